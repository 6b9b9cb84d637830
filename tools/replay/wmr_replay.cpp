// wmr-replay: plays a candump -L log onto a bus.
//   wmr-replay LOG [IN=OUT ...] [--bus SPEC] [--ignore-timestamps] [--speed F] [--loop N]
//              [--skip-gaps S] [--filter ID[:MASK]]... [--exclude ID[:MASK]]... [--allow-actuation]
//              [--lenient] [--verbose] [--quiet]
// Timing: every frame has an absolute deadline on CLOCK_MONOTONIC,
//   deadline_k = start + offset_loop + (t_k - t_0 - shortened_gaps) / speed,
// and the sender sleeps with clock_nanosleep(TIMER_ABSTIME) until it: no error accumulates over long
// logs. --skip-gaps S shortens every gap longer than S seconds to S. --loop N plays the log N times
// (0 = forever), each pass starting right after the previous one's last frame.
// Interface mapping: IN=OUT sends the frames recorded on interface IN to bus OUT (a bus spec, or a
// bare SocketCAN interface name). With mappings, frames of unmapped interfaces go to --bus if given,
// else they are not sent (like canplayer).
// Regression replay: `wmr-replay --through-firmware LOG` (through_firmware.hpp) runs the recorded inputs
// through firmware/runtime's FirmwareCycle and compares its outputs with the recorded ones.
// Safety: MotorCommand (0x201/0x202) and EStopReset (0x002) frames, the ones that make motors move,
// are withheld from buses that may reach real drivers (socketcan:) unless --allow-actuation is given;
// what was withheld is printed.
#include <signal.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/prctl.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "hal/util/strict_number.hpp"
#include "tools/canlog/bus_open.hpp"
#include "tools/canlog/canlog.hpp"
#include "tools/canlog/realtime.hpp"
#include "tools/replay/replay_core.hpp"
#include "tools/replay/through_firmware.hpp"
#include "hal/util/version.hpp"

namespace {

namespace canlog = wmr::tools::canlog;
namespace replay = wmr::tools::replay;

std::atomic<bool> g_stop{false};

// --dry-run: accepts every frame, sends nothing.
class NullBus final : public canlog::HostBus {
 public:
  wmr::hal::SendResult send(const wmr::hal::CanFrame&) override {
    ++counters_.tx_ok;
    return wmr::hal::SendResult::kOk;
  }
  wmr::hal::ReceiveResult receive(wmr::hal::CanFrame&, std::int64_t) override {
    return wmr::hal::ReceiveResult::kTimeout;
  }
  wmr::hal::BusState state() const override { return wmr::hal::BusState::kActive; }
  const wmr::hal::BusCounters& counters() const override { return counters_; }
  void note_dropped() override { ++counters_.tx_dropped; }

