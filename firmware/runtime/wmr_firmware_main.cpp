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

#include "firmware/config/driver_config.hpp"
#include "firmware/config/localisation_config.hpp"
#include "firmware/config/options.hpp"
#include "firmware/config/robot_config.hpp"
#include "firmware/config/waypoint_file.hpp"
#include "firmware/runtime/cycle_log.hpp"
#include "firmware/runtime/firmware_cycle.hpp"
#include "firmware/runtime/run_verdict.hpp"
#include "firmware/runtime/runtime_loop.hpp"
#include "hal/can/bus_factory.hpp"
#include "hal/can/spin_wait.hpp"
#include "hal/clock/clock.hpp"
#include "hal/protocol/secoc.hpp"
#include "hal/util/exit_status.hpp"
#include "hal/util/json_writer.hpp"
#include "hal/util/same_file.hpp"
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

// Program options (not robot keys: those are the key flags of firmware/config/options.hpp, with the key
// table's ranges). Ranges documented by --help.
constexpr const char* kProg = "wmr-firmware";
constexpr double kTfMin_s = 0.02;              // at least one cycle (--tf 0.001 would be 0 cycles)
constexpr double kTfMax_s = 1e7;               // ~115 days
constexpr long long kCyclesMax = 500'000'000;  // 1e7 s at 50 Hz
constexpr long long kLockstepSpinMaxUs = hal::kMaxLockstepSpin_ns / 1000;  // 10 ms
constexpr long long kLockstepSpinDefaultUs = wmr::hal::kLockstepSpinDefault_us;
constexpr int kFifoPrioMax = 99;

// The command line: program options here, the robot keys in `keys` (applied over the file by configure()).
struct Args {
  const char* scenario = "s1";
  const char* config_path = nullptr;
  const char* log_path = nullptr;
  const char* stats_path = nullptr;
  bool print_config = false;
  bool check_config = false;
  double tf_s = -1.0;
  long long cycles = -1;
  long long lockstep_spin_us = kLockstepSpinDefaultUs;
  long long fifo_prio = -1;
  long long cpu = -1;
  bool lock_memory = false;
  bool no_telemetry = false;
  bool quiet = false;
};
cli::KeyArgs g_keys;  // the key flags and --set (zero-initialised: .bss)

constexpr const char* kSynopsis =
    "wmr-firmware --bus SPEC [--config FILE | --scenario fig3|s1|s2] [options] [KEY FLAGS] [--set KEY=VALUE]...\n"
    "  SPEC: a bus string (below), or [bus] interface of the config. Flags override the file, each only its key.\n"
    "  exit status: 0 done/stopped, 1 runtime error, 2 usage, 3 plant lost (lockstep), 4 never drove / latched fault";

// The option table (pointers into `a`); one definition for parsing and --help.
#define WMR_FIRMWARE_OPTIONS(a)                                                                                    \
  {                                                                                                                \
    cli::Option::text("--config", "FILE", &(a).config_path,                                                        \
                      "robot configuration (configs/README.md); [plant] is ignored"),                              \
        cli::Option::text("--scenario", "NAME", &(a).scenario,                                                     \
                          "fig3 | s1 | s2: the built-in defaults (= configs/paper/NAME.ini)"),                     \
        cli::Option::flag("--print-config", &(a).print_config,                                                     \
                          "print the effective configuration (a valid config file) and exit"),                     \
        cli::Option::flag("--check-config", &(a).check_config,                                                     \
                          "validate the configuration, print its fingerprint and exit"),                           \
        cli::Option::real("--tf", "SECONDS", kTfMin_s, kTfMax_s, &(a).tf_s,                                        \
                          "run length in s (round(tf / dt) >= 1 cycles)"),                                         \
        cli::Option::integer("--cycles", "N", 1, kCyclesMax, &(a).cycles, "run length in cycles (excludes --tf)"), \
        cli::Option::text("--log", "FILE", &(a).log_path, "the firmware's view per cycle (CSV)"),                  \
        cli::Option::text("--stats", "FILE", &(a).stats_path, "JSON summary: timing statistics, counters"),        \
        cli::Option::integer(                                                                                      \
            "--lockstep-spin-us", "N", 0, kLockstepSpinMaxUs, &(a).lockstep_spin_us,                               \
            "lockstep: poll up to N us before blocking (0: block at once; default 100; 0 under --sched-fifo)"),    \
        cli::Option::flag("--no-telemetry", &(a).no_telemetry, "no ControllerStatus / ControllerErrors frames"),   \
        cli::Option::integer("--sched-fifo", "PRIO", 1, kFifoPrioMax, &(a).fifo_prio, "SCHED_FIFO priority"),      \
        cli::Option::flag("--mlockall", &(a).lock_memory, "lock all pages in memory"),                             \
        cli::Option::integer("--cpu", "N", 0, CPU_SETSIZE - 1, &(a).cpu, "pin to CPU N"),                          \
        cli::Option::flag("--quiet", &(a).quiet, "no start-up line and summary"),                                  \
  }

