// wmr-replay: plays a candump -L log onto a bus.
//   wmr-replay LOG [OUT=IN ...] [--bus SPEC] [--ignore-timestamps] [--speed F] [--loop N]
//              [--skip-gaps S] [--filter ID[:MASK]]... [--exclude ID[:MASK]]... [--allow-actuation]
//              [--lenient] [--verbose] [--quiet]
// Timing: every frame has an absolute deadline on CLOCK_MONOTONIC,
//   deadline_k = start + offset_loop + (t_k - t_0 - shortened_gaps) / speed,
// and the sender sleeps with clock_nanosleep(TIMER_ABSTIME) until it: no error accumulates over long
// logs. --skip-gaps S shortens every gap longer than S seconds to S. --loop N plays the log N times
// (0 = forever), each pass starting right after the previous one's last frame.
// Interface mapping: canplayer's OUT=IN sends the frames recorded on interface IN to bus OUT (a bus spec,
// or a bare SocketCAN interface name). With mappings, frames of unmapped interfaces go to --bus if given,
// else they are not sent (like canplayer).
// Regression replay: `wmr-replay --through-firmware LOG` (through_firmware.hpp) runs the recorded inputs
// through firmware/runtime's FirmwareCycle and compares its outputs with the recorded ones.
// Safety: every frame that can move, re-arm or reconfigure a drive of the --driver-profile (default: of
// any profile; replay_core.hpp actuation_kind()) is withheld from buses that may reach real drivers
// (socketcan:) unless --allow-actuation is given; what was withheld is printed.
#include <sched.h>
#include <signal.h>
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

#include "firmware/config/options.hpp"
#include "hal/can/bus_factory.hpp"
#include "hal/util/strict_number.hpp"
#include "hal/util/version.hpp"
#include "tools/canlog/bus_open.hpp"
#include "tools/canlog/canlog.hpp"
#include "tools/canlog/realtime.hpp"
#include "tools/replay/replay_core.hpp"
#include "tools/replay/through_firmware.hpp"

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
  bool dry_run = false;           // open no bus: report what would be sent and withheld
  bool realtime = true;           // SCHED_FIFO + mlockall when permitted (best effort)
  replay::FirmwareArgs firmware;  // the firmware's options and robot keys for --through-firmware
  std::string driver_profile;     // --driver-profile as given
};

[[noreturn]] void usage(int rc) {
  std::fprintf(
      rc == 0 ? stdout : stderr,
      "usage: wmr-replay LOG [OUT=IN ...] [--bus SPEC] [--ignore-timestamps] [--speed F]\n"
      "                  [--loop N] [--skip-gaps S] [--filter ID[:MASK]]... [--exclude ID[:MASK]]...\n"
      "                  [--allow-actuation] [--driver-profile P] [--dry-run] [--no-rt] [--lenient] [--verbose]\n"
      "                  [--quiet]\n"
      "       wmr-replay --through-firmware LOG [--scenario fig3|s1|s2] [--config FILE] [--no-telemetry]\n"
      "                  [--first-cycle K] [KEY FLAGS] [--set SECTION.KEY=VALUE]... [--print-config]\n"
      "                  [--check-config] [--lenient]\n"
      "    KEY FLAGS: the robot configuration's flags of wmr-firmware (listed below), each an alias of one\n"
      "    key with the key table's range; --set any key (e.g. --set controller.sofbc_K1=50.5,50.5).\n"
      "    --mode realtime: the recorded firmware ran the real-time loop.\n"
      "    Feeds the recorded pose/driver frames into the firmware's cycle (k from the Sync counters) and\n"
      "    compares its MotorCommand/telemetry frames with the recorded ones; exit 0 identical, 1 diverged.\n"
      "  SPEC: %s.\n"
      "  Mappings: canplayer's OUT=IN: `vcan2=can0` sends the frames logged on can0 to vcan2; OUT is a\n"
      "  SPEC (`udp=can0`: the UDP bus) or a SocketCAN interface. With mappings, frames of an interface\n"
      "  without one are skipped (counted); without any, every frame goes to --bus SPEC.\n"
      "  canplayer options: -I LOG, -l N|i (= --loop N, 'i' endless), -t (= --ignore-timestamps),\n"
      "  -g MS (wake-up grid, MS in [0, %llu]: a frame is sent on the first MS-multiple at or after its\n"
      "  time; default 0 = exact deadlines), -s S (a gap longer than S s is skipped: the next frame goes\n"
      "  out at once; --skip-gaps S shortens it to S instead), -v (= --verbose).\n"
      "  IDs and masks are hex. --loop N plays N passes, N in [0, %llu] (0 = forever; a pass lasts at least\n"
      "  1 ms). --speed F in [%g, %g]. --skip-gaps S shortens gaps > S s to S s, S in [0, %g].\n"
      "  --through-firmware: --first-cycle K in [0, %lld].\n"
      "  Frames that move or reconfigure a drive are withheld from socketcan: buses unless --allow-actuation\n"
      "  (--driver-profile native|vesc|cia402|any, default any: native MotorCommand/EStopReset; VESC\n"
      "  commands (every packet but its statuses); CANopen NMT, SYNC, RPDOs, SDO requests, heartbeats,\n"
      "  LSS) and listed.\n"
      "  --no-rt: no SCHED_FIFO (else best effort, under RLIMIT_RTTIME). Exit 0 ok, 1 error, 2 usage.\n",
      canlog::bus_spec_help(), kMaxGapMs, kMaxLoops, kMinSpeed, kMaxSpeed, kMaxSkipGapsS, replay::kMaxFirstCycle);
  if (rc == 0)
    wmr::cli::print_usage(stdout, "(the robot configuration of --through-firmware)", nullptr, 0, wmr::cli::Keys::kAll,
                          "--bus");
  std::exit(rc);
}

