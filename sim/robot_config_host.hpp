// The robot configuration (firmware/config/robot_config.hpp) as the host programs read it: wmr-sim,
// wmr-emulator and wmr-replay --through-firmware take the same file as wmr-firmware, plus its [plant]
// section (the plant truth; the firmware ignores it) through a ConfigExtension.
//
// [plant] keys: every key of sim/paper_defaults.cfg (sim/config.hpp: masses, motors, friction, noise, seed,
// integrator, step, mismatch) and the initial pose x0_m, y0_m, phi0_rad.
// Geometry: [robot] is the CONTROLLER's view (what the firmware believes: r, b, L of B2^{-1} and Eq. 49,
// d); [plant] r_m, b_m, d_m, L_m are the TRUTH the plant integrates. A plant geometry key that is not given
// (in [plant], --plant-config or --set) takes [robot]'s value, so one [robot] section describes both when
// the robot is known exactly; set the plant key as well to model a calibration error (e.g. [robot]
// wheel_radius_m = 0.1, [plant] r_m = 0.102: the controller thinks the wheels 2 % smaller than they are).
// mismatch_pct scales the dynamics only (masses, inertias, motor constants, friction), as before.
//
// Order of precedence, every program: the scenario's built-in values (--scenario, default s1; equal to
// configs/paper/NAME.ini) < --config FILE < --plant-config FILE (the old flat plant format) < flags.
#pragma once

#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "firmware/config/options.hpp"
#include "firmware/config/robot_config.hpp"
#include "sim/config.hpp"
#include "sim/wmr_model.hpp"

namespace wmr::sim {

// A key = value from a command-line flag (--seed, --set KEY=VALUE ...): a robot key or a [plant] key.
struct ConfigOverride {
  std::string option, key, value;  // option: the flag, for the message
};

struct HostConfig {
  config::RobotConfig robot = config::RobotConfig::paper(config::PaperScenario::kS1);
  SimConfig plant{};                 // [plant]: the keys of sim/paper_defaults.cfg
  Vec3 initial_pose = Vec3::Zero();  // [plant] x0_m, y0_m, phi0_rad
  // Where each [plant] key came from: "file:LINE", "flag" (absent: default). The geometry keys r_m b_m d_m
  // L_m without an entry follow [robot] (finalize()).
  std::map<std::string, std::string> plant_source;
  std::string scenario = "s1";

  // The scenario's built-in configuration (robot + initial pose). False for an unknown name.
  [[nodiscard]] static bool paper(const std::string& name, HostConfig& out);

  // Apply the file over this configuration, [plant] included. Returns "" or the one-line message
  // "FILE:LINE: what".
  [[nodiscard]] std::string load(const std::string& path);
  // One [plant] key from a flag (--seed, --noise, --set key=value ...): "" or the message.
  [[nodiscard]] std::string set_plant(const std::string& key, const std::string& value);
  // The old flat plant file (sim/paper_defaults.cfg format): its keys count as given.
  [[nodiscard]] std::string load_plant_file(const std::string& path);
  // After all sources: the plant geometry keys nobody gave take [robot]'s values; euler's default step.
  void finalize();

  // wmr-sim's and wmr-emulator's set-up: the scenario < --config FILE < --plant-config FILE < overrides
  // (each "" when absent). 0, or 2 after one line "PROG: ..." on stderr (unknown scenario, a bad file, a bad
  // flag value). finalize() is left to the caller (flags such as --tf or --initial-pose come after).
  [[nodiscard]] static int from_sources(const char* prog, const std::string& scenario, const std::string& config_file,
                                        const std::string& plant_config_file,
                                        const std::vector<ConfigOverride>& overrides, HostConfig& out);

  // The plant the emulator/simulator integrates (with the mismatch applied).
  [[nodiscard]] PlantParams plant_params() const { return plant.plant_params(); }

  // --print-config: the robot sections (print_config) and [plant] with every key, value and source.
  bool print(std::FILE* out) const;
};

// The key flags, --set and the [plant] flags of a command line (firmware/config/options.hpp), in order, as
// overrides for from_sources(). False after one line on stderr.
[[nodiscard]] bool key_overrides(const char* prog, const cli::KeyArgs& keys, std::vector<ConfigOverride>& out);

// Print `message` for a bad configuration as one line and return 2 (usage error): "PROG: --config: message".
int config_error(const char* prog, const std::string& message);

}  // namespace wmr::sim
