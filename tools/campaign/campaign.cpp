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
#include "tools/campaign/quantile_sketch.hpp"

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

// The verdict's figures, streamed from the rows (sim::RowSink; forwards every row to `next`, the log, when
// given). |e| is the Euclidean norm of e = h(q) - y_d: the distance of the look-ahead point from the
// reference. Rows are at t_k = k dt; checkpoint T (one per tf_curve_s value, and T_f) takes the rows with
// T - window <= t_k < T (T < window: from t = 0). Maxima propagate NaN (a NaN row fails the verdict).
class VerdictSink final : public sim::RowSink {
 public:
  VerdictSink(const CampaignSpec& spec, sim::RowSink* next)
      : next_(next), window_s_(spec.window_s), tol_m_(spec.tol_m) {
    for (const double t : spec.tf_curve_s) points_.push_back(Point{t});
    points_.push_back(Point{spec.tf_s});
  }
  void row(const sim::LogRow& r) override {
    const double e = r.e_m.norm();
    const double u = r.u_a_V.cwiseAbs().maxCoeff();
    const bool finite = std::isfinite(e) && r.u_a_V.allFinite();
    for (Point& p : points_) {
      if (r.t_s < p.tf_s - 1e-9 && r.t_s >= p.tf_s - window_s_ - 1e-9) {
        p.e_max_m = max_nan(p.e_max_m, finite ? e : kNaN);
        p.u_max_V = max_nan(p.u_max_V, finite ? u : kNaN);
      }
    }
    // Settling: the start of the current stretch of rows inside the band.
    const bool in_band = finite && e <= tol_m_;
    if (in_band && !in_band_) settle_start_s_ = r.t_s;
    in_band_ = in_band;
    if (next_ != nullptr) next_->row(r);
  }
  struct Point {
    double tf_s = 0.0;
    double e_max_m = 0.0;
    double u_max_V = 0.0;
  };
  [[nodiscard]] const std::vector<Point>& points() const { return points_; }
  // Time from which |e| <= tol_m holds to the end; NaN when the last row is outside the band.
  [[nodiscard]] double settle_time_s() const { return in_band_ ? settle_start_s_ : kNaN; }

 private:
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  static double max_nan(double a, double b) { return (std::isnan(a) || std::isnan(b)) ? kNaN : std::max(a, b); }
  sim::RowSink* next_;
  double window_s_;
  double tol_m_;
  std::vector<Point> points_;
  bool in_band_ = false;
  double settle_start_s_ = 0.0;
};

// A curve column's name: e_window_at_140s_m (the value as %g: 140, 262.5).
std::string curve_name(const char* what, double tf_s, const char* unit) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%s_at_%gs_%s", what, tf_s, unit);
  return buf;
}

std::string format_row(const CampaignSpec& spec, std::uint64_t run, std::size_t controller, const RunDraws& d,
                       const sim::MetricsAccumulator& acc, const sim::Plant& plant, std::size_t failed,
                       const VerdictSink& verdict, const std::string& log_dir, std::string& err);