Options parse_args(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto val = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "wmr-replay: %s: value is missing\n", a.c_str());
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
    } else if (a == "--ignore-timestamps" || a == "-t") o.replay.ignore_timestamps = true;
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
    else if (a == "--set") {
      const std::string kv = val();
      const std::size_t eq = kv.find('=');
      if (eq == std::string::npos || eq == 0) {
        std::fprintf(stderr, "wmr-replay: --set: '%s' is not KEY=VALUE (e.g. --set controller.sofbc_nu=0.5)\n",
                     kv.c_str());
        std::exit(2);
      }
      o.firmware.keys.push_back({a, kv.substr(0, eq), kv.substr(eq + 1)});
    } else if (a == "--scenario") o.firmware.scenario = val();
    else if (a == "--config") o.firmware.config = val();
    else if (a == "--print-config") o.firmware.print_config = true;
    else if (a == "--check-config") o.firmware.check_config = true;
    else if (a == "--first-cycle") {
      const std::string v = val();
      if (!wmr::util::take_int("wmr-replay", "--first-cycle", v.c_str(), 0, replay::kMaxFirstCycle,
                               o.firmware.first_cycle)) {
        std::exit(2);
      }
    } else if (a == "--no-telemetry") o.firmware.telemetry = 0;
    else if (a == "--driver-profile") o.driver_profile = val();
    else if (const int flag = wmr::config::find_flag(a.c_str()); flag >= 0) {
      // A key flag of the robot configuration (firmware/config/options.hpp): its key, for --through-firmware.
      const wmr::config::KeyInfo& ki =
          wmr::config::key_info(static_cast<std::size_t>(wmr::config::flag_key(static_cast<std::size_t>(flag))));
      o.firmware.keys.push_back({a, std::string(ki.section) + "." + ki.name, val()});
    } else if (a == "-h" || a == "--help") usage(0);
    else if (!a.empty() && a[0] == '-') {
      static constexpr const char* kOwn[] = {
          "--bus",         "--ignore-timestamps", "--speed",    "--loop",   "--skip-gaps",    "--filter",
          "--exclude",     "--allow-actuation",   "--dry-run",  "--no-rt",  "--lenient",      "--verbose",
          "--quiet",       "--through-firmware",  "--scenario", "--config", "--print-config", "--check-config",
          "--first-cycle", "--no-telemetry"};
      wmr::cli::Option own[sizeof kOwn / sizeof kOwn[0]];
      for (std::size_t j = 0; j < sizeof kOwn / sizeof kOwn[0]; ++j) own[j].name = kOwn[j];
      std::fprintf(stderr, "wmr-replay: unknown option '%s' (nearest: %s; see --help)\n", a.c_str(),
                   wmr::cli::nearest_option(a.c_str(), own, sizeof kOwn / sizeof kOwn[0], wmr::cli::Keys::kAll));
      std::exit(2);
    } else if (o.log_path.empty()) {
      o.log_path = a;
    } else {
      const std::size_t eq = a.find('=');
      if (eq == std::string::npos || eq == 0 || eq + 1 == a.size()) {
        std::fprintf(stderr, "wmr-replay: bad interface mapping '%s' (expected OUT=IN, e.g. vcan2=can0)\n", a.c_str());
        usage(2);
      }
      o.maps.emplace_back(a.substr(0, eq), a.substr(eq + 1));  // order resolved by resolve_maps()
    }
  }
  if (!o.driver_profile.empty()) {
    if (o.through_firmware) {
      o.firmware.keys.push_back({"--driver-profile", "drivers.profile", o.driver_profile});  // the profile run
    } else if (!replay::parse_guard_profile(o.driver_profile, o.replay.guard)) {
      // Replay onto a bus: whose actuation frames the guard withholds.
      std::fprintf(stderr, "wmr-replay: --driver-profile: '%s' is not native, vesc, cia402 or any\n",
                   o.driver_profile.c_str());
      std::exit(2);
    }
  }
  if (!o.firmware.keys.empty() && !replay::check_settings(o.firmware)) std::exit(2);
  if (o.log_path.empty()) usage(2);
  if (!o.through_firmware && o.bus_spec.empty() && o.maps.empty()) {
    std::fprintf(stderr, "wmr-replay: give --bus SPEC or OUT=IN mappings\n");
    usage(2);
  }
  return o;
}

