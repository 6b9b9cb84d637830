// Plain-text emulator configuration: one `key = value` per line, `#` starts a comment, blank lines are
// ignored, unknown keys are errors. Every key has the paper's value as its default (PlantParams,
// PlantOptions). Keys:
//   r_m b_m d_m L_m mc_kg mw_kg Ic_kgm2 Im_kgm2         Table I (b is half the track width)
//   ka1 ka2 u_max_V                                     Table II, driver limit
//   viscous_friction coulomb_friction                   Eq. 52 D1, D2
//   disturbance_amp disturbance_omega_radps             Eq. 52 d(t)
//   disturbance_phase_rad                               d(t) = amp sin(w t + phase) (the paper: 0)
//   friction disturbance                                on|off (true|false|1|0)
//   noise_sigma_m heading_noise_sigma_rad seed          localisation
//   integrator (rk4|euler) step_s                       plant integration
//   mismatch_pct                                        see with_mismatch()
// Numbers are parsed strictly (hal/util/strict_number.hpp: whole token, decimal, finite) and must lie
// in the key's documented range (find_config_range(), printed in every error message):
//   r_m b_m L_m [0.001, 10]  d_m [0, 10]  mc_kg [0.001, 1e4]  mw_kg Im_kgm2 ka2 [0, 1000]  Ic_kgm2 [1e-6, 1e4]
//   ka1 [1e-6, 1000]  u_max_V [0.001, 1e4]  friction/disturbance coefficients [0, 1e6]
//   noise_sigma_m [0, 1000]  heading_noise_sigma_rad [0, 10]  step_s [1e-6, 0.02]  mismatch_pct [-99, 1000]
//   disturbance_phase_rad [-100, 100]
//   seed [0, 2^64 - 1]. A file that cannot be read (a directory, no permission) is an error.
#pragma once

#include <string>

#include "sim/plant.hpp"
#include "sim/plant_params.hpp"

namespace wmr::sim {

struct SimConfig {
  PlantParams params{};  // nominal (paper) values, before the mismatch
  PlantOptions options{};
  double mismatch_pct = 0.0;
  bool step_set = false;  // step_s was given explicitly (else: 1 ms for rk4, the control period for euler)

  // The parameters the plant really has: params with the mismatch applied.
  [[nodiscard]] PlantParams plant_params() const { return with_mismatch(params, mismatch_pct); }
};

// Apply `key = value` lines to cfg. Returns an empty string on success, else "line N: what".
[[nodiscard]] std::string apply_config_text(const std::string& text, SimConfig& cfg);

// Same for a file; an unreadable file is an error.
[[nodiscard]] std::string apply_config_file(const std::string& path, SimConfig& cfg);

// The documented range of a numeric key, nullptr for other keys.
struct ConfigRange {
  const char* key;
  double min;
  double max;
};
[[nodiscard]] const ConfigRange* find_config_range(const std::string& key);

// Apply one key/value pair (also used for command-line overrides). Returns an error message or "".
[[nodiscard]] std::string apply_config_value(const std::string& key, const std::string& value, SimConfig& cfg);

// A boolean value of a configuration file: on/true/1/yes or off/false/0/no; false for anything else.
[[nodiscard]] bool parse_bool(const std::string& v, bool& out);

}  // namespace wmr::sim