 private:
  wmr::hal::BusCounters counters_{};
};
extern "C" void on_signal(int) { g_stop.store(true); }

// Documented ranges of the numeric options (--help).
constexpr double kMinSpeed = 1e-3;
constexpr double kMaxSpeed = 1e3;
constexpr unsigned long long kMaxLoops = 1'000'000'000ULL;
constexpr double kMaxSkipGapsS = 1e6;
constexpr unsigned long long kMaxGapMs = 1'000'000;  // -g

struct Options {
  std::string log_path;
  std::string bus_spec;
  std::vector<std::pair<std::string, std::string>> maps;  // as typed (A=B); resolve_maps(): IN -> OUT spec
  replay::ReplayOptions replay;
  bool lenient = false;
  bool verbose = false;
  bool quiet = false;
  bool through_firmware = false;
  bool dry_run = false;  // open no bus: report what would be sent and withheld
  bool realtime = true;  // SCHED_FIFO + mlockall when permitted (best effort)
  std::vector<std::string> firmware_args;  // --set KEY=VALUE etc. for --through-firmware
};

[[noreturn]] void usage(int rc) {
  std::fprintf(rc == 0 ? stdout : stderr,
               "usage: wmr-replay LOG [OUT=IN | IN=OUT ...] [--bus SPEC] [--ignore-timestamps] [--speed F]\n"
               "                  [--loop N] [--skip-gaps S] [--filter ID[:MASK]]... [--exclude ID[:MASK]]...\n"
               "                  [--allow-actuation] [--dry-run] [--no-rt] [--lenient] [--verbose] [--quiet]\n"
               "       wmr-replay --through-firmware LOG [--scenario fig3|s1|s2] [--controller sofbc|ofbc] [--nu X]\n"
               "                  [--mode lockstep|realtime] [--pose-stale N] [--no-telemetry] [--first-cycle K]\n"
               "                  [--driver-profile native|vesc|cia402] [--vesc-ids R,L] [--cia402-nodes R,L]\n"
               "                  [--cia402-torque-per-volt X] [--cia402-gear-ratio N] [--cia402-max-torque N]\n"
               "                  [--set GAIN=VALUE | KEY=VALUE]... [--config FILE] [--print-config] [--check-config]\n"
               "                  [--lenient]\n"
               "    GAIN: sofbc.{k1,k2,lambda,kd,eps_t,nu,command_limit_V} | ofbc.{k1,k2,lambda,kd,eps_t}\n"
               "    Feeds the recorded pose/driver frames into the firmware's cycle (k from the Sync counters) and\n"
               "    compares its MotorCommand/telemetry frames with the recorded ones; exit 0 identical, 1 diverged.\n"
               "  SPEC: %s.\n"
               "  Mappings: canplayer's OUT=IN (`vcan0=can0`: frames logged on can0 are sent to vcan0) and IN=OUT\n"
               "  are both accepted: a side that is a SPEC (has ':', or 'loopback') is the output; of two bare\n"
               "  names the one the log contains is the input (the other a SocketCAN interface). Both or neither\n"
               "  in the log: refused (exit 2) with both readings; write the output as a SPEC to say which.\n"
               "  canplayer options: -I LOG, -l N|i (= --loop N, 'i' endless), -t (= --ignore-timestamps),\n"
               "  -g MS (wake-up grid, MS in [0, %llu]: a frame is sent on the first MS-multiple at or after its\n"
               "  time; default 0 = exact deadlines), -s S (a gap longer than S s is skipped: the next frame goes\n"
               "  out at once; --skip-gaps S shortens it to S instead), -v (= --verbose).\n"
               "  IDs and masks are hex. --loop N plays N passes, N in [0, %llu] (0 = forever; a pass lasts at least\n"
               "  1 ms). --speed F in [%g, %g]. --skip-gaps S shortens gaps > S s to S s, S in [0, %g].\n"
               "  --through-firmware: --nu X in [%g, %g], --pose-stale N in [1, %ld], --first-cycle K in [0, %lld],\n"
               "  --set GAIN=V with V in [%g, %g].\n"
               "  MotorCommand/EStopReset frames are withheld from socketcan: buses unless --allow-actuation.\n"
               "  --no-rt: no SCHED_FIFO (else best effort, under RLIMIT_RTTIME). Exit 0 ok, 1 error, 2 usage.\n",
               canlog::bus_spec_help(), kMaxGapMs, kMaxLoops, kMinSpeed, kMaxSpeed, kMaxSkipGapsS, replay::kMinNu, replay::kMaxNu,
               replay::kMaxPoseStale, replay::kMaxFirstCycle, replay::kMinGain, replay::kMaxGain);
  std::exit(rc);
}

Options parse_args(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto val = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "wmr-replay: %s needs a value (see --help)\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    auto number = [&](double lo, double hi) -> double {
      const std::string v = val();
      double x = 0.0;
      if (!wmr::util::take_double("wmr-replay", a.c_str(), v.c_str(), lo, hi, x)) std::exit(2);
      return x;
    };
    if (a == "--bus") o.bus_spec = val();
    // canplayer's spellings (can-utils canplayer.c): -I FILE, -l N|i, -g MS, -s S, -t, -v.
    else if (a == "-I") {
      if (!o.log_path.empty()) {
        std::fprintf(stderr, "wmr-replay: -I: the log is already given ('%s')\n", o.log_path.c_str());
        std::exit(2);
      }
      o.log_path = val();
    } else if (a == "-l") {
      const std::string v = val();
      if (v == "i") {
        o.replay.loops = 0;
      } else {
        unsigned long long n = 0;
        const wmr::util::NumberError e = wmr::util::parse_uint(v.c_str(), 1, kMaxLoops, n);
        if (e != wmr::util::NumberError::kOk) {
          std::fprintf(stderr, "wmr-replay: -l: '%s' %s (expected a whole number in [1, %llu] or 'i' for endless)\n",
                       v.c_str(), wmr::util::to_string(e), kMaxLoops);
          std::exit(2);
        }
        o.replay.loops = n;
      }
    } else if (a == "-g") {
      const std::string v = val();
      unsigned long long ms = 0;
      if (!wmr::util::take_uint("wmr-replay", "-g", v.c_str(), 0, kMaxGapMs, ms)) std::exit(2);
      o.replay.granularity_ns = static_cast<std::int64_t>(ms) * 1'000'000;
    } else if (a == "-s") {
      o.replay.skip_gaps_s = number(0.0, kMaxSkipGapsS);
      o.replay.skip_gap_to_s = 0.0;
    }
    else if (a == "--ignore-timestamps" || a == "-t") o.replay.ignore_timestamps = true;
    else if (a == "--speed") o.replay.speed = number(kMinSpeed, kMaxSpeed);
    else if (a == "--loop") {
      const std::string v = val();
      if (!wmr::util::take_uint("wmr-replay", "--loop", v.c_str(), 0, kMaxLoops, o.replay.loops)) std::exit(2);
    } else if (a == "--skip-gaps") o.replay.skip_gaps_s = number(0.0, kMaxSkipGapsS);
    else if (a == "--filter" || a == "--exclude") {
      replay::IdFilter f;
      const std::string v = val();
      if (!replay::parse_filter(v, f)) {
        std::fprintf(stderr, "wmr-replay: bad id filter '%s' (expected hex ID or ID:MASK)\n", v.c_str());
        usage(2);
      }
      (a == "--filter" ? o.replay.filters : o.replay.excludes).push_back(f);
    } else if (a == "--allow-actuation") o.replay.allow_actuation = true;
    else if (a == "--lenient") o.lenient = true;
    else if (a == "--verbose" || a == "-v") o.verbose = true;
    else if (a == "--quiet" || a == "-q") o.quiet = true;
    else if (a == "--through-firmware") o.through_firmware = true;
    else if (a == "--dry-run" || a == "-n") o.dry_run = true;
    else if (a == "--no-rt") o.realtime = false;
    else if (a == "--set") o.firmware_args.push_back(val());
    else if (a == "--scenario") o.firmware_args.push_back("scenario=" + val());
    else if (a == "--config") o.firmware_args.push_back("config=" + val());
    else if (a == "--print-config") o.firmware_args.push_back("print_config=1");
    else if (a == "--check-config") o.firmware_args.push_back("check_config=1");
    else if (a == "--controller") o.firmware_args.push_back("controller=" + val());
    else if (a == "--nu") o.firmware_args.push_back("nu=" + val());
    else if (a == "--pose-stale") o.firmware_args.push_back("pose_stale=" + val());
    else if (a == "--first-cycle") o.firmware_args.push_back("first_cycle=" + val());
    else if (a == "--no-telemetry") o.firmware_args.push_back("telemetry=0");
    else if (a == "--mode") o.firmware_args.push_back("mode=" + val());
    else if (a == "--driver-profile") o.firmware_args.push_back("driver_profile=" + val());
    else if (a == "--vesc-ids") o.firmware_args.push_back("vesc_ids=" + val());
    else if (a == "--cia402-nodes") o.firmware_args.push_back("cia402_nodes=" + val());
    else if (a == "--cia402-torque-per-volt") o.firmware_args.push_back("cia402_torque_per_volt=" + val());
    else if (a == "--cia402-gear-ratio") o.firmware_args.push_back("cia402_gear_ratio=" + val());
    else if (a == "--cia402-max-torque") o.firmware_args.push_back("cia402_max_torque=" + val());
    // (--through-firmware settings are checked, with their ranges, by replay::check_settings below)
    else if (a == "-h" || a == "--help") usage(0);
    else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "wmr-replay: unknown option '%s'\n", a.c_str());
      usage(2);
    } else if (o.log_path.empty()) {
      o.log_path = a;
    } else {
      const std::size_t eq = a.find('=');
      if (eq == std::string::npos || eq == 0 || eq + 1 == a.size()) {
        std::fprintf(stderr, "wmr-replay: bad interface mapping '%s' (expected IN=OUT)\n", a.c_str());
        usage(2);
      }
      o.maps.emplace_back(a.substr(0, eq), a.substr(eq + 1));  // order resolved by resolve_maps()
    }
  }
  if (!o.firmware_args.empty() && !replay::check_settings(o.firmware_args)) std::exit(2);
  if (o.log_path.empty()) usage(2);
  if (!o.through_firmware && o.bus_spec.empty() && o.maps.empty()) {
    std::fprintf(stderr, "wmr-replay: give --bus SPEC or IN=OUT mappings\n");
    usage(2);
  }
  return o;
}

