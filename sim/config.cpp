#include "sim/config.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace wmr::sim {

namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

bool parse_double(const std::string& v, double& out) {
  if (v.empty()) return false;
  errno = 0;
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (errno != 0 || end == v.c_str() || *end != '\0' || !std::isfinite(d)) return false;
  out = d;
  return true;
}

bool parse_bool(const std::string& v, bool& out) {
  if (v == "on" || v == "true" || v == "1" || v == "yes") {
    out = true;
    return true;
  }
  if (v == "off" || v == "false" || v == "0" || v == "no") {
    out = false;
    return true;
  }
  return false;
}

}  // namespace

std::string apply_config_value(const std::string& key, const std::string& value, SimConfig& cfg) {
  PlantParams& p = cfg.params;
  struct DoubleKey {
    const char* name;
    double* target;
    bool positive;
  };
  const DoubleKey doubles[] = {
      {"r_m", &p.wheel_radius_m, true},
      {"b_m", &p.half_track_m, true},
      {"d_m", &p.com_offset_m, false},
      {"L_m", &p.lookahead_m, true},
      {"mc_kg", &p.platform_mass_kg, true},
      {"mw_kg", &p.wheel_mass_kg, false},
      {"Ic_kgm2", &p.platform_inertia_kgm2, true},
      {"Im_kgm2", &p.wheel_inertia_kgm2, false},
      {"ka1", &p.ka1_Nm_per_V, true},
      {"ka2", &p.ka2_Nms_per_rad, false},
      {"u_max_V", &p.u_max_V, true},
      {"viscous_friction", &p.viscous_friction, false},
      {"coulomb_friction", &p.coulomb_friction, false},
      {"disturbance_amp", &p.disturbance_amp, false},
      {"disturbance_omega_radps", &p.disturbance_omega_radps, false},
      {"noise_sigma_m", &p.noise_sigma_m, false},
      {"heading_noise_sigma_rad", &p.heading_noise_sigma_rad, false},
      {"step_s", &cfg.options.step_s, true},
      {"mismatch_pct", &cfg.mismatch_pct, false},
  };
  for (const auto& k : doubles) {
    if (key != k.name) continue;
    double d = 0.0;
    if (!parse_double(value, d)) return "bad number for " + key + ": '" + value + "'";
    if (k.positive && !(d > 0.0)) return key + " must be > 0";
    if (!k.positive && key != "mismatch_pct" && d < 0.0) return key + " must be >= 0";
    if (key == "mismatch_pct" && !(d > -100.0)) return "mismatch_pct must be > -100";
    *k.target = d;
    if (key == "step_s") cfg.step_set = true;
    return {};
  }
  if (key == "friction" || key == "disturbance") {
    bool b = false;
    if (!parse_bool(value, b)) return "bad boolean for " + key + ": '" + value + "'";
    (key == "friction" ? cfg.options.model.friction : cfg.options.model.disturbance) = b;
    return {};
  }
  if (key == "integrator") {
    if (value == "rk4") {
      cfg.options.integrator = Integrator::kRk4;
    } else if (value == "euler") {
      cfg.options.integrator = Integrator::kEuler;
    } else {
      return "integrator must be rk4 or euler";
    }
    return {};
  }
  if (key == "seed") {
    errno = 0;
    char* end = nullptr;
    const unsigned long long s = std::strtoull(value.c_str(), &end, 0);
    if (errno != 0 || value.empty() || *end != '\0' || value[0] == '-') return "bad seed: '" + value + "'";
    cfg.options.seed = s;
    return {};
  }
  return "unknown key '" + key + "'";
}

std::string apply_config_text(const std::string& text, SimConfig& cfg) {
  std::istringstream in(text);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.erase(hash);
    line = trim(line);
    if (line.empty()) continue;
    const auto eq = line.find('=');
    if (eq == std::string::npos) return "line " + std::to_string(n) + ": expected key = value";
    const std::string key = trim(line.substr(0, eq));
    const std::string value = trim(line.substr(eq + 1));
    const std::string err = apply_config_value(key, value, cfg);
    if (!err.empty()) return "line " + std::to_string(n) + ": " + err;
  }
  return {};
}

std::string apply_config_file(const std::string& path, SimConfig& cfg) {
  std::ifstream f(path);
  if (!f) return "cannot read " + path;
  std::ostringstream ss;
  ss << f.rdbuf();
  return apply_config_text(ss.str(), cfg);
}

}  // namespace wmr::sim