void usage() {
  Args a;
  const cli::Option opts[] = WMR_FIRMWARE_OPTIONS(a);
  cli::print_usage(stdout, kSynopsis, opts);
  std::printf("  SPEC: %s\n", hal::kBusSpecHelp);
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
  w.unsigned_integer("e2e_rejected", c.e2e_pose_xy.rejected() + c.e2e_pose_heading.rejected() + c.e2e_estop.rejected() +
                                         c.e2e_reset.rejected());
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

// The command line into `a` and g_keys. Its own frame (not inlined): the option table lives only here.
// Returns an exit status, or -1 to go on.
[[gnu::noinline]] int parse_args(int argc, char** argv, Args& a) {
  const cli::Option opts[] = WMR_FIRMWARE_OPTIONS(a);
  switch (cli::parse(kProg, argc, argv, opts, g_keys)) {
    case cli::Status::kOk:
      return -1;
    case cli::Status::kHelp:
      usage();
      return util::kExitOk;
    case cli::Status::kUsage:
      return util::kExitUsage;
  }
  return util::kExitUsage;
}

// What the run needs from the configuration (main() keeps it; the RobotConfig itself lives only on
// configure()'s frame).
struct Configured {
  runtime::CycleConfig cc;
  runtime::LoopOptions lo;
  drivers::DriverConfig drivers;
  std::uint32_t fingerprint = 0;
  char bus[config::kTextChars] = {};  // [bus] interface (or --bus)
  const char* mode_name = "realtime";
  long long lockstep_timeout_ms = 0;
  int rate_hz = 0;
  bool ofbc = false;
};

// [security] auth = cmac: the per-robot key (hal/protocol/secoc.hpp), refused unless only we can read it.
// Returns an exit status, or -1 to go on.
int configure_auth(const config::RobotConfig& rc, drivers::DriverConfig& dc) {
  if (rc.auth != config::AuthMode::kCmac) return -1;
  static hal::protocol::secoc::CommandAuthenticator auth;  // outlives the cycle (NativeParams::auth)
  if (rc.driver_profile != config::DriverProfileKind::kNative) {
    std::fprintf(stderr, "%s: [security] auth = cmac needs [drivers] profile = native\n", kProg);
    return util::kExitUsage;
  }
  if (rc.key_file[0] != '/') {
    std::fprintf(stderr, "%s: [security] key_file: an absolute path is needed (got '%s')\n", kProg, rc.key_file);
    return util::kExitUsage;
  }
  hal::protocol::secoc::Key key{};
  unsigned mode = 0;
  const hal::protocol::secoc::KeyFileError ke = hal::protocol::secoc::read_key_file(rc.key_file, key, mode);
  if (ke != hal::protocol::secoc::KeyFileError::kOk) {
    std::fprintf(stderr, "%s: [security] key_file %s: %s (mode %04o)\n", kProg, rc.key_file,
                 hal::protocol::secoc::to_string(ke), mode);
    return util::kExitUsage;
  }
  auth.set_key(key);
  dc.native.auth = &auth;
  return -1;
}

// The configuration: the scenario's built-in values (= configs/paper/NAME.ini), the file over them, the
// key flags and --set over both (source "flag" in --print-config). Its own frame (not inlined): the
// RobotConfig (2 KiB) lives only while it is read, and main()'s frame stays within the 4 KiB stack budget.
// Returns an exit status, or -1 to go on.
[[gnu::noinline]] int configure(const Args& a, const cli::KeyArgs& keys, Configured& out) {
  config::PaperScenario paper_scenario{};
  if (!config::parse_scenario(a.scenario, paper_scenario)) {
    std::fprintf(stderr, "%s: --scenario: unknown scenario %s (fig3, s1, s2)\n", kProg, a.scenario);
    return util::kExitUsage;
  }
  config::RobotConfig rc = config::RobotConfig::paper(paper_scenario);
  if (a.config_path != nullptr) {
    const config::ConfigResult r = config::load_robot_config(a.config_path, rc);  // [plant] is ignored
    if (!r.ok()) {
      std::fprintf(stderr, "%s: --config: %s\n", kProg, r.message);
      return util::kExitUsage;
    }
  }
  if (!cli::apply(kProg, keys, rc)) return util::kExitUsage;
  runtime::CycleConfig& cc = out.cc;
  {
    const config::ConfigResult r = config::controller_config(rc, cc.controller);
    if (!r.ok()) {
      std::fprintf(stderr, "%s: --config: %s\n", kProg, r.message);
      return util::kExitUsage;
    }
  }
  config::driver_config(rc, out.drivers);
  if (!drivers::profile_available(out.drivers.kind)) {
    std::fprintf(stderr, "%s: [drivers] profile: %s is not built into this firmware\n", kProg,
                 drivers::to_string(out.drivers.kind));
    return util::kExitUsage;
  }
  if (const int st = configure_auth(rc, out.drivers); st >= 0) return st;
  {
    std::array<config::PlausibilityWarning, config::kMaxPlausibilityWarnings> warn{};
    const std::size_t n = config::plausibility_warnings(rc, warn.data(), warn.size());
    for (std::size_t i = 0; i < n; ++i) {
      std::fprintf(
          stderr,
          "%s: warning: %s.%s = %g is outside the plausible %g..%g (%s); [robot] plausibility_warnings = 0 silences this\n",
          kProg, warn[i].section, warn[i].key, warn[i].value, warn[i].plausible_min, warn[i].plausible_max,
          warn[i].what);
    }
  }
  out.fingerprint = config::fingerprint(rc);
  if (a.print_config) {
    const bool ok = config::print_config(rc, stdout) && std::fflush(stdout) == 0;
    return ok ? util::kExitOk : util::kExitRuntimeError;
  }
  // A waypoint route against the robot's limits (warnings with time and segment), before the run.
  (void)config::report_trajectory_feasibility(rc, stderr, kProg);
  if (a.check_config) {
    std::printf("%s: configuration ok (%s), fingerprint 0x%08x\n", kProg,
                a.config_path != nullptr ? a.config_path : a.scenario, out.fingerprint);
    return util::kExitOk;
  }
  if (rc.bus_interface[0] == '\0') {
    std::fprintf(stderr, "%s: --bus is required (or [bus] interface in --config; see --help)\n", kProg);
    return util::kExitUsage;
  }
  std::snprintf(out.bus, sizeof out.bus, "%s", rc.bus_interface);  // both kTextChars: never cut
  if (a.tf_s > 0.0 && a.cycles > 0) {
    std::fprintf(stderr, "%s: --tf and --cycles exclude each other\n", kProg);
    return util::kExitUsage;
  }
  const bool lockstep = rc.mode == config::LoopModeSetting::kLockstep;
  out.mode_name = lockstep ? "lockstep" : "realtime";
  runtime::LoopOptions& lo = out.lo;
  lo.mode = lockstep ? runtime::LoopMode::kLockstep : runtime::LoopMode::kRealtime;
  lo.period_ns = rc.period_ns();
  lo.config_fingerprint = out.fingerprint;
  lo.config_rate_hz = static_cast<std::uint16_t>(rc.rate_hz);
  cc.supervisor = rc.supervisor;
  cc.controller_reset = rc.controller_reset;
  cc.period_s = rc.period_s();  // dt = 1 / rate_hz: the controller's step and the trajectory time t_k = k dt
  cc.telemetry = !a.no_telemetry;
  cc.drivers = out.drivers;
  // [localisation]: PoseXY/PoseHeading frames or wheel odometry from the drivers' position feedback.
  cc.pose_source = config::pose_source(rc);
  cc.odometry = config::odometry_params(rc);
  lo.heartbeat_every_cycles = config::heartbeat_every_cycles(cc.drivers.kind);  // as driver_config() assumes
  if (cc.drivers.kind == drivers::ProfileKind::kCia402) {
    if (const char* why = drivers::Cia402Profile::check(cc.drivers.cia402)) {
      std::fprintf(stderr, "%s: %s\n", kProg, why);
      return util::kExitUsage;
    }
  }
  // Lockstep: the emulator's pose and status counters are k mod 256 (the data's age, deterministically).
  cc.counters_track_k = lockstep;
  // The EStop challenge nonces of this run (firmware_cycle.hpp): from the kernel's random pool, so a reset
  // recorded in another run never answers this run's challenge. Without it the firmware does not start.
  if (getrandom(&cc.reset_nonce_seed, sizeof cc.reset_nonce_seed, 0) !=
      static_cast<ssize_t>(sizeof cc.reset_nonce_seed)) {
    std::fprintf(stderr, "%s: getrandom: %s\n", kProg, std::strerror(errno));
    return util::kExitRuntimeError;
  }
  out.lockstep_timeout_ms = rc.lockstep_timeout_ms;
  lo.lockstep_timeout_ns = rc.lockstep_timeout_ms * 1'000'000LL;  // <= 3.6e12 ns: no overflow
  lo.max_lockstep_timeouts = static_cast<std::uint64_t>(rc.max_lockstep_timeouts);
  // Polling for the answer never blocks: under --sched-fifo it would starve the emulator on a shared core
  // and run into RLIMIT_RTTIME (set below), so a SCHED_FIFO firmware always blocks at once.
  lo.lockstep_spin_ns = a.fifo_prio > 0 ? 0 : a.lockstep_spin_us * 1000;
  if (a.cycles > 0) {
    lo.cycles = static_cast<std::uint64_t>(a.cycles);
  } else if (a.tf_s > 0.0) {
    // rows k = 0 .. tf/dt - 1; >= 1 (at 50 Hz, tf >= 0.02 s gives one cycle; at a lower rate at least one)
    const long long n = std::llround(a.tf_s / cc.period_s);
    lo.cycles = static_cast<std::uint64_t>(n > 0 ? n : 1);
  }
  out.rate_hz = rc.rate_hz;
  out.ofbc = rc.kind == control::ControllerKind::kOfbc;
  return -1;
}

// Real-time setup (each is optional; a failure is reported and the run continues without it).
void setup_realtime(const Args& a) {
  if (a.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(static_cast<int>(a.cpu), &set);
    if (sched_setaffinity(0, sizeof set, &set) != 0)
      std::fprintf(stderr, "%s: --cpu: %s\n", kProg, std::strerror(errno));
  }
  if (a.fifo_prio > 0) {
    sched_param sp{};
    sp.sched_priority = static_cast<int>(a.fifo_prio);
    const rlimit rt_limit{500'000, 2'000'000};  // RLIMIT_RTTIME, us without blocking: a spinning loop is stopped
    (void)setrlimit(RLIMIT_RTTIME, &rt_limit);  // by the kernel (SIGXCPU, then SIGKILL); drivers' watchdog: 0 V
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
      std::fprintf(stderr, "%s: --sched-fifo: %s\n", kProg, std::strerror(errno));
    }
  }
  if (a.lock_memory && mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    std::fprintf(stderr, "%s: --mlockall: %s\n", kProg, std::strerror(errno));
  }
}

// The CANopen master's faults, one clear line per drive (start-up: SDO index/subindex/abort code).
void report_cia402_faults(const runtime::FirmwareCycle& cycle) {
  const drivers::Cia402Profile* cia402 = cycle.drivers().cia402();
  if (cia402 == nullptr) return;
  const drivers::Cia402Profile& co = *cia402;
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

// The end-of-run summary on stdout (the protocol in use named).
void print_summary(runtime::LoopResult result, const runtime::FirmwareCycle& cycle, const hal::CanBus& bus,
                   drivers::ProfileKind kind) {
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
  const bool vesc = kind == drivers::ProfileKind::kVesc;
  const bool cia402 = kind == drivers::ProfileKind::kCia402;
  const char* off_words = vesc     ? "SET_CURRENT 0 (bridge released) to both VESCs"
                          : cia402 ? "RPDO1 disable operation + torque 0, SYNC, NMT stop to both drives"
                                   : "mode-off 0 V to both drivers";
  std::printf("  final %s: %s (%u frames); rx: %llu oldest frames dropped in %llu cycles\n", off_words,
              g_stats.final_off_failed == 0 && g_stats.final_off_sent > 0 ? "sent" : "FAILED", g_stats.final_off_sent,
              static_cast<unsigned long long>(g_stats.rx_dropped_oldest),
              static_cast<unsigned long long>(g_stats.rx_buffer_full));
  const char* id_words =
      vesc     ? "the project's own frames are 11-bit, the VESCs' 29-bit; python-can: is_extended_id=False "
                 "for ours"
      : cia402 ? "the project's frames and CANopen (CiA 301) are 11-bit; python-can: is_extended_id=False"
               : "the native protocol is 11-bit; python-can: is_extended_id=False";
  std::printf("  rx: %llu frames with our ids in the extended id format ignored (%s)\n",
              static_cast<unsigned long long>(bus.counters().rx_wrong_id_format), id_words);
}

// The start-up polarity check (wheel_odometry.hpp): a latched supervisor fault, the run exits 4.
void report_polarity_fault(const runtime::FirmwareCycle& cycle) {
  const localisation::PolarityCheck& pc = cycle.counters().odometry_polarity;
  for (std::size_t w = 0; w < 2; ++w) {
    if (!cycle.counters().odometry_polarity_fault[w]) continue;
    std::fprintf(stderr,
                 "%s: odometry polarity check FAILED: the %s wheel's counter moved against its command in %u of the "
                 "first %u intervals: [localisation] %s_polarity is wrong (or the motor / encoder wiring); motors "
                 "off from cycle %llu (fault odometry_polarity) until restart (docs/localisation.md)\n",
                 kProg, w == 0 ? "right" : "left", pc.against_command[w], pc.against_command[w] + pc.with_command[w],
                 w == 0 ? "right" : "left",
                 static_cast<unsigned long long>(cycle.counters().odometry_polarity_fault_k));
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (wmr::util::version_requested(argc, argv)) return wmr::util::print_version("wmr-firmware");
  // parse -> configure -> run. Static storage: main()'s frame stays within the 4 KiB stack budget.
  static Args args;
  if (const int st = parse_args(argc, argv, args); st >= 0) return st;
  static Configured conf;
  if (const int st = configure(args, g_keys, conf); st >= 0) return st;
  runtime::CycleConfig& cc = conf.cc;
  runtime::LoopOptions& lo = conf.lo;
  const drivers::DriverConfig& driver_cfg = conf.drivers;
  const std::uint32_t fingerprint = conf.fingerprint;
  const char* const bus_spec = conf.bus;
  const char* const mode_name = conf.mode_name;
  const char* const scenario = args.scenario;
  const char* const log_path = args.log_path;
  const char* const stats_path = args.stats_path;
  const long long lockstep_timeout_ms = conf.lockstep_timeout_ms;
  const bool quiet = args.quiet;
  const int rate_hz = conf.rate_hz;
  const bool ofbc = conf.ofbc;
  const char* const config_file = args.config_path != nullptr ? args.config_path : "";
  static WallClock wall_clock;  // real time: frames are judged by their kernel receive timestamps
  if (lo.mode == runtime::LoopMode::kRealtime) lo.rx_clock = &wall_clock;

  setup_realtime(args);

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

  struct sigaction sa {};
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
      std::printf(
          "wmr-firmware: pose source odometry (%s position counters, %.17g counts per wheel revolution, "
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
  if (driver_cfg.kind == drivers::ProfileKind::kCia402) report_cia402_faults(cycle);
  if (!quiet) print_summary(result, cycle, *bus_storage.bus(), driver_cfg.kind);
  if (cc.pose_source == localisation::PoseSource::kOdometry) report_polarity_fault(cycle);
  // A run that went all the way but never drove, or ended in a latched fault (one that does not clear by
  // itself: a driver fault, a driver that is not operational, an applied-voltage mismatch) or an unreset
  // EStop, exits kExitNeverDrove (hal/util/exit_status.hpp): it did not do what was asked. A fault that
  // clears with fresh data (stale pose or status: a plant lost in real time) is not latched.
  const supervisor::SupervisorState final_state = cycle.last().decision.state;
  const runtime::RunVerdict verdict = runtime::run_verdict(cycle);  // firmware/runtime/run_verdict.hpp
  const bool never_drove = verdict.never_drove;
  const bool ended_faulted = verdict.ended_faulted;
  if (result == runtime::LoopResult::kDone && (never_drove || ended_faulted)) {
    std::fprintf(stderr, "%s: the run %s (final state %u, %s); exit status %d\n", kProg,
                 never_drove ? "never drove" : "ended in a fault", static_cast<unsigned>(final_state),
                 supervisor::to_string(cycle.last().decision.reason), util::kExitNeverDrove);
  }
  std::fflush(stdout);
  bus_storage.reset();
  const int sig = g_signal;
  if (result == runtime::LoopResult::kStopped && sig != 0) {
    std::fprintf(stderr, "%s: ended by signal %d (%s) after %llu cycles; motors commanded off; exit status %d\n", kProg,
                 sig, sigabbrev_np(sig) != nullptr ? sigabbrev_np(sig) : "?",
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
    case runtime::LoopResult::kStopped:
      return write_failed ? util::kExitRuntimeError : util::kExitOk;
    case runtime::LoopResult::kPlantLost:
      return util::kExitPlantLost;
    case runtime::LoopResult::kStartupTimeout:
    case runtime::LoopResult::kBusError:
      return util::kExitRuntimeError;
  }
  return util::kExitRuntimeError;
}
