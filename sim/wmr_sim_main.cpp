// wmr-sim: in-process closed loop of the control core and the plant emulator (paper Section 4).
//   wmr-sim --scenario fig3|s1|s2 --controller sofbc|ofbc [--tf S] [--nu X] [--command-limit V] [--noise SIGMA] [--seed N]
//           [--integrator rk4|euler] [--step S] [--config FILE] [--plant-config FILE] [--set key=value]...
//           [--mismatch PCT] [--wire-quantisation] [--driver-profile P] [--plots] [--print-config] [--check-config] --out DIR
// --config FILE: the robot configuration (configs/README.md; the same file as wmr-firmware's, with [plant]);
// --scenario NAME is the shortcut for configs/paper/NAME.ini (built-in, equal to the file).
// Writes DIR/log.csv (one row per control period), DIR/metrics.json and, with --plots, PNGs made by
// tools/plot/plot_run.py (Python is only called, never linked).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "firmware/config/localisation_config.hpp"
#include "firmware/config/options.hpp"
#include "firmware/config/waypoint_file.hpp"
#include "hal/util/exit_status.hpp"
#include "hal/util/strict_number.hpp"
#include "hal/util/version.hpp"
#include "sim/closed_loop.hpp"
#include "sim/config.hpp"
#include "sim/node/inprocess_pair.hpp"
#include "sim/online_metrics.hpp"
#include "sim/robot_config_host.hpp"
#include "sim/scenario.hpp"

#ifndef WMR_PLOT_SCRIPT
#define WMR_PLOT_SCRIPT "tools/plot/plot_run.py"
#endif

namespace {

// Documented ranges (--help). The log streams to disk (O(1) memory); --tf is bounded by the log's size
// (about 25 MB of log.csv per 1000 s simulated).
constexpr double kMinTfS = 0.02;
constexpr double kMaxTfS = 1e6;

namespace cli = wmr::cli;
constexpr const char* kProg = "wmr-sim";

// The command line: program options here, the robot keys and the [plant] flags in `keys` (applied over
// the files in command-line order, sim/robot_config_host.hpp).
struct Args {
  const char* scenario = "s1";
  const char* out_dir = "";
  const char* config_file = "";
  const char* plant_config_file = "";
  double tf = -1.0;
  bool print_config = false;
  bool check_config = false;
  bool wire_quantisation = false;
  bool plots = false;
  bool quiet = false;
  wmr::cli::KeyArgs keys;
};

constexpr const char* kSynopsis =
    "wmr-sim --out DIR [--config FILE | --scenario fig3|s1|s2] [options] [KEY FLAGS] [--set KEY=VALUE]...\n"
    "  Writes DIR/log.csv, DIR/metrics.json (and PNGs with --plots).\n"
    "  Precedence: scenario < --config < --plant-config < flags (each flag only its key). Exit 2: usage error.";

// The option table (pointers into `a`); one definition for parsing and --help.
#define WMR_SIM_OPTIONS(a)                                                                                             \
  {                                                                                                                    \
    cli::Option::text("--out", "DIR", &(a).out_dir, "output directory"),                                               \
        cli::Option::text("--config", "FILE", &(a).config_file,                                                        \
                          "robot configuration (configs/README.md), [plant] included"),                                \
        cli::Option::text("--scenario", "NAME", &(a).scenario,                                                         \
                          "fig3 | s1 | s2: the built-in defaults (= configs/paper/NAME.ini)"),                         \
        cli::Option::text("--plant-config", "FILE", &(a).plant_config_file,                                            \
                          "plant keys only (sim/paper_defaults.cfg format)"),                                          \
        cli::Option::flag("--print-config", &(a).print_config, "the effective configuration (with sources) and exit"), \
        cli::Option::flag("--check-config", &(a).check_config, "validate, print the fingerprint and exit"),            \
        cli::Option::real("--tf", "SECONDS", kMinTfS, kMaxTfS, &(a).tf,                                                \
                          "run length ([loop] duration_s; default: the scenario's)"),                                  \
        cli::Option::key_alias("--seed", "N", "seed", "= --set seed: noise seed, in [0, 2^64-1]"),                     \
        cli::Option::key_alias("--noise", "SIGMA_M", "noise_sigma_m",                                                  \
                               "= --set noise_sigma_m: pose noise, in [0, 1000] m"),                                   \
        cli::Option::key_alias("--integrator", "rk4|euler", "integrator", "= --set integrator"),                       \
        cli::Option::key_alias("--step", "S", "step_s", "= --set step_s: integration step, in [1e-06, 0.02] s"),       \
        cli::Option::key_alias("--mismatch", "PCT", "mismatch_pct",                                                    \
                               "= --set mismatch_pct: dynamics mismatch, in [-99, 1000]"),                             \
        cli::Option::flag("--wire-quantisation", &(a).wire_quantisation, "model the native wire's quantisation"),      \
        cli::Option::flag("--plots", &(a).plots, "PNGs by tools/plot/plot_run.py"),                                    \
        cli::Option::flag("--quiet", &(a).quiet, "no summary"),                                                        \
  }

void usage() {
  static Args a;
  const wmr::cli::Option opts[] = WMR_SIM_OPTIONS(a);
  wmr::cli::print_usage(stdout, kSynopsis, opts);
}

}  // namespace

