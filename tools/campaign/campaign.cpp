#include "tools/campaign/campaign.hpp"

#include <ini.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <sstream>

#include "hal/util/json_writer.hpp"
#include "hal/util/strict_number.hpp"
#include "sim/closed_loop.hpp"
#include "sim/online_metrics.hpp"
#include "sim/rng.hpp"

namespace wmr::campaign {

namespace {

std::string g17(double x) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}

// A metric in runs.csv: %.17g, or an empty field when it is not finite (a run that went NaN/inf): never the
// text "nan"/"inf", which readers would have to guess at; the merge (num()) and the python readers
// (plot_campaign.as_float) read an empty field as "no value".
std::string metric(double x) { return std::isfinite(x) ? g17(x) : std::string(); }

double sample(const Distribution& d, sim::Rng& rng, bool whole) {
  switch (d.kind) {
    case DistKind::kConstant:
      return d.a;
    case DistKind::kUniform:
      if (whole) {
        const double n = d.b - d.a + 1.0;
        return std::min(d.b, d.a + std::floor(n * rng.uniform()));
      }
      return d.a + (d.b - d.a) * rng.uniform();
    case DistKind::kNormal: {
      const double v = std::clamp(d.a + rng.normal(d.b), d.lo, d.hi);
      return whole ? std::round(v) : v;
    }
  }
  return d.a;
}

}  // namespace

RunDraws draw_run(const CampaignSpec& spec, std::uint64_t run) {
  RunDraws d;
  d.values.reserve(spec.perturbations.size());
  for (const Perturbation& p : spec.perturbations) {
    sim::Rng rng(derive_seed(spec.seed, run, p.stream));
    d.values.push_back(sample(p.dist, rng, p.target == Target::kDelayCycles));
  }
  d.noise_seed = derive_seed(spec.seed, run, fnv1a64("noise"));
  d.loss_seed = derive_seed(spec.seed, run, fnv1a64("pose_loss"));
  return d;
}

std::string runs_csv_header(const CampaignSpec& spec) {
  std::string h = "run,controller";
  for (const Perturbation& p : spec.perturbations) {
    h += ',';
    h += p.name;
  }
  h +=
      ",noise_seed,rms_e1_table3_m,rms_e2_table3_m,rms_u1_table3_V,rms_u2_table3_V,rms_u_sat1_table3_V,"
      "rms_u_sat2_table3_V,e_max1_m,e_max2_m,e_final1_m,e_final2_m,u_peak_V,saturated_fraction,"
      "convergence_time_s,failed_steps,nan,diverged,never_converged,success\n";
  return h;
}