const char* reset_name(control::ControllerReset r) {
  return r == control::ControllerReset::kFull ? "full" : r == control::ControllerReset::kObserver ? "observer" : "none";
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
  h += ",noise_seed,rms_e1_table3_m,rms_e2_table3_m,rms_u1_table3_V,rms_u2_table3_V,rms_u_sat1_table3_V,"
       "rms_u_sat2_table3_V,e_max1_m,e_max2_m,e_final1_m,e_final2_m,u_peak_V,saturated_fraction,"
       "convergence_time_s,failed_steps,nan,diverged,never_converged,success,e_window_m,u_window_peak_V,"
       "settle_time_s,tracks,limit_ok";
  for (const double t : spec.tf_curve_s) {
    h += ',' + curve_name("e_window", t, "m") + ',' + curve_name("u_window", t, "V");
  }
  h += ",sim_diverged,chatter_at_limit,estimate_runaway";
  h += '\n';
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
  lo.perturbation.controller_reset = spec.robot.controller_reset;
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
      case Target::kX0Offset:
        pose(0) += v;
        break;
      case Target::kY0Offset:
        pose(1) += v;
        break;
      case Target::kPhi0Offset:
        pose(2) += v;
        break;
      case Target::kDelayCycles:
        lo.perturbation.delay_cycles = static_cast<unsigned>(v);
        break;
      case Target::kPoseLossRate:
        lo.perturbation.pose_loss_rate = v;
        break;
      case Target::kPoseLossBurst:
        lo.perturbation.pose_loss_burst_cycles = v;
        break;
      case Target::kCommandStep:
        lo.perturbation.command_step_V = v;
        break;
    }
  }
  cfg.options.seed = d.noise_seed;
  sim::Plant plant(cfg.plant_params(), cfg.options, pose);
  control::TrackingController ctrl(spec.controllers[controller].config);
  sim::MetricsAccumulator acc(lo.control_dt_s, plant.params().u_max_V, 5.0, spec.tol_m);
  std::size_t failed = 0;
  if (log_dir.empty()) {
    VerdictSink verdict(spec, nullptr);
    failed = sim::run_closed_loop_streaming(plant, ctrl, lo, acc, &verdict);
    return format_row(spec, run, controller, d, acc, plant, failed, verdict, log_dir, err);
  }
  {
    std::error_code ec;
    std::filesystem::create_directories(log_dir, ec);
    sim::CsvLogWriter log;
    if (ec || !log.open(log_dir + "/log.csv")) {
      err = "cannot write " + log_dir + "/log.csv";
    }
    VerdictSink verdict(spec, &log);
    failed = sim::run_closed_loop_streaming(plant, ctrl, lo, acc, &verdict);
    if (err.empty() && !log.close()) err = "cannot write " + log_dir + "/log.csv";
    return format_row(spec, run, controller, d, acc, plant, failed, verdict, log_dir, err);
  }
}

namespace {

std::string format_row(const CampaignSpec& spec, std::uint64_t run, std::size_t controller, const RunDraws& d,
                       const sim::MetricsAccumulator& acc, const sim::Plant& plant, std::size_t failed,
                       const VerdictSink& verdict, const std::string& log_dir, std::string& err) {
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
  const VerdictSink::Point& at_tf = verdict.points().back();
  const bool tracks = !nan && !diverged && at_tf.e_max_m <= spec.tol_m;
  const bool limit_ok = at_tf.u_max_V <= spec.command_limit_V;
  const bool success = tracks && limit_ok;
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
  for (const double v : {at_tf.e_max_m, at_tf.u_max_V, verdict.settle_time_s()}) {
    row += ',';
    row += metric(v);
  }
  for (const bool flag : {tracks, limit_ok}) row += flag ? ",1" : ",0";
  for (std::size_t i = 0; i + 1 < verdict.points().size(); ++i) {
    row += ',';
    row += metric(verdict.points()[i].e_max_m);
    row += ',';
    row += metric(verdict.points()[i].u_max_V);
  }
  // Bad gains, metrics.json's rules (sim::BadGainRules; wmr-sim exits 5 on m.diverged).
  for (const bool flag : {m.diverged, m.chatter_at_limit, m.estimate_runaway}) row += flag ? ",1" : ",0";
  row += '\n';
  return row;
}

}  // namespace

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
  m.tol_m = spec.tol_m;
  m.window_s = spec.window_s;
  m.command_limit_V = spec.command_limit_V;
  m.tol_curve_m = spec.tol_curve_m;
  m.controller_reset = reset_name(spec.robot.controller_reset);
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
  s += "tol_m = " + g17(m.tol_m) + "\n";
  s += "window_s = " + g17(m.window_s) + "\n";
  s += "command_limit_V = " + g17(m.command_limit_V) + "\n";
  s += "tol_curve_m =";
  for (const double t : m.tol_curve_m) s += " " + g17(t);
  s += "\ncontroller_reset = " + m.controller_reset + "\n";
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
  } else if (k == "tol_m" || k == "window_s" || k == "command_limit_V") {
    double& t = k == "tol_m" ? p->m->tol_m : k == "window_s" ? p->m->window_s : p->m->command_limit_V;
    if (util::parse_double(v.c_str(), 0.0, 1e9, t) != util::NumberError::kOk) p->err = "bad " + k;
  } else if (k == "tol_curve_m") {
    std::istringstream in(v);
    std::string c;
    while (in >> c) {
      double t = 0.0;
      if (util::parse_double(c.c_str(), 0.0, 1e9, t) != util::NumberError::kOk) p->err = "bad " + k;
      p->m->tol_curve_m.push_back(t);
    }
  } else if (k == "controller_reset") {
    p->m->controller_reset = v;
  } else {
    p->err = "unknown key " + k;
  }
  return p->err.empty() ? 1 : 0;
}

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

