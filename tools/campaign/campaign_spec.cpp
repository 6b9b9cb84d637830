#include "tools/campaign/campaign_spec.hpp"

#include <ini.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <set>
#include <utility>

#include "firmware/config/robot_config.hpp"
#include "hal/util/strict_number.hpp"
#include "sim/config.hpp"
#include "sim/robot_config_host.hpp"

namespace wmr::campaign {

std::uint64_t fnv1a64(const std::string& s) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (const unsigned char c : s) {
    h ^= c;
    h *= 0x100000001b3ULL;
  }
  return h;
}

namespace {

std::uint64_t mix64(std::uint64_t z) {  // splitmix64's finaliser
  z += 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

std::uint32_t crc32_ieee(const std::string& s) {
  std::uint32_t c = 0xFFFFFFFFU;
  for (const unsigned char b : s) {
    c ^= b;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320U & (0U - (c & 1U)));
  }
  return ~c;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> d(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) d[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t prev = d[0];
    d[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t cur = d[j];
      d[j] = std::min({d[j] + 1, d[j - 1] + 1, prev + (a[i - 1] == b[j - 1] ? 0 : 1)});
      prev = cur;
    }
  }
  return d[b.size()];
}

std::string nearest(const std::string& key, const std::vector<std::string>& valid) {
  std::string best;
  std::size_t bd = 1000;
  for (const auto& v : valid) {
    const std::size_t d = edit_distance(key, v);
    if (d < bd) {
      bd = d;
      best = v;
    }
  }
  return best.empty() ? std::string() : " (did you mean '" + best + "'?)";
}

std::string fmt(double x) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.10g", x);
  return buf;
}

std::string number(const std::string& key, const std::string& v, double min, double max, double& out) {
  const util::NumberError e = util::parse_double(v.c_str(), min, max, out);
  if (e == util::NumberError::kOk) return {};
  return "bad number for " + key + ": '" + v + "' " + util::to_string(e) + " (expected a number in [" + fmt(min) +
         ", " + fmt(max) + "])";
}

const std::vector<std::string>& plant_keys() {
  static const std::vector<std::string> k = {"r_m",
                                             "b_m",
                                             "d_m",
                                             "L_m",
                                             "mc_kg",
                                             "mw_kg",
                                             "Ic_kgm2",
                                             "Im_kgm2",
                                             "ka1",
                                             "ka2",
                                             "u_max_V",
                                             "viscous_friction",
                                             "coulomb_friction",
                                             "disturbance_amp",
                                             "disturbance_omega_radps",
                                             "noise_sigma_m",
                                             "heading_noise_sigma_rad",
                                             "mismatch_pct",
                                             "disturbance_phase_rad"};
  return k;
}

struct LoopKey {
  const char* name;
  Target target;
  double min, max;
};
constexpr LoopKey kLoopKeys[] = {
    {"x0_offset_m", Target::kX0Offset, -1e4, 1e4},
    {"y0_offset_m", Target::kY0Offset, -1e4, 1e4},
    {"phi0_offset_rad", Target::kPhi0Offset, -100.0, 100.0},
    {"delay_cycles", Target::kDelayCycles, 0.0, 10.0},
    {"pose_loss_rate", Target::kPoseLossRate, 0.0, 0.99},
    {"pose_loss_burst_cycles", Target::kPoseLossBurst, 1.0, 1000.0},
    {"command_step_V", Target::kCommandStep, 0.0, 24.0},
};
constexpr double kMaxFactor = 1000.0;

const std::vector<std::string>& campaign_keys() {
  static const std::vector<std::string> k = {
      "runs",         "seed",     "scenario",        "tf_s",       "controllers", "wire_quantisation", "tol_m",
      "divergence_m", "window_s", "command_limit_V", "tf_curve_s", "tol_curve_m"};
  return k;
}
const std::vector<std::string>& gains_keys() {
  static const std::vector<std::string> k = {"kind", "nu", "command_limit_V", "k1", "k2", "lambda", "kd", "eps_t"};
  return k;
}
std::vector<std::string> perturb_keys() {
  std::vector<std::string> k = plant_keys();
  for (const auto& p : plant_keys()) k.push_back(p + "_factor");
  for (const auto& l : kLoopKeys) k.emplace_back(l.name);
  return k;
}

