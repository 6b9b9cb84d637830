#include "sim/config.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>

#include "hal/util/regular_file.hpp"
#include "hal/util/strict_number.hpp"

namespace wmr::sim {

namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

}  // namespace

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

std::string apply_config_value(const std::string& key, const std::string& value, SimConfig& cfg) {
  PlantParams& p = cfg.params;
  struct DoubleKey {
    const char* name;
    double* target;
  };
  const DoubleKey doubles[] = {
      {"r_m", &p.wheel_radius_m},
      {"b_m", &p.half_track_m},
      {"d_m", &p.com_offset_m},
      {"L_m", &p.lookahead_m},
      {"mc_kg", &p.platform_mass_kg},
      {"mw_kg", &p.wheel_mass_kg},
      {"Ic_kgm2", &p.platform_inertia_kgm2},
      {"Im_kgm2", &p.wheel_inertia_kgm2},
      {"ka1", &p.ka1_Nm_per_V},
      {"ka2", &p.ka2_Nms_per_rad},
      {"u_max_V", &p.u_max_V},
      {"viscous_friction", &p.viscous_friction},
      {"coulomb_friction", &p.coulomb_friction},
      {"disturbance_amp", &p.disturbance_amp},
      {"disturbance_omega_radps", &p.disturbance_omega_radps},
      {"disturbance_phase_rad", &p.disturbance_phase_rad},
      {"noise_sigma_m", &p.noise_sigma_m},
      {"heading_noise_sigma_rad", &p.heading_noise_sigma_rad},
      {"step_s", &cfg.options.step_s},
      {"mismatch_pct", &cfg.mismatch_pct},
  };
  for (const auto& k : doubles) {
    if (key != k.name) continue;
    const ConfigRange* r = find_config_range(key);
    double d = 0.0;
    const util::NumberError e = util::parse_double(value.c_str(), r->min, r->max, d);
    if (e != util::NumberError::kOk) {
      char buf[96];
      std::snprintf(buf, sizeof buf, " (expected a number in [%.10g, %.10g])", r->min, r->max);
      return "bad number for " + key + ": '" + value + "' " + util::to_string(e) + buf;
    }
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
    unsigned long long s = 0;
    const util::NumberError e = util::parse_uint(value.c_str(), 0, UINT64_MAX, s);
    if (e != util::NumberError::kOk) {
      return "bad seed: '" + value + "' " + util::to_string(e) +
             " (expected a whole number in [0, 18446744073709551615])";
    }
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
  // Only a regular file (a FIFO would block the start-up: hal/util/regular_file.hpp).
  const util::InputFile in = util::open_regular_file(path.c_str());
  if (!in.ok()) {
    if (in.error != 0) return "cannot read " + path + ": " + std::strerror(in.error);
    return "cannot read " + path + ": " + in.type + ", not a regular file";
  }
  std::FILE* f = ::fdopen(in.fd, "r");
  if (f == nullptr) {
    const int err = errno;
    ::close(in.fd);
    return "cannot read " + path + ": " + std::strerror(err);
  }
  std::string text;
  char buf[4096];
  std::size_t n = 0;
  constexpr std::size_t kMaxConfigBytes = std::size_t{1} << 20;  // a configuration file is small
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0 && text.size() <= kMaxConfigBytes) text.append(buf, n);
  // A directory opens but does not read (EISDIR): an error, not an empty configuration.
  const bool read_error = std::ferror(f) != 0;
  const int err = errno;
  std::fclose(f);
  if (read_error) return "cannot read " + path + ": " + std::strerror(err);
  if (text.size() > kMaxConfigBytes) return "cannot read " + path + ": larger than 1 MiB, not a configuration file";
  return apply_config_text(text, cfg);
}

const ConfigRange* find_config_range(const std::string& key) {
  // Documented ranges (paper_defaults.cfg lists the defaults; all lie inside).
  static const ConfigRange kRanges[] = {
      {"r_m", 1e-3, 10.0},
      {"b_m", 1e-3, 10.0},
      {"d_m", 0.0, 10.0},
      {"L_m", 1e-3, 10.0},
      {"mc_kg", 1e-3, 1e4},
      {"mw_kg", 0.0, 1e3},
      {"Ic_kgm2", 1e-6, 1e4},
      {"Im_kgm2", 0.0, 1e3},
      {"ka1", 1e-6, 1e3},
      {"ka2", 0.0, 1e3},
      {"u_max_V", 1e-3, 1e4},
      {"viscous_friction", 0.0, 1e6},
      {"coulomb_friction", 0.0, 1e6},
      {"disturbance_amp", 0.0, 1e6},
      {"disturbance_omega_radps", 0.0, 1e6},
      {"noise_sigma_m", 0.0, 1e3},
      {"heading_noise_sigma_rad", 0.0, 10.0},
      {"step_s", 1e-6, 0.02},
      {"mismatch_pct", -99.0, 1000.0},
      {"disturbance_phase_rad", -100.0, 100.0},
  };
  for (const ConfigRange& r : kRanges) {
    if (key == r.key) return &r;
  }
  return nullptr;
}

}  // namespace wmr::sim
