// wmr-sim: in-process closed loop of the control core and the plant emulator (paper Section 4).
//   wmr-sim --scenario fig3|s1|s2 --controller sofbc|ofbc [--tf S] [--nu X] [--command-limit V] [--noise SIGMA] [--seed N]
//           [--integrator rk4|euler] [--step S] [--config FILE] [--set key=value]... [--mismatch PCT]
//           [--wire-quantisation] [--plots] --out DIR
// Writes DIR/log.csv (one row per control period), DIR/metrics.json and, with --plots, PNGs made by
// tools/plot/plot_run.py (Python is only called, never linked).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "hal/util/strict_number.hpp"
#include "sim/closed_loop.hpp"
#include "sim/config.hpp"
#include "sim/online_metrics.hpp"
#include "sim/scenario.hpp"

#ifndef WMR_PLOT_SCRIPT
#define WMR_PLOT_SCRIPT "tools/plot/plot_run.py"
#endif

namespace {

// Documented ranges (--help). The log streams to disk (O(1) memory); --tf is bounded by the log's size
// (about 25 MB of log.csv per 1000 s simulated).
constexpr double kMinTfS = 0.02;
constexpr double kMaxTfS = 1e6;
constexpr double kMinNu = 1e-6;
constexpr double kMaxNu = 1e6;
constexpr double kMaxCommandLimitV = 1e4;

void usage(std::FILE* f) {
  std::fprintf(f,
               "usage: wmr-sim --scenario fig3|s1|s2 --controller sofbc|ofbc --out DIR [--tf SECONDS] [--nu X] [--command-limit V]\n"
               "               [--noise SIGMA_M] [--seed N] [--integrator rk4|euler] [--step SECONDS]\n"
               "               [--config FILE] [--set key=value]... [--mismatch PCT] [--wire-quantisation]\n"
               "               [--plots] [--quiet]\n"
               "  --tf S in [%g, %g] (default: the scenario's)   --nu X in [%g, %g]   --command-limit V in [0, %g] (0: off)\n"
               "  --noise SIGMA_M in [0, 1000]   --seed N in [0, 2^64-1]   --step S in [1e-06, 0.02]   --mismatch PCT in [-99, 1000]\n"
               "  --config/--set keys and their ranges: sim/config.hpp, sim/paper_defaults.cfg. Exit 2: usage error.\n",
               kMinTfS, kMaxTfS, kMinNu, kMaxNu, kMaxCommandLimitV);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace wmr;
  std::string scenario_name = "s1";
  std::string controller_name = "sofbc";
  std::string out_dir;
  double tf = -1.0;
  double nu = 1.0;
  double command_limit_V = 0.0;  // 0: the paper's SOFBC; > 0: provable |u_a| limit (SofbcGains)
  bool plots = false;
  bool quiet = false;
  sim::ClosedLoopOptions loop;
  sim::SimConfig cfg;
  // Command-line settings are applied after the config file, in order.
  std::string config_file;
  struct Override {
    std::string option, key, value;
  };
  std::vector<Override> overrides;

  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto need = [&](const char* what) -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "wmr-sim: %s needs %s\n", a.c_str(), what);
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--scenario") {
      scenario_name = need("a name");
    } else if (a == "--controller") {
      controller_name = need("sofbc|ofbc");
    } else if (a == "--out") {
      out_dir = need("a directory");
    } else if (a == "--tf") {
      if (!util::take_double("wmr-sim", "--tf", need("seconds"), kMinTfS, kMaxTfS, tf)) return 2;
    } else if (a == "--nu") {
      if (!util::take_double("wmr-sim", "--nu", need("a number"), kMinNu, kMaxNu, nu)) return 2;
    } else if (a == "--command-limit") {
      if (!util::take_double("wmr-sim", "--command-limit", need("volts"), 0.0, kMaxCommandLimitV, command_limit_V)) {
        return 2;
      }
    } else if (a == "--noise") {
      overrides.push_back({a, "noise_sigma_m", need("sigma")});
    } else if (a == "--seed") {
      overrides.push_back({a, "seed", need("N")});
    } else if (a == "--integrator") {
      overrides.push_back({a, "integrator", need("rk4|euler")});
    } else if (a == "--step") {
      overrides.push_back({a, "step_s", need("seconds")});
    } else if (a == "--mismatch") {
      overrides.push_back({a, "mismatch_pct", need("percent")});
    } else if (a == "--config") {
      config_file = need("a file");
    } else if (a == "--set") {
      const std::string kv = need("key=value");
      const auto eq = kv.find('=');
      if (eq == std::string::npos) {
        std::fprintf(stderr, "wmr-sim: --set needs key=value\n");
        return 2;
      }
      overrides.push_back({a, kv.substr(0, eq), kv.substr(eq + 1)});
    } else if (a == "--wire-quantisation") {
      loop.wire_quantisation = true;
    } else if (a == "--plots") {
      plots = true;
    } else if (a == "--quiet") {
      quiet = true;
    } else if (a == "-h" || a == "--help") {
      usage(stdout);
      return 0;
    } else {
      std::fprintf(stderr, "wmr-sim: unknown argument %s (see --help)\n", a.c_str());
      return 2;
    }
  }
  if (out_dir.empty()) {
    std::fprintf(stderr, "wmr-sim: --out DIR is required (see --help)\n");
    return 2;
  }
  if (!config_file.empty()) {
    const std::string err = sim::apply_config_file(config_file, cfg);
    if (!err.empty()) {
      std::fprintf(stderr, "wmr-sim: --config: %s: %s\n", config_file.c_str(), err.c_str());
      return 2;
    }
  }
  for (const auto& o : overrides) {
    const std::string err = sim::apply_config_value(o.key, o.value, cfg);
    if (!err.empty()) {
      std::fprintf(stderr, "wmr-sim: %s: %s\n", o.option.c_str(), err.c_str());
      return 2;
    }
  }
  if (!cfg.step_set && cfg.options.integrator == sim::Integrator::kEuler) cfg.options.step_s = loop.control_dt_s;

  const auto scenario = sim::find_scenario(scenario_name);
  if (!scenario) {
    std::fprintf(stderr, "wmr-sim: unknown scenario %s (fig3, s1, s2)\n", scenario_name.c_str());
    return 2;
  }
  control::ControllerKind kind;
  if (controller_name == "sofbc") {
    kind = control::ControllerKind::kSofbc;
  } else if (controller_name == "ofbc") {
    kind = control::ControllerKind::kOfbc;
  } else {
    std::fprintf(stderr, "wmr-sim: unknown controller %s (sofbc, ofbc)\n", controller_name.c_str());
    return 2;
  }
  loop.tf_s = tf > 0.0 ? tf : scenario->default_tf_s;

  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) {
    std::fprintf(stderr, "wmr-sim: cannot create %s: %s\n", out_dir.c_str(), ec.message().c_str());
    return 1;
  }

  sim::Plant plant(cfg.plant_params(), cfg.options, scenario->initial_pose);
  control::ControllerConfig controller_config = sim::scenario_controller(*scenario, kind, nu);
  controller_config.sofbc.command_limit_V = command_limit_V;
  control::TrackingController controller(controller_config);

  // The log streams (rows written as they are produced, checked writes, renamed into place at the end);
  // the metrics are accumulated online (sim/online_metrics.hpp): memory does not grow with --tf.
  sim::CsvLogWriter log;
  if (!log.open(out_dir + "/log.csv")) {
    std::fprintf(stderr, "wmr-sim: cannot write into %s\n", out_dir.c_str());
    return 1;
  }
  sim::MetricsAccumulator acc(loop.control_dt_s, plant.params().u_max_V);
  const auto t0 = std::chrono::steady_clock::now();
  sim::ClosedLoopResult res;
  res.failed_steps = sim::run_closed_loop_streaming(plant, controller, loop, acc, &log);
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
    std::printf("scenario %s controller %s nu %g tf %g s integrator %s step %g s%s\n", scenario_name.c_str(),
                controller_name.c_str(), nu, loop.tf_s,
                cfg.options.integrator == sim::Integrator::kRk4 ? "rk4" : "euler", cfg.options.step_s,
                loop.wire_quantisation ? " wire-quantised" : "");
    std::printf("rms_e_table3     %10.4g %10.4g m\n", m.rms_e_table3(0), m.rms_e_table3(1));
    std::printf("rms_u_table3     %10.4g %10.4g V\n", m.rms_u_table3(0), m.rms_u_table3(1));
    std::printf("rms_u_sat_table3 %10.4g %10.4g V\n", m.rms_u_sat_table3(0), m.rms_u_sat_table3(1));
    std::printf("e_max            %10.4g %10.4g m\n", m.e_max(0), m.e_max(1));
    std::printf("e_final          %10.4g %10.4g m\n", m.e_final(0), m.e_final(1));
    std::printf("u_peak           %10.4g %10.4g V   saturated_fraction %.4f\n", m.u_peak(0), m.u_peak(1),
                m.saturated_fraction);
    if (res.failed_steps > 0) std::printf("controller errors: %zu steps (0 V sent)\n", res.failed_steps);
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
  return res.failed_steps == 0 ? 0 : 3;
}