bool is_spec(const std::string& s) { return s.find(':') != std::string::npos || s == "loopback"; }

// Interface mappings A=B in either order: can-utils' canplayer writes OUT=IN (`vcan0=can0`: frames logged
// on can0 go to vcan0), older wmr-replay IN=OUT. A side that is a bus spec (has ':' or is "loopback") is
// the output. Two bare names are resolved against the interfaces the log really contains: the one in the
// log is the input. Both or neither in the log is ambiguous: exit 2 with both readings.
void resolve_maps(std::vector<std::pair<std::string, std::string>>& maps, canlog::LogReader& reader) {
  std::vector<std::string> log_ifaces;
  bool scanned = false;
  std::string scan_error;  // the log's first error, if the scan for interface names met one
  for (auto& [a, b] : maps) {
    std::string in;
    std::string out;
    if (is_spec(b) && !is_spec(a)) {
      in = a, out = b;
    } else if (is_spec(a) && !is_spec(b)) {
      in = b, out = a;
    } else if (is_spec(a) && is_spec(b)) {
      std::fprintf(stderr, "wmr-replay: mapping '%s=%s' names two buses: one side must be a log interface\n",
                   a.c_str(), b.c_str());
      std::exit(2);
    } else {
      if (!scanned) {
        canlog::LogRecord rec;
        while (reader.next(rec)) {
          if (std::find(log_ifaces.begin(), log_ifaces.end(), rec.iface) == log_ifaces.end()) {
            log_ifaces.emplace_back(rec.iface);
          }
        }
        if (reader.failed()) scan_error = reader.error_message();
        reader.rewind();
        scanned = true;
      }
      const auto in_log = [&](const std::string& n) {
        return std::find(log_ifaces.begin(), log_ifaces.end(), n) != log_ifaces.end();
      };
      if (in_log(b) && !in_log(a)) {
        in = b, out = a;  // can-utils order OUT=IN
      } else if (in_log(a) && !in_log(b)) {
        in = a, out = b;  // IN=OUT
      } else if (!scan_error.empty()) {
        // Cannot be resolved from the frames before the error: the error is the news.
        std::fprintf(stderr, "wmr-replay: %s\n", scan_error.c_str());
        std::exit(1);
      } else {
        std::string seen;
        for (const std::string& n : log_ifaces) seen += (seen.empty() ? "" : ", ") + n;
        std::fprintf(stderr,
                     "wmr-replay: ambiguous mapping '%s=%s' (interfaces in the log: %s): it reads as 'logged on %s "
                     "-> %s' (canplayer's OUT=IN) or 'logged on %s -> %s' (IN=OUT); give the output as a bus spec "
                     "to say which: 'socketcan:%s=%s' or '%s=socketcan:%s'\n",
                     a.c_str(), b.c_str(), seen.empty() ? "none" : seen.c_str(), b.c_str(), a.c_str(), a.c_str(),
                     b.c_str(), a.c_str(), b.c_str(), a.c_str(), b.c_str());
        std::exit(2);
      }
    }
    if (!is_spec(out)) out = "socketcan:" + out;
    a = in;
    b = out;
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (wmr::util::version_requested(argc, argv)) return wmr::util::print_version("wmr-replay");
  Options opt = parse_args(argc, argv);
  if (opt.through_firmware) {
    return replay::run_through_firmware(opt.log_path, opt.firmware_args, opt.lenient);
  }

  canlog::LogReader reader;
  if (!reader.open(opt.log_path, opt.lenient)) {
    std::fprintf(stderr, "wmr-replay: %s\n", reader.error_message().c_str());
    return 1;
  }

  resolve_maps(opt.maps, reader);

  // Every distinct output bus is opened once.
  std::vector<std::unique_ptr<canlog::HostBus>> owned;
  std::vector<replay::ReplayOutput> outputs;
  auto output_for_spec = [&](const std::string& spec) -> int {
    for (std::size_t i = 0; i < outputs.size(); ++i) {
      if (outputs[i].spec == spec) return static_cast<int>(i);
    }
    std::string err;
    std::unique_ptr<canlog::HostBus> bus =
        opt.dry_run ? std::make_unique<NullBus>() : canlog::open_bus(spec, err);
    if (!bus) {
      std::fprintf(stderr, "wmr-replay: cannot open bus '%s': %s\n", spec.c_str(), err.c_str());
      std::exit(1);
    }
    outputs.push_back({spec, bus.get(), canlog::is_actuating_bus(spec)});
    owned.push_back(std::move(bus));
    return static_cast<int>(outputs.size() - 1);
  };
  const int default_out = opt.bus_spec.empty() ? -1 : output_for_spec(opt.bus_spec);
  std::vector<replay::Route> routes;
  for (const auto& [in, out] : opt.maps) routes.push_back({in, output_for_spec(out)});

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  // Wake-ups as close to the deadline as the kernel can: no timer slack (default 50 us).
  (void)prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
  bool rt_ok = false;
  if (opt.realtime && !opt.replay.ignore_timestamps) {
    // Best effort: a sleeping SCHED_FIFO sender wakes on time even on a busy machine (--no-rt: off).
    // Under RLIMIT_RTTIME: a sender that stops blocking is dropped to SCHED_OTHER by the kernel.
    constexpr int kFifoPriority = 20;
    rt_ok = wmr::tools::rt::enter_sched_fifo(kFifoPriority);
    if (rt_ok) (void)mlockall(MCL_CURRENT | MCL_FUTURE);
  }

  replay::MonotonicScheduler sched(g_stop);
  replay::ReplayStats st =
      replay::run_replay(reader, opt.replay, outputs, routes, default_out, sched, g_stop, opt.verbose ? stdout : nullptr);

  if (st.parse_failed) std::fprintf(stderr, "wmr-replay: %s\n", reader.error_message().c_str());
  for (const replay::WithheldFrame& w : st.withheld_first) {
    std::fprintf(stderr, "wmr-replay: withheld (line %zu, to %s): %s\n", w.line, w.output.c_str(), w.text.c_str());
  }
  if (!opt.quiet) {
    std::fprintf(stderr, "wmr-replay: %s%llu frames %s, %llu dropped (bus full), %llu send errors, %llu filtered",
                 opt.dry_run ? "dry run: " : "", static_cast<unsigned long long>(st.sent),
                 opt.dry_run ? "would be sent" : "sent",
                 static_cast<unsigned long long>(st.dropped),
                 static_cast<unsigned long long>(st.send_errors), static_cast<unsigned long long>(st.filtered));
    if (st.unrouted != 0) {
      std::fprintf(stderr, ", %llu on unmapped interfaces", static_cast<unsigned long long>(st.unrouted));
    }
    if (reader.skipped_lines() != 0) {
      std::fprintf(stderr, ", %zu malformed lines skipped (first: line %zu, %s)", reader.skipped_lines(),
                   reader.first_skipped_line(), canlog::to_string(reader.first_skipped_error()));
    }
    if (reader.skipped_can_fd() != 0) {
      std::fprintf(stderr, ", %zu CAN FD frames skipped: unsupported (CAN FD)", reader.skipped_can_fd());
    }
    std::fprintf(stderr, "\n");
    if (!st.late_ns.empty()) {
      std::sort(st.late_ns.begin(), st.late_ns.end());
      const auto pct = [&](double q) {
        const auto idx = static_cast<std::size_t>(q * static_cast<double>(st.late_ns.size() - 1));
        return static_cast<double>(st.late_ns[idx]) / 1e3;
      };
      std::fprintf(stderr, "wmr-replay: send time - deadline: median %.1f us, p99 %.1f us, max %.1f us (%s)\n",
                   pct(0.5), pct(0.99), static_cast<double>(st.late_max_ns) / 1e3,
                   !rt_ok                      ? "normal scheduling"
                   : wmr::tools::rt::demoted() ? "SCHED_FIFO, dropped to normal by RLIMIT_RTTIME"
                                               : "SCHED_FIFO");
    }
  }
  if (st.withheld != 0) {
    std::fprintf(stderr, "wmr-replay: WITHHELD %llu actuation frames from real-bus outputs:",
                 static_cast<unsigned long long>(st.withheld));
    for (const auto& [id, n] : st.withheld_by_id) {
      std::fprintf(stderr, " %s 0x%03X x%llu", replay::actuation_name(id), id, static_cast<unsigned long long>(n));
    }
    std::fprintf(stderr, "; pass --allow-actuation to send them (motors will move)\n");
  }
  return (!st.parse_failed && st.send_errors == 0) ? 0 : 1;
}
