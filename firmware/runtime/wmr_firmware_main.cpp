// wmr-firmware: the 50 Hz firmware (FirmwareCycle inside the real-time or lockstep loop) on a CAN bus.
//
//   wmr-firmware --bus SPEC [options]   (usage() lists the options and their ranges)
//
// SPEC: a bus string of hal/can/bus_factory.hpp (usage() prints hal::kBusSpecHelp). Without --tf/--cycles the
// loop runs until SIGINT/SIGTERM. --log writes the firmware's view per cycle (cycle_log.hpp), --stats a
// JSON summary (timing statistics, counters). Every number is parsed strictly (hal/util/strict_number.hpp):
// a bad value is exit 2 with one line naming the option and its range.
// Exit status: 0 done (all cycles) or stopped (SIGINT/SIGTERM); 1 runtime error (bus or file cannot be
// opened, startup timeout, bus error, a log/stats write failed); 2 usage; 3 plant lost (lockstep: the
// emulator did not answer --max-lockstep-timeouts cycles in a row); 128+N after signal N other than
// SIGINT/SIGTERM (SIGHUP, SIGQUIT, SIGUSR1/2, SIGALRM, SIGXCPU, SIGPIPE from a closed stdout): the loop
// stops as on SIGINT, the log and the stats are written (stats "signal": N). On every exit after the bus
// is open the loop has sent mode-off 0 V to both drivers; the summary says whether the bus took it.
// Built under the firmware rules: no heap in the loop (the bus is opened, the log file and the statistics
// are set up before it), no exceptions, no iostreams.
#include <sched.h>
#include <sys/mman.h>
#include <sys/random.h>
#include <sys/resource.h>
#include <time.h>

#include <array>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "firmware/drivers/driver_options.hpp"
#include "firmware/config/robot_config.hpp"
#include "firmware/config/waypoint_file.hpp"
#include "firmware/runtime/cycle_log.hpp"
#include "firmware/runtime/firmware_cycle.hpp"
#include "firmware/runtime/runtime_loop.hpp"
#include "hal/can/bus_factory.hpp"
#include "hal/protocol/secoc.hpp"
#include "hal/can/spin_wait.hpp"
#include "hal/clock/clock.hpp"
#include "hal/util/exit_status.hpp"
#include "hal/util/json_writer.hpp"
#include "hal/util/same_file.hpp"
#include "firmware/config/localisation_config.hpp"
#include "hal/util/strict_number.hpp"
#include "hal/util/version.hpp"