bool is_spec(const std::string& s) { return s.find(':') != std::string::npos; }

// Interface assignments as canplayer's (can-utils canplayer.c, print_usage(): "<write-if>=<log-if>", e.g.
// "vcan2=can0  (send frames received from can0 on vcan2)"): the left side is the output, the right side an
// interface name of the log. The output is a bus spec (hal::kBusSpecHelp: `udp`, `udp:GROUP`, `loopback`,
// `can0`, `socketcan:IFACE`) or, as canplayer takes any network interface, a bare interface name
// (socketcan). With assignments, frames of an interface without one are skipped (canplayer: get_txidx()
// finds none and, assignments given, nothing is sent). A right side that is a bus spec is the IN=OUT order
// of older wmr-replay versions: refused with the canplayer spelling.
void resolve_maps(std::vector<std::pair<std::string, std::string>>& maps) {
  for (auto& [out, in] : maps) {
    if (is_spec(in)) {
      std::fprintf(stderr,
                   "wmr-replay: mapping '%s=%s': the right side is a log interface, not a bus; the order is "
                   "canplayer's OUT=IN ('%s=%s' sends the frames logged on %s to %s)\n",
                   out.c_str(), in.c_str(), in.c_str(), out.c_str(), out.c_str(), in.c_str());
      std::exit(2);
    }
    wmr::hal::BusSpec parsed;
    const bool parses = wmr::hal::parse_bus_spec(out, parsed) == wmr::hal::OpenStatus::kOk;
    if (!is_spec(out) && (!parses || parsed.kind == wmr::hal::BusKind::kSocketCan)) {
      out = "socketcan:" + out;  // a bare name: a SocketCAN interface, as canplayer's write-if
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (wmr::util::version_requested(argc, argv)) return wmr::util::print_version("wmr-replay");
  Options opt = parse_args(argc, argv);
  if (canlog::PcapReader::looks_like_pcap(opt.log_path)) {  // pcap or pcapng (tshark's default): binary
    std::fprintf(stderr,
                 "wmr-replay: %s is a pcap/pcapng capture, not a candump -L log: convert it first "
                 "(wmr-canlog convert %s OUT.log)\n",
                 opt.log_path.c_str(), opt.log_path.c_str());
    return 1;
  }
  if (opt.through_firmware) {
    return replay::run_through_firmware(opt.log_path, opt.firmware, opt.lenient);
  }

  canlog::LogReader reader;
  if (!reader.open(opt.log_path, opt.lenient)) {
    std::fprintf(stderr, "wmr-replay: %s\n", reader.error_message().c_str());
    return 1;
  }

  resolve_maps(opt.maps);

  // Every distinct output bus is opened once.
  std::vector<std::unique_ptr<canlog::HostBus>> owned;
  std::vector<replay::ReplayOutput> outputs;
  auto output_for_spec = [&](const std::string& spec) -> int {
    for (std::size_t i = 0; i < outputs.size(); ++i) {
      if (outputs[i].spec == spec) return static_cast<int>(i);
    }
    std::string err;
    std::unique_ptr<canlog::HostBus> bus = opt.dry_run ? std::make_unique<NullBus>() : canlog::open_bus(spec, err);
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
  for (const auto& [out, in] : opt.maps) routes.push_back({in, output_for_spec(out)});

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
  replay::ReplayStats st = replay::run_replay(reader, opt.replay, outputs, routes, default_out, sched, g_stop,
                                              opt.verbose ? stdout : nullptr);

  if (st.parse_failed) std::fprintf(stderr, "wmr-replay: %s\n", reader.error_message().c_str());
  for (const replay::WithheldFrame& w : st.withheld_first) {
    std::fprintf(stderr, "wmr-replay: withheld (line %zu, to %s): %s\n", w.line, w.output.c_str(), w.text.c_str());
  }
  if (!opt.quiet) {
    std::fprintf(stderr, "wmr-replay: %s%llu frames %s, %llu dropped (bus full), %llu send errors, %llu filtered",
                 opt.dry_run ? "dry run: " : "", static_cast<unsigned long long>(st.sent),
                 opt.dry_run ? "would be sent" : "sent", static_cast<unsigned long long>(st.dropped),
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
    for (const auto& [key, n] : st.withheld_by_id) {
      const bool ext = (key & replay::kExtendedKeyBit) != 0U;
      std::fprintf(stderr, ext ? " %s 0x%08X x%llu" : " %s 0x%03X x%llu", replay::actuation_name(key, opt.replay.guard),
                   key & ~replay::kExtendedKeyBit, static_cast<unsigned long long>(n));
    }
    std::fprintf(stderr, "; pass --allow-actuation to send them (motors will move)\n");
  }
  return (!st.parse_failed && st.send_errors == 0) ? 0 : 1;
}