void write_stat(util::JsonWriter<std::string>& w, const char* key, const QuantileSketch& s) {
  w.begin_object(key);
  w.unsigned_integer("n", s.count());
  w.unsigned_integer("non_finite", s.non_finite());
  w.number("p5", s.percentile(5.0));
  w.number("p50", s.percentile(50.0));
  w.number("p95", s.percentile(95.0));
  w.number("max", s.max());
  w.end_object();
}

double max_or_nan(double a, double b) {
  return (std::isnan(a) || std::isnan(b)) ? std::numeric_limits<double>::quiet_NaN() : std::max(a, b);
}

void write_rate(util::JsonWriter<std::string>& w, std::uint64_t k, std::uint64_t n) {
  double lo = 0.0, hi = 1.0;
  wilson_interval(k, n, lo, hi);
  w.unsigned_integer("successes", k);
  w.number("success_rate", n == 0 ? 0.0 : static_cast<double>(k) / static_cast<double>(n));
  w.begin_array("success_rate_ci95");
  w.number(nullptr, lo);
  w.number(nullptr, hi);
  w.end_array();
}

}  // namespace

std::string read_manifest(const std::string& path, Manifest& out) {
  out = Manifest{};
  ManifestParse p{&out, {}, 0};
  const int rc = ini_parse(path.c_str(), manifest_handler, &p);
  if (rc < 0) return "cannot read " + path;
  if (rc > 0) return path + ":" + std::to_string(rc) + ": " + (p.err.empty() ? "syntax error" : p.err);
  if (p.fields != 13) return path + ": incomplete manifest";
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

struct SummaryBuilder::PerController {
  std::uint64_t total = 0, ok = 0, nan = 0, div = 0, never = 0, tracks = 0, limit_ok = 0, has_window = 0;
  std::uint64_t sim_div = 0, chatter = 0, runaway = 0, bad_gains = 0;
  QuantileSketch ef, rms, up, sat, conv, ewin, uwin, settle;
  std::vector<std::uint64_t> tf_ok;   // per tf_curve point
  std::vector<std::uint64_t> tol_ok;  // per tol_curve point
};

SummaryBuilder::SummaryBuilder(const Manifest& m) : m_(m) {
  per_.resize(m.controllers.size());
  for (auto& p : per_) p.tol_ok.assign(m.tol_curve_m.size(), 0);
}
SummaryBuilder::~SummaryBuilder() = default;

std::string SummaryBuilder::header(const std::string& line) {
  head_ = split_csv(line);
  auto col = [&](const std::string& name) -> long {
    const auto it = std::find(head_.begin(), head_.end(), name);
    return it == head_.end() ? -1 : static_cast<long>(it - head_.begin());
  };
  const char* names[] = {
      "controller",         "e_final1_m",         "e_final2_m", "rms_e1_table3_m", "rms_e2_table3_m", "u_peak_V",
      "saturated_fraction", "convergence_time_s", "nan",        "diverged",        "never_converged", "success"};
  cols_.clear();
  for (const char* n : names) {
    cols_.push_back(col(n));
    if (cols_.back() < 0) return "runs.csv: missing columns";
  }
  // The windowed verdict's columns (absent in a runs.csv without them: those figures stay empty).
  for (const char* n : {"e_window_m", "u_window_peak_V", "settle_time_s", "tracks", "limit_ok"})
    cols_.push_back(col(n));
  // The bad-gain flags (absent in a runs.csv without them: then not counted and not in summary.json).
  for (const char* n : {"sim_diverged", "chatter_at_limit", "estimate_runaway"}) cols_.push_back(col(n));
  curve_cols_.clear();
  tf_points_.clear();
  for (std::size_t i = 0; i < head_.size(); ++i) {
    double t = 0.0;
    char unit[8] = {};
    if (std::sscanf(head_[i].c_str(), "e_window_at_%lfs_%1s", &t, unit) == 2 && i + 1 < head_.size()) {
      curve_cols_.push_back(static_cast<long>(i));
      tf_points_.push_back(t);
    }
  }
  for (auto& p : per_) p.tf_ok.assign(tf_points_.size(), 0);
  have_header_ = true;
  return {};
}

std::string SummaryBuilder::add(const std::string& line) {
  ++line_no_;
  if (!have_header_) return "runs.csv: no header";
  const auto f = split_csv(line);
  if (f.size() != head_.size()) {
    return "runs.csv:" + std::to_string(line_no_ + 1) + ": " + std::to_string(f.size()) + " fields, header has " +
           std::to_string(head_.size());
  }
  bool ok = true;
  auto at = [&](long c) {
    return c < 0 ? std::numeric_limits<double>::quiet_NaN() : num(f[static_cast<std::size_t>(c)], ok);
  };
  const std::string& name = f[static_cast<std::size_t>(cols_[0])];
  const double e1 = at(cols_[1]), e2 = at(cols_[2]), r1 = at(cols_[3]), r2 = at(cols_[4]);
  const double up = at(cols_[5]), sat = at(cols_[6]), conv = at(cols_[7]);
  const bool nan = at(cols_[8]) != 0.0, div = at(cols_[9]) != 0.0, never = at(cols_[10]) != 0.0,
             success = at(cols_[11]) != 0.0;
  const double ewin = at(cols_[12]), uwin = at(cols_[13]), settle = at(cols_[14]);
  const bool tracks = cols_[15] >= 0 && at(cols_[15]) != 0.0, limit_ok = cols_[16] >= 0 && at(cols_[16]) != 0.0;
  const bool sim_div = cols_[17] >= 0 && at(cols_[17]) != 0.0, chatter = cols_[18] >= 0 && at(cols_[18]) != 0.0,
             runaway = cols_[19] >= 0 && at(cols_[19]) != 0.0;
  std::vector<double> curve;
  for (const long c : curve_cols_) {
    curve.push_back(at(c));
    curve.push_back(at(c + 1));
  }
  if (!ok) return "runs.csv:" + std::to_string(line_no_ + 1) + ": bad number";
  ++rows_;
  const auto it = std::find(m_.controllers.begin(), m_.controllers.end(), name);
  if (it == m_.controllers.end()) return {};  // a row of another controller: not summarised
  PerController& p = per_[static_cast<std::size_t>(it - m_.controllers.begin())];
  ++p.total;
  p.ok += success ? 1 : 0;
  p.nan += nan ? 1 : 0;
  p.div += div ? 1 : 0;
  p.never += never ? 1 : 0;
  p.tracks += tracks ? 1 : 0;
  p.limit_ok += limit_ok ? 1 : 0;
  p.sim_div += sim_div ? 1 : 0;
  p.chatter += chatter ? 1 : 0;
  p.runaway += runaway ? 1 : 0;
  p.bad_gains += (sim_div || chatter || runaway) ? 1 : 0;
  p.ef.add(max_or_nan(e1, e2));
  p.rms.add(max_or_nan(r1, r2));
  p.up.add(up);
  p.sat.add(sat);
  if (!never) p.conv.add(conv);
  if (cols_[12] >= 0) {
    ++p.has_window;
    p.ewin.add(ewin);
    p.uwin.add(uwin);
    if (std::isfinite(settle)) p.settle.add(settle);
  }
  // The curves: the same rule at another T_f (not diverged, window within tol_m and the limit), and at
  // another tolerance (at T_f).
  const bool sound = !nan && !div;
  for (std::size_t i = 0; i < tf_points_.size(); ++i) {
    p.tf_ok[i] += (sound && curve[2 * i] <= m_.tol_m && curve[2 * i + 1] <= m_.command_limit_V) ? 1 : 0;
  }
  for (std::size_t i = 0; i < m_.tol_curve_m.size(); ++i) {
    p.tol_ok[i] += (sound && ewin <= m_.tol_curve_m[i] && limit_ok) ? 1 : 0;
  }
  return {};
}

std::string SummaryBuilder::json(std::string& err) const {
  std::string s;
  util::JsonWriter<std::string> w(s, "summary.json");
  char crc[16];
  std::snprintf(crc, sizeof crc, "%08x", m_.spec_crc32);
  w.begin_object();
  w.string("spec_crc32", crc);
  std::snprintf(crc, sizeof crc, "%08x", m_.robot_fingerprint);
  w.string("robot_fingerprint", crc);
  w.unsigned_integer("seed", m_.seed);
  w.unsigned_integer("runs", m_.runs);
  w.string("scenario", m_.scenario);
  w.number("tf_s", m_.tf_s);
  w.string("selection", m_.selection);
  w.unsigned_integer("rows", rows_);
  w.begin_object("verdict");
  w.string("rule", "not diverged, max |e| over [T_f - window_s, T_f] <= tol_m and max |u_a| there <= command_limit_V");
  w.number("tol_m", m_.tol_m);
  w.number("window_s", m_.window_s);
  w.number("command_limit_V", m_.command_limit_V);
  w.string("controller_reset", m_.controller_reset.c_str());
  w.end_object();
  w.begin_object("controllers");
  for (std::size_t ci = 0; ci < m_.controllers.size(); ++ci) {
    const PerController& p = per_[ci];
    w.begin_object(m_.controllers[ci].c_str());
    w.unsigned_integer("runs", p.total);
    write_rate(w, p.ok, p.total);
    w.unsigned_integer("nan", p.nan);
    w.unsigned_integer("diverged", p.div);
    w.unsigned_integer("never_converged", p.never);
    w.unsigned_integer("tracks", p.tracks);
    w.unsigned_integer("limit_ok", p.limit_ok);
    if (cols_[17] >= 0 && cols_[18] >= 0 && cols_[19] >= 0) {
      w.begin_object("bad_gains");  // runs flagged by metrics.json's rules (sim/online_metrics.hpp)
      w.unsigned_integer("diverged", p.sim_div);
      w.unsigned_integer("chatter_at_limit", p.chatter);
      w.unsigned_integer("estimate_runaway", p.runaway);
      w.unsigned_integer("any", p.bad_gains);
      w.end_object();
    }
    write_stat(w, "e_final_m", p.ef);
    write_stat(w, "rms_e_table3_m", p.rms);
    write_stat(w, "u_peak_V", p.up);
    write_stat(w, "saturated_fraction", p.sat);
    write_stat(w, "convergence_time_s", p.conv);
    write_stat(w, "e_window_m", p.ewin);
    write_stat(w, "u_window_peak_V", p.uwin);
    write_stat(w, "settle_time_s", p.settle);
    w.begin_array("success_vs_tf");
    for (std::size_t i = 0; i < tf_points_.size(); ++i) {
      w.begin_object(nullptr);
      w.number("tf_s", tf_points_[i]);
      write_rate(w, p.tf_ok[i], p.total);
      w.end_object();
    }
    w.begin_object(nullptr);
    w.number("tf_s", m_.tf_s);
    write_rate(w, p.ok, p.total);
    w.end_object();
    w.end_array();
    w.begin_array("success_vs_tol");
    for (std::size_t i = 0; i < m_.tol_curve_m.size(); ++i) {
      w.begin_object(nullptr);
      w.number("tol_m", m_.tol_curve_m[i]);
      write_rate(w, p.tol_ok[i], p.total);
      w.end_object();
    }
    w.end_array();
    w.end_object();
  }
  w.end_object();
  w.finish();
  if (w.misused()) err = "summary.json: writer misuse (nesting too deep)";
  return s;
}

std::size_t SummaryBuilder::memory_bytes() const {
  std::size_t b = 0;
  for (const PerController& p : per_) {
    for (const QuantileSketch* q : {&p.ef, &p.rms, &p.up, &p.sat, &p.conv, &p.ewin, &p.uwin, &p.settle}) {
      b += q->memory_bytes();
    }
  }
  return b;
}

std::string summary_json(const Manifest& m, const std::string& runs_csv, std::string& err) {
  std::istringstream in(runs_csv);
  std::string line;
  std::getline(in, line);
  SummaryBuilder b(m);
  err = b.header(line);
  if (!err.empty()) return {};
  while (std::getline(in, line)) {
    err = b.add(line);
    if (!err.empty()) return {};
  }
  return b.json(err);
}

}  // namespace wmr::campaign