std::string run_one(const CampaignSpec& spec, std::uint64_t run, std::size_t controller, const std::string& log_dir,
                    std::string& err) {
  const RunDraws d = draw_run(spec, run);
  sim::SimConfig cfg = spec.plant;
  sim::Vec3 pose = spec.initial_pose;
  sim::ClosedLoopOptions lo;
  lo.tf_s = spec.tf_s;
  lo.control_dt_s = spec.control_dt_s;
  lo.perturbation.pose_stale_cycles = spec.robot.supervisor.pose_stale_cycles;
  lo.wire_quantisation = spec.wire_quantisation;
  lo.perturbation.loss_seed = d.loss_seed;
  for (std::size_t k = 0; k < spec.perturbations.size(); ++k) {
    const Perturbation& p = spec.perturbations[k];
    const double v = d.values[k];
    switch (p.target) {
      case Target::kPlantAbsolute:
      case Target::kPlantFactor: {
        const double x = p.target == Target::kPlantFactor ? plant_value(spec.plant, p.plant_key) * v : v;
        const std::string e = sim::apply_config_value(p.plant_key, g17(x), cfg);
        if (!e.empty()) err = p.name + ": " + e;  // cannot happen: ranges are checked when the spec is read
        break;
      }
      case Target::kX0Offset: pose(0) += v; break;
      case Target::kY0Offset: pose(1) += v; break;
      case Target::kPhi0Offset: pose(2) += v; break;
      case Target::kDelayCycles: lo.perturbation.delay_cycles = static_cast<unsigned>(v); break;
      case Target::kPoseLossRate: lo.perturbation.pose_loss_rate = v; break;
      case Target::kPoseLossBurst: lo.perturbation.pose_loss_burst_cycles = v; break;
      case Target::kCommandStep: lo.perturbation.command_step_V = v; break;
    }
  }
  cfg.options.seed = d.noise_seed;
  sim::Plant plant(cfg.plant_params(), cfg.options, pose);
  control::TrackingController ctrl(spec.controllers[controller].config);
  sim::MetricsAccumulator acc(lo.control_dt_s, plant.params().u_max_V, 5.0, spec.tol_m);
  std::size_t failed = 0;
  if (log_dir.empty()) {
    failed = sim::run_closed_loop_streaming(plant, ctrl, lo, acc, nullptr);
  } else {
    std::error_code ec;
    std::filesystem::create_directories(log_dir, ec);
    sim::CsvLogWriter log;
    if (ec || !log.open(log_dir + "/log.csv")) {
      err = "cannot write " + log_dir + "/log.csv";
    }
    failed = sim::run_closed_loop_streaming(plant, ctrl, lo, acc, &log);
    if (err.empty() && !log.close()) err = "cannot write " + log_dir + "/log.csv";
  }
  const sim::Metrics m = acc.finish();
  if (!log_dir.empty() && err.empty() &&
      !sim::write_text_file(log_dir + "/metrics.json", sim::format_metrics_json(m))) {
    err = "cannot write " + log_dir + "/metrics.json";
  }
  const sim::RunExtras x = acc.extras();
  const bool state_nan = !plant.state().q.allFinite() || !plant.state().v.allFinite();
  const bool nan = x.non_finite || state_nan;
  const bool diverged = nan || !(x.max_error_norm_m <= spec.divergence_m);
  const bool never = !x.converged;
  const double ef = std::max(m.e_final(0), m.e_final(1));
  const bool success = !nan && !diverged && ef <= spec.tol_m;
  const double u_peak = (std::isnan(m.u_peak(0)) || std::isnan(m.u_peak(1))) ? std::numeric_limits<double>::quiet_NaN()
                                                                              : std::max(m.u_peak(0), m.u_peak(1));

  std::string row = std::to_string(run) + "," + spec.controllers[controller].name;
  for (const double v : d.values) {
    row += ',';
    row += g17(v);
  }
  row += ',';
  row += std::to_string(d.noise_seed);
  for (const double v : {m.rms_e_table3(0), m.rms_e_table3(1), m.rms_u_table3(0), m.rms_u_table3(1),
                         m.rms_u_sat_table3(0), m.rms_u_sat_table3(1), m.e_max(0), m.e_max(1), m.e_final(0),
                         m.e_final(1), u_peak, m.saturated_fraction, never ? m.t_final : x.convergence_time_s}) {
    row += ',';
    row += metric(v);
  }
  row += ',';
  row += std::to_string(failed);
  for (const bool flag : {nan, diverged, never, success}) row += flag ? ",1" : ",0";
  row += '\n';
  return row;
}

Manifest manifest_of(const CampaignSpec& spec, const std::string& selection) {
  Manifest m;
  m.spec_crc32 = spec.crc32;
  m.robot_fingerprint = spec.fingerprint;
  m.seed = spec.seed;
  m.runs = spec.runs;
  m.scenario = spec.scenario.name;
  m.tf_s = spec.tf_s;
  for (const auto& c : spec.controllers) m.controllers.push_back(c.name);
  m.selection = selection;
  return m;
}

std::string format_manifest(const Manifest& m) {
  char crc[16];
  std::snprintf(crc, sizeof crc, "%08x", m.spec_crc32);
  std::string s = "# wmr-campaign shard manifest (read by wmr-campaign merge)\n[shard]\n";
  s += std::string("spec_crc32 = ") + crc + "\n";
  std::snprintf(crc, sizeof crc, "%08x", m.robot_fingerprint);
  s += std::string("robot_fingerprint = ") + crc + "\n";
  s += "seed = " + std::to_string(m.seed) + "\n";
  s += "runs = " + std::to_string(m.runs) + "\n";
  s += "scenario = " + m.scenario + "\n";
  s += "tf_s = " + g17(m.tf_s) + "\n";
  s += "controllers =";
  for (const auto& c : m.controllers) s += " " + c;
  s += "\nselection = " + m.selection + "\n";
  return s;
}