bool is_robot_section(const std::string& s) {
  for (std::size_t i = 0; i < config::key_count(); ++i) {
    if (s == config::key_info(i).section) return true;
  }
  return false;
}

// The extension the robot loader hands our sections to: they were read (and checked) by the first pass.
bool ext_owns(void*, const char* section) {
  const std::string s = section;
  return s == "campaign" || s == "perturb" || s == "plant" || s.rfind("gains.", 0) == 0;
}
const char* ext_apply(void*, const char*, const char*, const char*, int) { return nullptr; }

struct GainsSection {
  std::string name;
  int line = 0;
  bool has_kind = false;
  control::ControllerKind kind = control::ControllerKind::kSofbc;
  // Overrides, NaN: not given.
  double nu = NAN, command_limit_V = NAN, k1 = NAN, k2 = NAN, lambda = NAN, kd = NAN, eps_t = NAN;
};

struct ParseState {
  CampaignSpec* spec = nullptr;
  const std::string* text = nullptr;
  std::size_t pos = 0;
  int line = 0;
  bool line_too_long = false;
  std::string error;
  int error_line = 0;
  std::set<std::string> seen;  // section + '\0' + key
  bool have_runs = false, have_controllers = false, have_scenario = false, have_tf = false, have_limit = false;
  int controllers_line = 0;
  bool pose_set[3] = {false, false, false};
  // [plant] by the rules every host program uses (sim/robot_config_host): its keys, the pose ranges, the
  // nearest-key hint, the geometry defaults from [robot] and euler's default step (finalize()).
  sim::HostConfig host;
  std::vector<std::string> controller_names;
  std::vector<GainsSection> gains;
};

// inih reads through this: one line per call, so ParseState::line is the current line in the handler.
char* reader(char* str, int num, void* stream) {
  auto* st = static_cast<ParseState*>(stream);
  const std::string& t = *st->text;
  if (st->pos >= t.size()) return nullptr;
  const std::size_t eol = t.find('\n', st->pos);
  const std::size_t end = eol == std::string::npos ? t.size() : eol + 1;
  std::size_t n = end - st->pos;
  ++st->line;
  if (n + 1 > static_cast<std::size_t>(num)) {
    st->line_too_long = true;
    n = static_cast<std::size_t>(num) - 2;
    std::memcpy(str, t.data() + st->pos, n);
    str[n] = '\n';
    str[n + 1] = '\0';
  } else {
    std::memcpy(str, t.data() + st->pos, n);
    str[n] = '\0';
  }
  st->pos = end;
  return str;
}