namespace {

using namespace wmr;

volatile std::sig_atomic_t g_stop = 0;
volatile std::sig_atomic_t g_signal = 0;  // the first signal that ended the run (0: none)
void on_signal(int sig) {
  if (g_signal == 0) g_signal = sig;
  g_stop = 1;
}

// Every signal whose default action ends the process without a core dump or whose sender asks for an end:
// each one ends the loop like a stop (final mode-off frames, the log, the stats, the summary). SIGPIPE is
// among them: a closed stdout raises it at the next write (the start-up line, the summary), and the write
// returns EPIPE. SIGINT/SIGTERM are an asked-for stop (exit 0); the others exit 128+N after the motors are off.
constexpr int kStopSignals[] = {SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGUSR1, SIGUSR2, SIGALRM, SIGXCPU, SIGPIPE};

// --log and --stats on one file (a path, a symbolic or hard link to it) are refused before either is
// written. Its own frame (not inlined): main()'s is within the 4 KiB stack budget.
[[gnu::noinline]] bool outputs_distinct(const char* log_path, const char* stats_path) {
  const util::OutputPath outs[] = {{"--log", log_path}, {"--stats", stats_path}};
  char msg[512];  // long paths are cut in the message only
  if (util::distinct_outputs(outs, 2, msg, sizeof msg)) return true;
  std::fprintf(stderr, "wmr-firmware: %s\n", msg);
  return false;
}

// Large objects in static storage (not on the stack, not on the heap).
runtime::LoopStats g_stats;
runtime::CycleCsvLog g_log;

// Option ranges (documented in usage()).
constexpr const char* kProg = "wmr-firmware";
constexpr double kNuMin = 1e-6;
constexpr double kNuMax = 1e6;
constexpr double kCommandLimitMax_V = 24.0;             // the drivers saturate at 24 V anyway
constexpr double kTfMin_s = 0.02;                       // at least one cycle (--tf 0.001 would be 0 cycles)
constexpr double kTfMax_s = 1e7;                        // ~115 days
constexpr long long kCyclesMax = 500'000'000;           // 1e7 s at 50 Hz
constexpr long long kPoseStaleMax = 1000;               // cycles (20 s)
constexpr long long kLockstepTimeoutMaxMs = 3'600'000;  // 1 h (x 1e6 ns: no overflow)
constexpr long long kMaxLockstepTimeoutsMax = 1'000'000;
constexpr long long kLockstepSpinMaxUs = hal::kMaxLockstepSpin_ns / 1000;  // 10 ms
constexpr long long kLockstepSpinDefaultUs = wmr::hal::kLockstepSpinDefault_us;
constexpr double kMaxSpeedMin_mps = 0.1;
constexpr double kMaxSpeedMax_mps = 100.0;

void usage() {
  std::fprintf(stderr,
               "usage: wmr-firmware --bus SPEC [--config FILE] [--print-config] [--check-config] [--set KEY=VALUE]...\n"
               "                    [--mode realtime|lockstep] [--scenario fig3|s1|s2]\n"
               "                    [--controller sofbc|ofbc] [--nu X] [--command-limit V] [--tf SECONDS | --cycles N]\n"
               "                    [--log FILE] [--stats FILE] [--pose-stale N] [--lockstep-timeout-ms N]\n"
               "                    [--max-lockstep-timeouts N] [--lockstep-spin-us N] [--max-speed MPS] [--no-telemetry]\n"
               "                    [--sched-fifo PRIO] [--mlockall] [--cpu N] [--quiet]\n"
               "  SPEC: %s (or [bus] interface of the config)\n"
               "  --config FILE              robot configuration (configs/README.md); --scenario NAME = configs/paper/NAME.ini\n"
               "                             (the built-in defaults); flags override the file\n"
               "  --print-config             print the effective configuration (a valid config file) and exit\n"
               "  --check-config             validate the configuration, print its fingerprint and exit\n"
               "  --set KEY=VALUE            one configuration key (e.g. --set rate_hz=100), same ranges as the file\n"
               "  --nu X                     SOFBC nu, in [1e-06, 1e+06] (default 1)\n"
               "  --command-limit V          command limit, in [0, 24] V (0 = the paper's law; default 0)\n"
               "  --tf SECONDS               run length, in [0.02, 1e+07] s (round(tf / 0.02) >= 1 cycles)\n"
               "  --cycles N                 run length, in [1, 500000000] cycles\n"
               "  --pose-stale N             pose stale limit (age of the data), in [1, 1000] cycles (default 3)\n"
               "  --lockstep-timeout-ms N    lockstep wait for the plant, in [1, 3600000] ms (default 1000)\n"
               "  --max-lockstep-timeouts N  lockstep timeouts in a row before exit 3, in [0, 1000000]\n"
               "                             (0 = never give up; default 3)\n"
               "  --lockstep-spin-us N       lockstep: poll for the plant's answer up to N us before blocking,\n"
               "                             in [0, 10000] (0 = block at once; default 100; 0 under --sched-fifo;\n"
               "                             real time never polls)\n"
               "  --max-speed MPS            pose plausibility: max speed of P_0, in [0.1, 100] m/s (default 5)\n"
               "  --sched-fifo PRIO          SCHED_FIFO priority, in [1, 99]\n"
               "  --cpu N                    pin to CPU N, in [0, %d]\n"
               "  exit status: 0 done/stopped, 1 runtime error, 2 usage, 3 plant lost (lockstep)\n",
               hal::kBusSpecHelp, CPU_SETSIZE - 1);
  std::fputs(drivers::kDriverOptionsUsage, stderr);
}

// CLOCK_REALTIME: the clock of the kernel receive timestamps (SO_TIMESTAMPNS) of SocketCAN and UDP frames.
class WallClock final : public hal::Clock {
 public:
  [[nodiscard]] std::int64_t now_ns() const override {
    timespec ts{};
    clock_gettime(CLOCK_REALTIME, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * hal::kNsPerSecond + ts.tv_nsec;
  }
  void sleep_until(std::int64_t /*deadline_ns*/) override {}  // only read, never slept on
};

using StatsWriter = util::JsonWriter<util::JsonFileSink>;

void print_hist(StatsWriter& w, const char* name, const runtime::LoopHistogram& h) {
  constexpr int kUsDecimals = 3;  // nanosecond resolution, printed in microseconds
  w.begin_object(name);
  w.unsigned_integer("count", h.count());
  w.number("min_us", static_cast<double>(h.min_ns()) * 1e-3, kUsDecimals);
  w.number("mean_us", h.mean_ns() * 1e-3, kUsDecimals);
  w.number("p99_us", static_cast<double>(h.percentile_ns(0.99)) * 1e-3, kUsDecimals);
  w.number("max_us", static_cast<double>(h.max_ns()) * 1e-3, kUsDecimals);
  w.end_object();
}

// The --stats document (hal/util/json_writer.hpp: always valid JSON). Returns false if a write failed.
bool write_stats(std::FILE* f, const char* mode, runtime::LoopResult result, const runtime::FirmwareCycle& cycle,
                 const hal::CanBus& bus, std::uint32_t fingerprint, const char* config_file, int rate_hz) {
  const runtime::CycleCounters& c = cycle.counters();
  const hal::BusCounters& b = bus.counters();
  util::JsonFileSink sink{f};
  StatsWriter w(sink, "wmr-firmware --stats");
  w.begin_object();
  char version[256];
  util::format_version(version, sizeof version);
  w.string("version", version);  // hal/util/version.hpp: git describe, build type, target, compiler
  w.string("mode", mode);
  w.string("result", runtime::to_string(result));
  w.unsigned_integer("signal", static_cast<unsigned>(g_signal));  // the signal that ended the run, 0: none
  w.string("driver_profile", drivers::to_string(cycle.drivers().kind()));
  char crc_text[16];
  std::snprintf(crc_text, sizeof crc_text, "0x%08x", fingerprint);
  w.string("config_fingerprint", crc_text);  // firmware/config: CRC-32 of the effective configuration
  w.string("config_file", config_file);
  w.unsigned_integer("rate_hz", static_cast<unsigned>(rate_hz));
  w.unsigned_integer("cycles_run", g_stats.cycles_run);
  w.unsigned_integer("missed_cycles", g_stats.missed_cycles);
  w.unsigned_integer("lockstep_timeouts", g_stats.lockstep_timeouts);
  w.number("wall_s", static_cast<double>(g_stats.wall_ns) * 1e-9, 6);
  print_hist(w, "exec_time", g_stats.exec_ns);
  print_hist(w, "period_jitter", g_stats.period_jitter_ns);
  print_hist(w, "wake_latency", g_stats.wake_latency_ns);
  w.unsigned_integer("frames_in", c.frames_in);
  w.unsigned_integer("decode_rejected", c.decode.rejected());
  w.unsigned_integer("frames_unknown", c.frames_unknown);
  w.unsigned_integer("pose_pairs", c.pose_pairs);
  w.unsigned_integer("pose_counter_gaps", c.pose_counter_gaps);
  w.unsigned_integer("controller_errors", c.controller_errors);
  w.unsigned_integer("controller_resets", c.controller_resets);
  w.unsigned_integer("commands_enabled", c.commands_enabled);
  w.unsigned_integer("fault_entries", cycle.supervisor().fault_entries());
  w.unsigned_integer("estops", c.estops);
  w.unsigned_integer("resets", c.resets);
  // E2E and applied-voltage checks (hal/protocol/e2e.hpp, FaultReason 13/14).
  w.unsigned_integer("bad_crc", c.decode.bad_crc);
  w.unsigned_integer("e2e_rejected", c.e2e_pose_xy.rejected() + c.e2e_pose_heading.rejected() +
                                         c.e2e_estop.rejected() + c.e2e_reset.rejected());
  w.unsigned_integer("applied_checks", c.applied_checks);
  w.unsigned_integer("applied_mismatches", c.applied_mismatches);
  // A third node: recorded resets (wrong nonce), E2E streams that failed and recovered (e2e.hpp).
  w.unsigned_integer("resets_rejected", c.resets_rejected);
  w.unsigned_integer("resets_wrong_nonce", c.resets_wrong_nonce);
  w.unsigned_integer("e2e_failures", c.e2e_pose_xy.failures + c.e2e_pose_heading.failures + c.e2e_estop.failures +
                                         c.e2e_reset.failures);
  w.unsigned_integer("e2e_recoveries", c.e2e_pose_xy.recoveries + c.e2e_pose_heading.recoveries +
                                           c.e2e_estop.recoveries + c.e2e_reset.recoveries);
  w.begin_object("drivers");  // the driver profile's counters (firmware/drivers/driver_profile.hpp)
  w.unsigned_integer("frames_taken", c.drivers.frames_taken);
  w.unsigned_integer("frames_foreign_id", c.drivers.frames_foreign_id);
  w.unsigned_integer("frames_std_ignored", c.drivers.frames_std_ignored);
  w.unsigned_integer("frames_rejected", c.drivers.frames_rejected);
  w.unsigned_integer("frames_emitted", c.drivers.frames_emitted);
  w.unsigned_integer("frames_truncated", c.drivers.frames_truncated);
  w.unsigned_integer("duty_clamped", c.drivers.duty_clamped);
  w.unsigned_integer("applied_unmatched", c.drivers.applied_unmatched);
  w.unsigned_integer("vin_implausible", c.drivers.vin_implausible);
  w.unsigned_integer("startup_steps", c.drivers.startup_steps);
  w.unsigned_integer("faults", c.drivers.faults);
  w.end_object();
  w.begin_object("bus");
  w.unsigned_integer("tx_ok", b.tx_ok);
  w.unsigned_integer("tx_would_block", b.tx_would_block);
  w.unsigned_integer("tx_dropped", b.tx_dropped);
  w.unsigned_integer("tx_error", b.tx_error);
  w.unsigned_integer("rx_ok", b.rx_ok);
  w.unsigned_integer("rx_rejected", b.rx_rejected);
  w.unsigned_integer("error_frames", b.error_frames);
  w.unsigned_integer("bus_off_events", b.bus_off_events);
  w.unsigned_integer("rx_wrong_id_format", b.rx_wrong_id_format);  // our ids as extended frames: ignored
  w.end_object();
  w.unsigned_integer("rx_buffer_full", g_stats.rx_buffer_full);
  w.unsigned_integer("rx_dropped_oldest", g_stats.rx_dropped_oldest);
  w.unsigned_integer("rx_drain_limit", g_stats.rx_drain_limit);
  w.unsigned_integer("frames_dropped", c.frames_dropped);
  w.unsigned_integer("lockstep_timeouts_max_run", g_stats.lockstep_timeouts_max_run);
  w.unsigned_integer("plant_lost_cycles", c.plant_lost_cycles);
  w.unsigned_integer("pose_stale_on_arrival", c.pose_stale_on_arrival);
  w.unsigned_integer("pose_out_of_order", c.pose_out_of_order);
  w.unsigned_integer("pose_implausible", c.pose_implausible);
  w.unsigned_integer("final_off_sent", g_stats.final_off_sent);
  w.unsigned_integer("final_off_failed", g_stats.final_off_failed);
  w.unsigned_integer("loop_tx_would_block", g_stats.tx_would_block);
  w.unsigned_integer("loop_tx_errors", g_stats.tx_errors);
  w.unsigned_integer("loop_rx_errors", g_stats.rx_errors);
  w.unsigned_integer("final_state", static_cast<unsigned>(cycle.last().decision.state));
  w.string("final_reason", supervisor::to_string(cycle.last().decision.reason));
  w.finish();
  return !sink.failed() && !w.misused();
}

}  // namespace

int main(int argc, char** argv) {
  if (wmr::util::version_requested(argc, argv)) return wmr::util::print_version("wmr-firmware");
  const char* bus_spec = nullptr;
  const char* mode_name = nullptr;  // nullptr: the configuration's [loop] mode
  const char* scenario = "s1";
  const char* controller_name = nullptr;
  const char* config_path = nullptr;
  bool print_config = false;
  bool check_config = false;
  constexpr int kMaxSets = 64;
  const char* sets[kMaxSets] = {};
  int n_sets = 0;
  // Flags given on the command line (they override the configuration file).
  bool have_nu = false, have_limit = false, have_pose_stale = false, have_timeout = false, have_max_timeouts = false,
       have_max_speed = false;
  const char* log_path = nullptr;
  const char* stats_path = nullptr;
  double nu = 1.0;
  double command_limit_V = 0.0;
  double tf_s = -1.0;
  long long cycles = -1;
  long long pose_stale = 3;
  long long lockstep_timeout_ms = 1000;
  long long max_lockstep_timeouts = 3;
  long long lockstep_spin_us = kLockstepSpinDefaultUs;
  double max_speed_mps = supervisor::SupervisorConfig{}.max_speed_mps;
  long long fifo_prio = -1;
  long long cpu = -1;
  bool lock_memory = false;
  bool telemetry = true;
  bool quiet = false;
  static drivers::DriverConfig driver_cfg;  // static storage (main()'s frame: 4 KiB stack budget)
  bool cli_driver = false;  // a --driver-profile / --vesc-* option: they replace the [drivers] section

  for (int i = 1; i < argc; ++i) {
    const char* a = argv[i];
    auto is = [&](const char* name) { return std::strcmp(a, name) == 0; };
    // The option's value (nullptr when missing: the strict parsers report it as "is missing").
    auto value = [&]() -> const char* { return i + 1 < argc ? argv[++i] : nullptr; };
    auto text = [&](const char*& out) {
      out = value();
      if (out == nullptr) std::fprintf(stderr, "%s: %s: value is missing\n", kProg, a);
      return out != nullptr;
    };
    bool ok = true;
    bool driver_option = false;
    if (!drivers::take_driver_option(kProg, a, value, driver_cfg, driver_option)) return 2;
    cli_driver = cli_driver || driver_option;
    if (driver_option) continue;
    if (is("--bus")) {
      ok = text(bus_spec);
    } else if (is("--mode")) {
      ok = text(mode_name);
    } else if (is("--scenario")) {
      ok = text(scenario);
    } else if (is("--controller")) {
      ok = text(controller_name);
    } else if (is("--log")) {
      ok = text(log_path);
    } else if (is("--stats")) {
      ok = text(stats_path);
    } else if (is("--config")) {
      ok = text(config_path);
    } else if (is("--print-config")) {
      print_config = true;
    } else if (is("--check-config")) {
      check_config = true;
    } else if (is("--set")) {
      const char* kv = nullptr;
      ok = text(kv);
      if (ok && n_sets == kMaxSets) {
        std::fprintf(stderr, "%s: --set: at most %d\n", kProg, kMaxSets);
        ok = false;
      } else if (ok) {
        sets[n_sets++] = kv;
      }
    } else if (is("--nu")) {
      ok = have_nu = util::take_double(kProg, a, value(), kNuMin, kNuMax, nu);
    } else if (is("--command-limit")) {
      ok = have_limit = util::take_double(kProg, a, value(), 0.0, kCommandLimitMax_V, command_limit_V);
    } else if (is("--tf")) {
      ok = util::take_double(kProg, a, value(), kTfMin_s, kTfMax_s, tf_s);
    } else if (is("--cycles")) {
      ok = util::take_int(kProg, a, value(), 1, kCyclesMax, cycles);
    } else if (is("--pose-stale")) {
      ok = have_pose_stale = util::take_int(kProg, a, value(), 1, kPoseStaleMax, pose_stale);
    } else if (is("--lockstep-timeout-ms")) {
      ok = have_timeout = util::take_int(kProg, a, value(), 1, kLockstepTimeoutMaxMs, lockstep_timeout_ms);
    } else if (is("--max-lockstep-timeouts")) {
      ok = have_max_timeouts = util::take_int(kProg, a, value(), 0, kMaxLockstepTimeoutsMax, max_lockstep_timeouts);
    } else if (is("--lockstep-spin-us")) {
      ok = util::take_int(kProg, a, value(), 0, kLockstepSpinMaxUs, lockstep_spin_us);
    } else if (is("--max-speed")) {
      ok = have_max_speed = util::take_double(kProg, a, value(), kMaxSpeedMin_mps, kMaxSpeedMax_mps, max_speed_mps);
    } else if (is("--sched-fifo")) {
      ok = util::take_int(kProg, a, value(), 1, 99, fifo_prio);
    } else if (is("--cpu")) {
      ok = util::take_int(kProg, a, value(), 0, CPU_SETSIZE - 1, cpu);
    } else if (is("--mlockall")) {
      lock_memory = true;
    } else if (is("--no-telemetry")) {
      telemetry = false;
    } else if (is("--quiet")) {
      quiet = true;
    } else if (is("-h") || is("--help")) {
      usage();
      return 0;
    } else {
      std::fprintf(stderr, "%s: unknown argument %s (see --help)\n", kProg, a);
      ok = false;
    }
    if (!ok) return 2;  // the one line naming the option (and its range) is printed
  }
  // Start-up configuration in a frame of its own (the lambda below; its code stays in place, not re-indented,
  // so that it reads in order): the robot configuration (RobotConfig, 2 KiB) lives only while it is read and
  // applied, on that frame, instead of in static storage for the whole run (wmr-firmware's static RAM budget
  // is 64 KiB, tools/size-report). main() keeps what the run needs: cc, lo, driver_cfg, the fingerprint, the
  // bus string, the rate. The lambda returns an exit status, or -1 to go on.
  static runtime::CycleConfig cc;  // static storage: keeps main()'s frame within the 4 KiB stack budget
  runtime::LoopOptions lo;
  std::uint32_t fingerprint = 0;
  char bus_text[config::kTextChars] = {};  // [bus] interface (or --bus)
  int rate_hz = 0;
  bool ofbc = false;
  const int configured = [&]() -> int {
  // The configuration: the scenario's built-in values (= configs/paper/NAME.ini), the file over them, the
  // flags over both (source "flag" in --print-config).
  config::PaperScenario paper_scenario{};
  if (!config::parse_scenario(scenario, paper_scenario)) {
    std::fprintf(stderr, "%s: --scenario: unknown scenario %s (fig3, s1, s2)\n", kProg, scenario);
    return 2;
  }
  config::RobotConfig rc = config::RobotConfig::paper(paper_scenario);  // on the lambda's frame (start-up only)
  if (config_path != nullptr) {
    const config::ConfigResult r = config::load_robot_config(config_path, rc);  // [plant] is ignored
    if (!r.ok()) {
      std::fprintf(stderr, "%s: --config: %s\n", kProg, r.message);
      return 2;
    }
  }
  if (controller_name != nullptr) {
    const config::ConfigResult r = config::set_from_flag(rc, "controller.kind", controller_name);
    if (!r.ok()) {
      std::fprintf(stderr, "%s: --controller: unknown controller %s (sofbc, ofbc)\n", kProg, controller_name);
      return 2;
    }
  }
  if (mode_name != nullptr) {
    const config::ConfigResult r = config::set_from_flag(rc, "loop.mode", mode_name);
    if (!r.ok()) {
      std::fprintf(stderr, "%s: --mode: unknown mode %s (realtime, lockstep)\n", kProg, mode_name);
      return 2;
    }
  }
  if (bus_spec != nullptr) {
    const config::ConfigResult r = config::set_from_flag(rc, "bus.interface", bus_spec);
    if (!r.ok()) {
      std::fprintf(stderr, "%s: --bus: %s\n", kProg, r.message);
      return 2;
    }
  }
  if (have_nu) {
    rc.sofbc.nu = nu;
    config::mark_flag(rc, "sofbc_nu");
  }
  if (have_limit) {
    rc.sofbc.command_limit_V = command_limit_V;  // 0: the paper's law (see SofbcGains)
    config::mark_flag(rc, "command_limit_V");
  }
  if (have_pose_stale) {
    rc.supervisor.pose_stale_cycles = static_cast<std::uint32_t>(pose_stale);
    config::mark_flag(rc, "pose_stale_cycles");
  }
  if (have_max_speed) {
    rc.supervisor.max_speed_mps = max_speed_mps;
    config::mark_flag(rc, "max_speed_mps");
  }
  if (have_timeout) {
    rc.lockstep_timeout_ms = lockstep_timeout_ms;
    config::mark_flag(rc, "lockstep_timeout_ms");
  }
  if (have_max_timeouts) {
    rc.max_lockstep_timeouts = max_lockstep_timeouts;
    config::mark_flag(rc, "max_lockstep_timeouts");
  }
  for (int s = 0; s < n_sets; ++s) {
    char key[config::kTextChars] = {};
    const char* eq = std::strchr(sets[s], '=');
    const std::size_t kl = eq != nullptr ? static_cast<std::size_t>(eq - sets[s]) : 0;
    if (eq == nullptr || kl == 0 || kl >= sizeof key) {
      std::fprintf(stderr, "%s: --set: '%s' is not KEY=VALUE\n", kProg, sets[s]);
      return 2;
    }
    std::memcpy(key, sets[s], kl);
    const config::ConfigResult r = config::set_from_flag(rc, key, eq + 1);
    if (!r.ok()) {
      std::fprintf(stderr, "%s: --set: %s\n", kProg, r.message);
      return 2;
    }
  }
  {
    const config::ConfigResult r = config::controller_config(rc, cc.controller);
    if (!r.ok()) {
      std::fprintf(stderr, "%s: --config: %s\n", kProg, r.message);
      return 2;
    }
  }
  // [drivers] (firmware/config) <-> drivers::DriverConfig; command-line driver options replace the section
  // (and are written back, so the fingerprint and --print-config show what runs).
  if (cli_driver) {
    if (!drivers::profile_available(driver_cfg.kind) ||
        !config::set_from_flag(rc, "drivers.profile", drivers::to_string(driver_cfg.kind)).ok()) {
      std::fprintf(stderr, "%s: --driver-profile: %s is not built into this firmware\n", kProg,
                   drivers::to_string(driver_cfg.kind));
      return 2;
    }
    rc.vesc_right_id = driver_cfg.vesc.ids[0];
    rc.vesc_left_id = driver_cfg.vesc.ids[1];
    rc.vesc_nominal_V = driver_cfg.vesc.nominal_V;
    rc.vesc_max_duty = driver_cfg.vesc.max_duty;
    rc.vesc_status_timeout_cycles = driver_cfg.vesc.status_timeout_cycles;
    rc.vesc_min_input_V = driver_cfg.vesc.min_input_V;
    for (const char* k : {"vesc_right_id", "vesc_left_id", "vesc_nominal_V", "vesc_max_duty",
                          "vesc_status_timeout_cycles", "vesc_min_input_V"}) {
      (void)config::mark_flag(rc, k);
    }
    if (driver_cfg.kind == drivers::ProfileKind::kCia402) {
      rc.right_node_id = driver_cfg.cia402.node_id[0];
      rc.left_node_id = driver_cfg.cia402.node_id[1];
      rc.cia402_torque_per_volt_Nm_per_V = driver_cfg.cia402.torque_per_volt_Nm_per_V;
      rc.cia402_gear_ratio = driver_cfg.cia402.gear_ratio;
      rc.cia402_max_torque_permille = driver_cfg.cia402.max_torque_permille;
      for (const char* k : {"right_node_id", "left_node_id", "cia402_torque_per_volt_Nm_per_V", "cia402_gear_ratio",
                            "cia402_max_torque_permille"}) {
        (void)config::mark_flag(rc, k);
      }
    }
  }
  static_assert(static_cast<int>(config::DriverProfileKind::kCia402) == static_cast<int>(drivers::ProfileKind::kCia402));
  static_assert(static_cast<int>(config::DriverProfileKind::kVesc) == static_cast<int>(drivers::ProfileKind::kVesc));
  driver_cfg.kind = static_cast<drivers::ProfileKind>(static_cast<std::uint8_t>(rc.driver_profile));
  driver_cfg.vesc.ids = {static_cast<std::uint8_t>(rc.vesc_right_id), static_cast<std::uint8_t>(rc.vesc_left_id)};
  driver_cfg.vesc.nominal_V = rc.vesc_nominal_V;
  driver_cfg.vesc.max_duty = rc.vesc_max_duty;
  driver_cfg.vesc.status_timeout_cycles = rc.vesc_status_timeout_cycles;
  driver_cfg.vesc.min_input_V = rc.vesc_min_input_V;
  // [security] auth = cmac: the per-robot key (hal/protocol/secoc.hpp), refused unless only we can read it.
  if (rc.auth == config::AuthMode::kCmac) {
    static hal::protocol::secoc::CommandAuthenticator auth;  // outlives the cycle (NativeParams::auth)
    if (rc.driver_profile != config::DriverProfileKind::kNative) {
      std::fprintf(stderr, "%s: [security] auth = cmac needs [drivers] profile = native\n", kProg);
      return 2;
    }
    if (rc.key_file[0] != '/') {
      std::fprintf(stderr, "%s: [security] key_file: an absolute path is needed (got '%s')\n", kProg, rc.key_file);
      return 2;
    }
    hal::protocol::secoc::Key key{};
    unsigned mode = 0;
    const hal::protocol::secoc::KeyFileError ke = hal::protocol::secoc::read_key_file(rc.key_file, key, mode);
    if (ke != hal::protocol::secoc::KeyFileError::kOk) {
      std::fprintf(stderr, "%s: [security] key_file %s: %s (mode %04o)\n", kProg, rc.key_file,
                   hal::protocol::secoc::to_string(ke), mode);
      return 2;
    }
    auth.set_key(key);
    driver_cfg.native.auth = &auth;
  }
  driver_cfg.vesc.max_input_V = rc.vesc_max_input_V;
  driver_cfg.vesc.vin_step_max_V = rc.vesc_vin_step_max_V;
  driver_cfg.vesc.vin_agree_V = rc.vesc_vin_agree_V;
  if (driver_cfg.kind == drivers::ProfileKind::kCia402) {
    driver_cfg.cia402.node_id = {static_cast<std::uint8_t>(rc.right_node_id), static_cast<std::uint8_t>(rc.left_node_id)};
  }
  driver_cfg.cia402.torque_per_volt_Nm_per_V = rc.cia402_torque_per_volt_Nm_per_V;
  driver_cfg.cia402.gear_ratio = rc.cia402_gear_ratio;
  driver_cfg.cia402.max_torque_permille = static_cast<std::uint16_t>(rc.cia402_max_torque_permille);
  {
    std::array<config::PlausibilityWarning, config::kMaxPlausibilityWarnings> warn{};
    const std::size_t n = config::plausibility_warnings(rc, warn.data(), warn.size());
    for (std::size_t i = 0; i < n; ++i) {
      std::fprintf(stderr, "%s: warning: %s.%s = %g is outside the plausible %g..%g (%s); [robot] plausibility_warnings = 0 silences this\n",
                   kProg, warn[i].section, warn[i].key, warn[i].value, warn[i].plausible_min, warn[i].plausible_max, warn[i].what);
    }
  }
  fingerprint = config::fingerprint(rc);
  if (print_config) {
    const bool ok = config::print_config(rc, stdout) && std::fflush(stdout) == 0;
    return ok ? 0 : 1;
  }
  // A waypoint route against the robot's limits (warnings with time and segment), before the run.
  (void)config::report_trajectory_feasibility(rc, stderr, kProg);
  if (check_config) {
    std::printf("%s: configuration ok (%s), fingerprint 0x%08x\n", kProg,
                config_path != nullptr ? config_path : scenario, fingerprint);
    return 0;
  }
  if (rc.bus_interface[0] == '\0') {
    std::fprintf(stderr, "%s: --bus is required (or [bus] interface in --config; see --help)\n", kProg);
    return 2;
  }
  std::snprintf(bus_text, sizeof bus_text, "%s", rc.bus_interface);  // both kTextChars: never cut
  bus_spec = bus_text;
  if (tf_s > 0.0 && cycles > 0) {
    std::fprintf(stderr, "%s: --tf and --cycles exclude each other\n", kProg);
    return 2;
  }
  mode_name = rc.mode == config::LoopModeSetting::kLockstep ? "lockstep" : "realtime";

  lo.mode = rc.mode == config::LoopModeSetting::kLockstep ? runtime::LoopMode::kLockstep : runtime::LoopMode::kRealtime;
  lo.period_ns = rc.period_ns();
  lo.config_fingerprint = fingerprint;
  lo.config_rate_hz = static_cast<std::uint16_t>(rc.rate_hz);
  cc.supervisor = rc.supervisor;
  cc.controller_reset = rc.controller_reset;
  cc.period_s = rc.period_s();  // dt = 1 / rate_hz: the controller's step and the trajectory time t_k = k dt
  cc.telemetry = telemetry;
  if (!drivers::profile_available(driver_cfg.kind)) {
    std::fprintf(stderr, "%s: --driver-profile: %s is not built into this firmware\n", kProg,
                 drivers::to_string(driver_cfg.kind));
    return 2;
  }
  cc.drivers = driver_cfg;
  // [localisation]: PoseXY/PoseHeading frames or wheel odometry from the drivers' position feedback.
  cc.pose_source = config::pose_source(rc);
  cc.odometry = config::odometry_params(rc);
  cc.drivers.cia402.period_s = cc.period_s;  // the master's timeouts are counted in cycles of this period
  // cia402: the firmware's heartbeat every cycle (the drives' consumer 0x1016 is 3 periods).
  if (driver_cfg.kind == drivers::ProfileKind::kCia402) lo.heartbeat_every_cycles = drivers::kCia402MasterHeartbeatEveryCycles;
  cc.drivers.cia402.master_heartbeat_period_s = cc.period_s * static_cast<double>(lo.heartbeat_every_cycles);
  if (driver_cfg.kind == drivers::ProfileKind::kCia402) {
    if (const char* why = drivers::Cia402Profile::check(cc.drivers.cia402)) {
      std::fprintf(stderr, "%s: %s\n", kProg, why);
      return 2;
    }
  }
  // Lockstep: the emulator's pose and status counters are k mod 256 (the data's age, deterministically).
  cc.counters_track_k = lo.mode == runtime::LoopMode::kLockstep;
  // The EStop challenge nonces of this run (firmware_cycle.hpp): from the kernel's random pool, so a reset
  // recorded in another run never answers this run's challenge. Without it the firmware does not start.
  if (getrandom(&cc.reset_nonce_seed, sizeof cc.reset_nonce_seed, 0) != static_cast<ssize_t>(sizeof cc.reset_nonce_seed)) {
    std::fprintf(stderr, "%s: getrandom: %s\n", kProg, std::strerror(errno));
    return 1;
  }
  lockstep_timeout_ms = rc.lockstep_timeout_ms;
  lo.lockstep_timeout_ns = lockstep_timeout_ms * 1'000'000LL;  // <= 3.6e12 ns: no overflow
  lo.max_lockstep_timeouts = static_cast<std::uint64_t>(rc.max_lockstep_timeouts);
  // Polling for the answer never blocks: under --sched-fifo it would starve the emulator on a shared core
  // and run into RLIMIT_RTTIME (set below), so a SCHED_FIFO firmware always blocks at once.
  lo.lockstep_spin_ns = fifo_prio > 0 ? 0 : lockstep_spin_us * 1000;
  rate_hz = rc.rate_hz;
  ofbc = rc.kind == control::ControllerKind::kOfbc;
  return -1;
  }();
  if (configured >= 0) return configured;
  // rc.config_path is the --config path (or ""): the same text as config_path.
  const char* const config_file = config_path != nullptr ? config_path : "";
  if (cycles > 0) {
    lo.cycles = static_cast<std::uint64_t>(cycles);
  } else if (tf_s > 0.0) {
    // rows k = 0 .. tf/dt - 1; >= 1 (at 50 Hz, tf >= 0.02 s gives one cycle; at a lower rate at least one)
    const long long n = std::llround(tf_s / cc.period_s);
    lo.cycles = static_cast<std::uint64_t>(n > 0 ? n : 1);
  }
  static WallClock wall_clock;  // real time: frames are judged by their kernel receive timestamps
  if (lo.mode == runtime::LoopMode::kRealtime) lo.rx_clock = &wall_clock;

  // Real-time setup (each is optional; a failure is reported and the run continues without it).
  if (cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(static_cast<int>(cpu), &set);
    if (sched_setaffinity(0, sizeof set, &set) != 0) std::fprintf(stderr, "%s: --cpu: %s\n", kProg, std::strerror(errno));
  }
  if (fifo_prio > 0) {
    sched_param sp{};
    sp.sched_priority = static_cast<int>(fifo_prio);
    const rlimit rt_limit{500'000, 2'000'000};  // RLIMIT_RTTIME, us without blocking: a spinning loop is stopped
    (void)setrlimit(RLIMIT_RTTIME, &rt_limit);    // by the kernel (SIGXCPU, then SIGKILL); drivers' watchdog: 0 V
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
      std::fprintf(stderr, "%s: --sched-fifo: %s\n", kProg, std::strerror(errno));
    }
  }
  if (lock_memory && mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    std::fprintf(stderr, "%s: --mlockall: %s\n", kProg, std::strerror(errno));
  }

  if (!outputs_distinct(log_path, stats_path)) return util::kExitUsage;
  // The log first: a failure before the bus is open leaves nothing commanded.
  g_log.set_config_fingerprint(fingerprint);
  if (log_path != nullptr && !g_log.open(log_path)) {
    std::fprintf(stderr, "%s: cannot open %s\n", kProg, log_path);
    return 1;
  }
  static hal::BusStorage bus_storage;
  hal::BusOptions bus_options;
  // The native id filter passes 11-bit ids only: the other profiles' drivers (29-bit VESC ids) need all.
  if (driver_cfg.kind == drivers::ProfileKind::kNative) bus_options.rx_ids = hal::protocol::kFirmwareRxIds;
  const hal::OpenStatus os = hal::open_bus(bus_spec, bus_storage, bus_options);
  if (os != hal::OpenStatus::kOk || bus_storage.bus() == nullptr) {
    std::fprintf(stderr, "%s: cannot open bus %s: %s\n", kProg, bus_spec, hal::to_string(os));
    return 1;
  }
  hal::CanBus* bus = bus_storage.bus();

  struct sigaction sa{};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  for (const int sig : kStopSignals) sigaddset(&sa.sa_mask, sig);  // one handler at a time
  // RLIMIT_RTTIME's soft limit (set with --sched-fifo) sends SIGXCPU: a loop that ran too long without
  // blocking ends like a stop, with the final mode-off frames, before the hard limit's SIGKILL.
  for (const int sig : kStopSignals) sigaction(sig, &sa, nullptr);

  if (!quiet) {
    char version[256];
    util::format_version(version, sizeof version);
    std::printf("wmr-firmware: config %s, fingerprint 0x%08x, %s at %d Hz (dt %.6g s), controller %s, version %s\n",
                config_file[0] != '\0' ? config_file : scenario, fingerprint, mode_name, rate_hz, cc.period_s,
                ofbc ? "ofbc" : "sofbc", version);
    if (cc.pose_source == localisation::PoseSource::kOdometry) {
      std::printf("wmr-firmware: pose source odometry (%s position counters, %.17g counts per wheel revolution, "
                  "polarity right %s left %s); PoseXY/PoseHeading frames are ignored\n",
                  drivers::to_string(cc.drivers.kind), cc.odometry.counts_per_wheel_rev,
                  cc.odometry.polarity[0] == localisation::WheelPolarity::kInverted ? "inverted" : "normal",
                  cc.odometry.polarity[1] == localisation::WheelPolarity::kInverted ? "inverted" : "normal");
    }
    std::fflush(stdout);
  }
  static runtime::FirmwareCycle cycle(cc);  // static storage: the controller state lives here
  hal::SteadyClock clock;
  runtime::CycleObserver obs;
  if (g_log.is_open()) {
    obs.fn = &runtime::CycleCsvLog::observe;
    obs.ctx = &g_log;
  }
  // run_loop sends the final mode-off pair on every way out.
  const runtime::LoopResult result = runtime::run_loop(cycle, *bus, clock, lo, g_stats, &g_stop, obs);
  bool write_failed = false;
  if (log_path != nullptr && !g_log.close()) {
    std::fprintf(stderr, "%s: writing %s failed (%llu errors)\n", kProg, log_path,
                 static_cast<unsigned long long>(g_log.write_errors()));
    write_failed = true;
  }
  if (stats_path != nullptr) {
    std::FILE* f = std::fopen(stats_path, "w");
    bool ok = f != nullptr;
    if (f != nullptr) {
      if (!write_stats(f, mode_name, result, cycle, *bus, fingerprint, config_file, rate_hz)) ok = false;
      if (std::ferror(f) != 0) ok = false;
      if (std::fclose(f) != 0) ok = false;
    }
    if (!ok) {
      std::fprintf(stderr, "%s: writing %s failed\n", kProg, stats_path);
      write_failed = true;
    }
  }
  if (result == runtime::LoopResult::kPlantLost) {
    std::fprintf(stderr,
                 "%s: plant lost: no answer to Sync in %llu consecutive lockstep cycles (%lld ms each) before cycle "
                 "%llu; motors commanded off, exit status 3\n",
                 kProg, static_cast<unsigned long long>(g_stats.lockstep_timeouts_max_run), lockstep_timeout_ms,
                 static_cast<unsigned long long>(g_stats.last_k));
  } else if (result == runtime::LoopResult::kStartupTimeout) {
    std::fprintf(stderr, "%s: startup timeout: the plant never answered Sync(0)\n", kProg);
  } else if (result == runtime::LoopResult::kBusError) {
    std::fprintf(stderr, "%s: bus receive error at cycle %llu\n", kProg,
                 static_cast<unsigned long long>(g_stats.last_k));
  }
  if (g_stats.final_off_failed != 0 || g_stats.final_off_sent == 0) {
    std::fprintf(stderr, "%s: final mode-off: only %u shut-down frames accepted by the bus (%u refused)\n", kProg,
                 g_stats.final_off_sent, g_stats.final_off_failed);
  }
  if (driver_cfg.kind == drivers::ProfileKind::kCia402) {
    // The CANopen master's faults, one clear line per drive (start-up: SDO index/subindex/abort code).
    const drivers::Cia402Profile& co = cycle.drivers().cia402();
    for (std::size_t w = 0; w < drivers::kWheels; ++w) {
      const drivers::Cia402Fault& f = co.fault(w);
      if (f.kind == drivers::Cia402FaultKind::kNone) continue;
      std::fprintf(stderr, "%s: cia402 drive %s (node %u): %s", kProg, w == 0 ? "right" : "left",
                   static_cast<unsigned>(co.params().node_id[w]), drivers::to_string(f.kind));
      if (f.kind == drivers::Cia402FaultKind::kSdoAbort || f.kind == drivers::Cia402FaultKind::kSdoTimeout ||
          f.kind == drivers::Cia402FaultKind::kWrongDevice) {
        std::fprintf(stderr, " at object 0x%04X sub %u, code 0x%08X", static_cast<unsigned>(f.index),
                     static_cast<unsigned>(f.sub), static_cast<unsigned>(f.code));
      } else if (f.kind == drivers::Cia402FaultKind::kEmcy || f.kind == drivers::Cia402FaultKind::kFaultResetFailed) {
        std::fprintf(stderr, ", error code 0x%04X", static_cast<unsigned>(f.code));
      } else if (f.kind == drivers::Cia402FaultKind::kLeftOperation || f.kind == drivers::Cia402FaultKind::kQuickStop) {
        std::fprintf(stderr, ", statusword 0x%04X", static_cast<unsigned>(f.code));
      }
      std::fprintf(stderr, " (cycle %llu, phase %s); motors off\n", static_cast<unsigned long long>(f.k),
                   drivers::to_string(co.phase(w)));
    }
  }
  if (!quiet) {
    std::printf("wmr-firmware: %s, %llu cycles in %.3f s, missed %llu, lockstep timeouts %llu, final state %u (%s)\n",
                runtime::to_string(result), static_cast<unsigned long long>(g_stats.cycles_run),
                static_cast<double>(g_stats.wall_ns) * 1e-9, static_cast<unsigned long long>(g_stats.missed_cycles),
                static_cast<unsigned long long>(g_stats.lockstep_timeouts),
                static_cast<unsigned>(cycle.last().decision.state), supervisor::to_string(cycle.last().decision.reason));
    std::printf("  exec us: min %.1f mean %.1f p99 %.1f max %.1f; period jitter us: mean %.1f p99 %.1f max %.1f\n",
                static_cast<double>(g_stats.exec_ns.min_ns()) * 1e-3, g_stats.exec_ns.mean_ns() * 1e-3,
                static_cast<double>(g_stats.exec_ns.percentile_ns(0.99)) * 1e-3,
                static_cast<double>(g_stats.exec_ns.max_ns()) * 1e-3, g_stats.period_jitter_ns.mean_ns() * 1e-3,
                static_cast<double>(g_stats.period_jitter_ns.percentile_ns(0.99)) * 1e-3,
                static_cast<double>(g_stats.period_jitter_ns.max_ns()) * 1e-3);
    // The summary speaks of the protocol in use.
    const bool vesc = driver_cfg.kind == drivers::ProfileKind::kVesc;
    const bool cia402 = driver_cfg.kind == drivers::ProfileKind::kCia402;
    const char* off_words = vesc     ? "SET_CURRENT 0 (bridge released) to both VESCs"
                            : cia402 ? "RPDO1 disable operation + torque 0, SYNC, NMT stop to both drives"
                                     : "mode-off 0 V to both drivers";
    std::printf("  final %s: %s (%u frames); rx: %llu oldest frames dropped in %llu cycles\n", off_words,
                g_stats.final_off_failed == 0 && g_stats.final_off_sent > 0 ? "sent" : "FAILED", g_stats.final_off_sent,
                static_cast<unsigned long long>(g_stats.rx_dropped_oldest),
                static_cast<unsigned long long>(g_stats.rx_buffer_full));
    const char* id_words = vesc ? "the project's own frames are 11-bit, the VESCs' 29-bit; python-can: is_extended_id=False "
                                  "for ours"
                           : cia402 ? "the project's frames and CANopen (CiA 301) are 11-bit; python-can: is_extended_id=False"
                                    : "the native protocol is 11-bit; python-can: is_extended_id=False";
    std::printf("  rx: %llu frames with our ids in the extended id format ignored (%s)\n",
                static_cast<unsigned long long>(bus_storage.bus()->counters().rx_wrong_id_format), id_words);
  }
  if (cc.pose_source == localisation::PoseSource::kOdometry) {
    const localisation::PolarityCheck& pc = cycle.counters().odometry_polarity;
    for (std::size_t w = 0; w < 2; ++w) {
      if (!pc.suspect(w)) continue;
      std::fprintf(stderr,
                   "%s: WARNING: odometry: the %s wheel's counter moved against its command in %u intervals, with it "
                   "in %u: wrong [localisation] %s_polarity? (docs/localisation.md)\n",
                   kProg, w == 0 ? "right" : "left", pc.against_command[w], pc.with_command[w],
                   w == 0 ? "right" : "left");
    }
  }
  // A run that went all the way but never drove, or ended in a latched fault (one that does not clear by
  // itself: a driver fault, a driver that is not operational, an applied-voltage mismatch) or an unreset
  // EStop, exits kExitNeverDrove (hal/util/exit_status.hpp): it did not do what was asked. A fault that
  // clears with fresh data (stale pose or status: a plant lost in real time) is not latched.
  const supervisor::SupervisorState final_state = cycle.last().decision.state;
  const supervisor::FaultReason final_reason = cycle.last().decision.reason;
  const bool never_drove = cycle.counters().commands_enabled == 0;
  const bool latched_reason = final_reason == supervisor::FaultReason::kDriverFault ||
                              final_reason == supervisor::FaultReason::kDriverNotOperational ||
                              final_reason == supervisor::FaultReason::kAppliedVoltageMismatch;
  const bool ended_faulted = final_state == supervisor::SupervisorState::kEStop ||
                             (final_state == supervisor::SupervisorState::kFault && latched_reason);
  if (result == runtime::LoopResult::kDone && (never_drove || ended_faulted)) {
    std::fprintf(stderr, "%s: the run %s (final state %u, %s); exit status %d\n", kProg,
                 never_drove ? "never drove" : "ended in a fault", static_cast<unsigned>(final_state),
                 supervisor::to_string(cycle.last().decision.reason), util::kExitNeverDrove);
  }
  std::fflush(stdout);
  bus_storage.reset();
  const int sig = g_signal;
  if (result == runtime::LoopResult::kStopped && sig != 0) {
    std::fprintf(stderr, "%s: ended by signal %d (%s) after %llu cycles; motors commanded off; exit status %d\n",
                 kProg, sig, sigabbrev_np(sig) != nullptr ? sigabbrev_np(sig) : "?",
                 static_cast<unsigned long long>(g_stats.cycles_run),
                 sig == SIGINT || sig == SIGTERM ? (write_failed ? util::kExitRuntimeError : util::kExitOk)
                                                 : util::signal_exit_status(sig));
  }
  // A signal other than SIGINT/SIGTERM (also SIGPIPE from a closed stdout, whenever it came) is 128+N.
  if (sig != 0 && sig != SIGINT && sig != SIGTERM) return util::signal_exit_status(sig);
  switch (result) {
    case runtime::LoopResult::kDone:
      if (write_failed) return util::kExitRuntimeError;
      return never_drove || ended_faulted ? util::kExitNeverDrove : util::kExitOk;
    case runtime::LoopResult::kStopped: return write_failed ? util::kExitRuntimeError : util::kExitOk;
    case runtime::LoopResult::kPlantLost: return util::kExitPlantLost;
    case runtime::LoopResult::kStartupTimeout:
    case runtime::LoopResult::kBusError: return util::kExitRuntimeError;
  }
  return util::kExitRuntimeError;
}
