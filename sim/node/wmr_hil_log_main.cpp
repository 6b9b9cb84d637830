// wmr-hil-log: plant.csv (wmr-emulator) [+ firmware.csv (wmr-firmware --log)] -> DIR/log.csv and
// DIR/metrics.json in wmr-sim's format (sim's own formatting and metrics code), optionally the plots.
//   wmr-hil-log --plant FILE [--firmware FILE] --out DIR [--dt SECONDS] [--u-max VOLTS] [--command-limit VOLTS]
//               [--odometry] [--plots]
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "firmware/config/robot_config.hpp"
#include "hal/util/strict_number.hpp"
#include "hal/util/version.hpp"
#include "sim/node/hil_log.hpp"
#include "sim/online_metrics.hpp"

#ifndef WMR_PLOT_SCRIPT
#define WMR_PLOT_SCRIPT "tools/plot/plot_run.py"
#endif

namespace {
constexpr double kMinDtS = 1e-4;
constexpr double kMaxDtS = 1.0;
constexpr double kMinUMaxV = 1e-3;
constexpr double kMaxUMaxV = 1e4;
void usage(std::FILE* f) {
  std::fprintf(f,
               "usage: wmr-hil-log --plant FILE [--firmware FILE] --out DIR [--dt S] [--u-max V] [--command-limit V]\n"
               "                   [--odometry] [--plots]\n"
               "  --command-limit V in [0, 1e4]: the SOFBC's command limit (clipped samples count as saturated);\n"
               "  --odometry: the firmware ran on wheel odometry (metrics.json gets odometry_drift_*).\n"
               "  --dt S in [%g, %g] (default 0.02); --u-max V in [%g, %g] (default 24). A last line cut by a\n"
               "  killed writer is dropped and reported. Exit 1: unreadable logs or outputs; 2: usage error.\n",
               kMinDtS, kMaxDtS, kMinUMaxV, kMaxUMaxV);
}
}  // namespace

int main(int argc, char** argv) {
  if (wmr::util::version_requested(argc, argv)) return wmr::util::print_version("wmr-hil-log");
  using namespace wmr;
  std::string plant_path, fw_path, out_dir;
  double dt = 0.02;
  double u_max = 24.0;
  bool plots = false;
  double command_limit = 0.0;
  bool odometry = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto val = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "wmr-hil-log: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--plant") {
      plant_path = val();
    } else if (a == "--firmware") {
      fw_path = val();
    } else if (a == "--out") {
      out_dir = val();
    } else if (a == "--dt") {
      if (!util::take_double("wmr-hil-log", "--dt", val().c_str(), kMinDtS, kMaxDtS, dt)) return 2;
    } else if (a == "--u-max") {
      if (!util::take_double("wmr-hil-log", "--u-max", val().c_str(), kMinUMaxV, kMaxUMaxV, u_max)) return 2;
    } else if (a == "--command-limit") {
      // The key's range (controller.command_limit_V, firmware/config/robot_config.cpp): one definition.
      const config::KeyInfo& k =
          config::key_info(static_cast<std::size_t>(config::find_key("controller.command_limit_V")));
      if (!util::take_double("wmr-hil-log", "--command-limit", val().c_str(), k.min, k.max, command_limit)) return 2;
    } else if (a == "--odometry") {
      odometry = true;
    } else if (a == "--plots") {
      plots = true;
    } else if (a == "-h" || a == "--help") {
      usage(stdout);
      return 0;
    } else {
      std::fprintf(stderr, "wmr-hil-log: unknown argument %s (see --help)\n", a.c_str());
      return 2;
    }
  }
  if (plant_path.empty() || out_dir.empty()) {
    std::fprintf(stderr, "wmr-hil-log: --plant FILE and --out DIR are required (see --help)\n");
    return 2;
  }
  sim::node::CsvTable plant, fw;
  std::string err = sim::node::read_csv(plant_path, plant);
  if (err.empty() && !fw_path.empty()) err = sim::node::read_csv(fw_path, fw);
  for (const auto& [t, path] : {std::pair{&plant, &plant_path}, std::pair{&fw, &fw_path}}) {
    if (err.empty() && t->cut_line != 0) {
      std::fprintf(stderr, "wmr-hil-log: %s: line %zu was cut (the writer did not finish it): dropped, %zu rows used\n",
                   path->c_str(), t->cut_line, t->rows.size());
    }
  }
  if (err.empty() && !fw_path.empty() && fw.cut_line != 0 && !fw.rows.empty()) {
    // The firmware log ends early (cut): merge only the periods both logs have.
    const int kp = plant.col("k");
    const int kf = fw.col("k");
    if (kp >= 0 && kf >= 0) {
      const double last_k = fw.rows.back()[static_cast<std::size_t>(kf)];
      const std::size_t before = plant.rows.size();
      std::erase_if(plant.rows, [&](const std::vector<double>& r) { return r[static_cast<std::size_t>(kp)] > last_k; });
      if (plant.rows.size() != before) {
        std::fprintf(stderr, "wmr-hil-log: %zu plant rows after the firmware log's last row dropped\n",
                     before - plant.rows.size());
      }
    }
  }
  std::vector<sim::LogRow> rows;
  if (err.empty()) err = sim::node::merge_hil_rows(plant, fw_path.empty() ? nullptr : &fw, rows);
  if (!err.empty()) {
    std::fprintf(stderr, "wmr-hil-log: %s\n", err.c_str());
    return 1;
  }
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) {
    std::fprintf(stderr, "wmr-hil-log: cannot create %s: %s\n", out_dir.c_str(), ec.message().c_str());
    return 1;
  }
  sim::MetricsAccumulator acc(dt, u_max);
  acc.set_command_limit(command_limit);
  acc.set_odometry(odometry);
  for (const sim::LogRow& r : rows) acc.add(r);
  const sim::Metrics m = acc.finish();
  if (!sim::write_text_file(out_dir + "/log.csv", sim::format_log_csv(rows)) ||
      !sim::write_text_file(out_dir + "/metrics.json", sim::format_metrics_json(m))) {
    std::fprintf(stderr, "wmr-hil-log: cannot write into %s\n", out_dir.c_str());
    return 1;
  }
  std::printf("rows %zu  rms_e_table3 %.4g %.4g m  rms_u_table3 %.4g %.4g V  e_final %.4g %.4g m\n", rows.size(),
              m.rms_e_table3(0), m.rms_e_table3(1), m.rms_u_table3(0), m.rms_u_table3(1), m.e_final(0), m.e_final(1));
  if (plots) {
    char u_max_text[32];
    std::snprintf(u_max_text, sizeof u_max_text, "%.17g", u_max);
    const std::string cmd =
        std::string("/usr/bin/python3 '") + WMR_PLOT_SCRIPT + "' '" + out_dir + "' --u-max " + u_max_text;
    if (std::system(cmd.c_str()) != 0) {
      std::fprintf(stderr, "wmr-hil-log: plotting failed\n");
      return 1;
    }
  }
  return 0;
}
