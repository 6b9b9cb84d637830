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
// emulator did not answer --max-lockstep-timeouts cycles in a row). On every exit after the bus is open
// the loop has sent mode-off 0 V to both drivers; the summary says whether the bus took it.
// Built under the firmware rules: no heap in the loop (the bus is opened, the log file and the statistics
// are set up before it), no exceptions, no iostreams.
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <time.h>

#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "firmware/runtime/cycle_log.hpp"
#include "firmware/runtime/firmware_cycle.hpp"
#include "firmware/runtime/runtime_loop.hpp"
#include "firmware/runtime/scenario_config.hpp"
#include "hal/can/bus_factory.hpp"
#include "hal/clock/clock.hpp"
#include "hal/util/json_writer.hpp"
#include "hal/util/strict_number.hpp"

namespace {

using namespace wmr;

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int /*sig*/) { g_stop = 1; }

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
constexpr double kMaxSpeedMin_mps = 0.1;
constexpr double kMaxSpeedMax_mps = 100.0;

void usage() {
  std::fprintf(stderr,
               "usage: wmr-firmware --bus SPEC [--mode realtime|lockstep] [--scenario fig3|s1|s2]\n"
               "                    [--controller sofbc|ofbc] [--nu X] [--command-limit V] [--tf SECONDS | --cycles N]\n"
               "                    [--log FILE] [--stats FILE] [--pose-stale N] [--lockstep-timeout-ms N]\n"
               "                    [--max-lockstep-timeouts N] [--max-speed MPS] [--no-telemetry]\n"
               "                    [--sched-fifo PRIO] [--mlockall] [--cpu N] [--quiet]\n"
               "  SPEC: %s\n"
               "  --nu X                     SOFBC nu, in [1e-06, 1e+06] (default 1)\n"
               "  --command-limit V          command limit, in [0, 24] V (0 = the paper's law; default 0)\n"
               "  --tf SECONDS               run length, in [0.02, 1e+07] s (round(tf / 0.02) >= 1 cycles)\n"
               "  --cycles N                 run length, in [1, 500000000] cycles\n"
               "  --pose-stale N             pose stale limit (age of the data), in [1, 1000] cycles (default 3)\n"
               "  --lockstep-timeout-ms N    lockstep wait for the plant, in [1, 3600000] ms (default 1000)\n"
               "  --max-lockstep-timeouts N  lockstep timeouts in a row before exit 3, in [0, 1000000]\n"
               "                             (0 = never give up; default 3)\n"
               "  --max-speed MPS            pose plausibility: max speed of P_0, in [0.1, 100] m/s (default 5)\n"
               "  --sched-fifo PRIO          SCHED_FIFO priority, in [1, 99]\n"
               "  --cpu N                    pin to CPU N, in [0, %d]\n"
               "  exit status: 0 done/stopped, 1 runtime error, 2 usage, 3 plant lost (lockstep)\n",
               hal::kBusSpecHelp, CPU_SETSIZE - 1);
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
                 const hal::CanBus& bus) {
  const runtime::CycleCounters& c = cycle.counters();
  const hal::BusCounters& b = bus.counters();
  util::JsonFileSink sink{f};
  StatsWriter w(sink, "wmr-firmware --stats");
  w.begin_object();
  w.string("mode", mode);
  w.string("result", runtime::to_string(result));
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
  const char* bus_spec = nullptr;
  const char* mode_name = "realtime";
  const char* scenario = "s1";
  const char* controller_name = "sofbc";
  const char* log_path = nullptr;
  const char* stats_path = nullptr;
  double nu = 1.0;
  double command_limit_V = 0.0;
  double tf_s = -1.0;
  long long cycles = -1;
  long long pose_stale = 3;
  long long lockstep_timeout_ms = 1000;
  long long max_lockstep_timeouts = 3;
  double max_speed_mps = supervisor::SupervisorConfig{}.max_speed_mps;
  long long fifo_prio = -1;
  long long cpu = -1;
  bool lock_memory = false;
  bool telemetry = true;
  bool quiet = false;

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
    } else if (is("--nu")) {
      ok = util::take_double(kProg, a, value(), kNuMin, kNuMax, nu);
    } else if (is("--command-limit")) {
      ok = util::take_double(kProg, a, value(), 0.0, kCommandLimitMax_V, command_limit_V);
    } else if (is("--tf")) {
      ok = util::take_double(kProg, a, value(), kTfMin_s, kTfMax_s, tf_s);
    } else if (is("--cycles")) {
      ok = util::take_int(kProg, a, value(), 1, kCyclesMax, cycles);
    } else if (is("--pose-stale")) {
      ok = util::take_int(kProg, a, value(), 1, kPoseStaleMax, pose_stale);
    } else if (is("--lockstep-timeout-ms")) {
      ok = util::take_int(kProg, a, value(), 1, kLockstepTimeoutMaxMs, lockstep_timeout_ms);
    } else if (is("--max-lockstep-timeouts")) {
      ok = util::take_int(kProg, a, value(), 0, kMaxLockstepTimeoutsMax, max_lockstep_timeouts);
    } else if (is("--max-speed")) {
      ok = util::take_double(kProg, a, value(), kMaxSpeedMin_mps, kMaxSpeedMax_mps, max_speed_mps);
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
  if (bus_spec == nullptr) {
    std::fprintf(stderr, "%s: --bus is required (see --help)\n", kProg);
    return 2;
  }
  if (tf_s > 0.0 && cycles > 0) {
    std::fprintf(stderr, "%s: --tf and --cycles exclude each other\n", kProg);
    return 2;
  }

  runtime::LoopOptions lo;
  if (std::strcmp(mode_name, "realtime") == 0) {
    lo.mode = runtime::LoopMode::kRealtime;
  } else if (std::strcmp(mode_name, "lockstep") == 0) {
    lo.mode = runtime::LoopMode::kLockstep;
  } else {
    std::fprintf(stderr, "%s: --mode: unknown mode %s (realtime, lockstep)\n", kProg, mode_name);
    return 2;
  }
  control::ControllerKind kind = control::ControllerKind::kSofbc;
  if (std::strcmp(controller_name, "ofbc") == 0) {
    kind = control::ControllerKind::kOfbc;
  } else if (std::strcmp(controller_name, "sofbc") != 0) {
    std::fprintf(stderr, "%s: --controller: unknown controller %s (sofbc, ofbc)\n", kProg, controller_name);
    return 2;
  }
  runtime::CycleConfig cc;
  if (!runtime::scenario_controller_config(scenario, kind, nu, cc.controller)) {
    std::fprintf(stderr, "%s: --scenario: unknown scenario %s (fig3, s1, s2)\n", kProg, scenario);
    return 2;
  }
  cc.controller.sofbc.command_limit_V = command_limit_V;  // 0: the paper's law (see SofbcGains)
  cc.supervisor.pose_stale_cycles = static_cast<std::uint32_t>(pose_stale);
  cc.supervisor.max_speed_mps = max_speed_mps;
  cc.telemetry = telemetry;
  // Lockstep: the emulator's pose and status counters are k mod 256 (the data's age, deterministically).
  cc.counters_track_k = lo.mode == runtime::LoopMode::kLockstep;
  lo.lockstep_timeout_ns = lockstep_timeout_ms * 1'000'000LL;  // <= 3.6e12 ns: no overflow
  lo.max_lockstep_timeouts = static_cast<std::uint64_t>(max_lockstep_timeouts);
  if (cycles > 0) {
    lo.cycles = static_cast<std::uint64_t>(cycles);
  } else if (tf_s > 0.0) {
    lo.cycles = static_cast<std::uint64_t>(std::llround(tf_s / cc.period_s));  // rows k = 0 .. tf/dt - 1; >= 1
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

  // The log first: a failure before the bus is open leaves nothing commanded.
  if (log_path != nullptr && !g_log.open(log_path)) {
    std::fprintf(stderr, "%s: cannot open %s\n", kProg, log_path);
    return 1;
  }
  static hal::BusStorage bus_storage;
  hal::BusOptions bus_options;
  bus_options.rx_ids = hal::protocol::kFirmwareRxIds;
  const hal::OpenStatus os = hal::open_bus(bus_spec, bus_storage, bus_options);
  if (os != hal::OpenStatus::kOk || bus_storage.bus() == nullptr) {
    std::fprintf(stderr, "%s: cannot open bus %s: %s\n", kProg, bus_spec, hal::to_string(os));
    return 1;
  }
  hal::CanBus* bus = bus_storage.bus();

  struct sigaction sa{};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  // RLIMIT_RTTIME's soft limit (set with --sched-fifo) sends SIGXCPU: a loop that ran too long without
  // blocking ends like a stop, with the final mode-off frames, before the hard limit's SIGKILL.
  sigaction(SIGXCPU, &sa, nullptr);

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
      if (!write_stats(f, mode_name, result, cycle, *bus)) ok = false;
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
  if (g_stats.final_off_sent != 2) {
    std::fprintf(stderr, "%s: final mode-off: only %u of 2 commands accepted by the bus (%u refused)\n", kProg,
                 g_stats.final_off_sent, g_stats.final_off_failed);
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
    std::printf("  final mode-off 0 V to both drivers: %s (%u/2); rx: %llu oldest frames dropped in %llu cycles\n",
                g_stats.final_off_sent == 2 ? "sent" : "FAILED", g_stats.final_off_sent,
                static_cast<unsigned long long>(g_stats.rx_dropped_oldest),
                static_cast<unsigned long long>(g_stats.rx_buffer_full));
    std::printf("  rx: %llu frames with our ids in the extended id format ignored (the protocol is 11-bit; "
                "python-can: is_extended_id=False)\n",
                static_cast<unsigned long long>(bus_storage.bus()->counters().rx_wrong_id_format));
  }
  std::fflush(stdout);
  bus_storage.reset();
  switch (result) {
    case runtime::LoopResult::kDone:
    case runtime::LoopResult::kStopped: return write_failed ? 1 : 0;
    case runtime::LoopResult::kPlantLost: return 3;
    case runtime::LoopResult::kStartupTimeout:
    case runtime::LoopResult::kBusError: return 1;
  }
  return 1;
}
