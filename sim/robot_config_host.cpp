#include "sim/robot_config_host.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "hal/util/strict_number.hpp"
#include "sim/scenario.hpp"

namespace wmr::sim {

namespace {

constexpr double kMaxPoseXY_m = 1e6;  // initial pose ranges (as wmr-emulator --initial-pose)
constexpr double kMaxPosePhi_rad = 1e3;

struct PoseKey {
  const char* name;
  int index;  // into initial_pose
  double max;
  const char* unit;
};
constexpr PoseKey kPoseKeys[] = {
    {"x0_m", 0, kMaxPoseXY_m, "m"}, {"y0_m", 1, kMaxPoseXY_m, "m"}, {"phi0_rad", 2, kMaxPosePhi_rad, "rad"}};

// The [plant] keys in print order (sim/paper_defaults.cfg), with a getter of the current value.
std::string fmt(double v) {
  char buf[40];
  for (int prec = 15; prec <= 17; ++prec) {
    std::snprintf(buf, sizeof buf, "%.*g", prec, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

struct PlantKey {
  const char* name;
  std::string (*get)(const HostConfig&);
};
#define WMR_PD(key, expr)                                \
  PlantKey {                                             \
    key, [](const HostConfig& h) { return fmt(h.expr); } \
  }
const PlantKey kPlantKeys[] = {
    WMR_PD("r_m", plant.params.wheel_radius_m),
    WMR_PD("b_m", plant.params.half_track_m),
    WMR_PD("d_m", plant.params.com_offset_m),
    WMR_PD("L_m", plant.params.lookahead_m),
    WMR_PD("mc_kg", plant.params.platform_mass_kg),
    WMR_PD("mw_kg", plant.params.wheel_mass_kg),
    WMR_PD("Ic_kgm2", plant.params.platform_inertia_kgm2),
    WMR_PD("Im_kgm2", plant.params.wheel_inertia_kgm2),
    WMR_PD("ka1", plant.params.ka1_Nm_per_V),
    WMR_PD("ka2", plant.params.ka2_Nms_per_rad),
    WMR_PD("u_max_V", plant.params.u_max_V),
    PlantKey{"friction",
             [](const HostConfig& h) { return std::string(h.plant.options.model.friction ? "on" : "off"); }},
    WMR_PD("viscous_friction", plant.params.viscous_friction),
    WMR_PD("coulomb_friction", plant.params.coulomb_friction),
    PlantKey{"disturbance",
             [](const HostConfig& h) { return std::string(h.plant.options.model.disturbance ? "on" : "off"); }},
    WMR_PD("disturbance_amp", plant.params.disturbance_amp),
    WMR_PD("disturbance_omega_radps", plant.params.disturbance_omega_radps),
    WMR_PD("noise_sigma_m", plant.params.noise_sigma_m),
    WMR_PD("heading_noise_sigma_rad", plant.params.heading_noise_sigma_rad),
    PlantKey{"seed", [](const HostConfig& h) { return std::to_string(h.plant.options.seed); }},
    PlantKey{"integrator",
             [](const HostConfig& h) {
               return std::string(h.plant.options.integrator == Integrator::kRk4 ? "rk4" : "euler");
             }},
    WMR_PD("step_s", plant.options.step_s),
    WMR_PD("mismatch_pct", plant.mismatch_pct),
    WMR_PD("x0_m", initial_pose(0)),
    WMR_PD("y0_m", initial_pose(1)),
    WMR_PD("phi0_rad", initial_pose(2)),
};
#undef WMR_PD

// The extension's state during one load.
struct ExtCtx {
  HostConfig* host = nullptr;
  std::map<std::string, int> seen;  // key -> line
  std::string message;
};

bool owns_section(void* /*ctx*/, const char* section) { return std::strcmp(section, "plant") == 0; }

const char* apply(void* ctx, const char* /*section*/, const char* key, const char* value, int line) {
  auto& c = *static_cast<ExtCtx*>(ctx);
  const auto it = c.seen.find(key);
  if (it != c.seen.end()) {
    c.message =
        "duplicate key '" + std::string(key) + "' in [plant] (first on line " + std::to_string(it->second) + ")";
    return c.message.c_str();
  }
  if (*value == '\0') {
    c.message = "missing value for " + std::string(key);
    return c.message.c_str();
  }
  const std::string err = c.host->set_plant(key, value);
  if (!err.empty()) {
    c.message = err;
    return c.message.c_str();
  }
  c.seen[key] = line;
  c.host->plant_source[key] = "file:" + std::to_string(line);
  return nullptr;
}

}  // namespace

bool HostConfig::paper(const std::string& name, HostConfig& out) {
  config::PaperScenario s{};
  const auto scenario = find_scenario(name);
  if (!scenario || !config::parse_scenario(name.c_str(), s)) return false;
  out = HostConfig{};
  out.robot = config::RobotConfig::paper(s);
  out.initial_pose = scenario->initial_pose;
  out.scenario = name;
  return true;
}

std::string HostConfig::set_plant(const std::string& key, const std::string& value) {
  for (const PoseKey& p : kPoseKeys) {
    if (key != p.name) continue;
    double v = 0.0;
    const util::NumberError e = util::parse_double(value.c_str(), -p.max, p.max, v);
    if (e != util::NumberError::kOk) {
      char range[64];
      std::snprintf(range, sizeof range, " (expected a number in [%g, %g] %s)", -p.max, p.max, p.unit);
      return key + ": '" + value + "' " + util::to_string(e) + range;
    }
    initial_pose(p.index) = v;
    return {};
  }
  std::string err = apply_config_value(key, value, plant);
  if (err.rfind("unknown key", 0) == 0) {
    // The nearest [plant] key (edit distance) helps as in the robot sections.
    std::size_t best_d = 1000;
    std::string best;
    for (const PlantKey& k : kPlantKeys) {
      const std::string b = k.name;
      std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
      for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
      for (std::size_t i = 1; i <= key.size(); ++i) {
        cur[0] = i;
        for (std::size_t j = 1; j <= b.size(); ++j) {
          cur[j] = std::min({prev[j - 1] + (key[i - 1] == b[j - 1] ? 0 : 1), prev[j] + 1, cur[j - 1] + 1});
        }
        prev.swap(cur);
      }
      // A prefix ("mc" / "mc_kg": the unit left out) counts as 1, as in firmware/config.
      const bool prefix = !key.empty() && (b.rfind(key, 0) == 0 || key.rfind(b, 0) == 0);
      const std::size_t d = prefix ? 1 : prev[b.size()];
      if (d < best_d) {
        best_d = d;
        best = b;
      }
    }
    err = "unknown key '" + key + "' in [plant] (nearest valid key: [plant] " + best + ")";
  }
  return err;
}

std::string HostConfig::load(const std::string& path) {
  ExtCtx ctx;
  ctx.host = this;
  config::ConfigExtension ext;
  ext.ctx = &ctx;
  ext.owns_section = owns_section;
  ext.apply = apply;
  const config::ConfigResult r = config::load_robot_config(path.c_str(), robot, &ext);
  return r.ok() ? std::string() : std::string(r.message);
}

std::string HostConfig::load_plant_file(const std::string& path) {
  const std::string err = apply_config_file(path, plant);
  if (!err.empty()) return err;
  // Which geometry keys it set: compare (a set key equal to the default still counts as given below).
  std::FILE* f = std::fopen(path.c_str(), "r");
  if (f != nullptr) {
    char line[512];
    while (std::fgets(line, sizeof line, f) != nullptr) {
      for (const char* k : {"r_m", "b_m", "d_m", "L_m"}) {
        const char* p = line;
        while (*p == ' ' || *p == '\t') ++p;
        const std::size_t n = std::strlen(k);
        if (std::strncmp(p, k, n) == 0 && (p[n] == ' ' || p[n] == '=' || p[n] == '\t')) plant_source[k] = path;
      }
    }
    std::fclose(f);
  }
  return {};
}

void HostConfig::finalize() {
  // [robot] geometry is the plant's unless a plant key says otherwise (calibration error).
  if (plant_source.count("r_m") == 0) plant.params.wheel_radius_m = robot.geometry.wheel_radius_m;
  if (plant_source.count("b_m") == 0) plant.params.half_track_m = robot.geometry.half_track_m;
  if (plant_source.count("d_m") == 0) plant.params.com_offset_m = robot.axle_offset_m;
  if (plant_source.count("L_m") == 0) plant.params.lookahead_m = robot.geometry.lookahead_m;
  if (!plant.step_set && plant.options.integrator == Integrator::kEuler) plant.options.step_s = robot.period_s();
}

bool HostConfig::print(std::FILE* out) const {
  bool ok = config::print_config(robot, out);
  ok = std::fprintf(out, "\n[plant]   # the plant truth (wmr-emulator, wmr-sim); the firmware ignores this section\n") >
           0 &&
       ok;
  for (const PlantKey& k : kPlantKeys) {
    const auto it = plant_source.find(k.name);
    std::string src = it != plant_source.end() ? it->second : "default";
    const std::string name = k.name;
    if (it == plant_source.end() && (name == "r_m" || name == "b_m" || name == "d_m" || name == "L_m")) {
      src = "[robot]";
    }
    if (it == plant_source.end() && (name == "x0_m" || name == "y0_m" || name == "phi0_rad")) {
      src = "scenario " + scenario;
    }
    ok = std::fprintf(out, "%s = %s   # %s\n", k.name, k.get(*this).c_str(), src.c_str()) > 0 && ok;
  }
  return ok;
}

int HostConfig::from_sources(const char* prog, const std::string& scenario, const std::string& config_file,
                             const std::string& plant_config_file, const std::vector<ConfigOverride>& overrides,
                             HostConfig& out) {
  if (!paper(scenario, out)) {
    std::fprintf(stderr, "%s: unknown scenario %s (fig3, s1, s2)\n", prog, scenario.c_str());
    return 2;
  }
  if (!config_file.empty()) {
    const std::string err = out.load(config_file);
    if (!err.empty()) return config_error(prog, err);
  }
  if (!plant_config_file.empty()) {
    const std::string err = out.load_plant_file(plant_config_file);
    if (!err.empty()) {
      std::fprintf(stderr, "%s: --plant-config: %s: %s\n", prog, plant_config_file.c_str(), err.c_str());
      return 2;
    }
  }
  for (const ConfigOverride& o : overrides) {
    std::string err;
    const bool robot_section = o.key.find('.') != std::string::npos && o.key.rfind("plant.", 0) != 0;
    if (config::find_key(o.key.c_str()) >= 0 || robot_section) {  // a robot key: the one message of every program
      if (!cli::apply_one(prog, cli::KeyArg{o.option.c_str(), o.key.c_str(), o.key.size(), o.value.c_str()},
                          out.robot)) {
        return 2;
      }
    } else {
      err = out.set_plant(o.key, o.value);
      if (err.empty()) out.plant_source[o.key] = "flag";
    }
    if (!err.empty()) {
      std::fprintf(stderr, "%s: %s: %s\n", prog, o.option.c_str(), err.c_str());
      return 2;
    }
  }
  if (!overrides.empty()) {  // the checks across keys a file gets, after the flags
    const config::ConfigResult r = config::check_keys(out.robot);
    if (!r.ok()) {
      std::fprintf(stderr, "%s: the flags: %s\n", prog, r.message);
      return 2;
    }
  }
  return 0;
}

bool key_overrides(const char* prog, const cli::KeyArgs& keys, std::vector<ConfigOverride>& out) {
  for (std::size_t i = 0; i < keys.count; ++i) {
    char key[config::kKeySectionChars + config::kKeyNameChars + 8];
    if (!cli::key_text(keys.arg[i], key, sizeof key)) {
      std::fprintf(stderr, "%s: %s: unknown key '%.*s'\n", prog, keys.arg[i].option,
                   static_cast<int>(keys.arg[i].key_len), keys.arg[i].key);
      return false;
    }
    out.push_back({keys.arg[i].option, key, keys.arg[i].value});
  }
  return true;
}

int config_error(const char* prog, const std::string& message) {
  std::fprintf(stderr, "%s: --config: %s\n", prog, message.c_str());
  return 2;
}

}  // namespace wmr::sim