std::string handle(ParseState& st, const std::string& section, const std::string& key, std::string value) {
  value = trim(value);
  if (!st.seen.insert(section + '\0' + key).second) {
    return "duplicate key '" + key + "' in [" + section + "]";
  }
  CampaignSpec& s = *st.spec;
  if (section == "campaign") {
    if (key == "runs") {
      unsigned long long n = 0;
      if (util::parse_uint(value.c_str(), 1, 10000000, n) != util::NumberError::kOk) {
        return "bad runs: '" + value + "' (expected a whole number in [1, 10000000])";
      }
      s.runs = n;
      st.have_runs = true;
    } else if (key == "seed") {
      unsigned long long n = 0;
      if (util::parse_uint(value.c_str(), 0, UINT64_MAX, n) != util::NumberError::kOk) {
        return "bad seed: '" + value + "' (expected a whole number in [0, 18446744073709551615])";
      }
      s.seed = n;
    } else if (key == "scenario") {
      const auto sc = sim::find_scenario(value);
      if (!sc) return "unknown scenario '" + value + "' (fig3, s1, s2)";
      s.scenario = *sc;
      st.have_scenario = true;
    } else if (key == "tf_s") {
      st.have_tf = true;
      return number(key, value, 0.02, 1e5, s.tf_s);
    } else if (key == "tol_m") {
      return number(key, value, 1e-9, 1e4, s.tol_m);
    } else if (key == "divergence_m") {
      return number(key, value, 1e-3, 1e9, s.divergence_m);
    } else if (key == "window_s") {
      return number(key, value, 0.02, 1e5, s.window_s);
    } else if (key == "command_limit_V") {
      st.have_limit = true;
      return number(key, value, 1e-3, 1e4, s.command_limit_V);
    } else if (key == "tf_curve_s" || key == "tol_curve_m") {
      std::vector<double>& list = key == "tf_curve_s" ? s.tf_curve_s : s.tol_curve_m;
      std::string item;
      for (std::size_t i = 0; i <= value.size(); ++i) {
        if (i == value.size() || value[i] == ',') {
          double v = 0.0;
          const std::string e =
              key == "tf_curve_s" ? number(key, trim(item), 0.02, 1e5, v) : number(key, trim(item), 1e-9, 1e4, v);
          if (!e.empty()) return e;
          if (!list.empty() && !(v > list.back())) return key + ": values must increase";
          if (list.size() >= kMaxCurvePoints) return key + ": more than " + std::to_string(kMaxCurvePoints) + " values";
          list.push_back(v);
          item.clear();
        } else {
          item += value[i];
        }
      }
    } else if (key == "wire_quantisation") {
      if (!sim::parse_bool(value, s.wire_quantisation)) return "bad boolean for wire_quantisation: '" + value + "'";
    } else if (key == "controllers") {
      st.have_controllers = true;
      st.controllers_line = st.line;
      std::string item;
      for (std::size_t i = 0; i <= value.size(); ++i) {
        if (i == value.size() || value[i] == ',' || value[i] == ' ' || value[i] == '\t') {
          if (!item.empty()) {
            if (std::find(st.controller_names.begin(), st.controller_names.end(), item) != st.controller_names.end()) {
              return "controller '" + item + "' listed twice";
            }
            st.controller_names.push_back(item);
          }
          item.clear();
        } else {
          const char c = value[i];
          if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) {
            return "bad controller name in '" + value + "' (letters, digits, _ and -)";
          }
          item += c;
        }
      }
      if (st.controller_names.empty()) return "controllers is empty";
    } else {
      return "unknown key '" + key + "' in [campaign]" + nearest(key, campaign_keys());
    }
    return {};
  }
  if (section == "plant") {
    const std::string e = st.host.set_plant(key, value);
    if (!e.empty()) return e;
    st.host.plant_source[key] = "file:" + std::to_string(st.line);  // given: finalize() keeps it
    const int pose_i = key == "x0_m" ? 0 : key == "y0_m" ? 1 : key == "phi0_rad" ? 2 : -1;
    if (pose_i >= 0) st.pose_set[pose_i] = true;
    return {};
  }
  if (is_robot_section(section)) return {};  // the robot configuration's: read by config::load_robot_config
  if (section.rfind("gains.", 0) == 0) {
    const std::string name = section.substr(6);
    auto it = std::find_if(st.gains.begin(), st.gains.end(), [&](const GainsSection& g) { return g.name == name; });
    if (it == st.gains.end()) {
      st.gains.push_back(GainsSection{});
      it = st.gains.end() - 1;
      it->name = name;
      it->line = st.line;
    }
    GainsSection& g = *it;
    if (key == "kind") {
      if (value == "sofbc") {
        g.kind = control::ControllerKind::kSofbc;
      } else if (value == "ofbc") {
        g.kind = control::ControllerKind::kOfbc;
      } else {
        return "kind must be sofbc or ofbc, not '" + value + "'";
      }
      g.has_kind = true;
      return {};
    }
    struct G {
      const char* k;
      double* t;
      double min, max;
    };
    const G gs[] = {{"nu", &g.nu, 1e-6, 1e6},         {"command_limit_V", &g.command_limit_V, 0.0, 1e4},
                    {"k1", &g.k1, 0.0, 1e6},          {"k2", &g.k2, 0.0, 1e6},
                    {"lambda", &g.lambda, 1e-6, 1e4}, {"kd", &g.kd, 1e-6, 1e4},
                    {"eps_t", &g.eps_t, 1e-9, 1e6}};
    for (const G& x : gs) {
      if (key == x.k) return number(key, value, x.min, x.max, *x.t);
    }
    return "unknown key '" + key + "' in [" + section + "]" + nearest(key, gains_keys());
  }
  if (section == "perturb") {
    Perturbation p;
    p.name = key;
    p.line = st.line;
    p.stream = fnv1a64(key);
    std::string err = parse_distribution(value, p.dist);
    if (!err.empty()) return key + ": " + err;
    double min = 0.0, max = 0.0;
    bool found = false;
    for (const LoopKey& l : kLoopKeys) {
      if (key == l.name) {
        p.target = l.target;
        min = l.min;
        max = l.max;
        found = true;
      }
    }
    if (!found) {
      const bool factor = key.size() > 7 && key.compare(key.size() - 7, 7, "_factor") == 0;
      const std::string base = factor ? key.substr(0, key.size() - 7) : key;
      if (std::find(plant_keys().begin(), plant_keys().end(), base) == plant_keys().end()) {
        return "unknown perturbation '" + key + "'" + nearest(key, perturb_keys());
      }
      p.plant_key = base;
      p.target = factor ? Target::kPlantFactor : Target::kPlantAbsolute;
      const sim::ConfigRange* r = sim::find_config_range(base);
      min = factor ? 0.0 : r->min;
      max = factor ? kMaxFactor : r->max;
      found = true;
    }
    if (p.dist.min() < min || p.dist.max() > max) {
      return key + ": values in [" + fmt(p.dist.min()) + ", " + fmt(p.dist.max()) + "] leave the key's range [" +
             fmt(min) + ", " + fmt(max) + "]";
    }
    if (p.target == Target::kDelayCycles && p.dist.kind != DistKind::kNormal &&
        (p.dist.min() != std::floor(p.dist.min()) || p.dist.max() != std::floor(p.dist.max()))) {
      return "delay_cycles: bounds must be whole numbers of cycles";
    }
    s.perturbations.push_back(p);
    return {};
  }
  return "unknown section [" + section + "] (campaign, perturb, gains.NAME, plant and the robot configuration's)";
}

