// wmr-emulator: the plant (sim::Plant) behind the CAN protocol: two motor drivers and a localisation
// node (emulator_node.hpp), on any bus of the hal factory.
//
//   wmr-emulator --bus SPEC [--mode lockstep|realtime] [--scenario fig3|s1|s2] [--tf SECONDS]
//                [--seed N] [--noise SIGMA] [--integrator rk4|euler] [--step S] [--config FILE]
//                [--set key=value]... [--mismatch PCT] [--log plant.csv] [--initial-pose X,Y,PHI]
//                [--pose-stop T] [--pose-resume T] [--estop-at T] [--reset-at T]
//                [--fault-at T] [--fault-clear T] [--fault-bits N] [--fault-driver 1|2|3]
//                [--watchdog-ms N] [--idle-timeout S] [--quiet]
// Lockstep: answers each Sync for round(tf/dt) steps, then exits. Realtime: runs for tf seconds of its
// own clock (or until SIGINT/SIGTERM). The plant options (seed, noise, ...) mean what they mean for wmr-sim.
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "hal/can/bus_factory.hpp"
#include "hal/clock/clock.hpp"
#include "hal/util/strict_number.hpp"
#include "sim/config.hpp"
#include "sim/node/emulator_node.hpp"
#include "sim/scenario.hpp"

namespace {
volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

// Documented ranges (--help).
constexpr double kMinTfS = 0.02;
constexpr double kMaxTfS = 3600.0;        // rows are kept in memory for the end-of-run summary
constexpr double kMaxEventTimeS = kMaxTfS;  // --pose-stop ... --fault-clear
constexpr double kMinWatchdogMs = 1.0;
constexpr double kMaxWatchdogMs = 10'000.0;
constexpr double kMinIdleTimeoutS = 0.1;
constexpr double kMaxIdleTimeoutS = 86'400.0;
constexpr double kMaxPoseXY_m = 1e6;
constexpr double kMaxPosePhi_rad = 1e3;

void usage() {
  std::fprintf(stdout,
               "usage: wmr-emulator --bus SPEC [--mode lockstep|realtime] [--scenario fig3|s1|s2] [--tf S]\n"
               "                    [--seed N] [--noise SIGMA] [--integrator rk4|euler] [--step S] [--config FILE]\n"
               "                    [--set key=value]... [--mismatch PCT] [--log FILE] [--initial-pose X,Y,PHI]\n"
               "                    [--pose-stop T] [--pose-resume T] [--estop-at T] [--reset-at T]\n"
               "                    [--fault-at T] [--fault-clear T] [--fault-bits N] [--fault-driver 1|2|3]\n"
               "                    [--watchdog-ms N] [--idle-timeout S] [--quiet]\n"
               "                    [--applied-offset V] [--applied-offset-at T] [--applied-offset-driver 1|2|3]\n"
               "                    [--stats FILE]\n"
               "  SPEC: %s\n"
               "  --tf S in [%g, %g]; event times (--pose-stop ... --fault-clear) T in [0, %g] s;\n"
               "  --fault-bits N in [0, 255]; --watchdog-ms N in [%g, %g]; --idle-timeout S in [%g, %g];\n"
               "  --initial-pose X,Y in [-%g, %g] m, PHI in [-%g, %g] rad; plant options: see wmr-sim --help.\n"
               "  --log FILE is written row by row while running (flushed every period). Exit 2: usage error.\n",
               wmr::hal::kBusSpecHelp, kMinTfS, kMaxTfS, kMaxEventTimeS, kMinWatchdogMs, kMaxWatchdogMs, kMinIdleTimeoutS, kMaxIdleTimeoutS,
               kMaxPoseXY_m, kMaxPoseXY_m, kMaxPosePhi_rad, kMaxPosePhi_rad);
}
}  // namespace