int main(int argc, char** argv) {
  if (wmr::util::version_requested(argc, argv)) return wmr::util::print_version("wmr-sim");
  using namespace wmr;
  // parse -> configure -> run.
  static Args args;
  {
    const cli::Option opts[] = WMR_SIM_OPTIONS(args);
    switch (cli::parse(kProg, argc, argv, opts, args.keys)) {
      case cli::Status::kOk:
        break;
      case cli::Status::kHelp:
        usage();
        return util::kExitOk;
      case cli::Status::kUsage:
        return util::kExitUsage;
    }
  }
  const std::string scenario_name = args.scenario, config_file = args.config_file, out_dir = args.out_dir;
  const bool print_config = args.print_config, check_config = args.check_config, plots = args.plots, quiet = args.quiet;
  const double tf = args.tf;
  sim::ClosedLoopOptions loop;
  loop.wire_quantisation = args.wire_quantisation;
  std::vector<sim::ConfigOverride> overrides;
  if (!sim::key_overrides(kProg, args.keys, overrides)) return util::kExitUsage;
  // The configuration: scenario < --config < --plant-config < flags (sim/robot_config_host.hpp).
  sim::HostConfig hc;
  if (const int rc =
          sim::HostConfig::from_sources(kProg, scenario_name, config_file, args.plant_config_file, overrides, hc);
      rc != 0) {
    return rc;
  }
  if (tf > 0.0) {
    hc.robot.duration_s = tf;
    config::mark_flag(hc.robot, "duration_s");
  }
  hc.finalize();
  control::ControllerConfig controller_config;
  {
    const config::ConfigResult r = config::controller_config(hc.robot, controller_config);
    if (!r.ok()) return sim::config_error("wmr-sim", r.message);
  }
  if (print_config) return hc.print(stdout) && std::fflush(stdout) == 0 ? 0 : 1;
  (void)config::report_trajectory_feasibility(hc.robot, stderr, "wmr-sim");  // waypoint routes
  if (check_config) {
    std::printf("wmr-sim: configuration ok (%s), fingerprint 0x%08x\n",
                config_file.empty() ? scenario_name.c_str() : config_file.c_str(), config::fingerprint(hc.robot));
    return 0;
  }
  if (out_dir.empty()) {
    std::fprintf(stderr, "wmr-sim: --out DIR is required (see --help)\n");
    return 2;
  }
  if (!(hc.robot.duration_s >= kMinTfS && hc.robot.duration_s <= kMaxTfS)) {
    std::fprintf(stderr, "wmr-sim: [loop] duration_s = %g: the simulated run needs one in [%g, %g] s (or --tf)\n",
                 hc.robot.duration_s, kMinTfS, kMaxTfS);
    return 2;
  }
  loop.tf_s = hc.robot.duration_s;
  loop.control_dt_s = hc.robot.period_s();  // [loop] rate_hz: the controller's dt
  const std::string controller_name = hc.robot.kind == control::ControllerKind::kOfbc ? "ofbc" : "sofbc";
  const double nu = hc.robot.sofbc.nu;
  const sim::SimConfig& cfg = hc.plant;

  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) {
    std::fprintf(stderr, "wmr-sim: cannot create %s: %s\n", out_dir.c_str(), ec.message().c_str());
    return 1;
  }

  sim::Plant plant(hc.plant_params(), cfg.options, hc.initial_pose);
  control::TrackingController controller(controller_config);

  // The log streams (rows written as they are produced, checked writes, renamed into place at the end);
  // the metrics are accumulated online (sim/online_metrics.hpp): memory does not grow with --tf.
  sim::CsvLogWriter log;
  if (!log.open(out_dir + "/log.csv")) {
    std::fprintf(stderr, "wmr-sim: cannot write into %s\n", out_dir.c_str());
    return 1;
  }
  // [localisation] source = odometry: the controller's pose is the firmware's wheel odometry of the drivers'
  // counters (sim/closed_loop.hpp OdometryLoop), not the localisation's measurement.
  loop.odometry.enabled = config::pose_source(hc.robot) == localisation::PoseSource::kOdometry;
  loop.odometry.params = config::odometry_params(hc.robot);
  sim::MetricsAccumulator acc(loop.control_dt_s, plant.params().u_max_V);
  acc.set_command_limit(hc.robot.kind == control::ControllerKind::kSofbc ? hc.robot.sofbc.command_limit_V : 0.0);
  acc.set_odometry(loop.odometry.enabled);
  const auto t0 = std::chrono::steady_clock::now();
  sim::ClosedLoopResult res;
  // [drivers] profile = vesc | cia402: the drivers' wire is the lockstep pair's own code, in process
  // (sim/node/inprocess_pair.hpp); native: the closed loop with the native wire's quantisation.
  const bool pair = hc.robot.driver_profile != config::DriverProfileKind::kNative;
  sim::node::PairResult pair_result;
  if (pair) {
    if (hc.robot.duration_s > sim::node::kMaxPairDuration_s) {
      std::fprintf(stderr,
                   "wmr-sim: profile %s: [loop] duration_s = %g is more than %g s (the in-process lockstep "
                   "pair keeps its rows; --tf)\n",
                   drivers::to_string(config::profile_kind(hc.robot)), hc.robot.duration_s,
                   sim::node::kMaxPairDuration_s);
      return 2;
    }
    loop.wire_quantisation = true;
    pair_result = sim::node::run_inprocess_pair(hc, controller_config, acc, &log);
    if (pair_result.firmware_status == util::kExitUsage) return sim::config_error("wmr-sim", pair_result.message);
  } else {
    res.failed_steps = sim::run_closed_loop_streaming(plant, controller, loop, acc, &log);
  }
  res.metrics = acc.finish();
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  if (!log.close() || !sim::write_text_file(out_dir + "/metrics.json", sim::format_metrics_json(res.metrics))) {
    std::fprintf(stderr, "wmr-sim: cannot write into %s\n", out_dir.c_str());
    return 1;
  }
  const double steps = static_cast<double>(acc.count());
  const double sub = steps * std::ceil(loop.control_dt_s / cfg.options.step_s - 1e-9);
  if (!quiet) {
    const sim::Metrics& m = res.metrics;
    std::printf("config %s fingerprint 0x%08x rate %d Hz\n",
                config_file.empty() ? scenario_name.c_str() : config_file.c_str(), config::fingerprint(hc.robot),
                hc.robot.rate_hz);
    std::printf("scenario %s controller %s nu %g tf %g s integrator %s step %g s%s\n",
                config_file.empty() ? scenario_name.c_str() : config_file.c_str(), controller_name.c_str(), nu,
                loop.tf_s, cfg.options.integrator == sim::Integrator::kRk4 ? "rk4" : "euler", cfg.options.step_s,
                loop.wire_quantisation ? " wire-quantised" : "");
    if (pair) {
      std::printf(
          "drivers          %s: the lockstep pair in process (firmware cycle + emulated drivers), first "
          "driving cycle %llu\n",
          drivers::to_string(config::profile_kind(hc.robot)),
          static_cast<unsigned long long>(pair_result.first_driving_k));
    }
    std::printf("rms_e_table3     %10.4g %10.4g m\n", m.rms_e_table3(0), m.rms_e_table3(1));
    std::printf("rms_u_table3     %10.4g %10.4g V\n", m.rms_u_table3(0), m.rms_u_table3(1));
    std::printf("rms_u_sat_table3 %10.4g %10.4g V\n", m.rms_u_sat_table3(0), m.rms_u_sat_table3(1));
    std::printf("e_max            %10.4g %10.4g m\n", m.e_max(0), m.e_max(1));
    std::printf("e_final          %10.4g %10.4g m\n", m.e_final(0), m.e_final(1));
    std::printf("u_peak           %10.4g %10.4g V   saturated_fraction %.4f\n", m.u_peak(0), m.u_peak(1),
                m.saturated_fraction);
    if (res.failed_steps > 0) std::printf("controller errors: %zu steps (0 V sent)\n", res.failed_steps);
    std::printf("pose source      %s\n", loop.odometry.enabled ? "odometry (wheel counters)" : "external");
    if (m.has_odometry) {
      std::printf("odometry drift   max %.4g m, final %.4g m (|y_meas - y_true|)\n", m.odometry_drift_max_m,
                  m.odometry_drift_final_m);
    }
    std::printf("diverged         %s (max |e| %.4g m after %.4g m at settle, bound %.4g m)\n",
                m.diverged ? "YES" : "no", m.error_max_after_settle_m, m.error_at_settle_m, m.divergence_bound_m);
    std::printf("chatter_at_limit %s (%.3g sign changes/s near the limit)\n", m.chatter_at_limit ? "YES" : "no",
                m.chatter_sign_changes_per_s);
    std::printf("estimate_runaway %s (estimates %.4g at settle, %.4g at the end)\n", m.estimate_runaway ? "YES" : "no",
                m.estimate_at_settle, m.estimate_final);
    std::printf("%zu control steps, %.0f plant steps in %.3f s: %.0f control steps/s, %.0f plant steps/s\n",
                acc.count(), sub, wall_s, steps / wall_s, sub / wall_s);
  }
  if (plots) {
    std::fflush(stdout);
    const std::string cmd = std::string("/usr/bin/python3 '") + WMR_PLOT_SCRIPT + "' '" + out_dir + "'";
    const int rc = std::system(cmd.c_str());
    if (rc != 0) {
      std::fprintf(stderr, "wmr-sim: plotting failed (%d)\n", rc);
      return 1;
    }
  }
  if (pair && pair_result.firmware_status != 0) {
    std::fprintf(stderr, "wmr-sim: profile %s: %s; exit status %d\n",
                 drivers::to_string(config::profile_kind(hc.robot)), pair_result.message.c_str(),
                 pair_result.firmware_status);
    return pair_result.firmware_status;
  }
  if (res.metrics.diverged) {
    std::fprintf(stderr,
                 "wmr-sim: the closed loop diverged (max |e| %.4g m after the settling time, bound %.4g m); "
                 "exit status %d\n",
                 res.metrics.error_max_after_settle_m, res.metrics.divergence_bound_m, util::kExitDiverged);
    return util::kExitDiverged;
  }
  return res.failed_steps == 0 ? 0 : 3;
}