namespace {

struct ManifestParse {
  Manifest* m;
  std::string err;
  int fields = 0;
};

int manifest_handler(void* user, const char* section, const char* name, const char* value) {
  auto* p = static_cast<ManifestParse*>(user);
  const std::string k = name;
  const std::string v = value;
  if (std::string(section) != "shard") {
    p->err = "unknown section";
    return 0;
  }
  unsigned long long u = 0;
  ++p->fields;
  if (k == "spec_crc32" || k == "robot_fingerprint") {
    char* end = nullptr;
    const unsigned long x = std::strtoul(v.c_str(), &end, 16);
    if (v.size() != 8 || *end != '\0') p->err = "bad " + k;
    (k == "spec_crc32" ? p->m->spec_crc32 : p->m->robot_fingerprint) = static_cast<std::uint32_t>(x);
  } else if (k == "seed" || k == "runs") {
    if (util::parse_uint(v.c_str(), 0, UINT64_MAX, u) != util::NumberError::kOk) p->err = "bad " + k;
    (k == "seed" ? p->m->seed : p->m->runs) = u;
  } else if (k == "scenario") {
    p->m->scenario = v;
  } else if (k == "tf_s") {
    if (util::parse_double(v.c_str(), 0.0, 1e9, p->m->tf_s) != util::NumberError::kOk) p->err = "bad tf_s";
  } else if (k == "controllers") {
    std::istringstream in(v);
    std::string c;
    while (in >> c) p->m->controllers.push_back(c);
  } else if (k == "selection") {
    p->m->selection = v;
  } else {
    p->err = "unknown key " + k;
  }
  return p->err.empty() ? 1 : 0;
}

// runs.csv parsed back: the columns summary_json needs.
struct Row {
  std::string controller;
  double e_final = 0.0, rms_e = 0.0, u_peak = 0.0, sat = 0.0, conv = 0.0;
  bool nan = false, diverged = false, never = false, success = false;
};

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> f;
  std::string cur;
  for (const char c : line) {
    if (c == ',') {
      f.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  f.push_back(cur);
  return f;
}

// A runs.csv field: empty = a non-finite metric (NaN here, counted as non_finite in summary.json);
// anything else must be a whole finite number ("nan", "inf" or junk: ok = false, the merge fails).
double num(const std::string& s, bool& ok) {
  if (s.empty()) return std::numeric_limits<double>::quiet_NaN();
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (*end != '\0' || !std::isfinite(v)) ok = false;
  return v;
}

struct Stat {
  std::vector<double> v;
  std::uint64_t non_finite = 0;
  void add(double x) {
    if (std::isfinite(x)) {
      v.push_back(x);
    } else {
      ++non_finite;
    }
  }
};

void write_stat(util::JsonWriter<std::string>& w, const char* key, Stat s) {
  std::sort(s.v.begin(), s.v.end());
  w.begin_object(key);
  w.unsigned_integer("n", s.v.size());
  w.unsigned_integer("non_finite", s.non_finite);
  w.number("p5", percentile(s.v, 5.0));
  w.number("p50", percentile(s.v, 50.0));
  w.number("p95", percentile(s.v, 95.0));
  w.number("max", s.v.empty() ? 0.0 : s.v.back());
  w.end_object();
}

}  // namespace

std::string read_manifest(const std::string& path, Manifest& out) {
  out = Manifest{};
  ManifestParse p{&out, {}, 0};
  const int rc = ini_parse(path.c_str(), manifest_handler, &p);
  if (rc < 0) return "cannot read " + path;
  if (rc > 0) return path + ":" + std::to_string(rc) + ": " + (p.err.empty() ? "syntax error" : p.err);
  if (p.fields != 8) return path + ": incomplete manifest";
  return {};
}

void wilson_interval(std::uint64_t k, std::uint64_t n, double& lo, double& hi) {
  if (n == 0) {
    lo = 0.0;
    hi = 1.0;
    return;
  }
  constexpr double z = 1.959963984540054;
  const double nn = static_cast<double>(n);
  const double ph = static_cast<double>(k) / nn;
  const double den = 1.0 + z * z / nn;
  const double centre = (ph + z * z / (2.0 * nn)) / den;
  const double half = z * std::sqrt(ph * (1.0 - ph) / nn + z * z / (4.0 * nn * nn)) / den;
  lo = std::max(0.0, centre - half);
  hi = std::min(1.0, centre + half);
}

double percentile(const std::vector<double>& s, double p) {
  if (s.empty()) return 0.0;
  const double pos = p / 100.0 * static_cast<double>(s.size() - 1);
  const auto i = static_cast<std::size_t>(std::floor(pos));
  if (i + 1 >= s.size()) return s.back();
  const double f = pos - static_cast<double>(i);
  return s[i] + (s[i + 1] - s[i]) * f;
}

std::string summary_json(const Manifest& m, const std::string& runs_csv, std::string& err) {
  std::istringstream in(runs_csv);
  std::string line;
  std::getline(in, line);
  const std::vector<std::string> head = split_csv(line);
  auto col = [&](const char* name) -> long {
    const auto it = std::find(head.begin(), head.end(), name);
    return it == head.end() ? -1 : static_cast<long>(it - head.begin());
  };
  const long c_ctrl = col("controller"), c_ef1 = col("e_final1_m"), c_ef2 = col("e_final2_m"),
             c_r1 = col("rms_e1_table3_m"), c_r2 = col("rms_e2_table3_m"), c_up = col("u_peak_V"),
             c_sat = col("saturated_fraction"), c_conv = col("convergence_time_s"), c_nan = col("nan"),
             c_div = col("diverged"), c_nev = col("never_converged"), c_suc = col("success");
  if (std::min({c_ctrl, c_ef1, c_ef2, c_r1, c_r2, c_up, c_sat, c_conv, c_nan, c_div, c_nev, c_suc}) < 0) {
    err = "runs.csv: missing columns";
    return {};
  }
  std::vector<Row> rows;
  std::size_t n = 1;
  while (std::getline(in, line)) {
    ++n;
    const auto f = split_csv(line);
    if (f.size() != head.size()) {
      err = "runs.csv:" + std::to_string(n) + ": " + std::to_string(f.size()) + " fields, header has " +
            std::to_string(head.size());
      return {};
    }
    bool ok = true;
    Row r;
    r.controller = f[static_cast<std::size_t>(c_ctrl)];
    auto at = [&](long c) { return num(f[static_cast<std::size_t>(c)], ok); };
    const double e1 = at(c_ef1), e2 = at(c_ef2), r1 = at(c_r1), r2 = at(c_r2);
    r.e_final = (std::isnan(e1) || std::isnan(e2)) ? std::numeric_limits<double>::quiet_NaN() : std::max(e1, e2);
    r.rms_e = (std::isnan(r1) || std::isnan(r2)) ? std::numeric_limits<double>::quiet_NaN() : std::max(r1, r2);
    r.u_peak = at(c_up);
    r.sat = at(c_sat);
    r.conv = at(c_conv);
    r.nan = at(c_nan) != 0.0;
    r.diverged = at(c_div) != 0.0;
    r.never = at(c_nev) != 0.0;
    r.success = at(c_suc) != 0.0;
    if (!ok) {
      err = "runs.csv:" + std::to_string(n) + ": bad number";
      return {};
    }
    rows.push_back(r);
  }

  std::string s;
  util::JsonWriter<std::string> w(s, "summary.json");
  char crc[16];
  std::snprintf(crc, sizeof crc, "%08x", m.spec_crc32);
  w.begin_object();
  w.string("spec_crc32", crc);
  std::snprintf(crc, sizeof crc, "%08x", m.robot_fingerprint);
  w.string("robot_fingerprint", crc);
  w.unsigned_integer("seed", m.seed);
  w.unsigned_integer("runs", m.runs);
  w.string("scenario", m.scenario);
  w.number("tf_s", m.tf_s);
  w.string("selection", m.selection);
  w.unsigned_integer("rows", rows.size());
  w.begin_object("controllers");
  for (const std::string& c : m.controllers) {
    std::uint64_t total = 0, ok = 0, nan = 0, div = 0, never = 0;
    Stat ef, rms, up, sat, conv;
    for (const Row& r : rows) {
      if (r.controller != c) continue;
      ++total;
      ok += r.success ? 1 : 0;
      nan += r.nan ? 1 : 0;
      div += r.diverged ? 1 : 0;
      never += r.never ? 1 : 0;
      ef.add(r.e_final);
      rms.add(r.rms_e);
      up.add(r.u_peak);
      sat.add(r.sat);
      if (!r.never) conv.add(r.conv);
    }
    double lo = 0.0, hi = 1.0;
    wilson_interval(ok, total, lo, hi);
    w.begin_object(c.c_str());
    w.unsigned_integer("runs", total);
    w.unsigned_integer("successes", ok);
    w.number("success_rate", total == 0 ? 0.0 : static_cast<double>(ok) / static_cast<double>(total));
    w.begin_array("success_rate_ci95");
    w.number(nullptr, lo);
    w.number(nullptr, hi);
    w.end_array();
    w.unsigned_integer("nan", nan);
    w.unsigned_integer("diverged", div);
    w.unsigned_integer("never_converged", never);
    write_stat(w, "e_final_m", ef);
    write_stat(w, "rms_e_table3_m", rms);
    write_stat(w, "u_peak_V", up);
    write_stat(w, "saturated_fraction", sat);
    write_stat(w, "convergence_time_s", conv);
    w.end_object();
  }
  w.end_object();
  w.finish();
  if (w.misused()) err = "summary.json: writer misuse (nesting too deep)";
  return s;
}

}  // namespace wmr::campaign