int ini_handler(void* user, const char* section, const char* name, const char* value) {
  auto* st = static_cast<ParseState*>(user);
  if (!st->error.empty()) return 1;  // keep the first error
  const std::string err = handle(*st, section, name, value);
  if (err.empty()) return 1;
  st->error = err;
  st->error_line = st->line;
  return 0;
}

}  // namespace

std::uint64_t derive_seed(std::uint64_t campaign_seed, std::uint64_t run, std::uint64_t stream) {
  return mix64(mix64(campaign_seed ^ mix64(run)) ^ stream);
}

std::string parse_distribution(const std::string& text_in, Distribution& out) {
  const std::string text = trim(text_in);
  const auto open = text.find('(');
  if (open == std::string::npos) {
    out.kind = DistKind::kConstant;
    const util::NumberError e = util::parse_double(text.c_str(), -1e300, 1e300, out.a);
    if (e != util::NumberError::kOk) {
      // A word without parentheses is most likely a distribution written wrong.
      return "'" + text + "' is not a number or a distribution (uniform(a, b), normal(mean, sigma, lo, hi), " +
             "constant(c)): " + util::to_string(e);
    }
    return {};
  }
  const std::string name = trim(text.substr(0, open));
  if (text.back() != ')') return "'" + text + "': missing ')'";
  std::vector<double> args;
  std::string inner = text.substr(open + 1, text.size() - open - 2);
  std::size_t start = 0;
  while (true) {
    const auto comma = inner.find(',', start);
    const std::string a = trim(inner.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    double v = 0.0;
    const util::NumberError e = util::parse_double(a.c_str(), -1e300, 1e300, v);
    if (e != util::NumberError::kOk) return "argument '" + a + "' of " + name + "(): " + util::to_string(e);
    args.push_back(v);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (name == "uniform") {
    if (args.size() != 2) return "uniform(a, b) takes 2 arguments";
    if (args[0] > args[1]) return "uniform(" + fmt(args[0]) + ", " + fmt(args[1]) + "): min > max";
    out = Distribution{DistKind::kUniform, args[0], args[1], args[0], args[1]};
  } else if (name == "normal") {
    if (args.size() != 4) return "normal(mean, sigma, lo, hi) takes 4 arguments";
    if (args[1] < 0.0) return "normal(): sigma < 0";
    if (args[2] > args[3]) return "normal(): lo > hi (min > max)";
    if (args[0] < args[2] || args[0] > args[3]) return "normal(): mean outside [lo, hi]";
    out = Distribution{DistKind::kNormal, args[0], args[1], args[2], args[3]};
  } else if (name == "constant") {
    if (args.size() != 1) return "constant(c) takes 1 argument";
    out = Distribution{DistKind::kConstant, args[0], 0.0, args[0], args[0]};
  } else {
    return "unknown distribution '" + name + "' (uniform, normal, constant)";
  }
  return {};
}

std::string load_campaign_spec(const std::string& path, CampaignSpec& out) {
  out = CampaignSpec{};
  out.path = path;
  out.scenario = *sim::find_scenario("s1");
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return path + ":0: cannot read: " + std::strerror(errno);
  std::string text;
  char buf[4096];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0 && text.size() <= (1U << 20)) text.append(buf, n);
  const bool read_error = std::ferror(f) != 0;
  const int err = errno;
  std::fclose(f);
  if (read_error) return path + ":0: cannot read: " + std::strerror(err);
  if (text.size() > (1U << 20)) return path + ":0: larger than 1 MiB, not a campaign spec";
  out.crc32 = crc32_ieee(text);

  // inih's run-time settings as config::load_robot_config sets them (the second pass), so both passes
  // read the file alike: '#' and ';' comments (also inline), no continuation lines, stop at the first error.
  static char comment_prefixes[] = "#;";
  ini_use_stack = true;
  ini_stop_on_first_error = true;
  ini_allow_multiline = false;
  ini_allow_no_value = false;
  ini_allow_inline_comments = true;
  ini_inline_comment_prefixes = comment_prefixes;
  ini_start_comment_prefixes = comment_prefixes;
  ini_allow_bom = true;
  ParseState st;
  st.spec = &out;
  st.text = &text;
  const int rc = ini_parse_stream(reader, &st, ini_handler, &st);
  auto at = [&](int line, const std::string& m) { return path + ":" + std::to_string(line) + ": " + m; };
  if (!st.error.empty()) return at(st.error_line, st.error);
  if (st.line_too_long) return at(rc > 0 ? rc : 0, "line longer than 200 characters");
  if (rc != 0) return at(rc, "syntax error (expected [section] or key = value)");
  if (!st.have_runs) return at(0, "[campaign] runs is required");

  // Second pass: the robot configuration (its own strict checks and messages "SPEC:LINE: ...").
  config::PaperScenario ps = config::PaperScenario::kS1;
  if (!config::parse_scenario(out.scenario.name.c_str(), ps)) return at(0, "scenario without a robot configuration");
  out.robot = config::RobotConfig::paper(ps);
  config::ConfigExtension ext;
  ext.owns_section = ext_owns;
  ext.apply = ext_apply;
  const config::ConfigResult rr = config::load_robot_config(path.c_str(), out.robot, &ext);
  if (!rr.ok()) return rr.message;
  out.fingerprint = config::fingerprint(out.robot);
  out.control_dt_s = out.robot.period_s();
  control::ControllerConfig base;
  const config::ConfigResult cr = config::controller_config(out.robot, base);
  if (!cr.ok()) return cr.message;
  if (!st.have_controllers)
    st.controller_names.push_back(base.kind == control::ControllerKind::kSofbc ? "sofbc" : "ofbc");
  if (!st.have_tf) out.tf_s = out.robot.duration_s > 0.0 ? out.robot.duration_s : out.scenario.default_tf_s;
  if (out.tf_s < out.control_dt_s) return at(0, "tf_s is shorter than one control period");
  if (!out.tf_curve_s.empty() && out.tf_curve_s.back() > out.tf_s) return at(0, "tf_curve_s goes beyond tf_s");
  // The plant's geometry defaults to the controller's ([robot]), euler's step to the control period; the
  // initial pose to the scenario's.
  st.host.robot = out.robot;
  st.host.finalize();
  out.plant = st.host.plant;
  if (!st.have_limit) out.command_limit_V = out.plant.params.u_max_V;
  out.initial_pose = out.scenario.initial_pose;
  for (int i = 0; i < 3; ++i) {
    if (st.pose_set[i]) out.initial_pose(i) = st.host.initial_pose(i);
  }

  for (const GainsSection& g : st.gains) {
    if (!g.has_kind) return at(g.line, "[gains." + g.name + "] needs kind = sofbc|ofbc");
    if (std::find(st.controller_names.begin(), st.controller_names.end(), g.name) == st.controller_names.end()) {
      return at(g.line, "[gains." + g.name + "] is not in [campaign] controllers");
    }
  }
  for (const std::string& name : st.controller_names) {
    ControllerSpec c;
    c.name = name;
    const auto g =
        std::find_if(st.gains.begin(), st.gains.end(), [&](const GainsSection& x) { return x.name == name; });
    control::ControllerKind kind = control::ControllerKind::kSofbc;
    if (g != st.gains.end()) {
      kind = g->kind;
    } else if (name == "ofbc") {
      kind = control::ControllerKind::kOfbc;
    } else if (name != "sofbc") {
      return at(st.controllers_line,
                "controller '" + name + "' is neither sofbc, ofbc nor a [gains." + name + "] section");
    }
    c.config = base;
    c.config.kind = kind;
    if (g != st.gains.end()) {
      auto set = [](double v, double& t) {
        if (!std::isnan(v)) t = v;
      };
      auto set2 = [](double v, control::Vec2& t) {
        if (!std::isnan(v)) t = control::Vec2::Constant(v);
      };
      if (kind == control::ControllerKind::kSofbc) {
        set(g->nu, c.config.sofbc.nu);
        set(g->command_limit_V, c.config.sofbc.command_limit_V);
        set2(g->k1, c.config.sofbc.k1);
        set2(g->k2, c.config.sofbc.k2);
        set(g->lambda, c.config.sofbc.lambda);
        set(g->kd, c.config.sofbc.kd);
        set(g->eps_t, c.config.sofbc.eps_t);
      } else {
        if (!std::isnan(g->nu) || !std::isnan(g->command_limit_V)) {
          return at(g->line, "[gains." + name + "]: nu and command_limit_V are SOFBC gains");
        }
        set2(g->k1, c.config.ofbc.k1);
        set2(g->k2, c.config.ofbc.k2);
        set(g->lambda, c.config.ofbc.lambda);
        set(g->kd, c.config.ofbc.kd);
        set(g->eps_t, c.config.ofbc.eps_t);
      }
    }
    out.controllers.push_back(c);
  }
  // A factor times the nominal value must stay inside the key's range.
  for (const Perturbation& p : out.perturbations) {
    if (p.target != Target::kPlantFactor) continue;
    sim::SimConfig probe = out.plant;
    for (const double fct : {p.dist.min(), p.dist.max()}) {
      // The nominal value: read back by planting the factor's product on a probe (apply_config_value checks the range).
      const double v = plant_value(out.plant, p.plant_key) * fct;
      char vb[40];
      std::snprintf(vb, sizeof vb, "%.17g", v);
      const std::string e = sim::apply_config_value(p.plant_key, vb, probe);
      if (!e.empty()) return at(p.line, p.name + " = " + fmt(fct) + " gives " + e);
    }
  }
  return {};
}

double plant_value(const sim::SimConfig& c, const std::string& key) {
  const sim::PlantParams& p = c.params;
  if (key == "r_m") return p.wheel_radius_m;
  if (key == "b_m") return p.half_track_m;
  if (key == "d_m") return p.com_offset_m;
  if (key == "L_m") return p.lookahead_m;
  if (key == "mc_kg") return p.platform_mass_kg;
  if (key == "mw_kg") return p.wheel_mass_kg;
  if (key == "Ic_kgm2") return p.platform_inertia_kgm2;
  if (key == "Im_kgm2") return p.wheel_inertia_kgm2;
  if (key == "ka1") return p.ka1_Nm_per_V;
  if (key == "ka2") return p.ka2_Nms_per_rad;
  if (key == "u_max_V") return p.u_max_V;
  if (key == "viscous_friction") return p.viscous_friction;
  if (key == "coulomb_friction") return p.coulomb_friction;
  if (key == "disturbance_amp") return p.disturbance_amp;
  if (key == "disturbance_omega_radps") return p.disturbance_omega_radps;
  if (key == "disturbance_phase_rad") return p.disturbance_phase_rad;
  if (key == "noise_sigma_m") return p.noise_sigma_m;
  if (key == "heading_noise_sigma_rad") return p.heading_noise_sigma_rad;
  if (key == "mismatch_pct") return c.mismatch_pct;
  return NAN;
}

}  // namespace wmr::campaign
