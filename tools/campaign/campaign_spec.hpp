// Campaign specification for wmr-campaign: the robot configuration INI (firmware/config,
// configs/README.md: [robot] [controller] [loop] [supervisor] [trajectory] ..., read by
// config::load_robot_config over RobotConfig::paper(scenario)) plus the sections below, which this file
// reads through the loader's ConfigExtension. Everything strict; errors are "SPEC:LINE: message" (exit 2).
// The controller's view (geometry, gains, trajectory, rate, pose_stale_cycles) comes from the robot
// sections; the plant truth from [plant] (r_m, b_m, d_m, L_m default to [robot]'s; x0_m y0_m phi0_rad: the
// initial pose, default the scenario's).
//
//   [campaign]  runs = N (1..10000000), seed = U64, scenario = fig3|s1|s2 (the defaults under the file),
//               tf_s = S (default: [loop] duration_s), controllers = NAME[, NAME...] (sofbc, ofbc: the
//               [controller] gains with that kind; or a [gains.NAME] section; default: [controller] kind),
//               wire_quantisation = on|off, tol_m (0.05: convergence / success tolerance),
//               divergence_m (200: |e| above it is "diverged"), window_s (126: the final window of the
//               verdict), command_limit_V (default [plant] u_max_V), tf_curve_s = T, T, ... (<= tf_s) and
//               tol_curve_m = E, E, ... (increasing): the verdict's curves in summary.json
//   [plant]     the keys of sim/config.hpp (sim/paper_defaults.cfg): the plant's nominal values
//   [gains.NAME] kind = sofbc|ofbc (required), nu, command_limit_V, k1, k2, lambda, kd, eps_t
//   [perturb]   one perturbation per line: KEY = DIST, DIST one of
//                 uniform(a, b)                  a <= b
//                 normal(mean, sigma, lo, hi)    sigma >= 0, lo <= hi, clipped to [lo, hi]
//                 constant(c) or a bare number c
//               KEY: a numeric sim/config key (absolute value for the plant; r_m, b_m, L_m perturb the
//               plant's geometry while the controller keeps its nominal one: wheel-radius and track-width
//               errors), KEY_factor for a plant key (multiplies the [plant] nominal value), or a loop key:
//                 x0_offset_m y0_offset_m phi0_offset_rad   added to the scenario's initial pose
//                 delay_cycles                               [0, 10], whole: uniform draws integers in [a, b]
//                 pose_loss_rate [0, 0.99]  pose_loss_burst_cycles [1, 1000]  command_step_V [0, 24]
//               Every value the distribution can produce must lie in the key's documented range.
// Unknown sections, keys or distributions, NaN, min > max, a duplicate key: errors with the line.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "firmware/config/robot_config.hpp"
#include "firmware/control/tracking_controller.hpp"
#include "sim/config.hpp"
#include "sim/scenario.hpp"

namespace wmr::campaign {

inline constexpr std::size_t kMaxCurvePoints = 32;

enum class DistKind : std::uint8_t { kConstant, kUniform, kNormal };

struct Distribution {
  DistKind kind = DistKind::kConstant;
  double a = 0.0;   // constant value | uniform min | normal mean
  double b = 0.0;   // uniform max | normal sigma
  double lo = 0.0;  // normal clip
  double hi = 0.0;
  [[nodiscard]] double min() const { return kind == DistKind::kConstant ? a : kind == DistKind::kUniform ? a : lo; }
  [[nodiscard]] double max() const { return kind == DistKind::kConstant ? a : kind == DistKind::kUniform ? b : hi; }
};

enum class Target : std::uint8_t {
  kPlantAbsolute,  // sim/config key, absolute value
  kPlantFactor,    // sim/config key, times the nominal
  kX0Offset,
  kY0Offset,
  kPhi0Offset,
  kDelayCycles,
  kPoseLossRate,
  kPoseLossBurst,
  kCommandStep,
};

struct Perturbation {
  std::string name;       // the key as written (runs.csv column)
  std::string plant_key;  // for kPlantAbsolute / kPlantFactor
  Target target = Target::kPlantAbsolute;
  Distribution dist{};
  int line = 0;
  std::uint64_t stream = 0;  // FNV-1a of the name: the draw's own random stream
};

struct ControllerSpec {
  std::string name;
  control::ControllerConfig config{};  // scenario gains with the [gains.NAME] overrides
};

struct CampaignSpec {
  std::string path;
  std::uint32_t crc32 = 0;  // of the spec file's bytes
  std::uint64_t runs = 0;
  std::uint64_t seed = 1;
  sim::Scenario scenario{};
  double tf_s = 0.0;
  bool wire_quantisation = false;
  double tol_m = 0.05;
  double divergence_m = 200.0;
  // The verdict (tools/campaign/README.md "Success"): max |e| over the final window [T_f - window_s, T_f]
  // <= tol_m and max |u_a| over that window <= command_limit_V (default: the nominal plant's u_max_V).
  double window_s = 126.0;  // one period of the paper's disturbance, 2 pi / 0.05 rad/s = 125.7 s
  double command_limit_V = 0.0;
  std::vector<double> tf_curve_s;              // the verdict also at these T_f (<= tf_s), for success-vs-T_f
  std::vector<double> tol_curve_m;             // and at these tolerances (at tf_s), for success-vs-tolerance
  sim::SimConfig plant{};                      // nominal plant ([plant] over the paper's defaults)
  sim::Vec3 initial_pose = sim::Vec3::Zero();  // scenario's, or [plant] x0_m y0_m phi0_rad
  config::RobotConfig robot{};                 // the robot sections over RobotConfig::paper(scenario)
  std::uint32_t fingerprint = 0;               // config::fingerprint(robot)
  double control_dt_s = 0.02;                  // 1 / [loop] rate_hz
  std::vector<ControllerSpec> controllers;
  std::vector<Perturbation> perturbations;
};

// Parse the file. Returns "" or the error line "PATH:LINE: message" (LINE 0: not tied to a line).
[[nodiscard]] std::string load_campaign_spec(const std::string& path, CampaignSpec& out);

// Parse a distribution text ("uniform(1, 2)", "3.5"). Returns "" or a message.
[[nodiscard]] std::string parse_distribution(const std::string& text, Distribution& out);

// The current value of a numeric sim/config key (NaN for other keys).
[[nodiscard]] double plant_value(const sim::SimConfig& c, const std::string& key);

// Counter-based seeds: run i's draws depend only on (campaign seed, i, stream).
[[nodiscard]] std::uint64_t derive_seed(std::uint64_t campaign_seed, std::uint64_t run, std::uint64_t stream);
[[nodiscard]] std::uint64_t fnv1a64(const std::string& s);

}  // namespace wmr::campaign
