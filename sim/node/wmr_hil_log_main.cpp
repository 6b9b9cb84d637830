// wmr-hil-log: plant.csv (wmr-emulator) [+ firmware.csv (wmr-firmware --log)] -> DIR/log.csv and
// DIR/metrics.json in wmr-sim's format (sim's own formatting and metrics code), optionally the plots.
//   wmr-hil-log --plant FILE [--firmware FILE] --out DIR [--dt SECONDS] [--u-max VOLTS] [--plots]
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "sim/node/hil_log.hpp"

#ifndef WMR_PLOT_SCRIPT
#define WMR_PLOT_SCRIPT "tools/plot/plot_run.py"
#endif

int main(int argc, char** argv) {
  using namespace wmr;
  std::string plant_path, fw_path, out_dir;
  double dt = 0.02;
  double u_max = 24.0;
  bool plots = false;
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
      dt = std::strtod(val().c_str(), nullptr);
    } else if (a == "--u-max") {
      u_max = std::strtod(val().c_str(), nullptr);
    } else if (a == "--plots") {
      plots = true;
    } else {
      std::fprintf(stderr, "usage: wmr-hil-log --plant FILE [--firmware FILE] --out DIR [--dt S] [--u-max V] [--plots]\n");
      return 2;
    }
  }
  if (plant_path.empty() || out_dir.empty() || !(dt > 0.0)) {
    std::fprintf(stderr, "usage: wmr-hil-log --plant FILE [--firmware FILE] --out DIR [--dt S] [--u-max V] [--plots]\n");
    return 2;
  }
  sim::node::CsvTable plant, fw;
  std::string err = sim::node::read_csv(plant_path, plant);
  if (err.empty() && !fw_path.empty()) err = sim::node::read_csv(fw_path, fw);
  std::vector<sim::LogRow> rows;
  if (err.empty()) err = sim::node::merge_hil_rows(plant, fw_path.empty() ? nullptr : &fw, rows);
  if (!err.empty()) {
    std::fprintf(stderr, "wmr-hil-log: %s\n", err.c_str());
    return 1;
  }
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  const sim::Metrics m = sim::compute_metrics(rows, dt, u_max);
  if (!sim::write_text_file(out_dir + "/log.csv", sim::format_log_csv(rows)) ||
      !sim::write_text_file(out_dir + "/metrics.json", sim::format_metrics_json(m))) {
    std::fprintf(stderr, "wmr-hil-log: cannot write into %s\n", out_dir.c_str());
    return 1;
  }
  std::printf("rows %zu  rms_e_table3 %.4g %.4g m  rms_u_table3 %.4g %.4g V  e_final %.4g %.4g m\n", rows.size(),
              m.rms_e_table3(0), m.rms_e_table3(1), m.rms_u_table3(0), m.rms_u_table3(1), m.e_final(0), m.e_final(1));
  if (plots) {
    const std::string cmd = std::string("/usr/bin/python3 '") + WMR_PLOT_SCRIPT + "' '" + out_dir + "'";
    if (std::system(cmd.c_str()) != 0) {
      std::fprintf(stderr, "wmr-hil-log: plotting failed\n");
      return 1;
    }
  }
  return 0;
}