int main(int argc, char** argv) {
  using namespace wmr;
  using sim::Vec3;
  std::string bus_spec, mode = "lockstep", scenario_name = "s1", log_path, config_file, stats_path;
  double tf = -1.0;
  bool quiet = false;
  Vec3 initial_pose = Vec3::Zero();
  bool have_initial_pose = false;
  sim::node::EmulatorOptions eo;
  sim::SimConfig cfg;
  struct Override {
    std::string option, key, value;
  };
  std::vector<Override> overrides;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto val = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "wmr-emulator: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    auto num = [&](double lo, double hi) -> double {
      const std::string v = val();
      double d = 0.0;
      if (!util::take_double("wmr-emulator", a.c_str(), v.c_str(), lo, hi, d)) std::exit(2);
      return d;
    };
    auto event_time = [&]() { return num(0.0, kMaxEventTimeS); };
    if (a == "--bus") bus_spec = val();
    else if (a == "--mode") mode = val();
    else if (a == "--scenario") scenario_name = val();
    else if (a == "--tf") tf = num(kMinTfS, kMaxTfS);
    else if (a == "--seed") overrides.push_back({a, "seed", val()});
    else if (a == "--noise") overrides.push_back({a, "noise_sigma_m", val()});
    else if (a == "--integrator") overrides.push_back({a, "integrator", val()});
    else if (a == "--step") overrides.push_back({a, "step_s", val()});
    else if (a == "--mismatch") overrides.push_back({a, "mismatch_pct", val()});
    else if (a == "--config") config_file = val();
    else if (a == "--set") {
      const std::string kv = val();
      const auto eq = kv.find('=');
      if (eq == std::string::npos) {
        std::fprintf(stderr, "wmr-emulator: --set needs key=value\n");
        return 2;
      }
      overrides.push_back({a, kv.substr(0, eq), kv.substr(eq + 1)});
    } else if (a == "--log") log_path = val();
    else if (a == "--initial-pose") {
      const std::string v = val();
      const auto c1 = v.find(',');
      const auto c2 = c1 == std::string::npos ? std::string::npos : v.find(',', c1 + 1);
      if (c2 == std::string::npos || v.find(',', c2 + 1) != std::string::npos) {
        std::fprintf(stderr, "wmr-emulator: --initial-pose: '%s' is not X,Y,PHI\n", v.c_str());
        return 2;
      }
      const std::string xs = v.substr(0, c1), ys = v.substr(c1 + 1, c2 - c1 - 1), ps = v.substr(c2 + 1);
      double x = 0, y = 0, phi = 0;
      if (!util::take_double("wmr-emulator", "--initial-pose X", xs.c_str(), -kMaxPoseXY_m, kMaxPoseXY_m, x) ||
          !util::take_double("wmr-emulator", "--initial-pose Y", ys.c_str(), -kMaxPoseXY_m, kMaxPoseXY_m, y) ||
          !util::take_double("wmr-emulator", "--initial-pose PHI", ps.c_str(), -kMaxPosePhi_rad, kMaxPosePhi_rad,
                             phi)) {
        return 2;
      }
      initial_pose = Vec3{x, y, phi};
      have_initial_pose = true;
    }
    else if (a == "--pose-stop") eo.pose_stop_s = event_time();
    else if (a == "--pose-resume") eo.pose_resume_s = event_time();
    else if (a == "--estop-at") eo.estop_at_s = event_time();
    else if (a == "--reset-at") eo.reset_at_s = event_time();
    else if (a == "--fault-at") eo.fault_at_s = event_time();
    else if (a == "--fault-clear") eo.fault_clear_s = event_time();
    else if (a == "--fault-bits") {
      if (!util::take_uint("wmr-emulator", "--fault-bits", val().c_str(), 0, 255, eo.fault_bits)) return 2;
    } else if (a == "--fault-driver") {
      if (!util::take_int("wmr-emulator", "--fault-driver", val().c_str(), 1, 3, eo.fault_driver)) return 2;
    } else if (a == "--watchdog-ms") eo.watchdog_s = num(kMinWatchdogMs, kMaxWatchdogMs) * 1e-3;
    else if (a == "--idle-timeout") eo.idle_timeout_s = num(kMinIdleTimeoutS, kMaxIdleTimeoutS);
    else if (a == "--quiet") quiet = true;
    // Injection of a broken output stage (FaultReason 13 on the firmware side) and the counters as JSON.
    else if (a == "--applied-offset") {
      if (!util::take_double("wmr-emulator", "--applied-offset", val().c_str(), -48.0, 48.0, eo.applied_offset_V)) return 2;
    } else if (a == "--applied-offset-at") {
      if (!util::take_double("wmr-emulator", "--applied-offset-at", val().c_str(), 0.0, 1e6, eo.applied_offset_at_s)) return 2;
    } else if (a == "--applied-offset-driver") {
      if (!util::take_int("wmr-emulator", "--applied-offset-driver", val().c_str(), 1, 3, eo.applied_offset_driver)) return 2;
    } else if (a == "--stats") stats_path = val();
    else if (a == "-h" || a == "--help") {
      usage();
      return 0;
    } else {
      std::fprintf(stderr, "wmr-emulator: unknown argument %s (see --help)\n", a.c_str());
      return 2;
    }
  }
  if (bus_spec.empty()) {
    std::fprintf(stderr, "wmr-emulator: --bus SPEC is required (see --help)\n");
    return 2;
  }
  if (mode == "lockstep") {
    eo.mode = sim::node::EmulatorMode::kLockstep;
  } else if (mode == "realtime") {
    eo.mode = sim::node::EmulatorMode::kRealtime;
  } else {
    std::fprintf(stderr, "wmr-emulator: unknown mode %s\n", mode.c_str());
    return 2;
  }
  if (!config_file.empty()) {
    const std::string err = sim::apply_config_file(config_file, cfg);
    if (!err.empty()) {
      std::fprintf(stderr, "wmr-emulator: --config: %s: %s\n", config_file.c_str(), err.c_str());
      return 2;
    }
  }
  for (const auto& o : overrides) {
    const std::string err = sim::apply_config_value(o.key, o.value, cfg);
    if (!err.empty()) {
      std::fprintf(stderr, "wmr-emulator: %s: %s\n", o.option.c_str(), err.c_str());
      return 2;
    }
  }
  if (!cfg.step_set && cfg.options.integrator == sim::Integrator::kEuler) cfg.options.step_s = eo.period_s;
  const auto scenario = sim::find_scenario(scenario_name);
  if (!scenario) {
    std::fprintf(stderr, "wmr-emulator: unknown scenario %s\n", scenario_name.c_str());
    return 2;
  }
  const double run_s = tf > 0.0 ? tf : scenario->default_tf_s;
  eo.steps = static_cast<std::uint64_t>(std::llround(run_s / eo.period_s));
  eo.duration_s = run_s;

  static hal::BusStorage storage;
  hal::BusOptions bo;
  bo.rx_ids = hal::protocol::kEmulatorRxIds;
  const hal::OpenStatus os = hal::open_bus(bus_spec, storage, bo);
  if (os != hal::OpenStatus::kOk) {
    std::fprintf(stderr, "wmr-emulator: cannot open bus %s: %s\n", bus_spec.c_str(), hal::to_string(os));
    return 1;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);

  sim::Plant plant(cfg.plant_params(), cfg.options, have_initial_pose ? initial_pose : scenario->initial_pose);
  // The reference only serves the log's y_d / e columns (the controller's own reference is in the firmware).
  const control::Trajectory trajectory =
      sim::scenario_controller(*scenario, control::ControllerKind::kSofbc, 1.0).trajectory;
  sim::node::Emulator emu(plant, trajectory, eo);
  // The log is written while the plant runs (every row flushed at once): a killed emulator keeps it.
  sim::node::PlantCsvStream log;
  if (!log_path.empty()) {
    if (!log.open(log_path)) {
      std::fprintf(stderr, "wmr-emulator: cannot write %s\n", log_path.c_str());
      return 1;
    }
    emu.set_row_sink([&log](const sim::node::EmulatorRow& row) { log.write(row); });
  }
  hal::SteadyClock clock;
  const std::int64_t t0 = clock.now_ns();
  const int rc = emu.run(*storage.bus(), clock, &g_stop);
  const double wall = static_cast<double>(clock.now_ns() - t0) * 1e-9;
  if (!log_path.empty() && !log.close()) {
    std::fprintf(stderr, "wmr-emulator: cannot write %s\n", log_path.c_str());
    return 1;
  }
  const auto& c = emu.counters();
  if (!quiet) {
    std::printf(
        "wmr-emulator: %s %s, %zu periods in %.3f s; syncs %llu (dup %llu, unexpected %llu), commands %llu "
        "(stale %llu), command timeouts %llu, watchdog trips %llu, frames sent %llu, send failures %llu, "
        "decode rejects %llu\n",
        mode.c_str(), rc == 0 ? "done" : "FAILED", emu.rows().size(), wall, static_cast<unsigned long long>(c.syncs),
        static_cast<unsigned long long>(c.duplicate_syncs), static_cast<unsigned long long>(c.unexpected_syncs),
        static_cast<unsigned long long>(c.commands), static_cast<unsigned long long>(c.stale_commands),
        static_cast<unsigned long long>(c.command_timeouts), static_cast<unsigned long long>(c.watchdog_trips),
        static_cast<unsigned long long>(c.frames_sent), static_cast<unsigned long long>(c.send_failures),
        static_cast<unsigned long long>(c.decode.rejected()));
    std::printf("wmr-emulator: E2E commands rejected %llu (bad CRC %llu, repeated R/L %llu/%llu, wrong sequence R/L "
                "%llu/%llu), undated %llu, bus rejects %llu, our ids in the extended id format ignored %llu\n",
                static_cast<unsigned long long>(c.commands_rejected), static_cast<unsigned long long>(c.decode.bad_crc),
                static_cast<unsigned long long>(c.e2e[0].repeated), static_cast<unsigned long long>(c.e2e[1].repeated),
                static_cast<unsigned long long>(c.e2e[0].wrong_sequence),
                static_cast<unsigned long long>(c.e2e[1].wrong_sequence),
                static_cast<unsigned long long>(c.undated_commands), static_cast<unsigned long long>(c.rx_rejected),
                static_cast<unsigned long long>(storage.bus()->counters().rx_wrong_id_format));
  }
  if (!stats_path.empty() && !sim::node::write_emulator_stats(stats_path, c, rc == 0, storage.bus()->counters().rx_wrong_id_format)) {
    std::fprintf(stderr, "wmr-emulator: cannot write %s\n", stats_path.c_str());
    return 1;
  }
  return rc;
}
