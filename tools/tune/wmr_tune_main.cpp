// wmr-tune: gains for the user's robot. A campaign spec (robot configuration + [campaign] + [perturb],
// tools/campaign/README.md) and a budget of objective evaluations -> DIR/tuned.ini (the robot configuration
// with the tuned gains), DIR/report.md (before / after on the tuning draws and on fresh holdout seeds),
// DIR/progress.csv (every evaluation), DIR/runs_before.csv / runs_after.csv (per-run figures).
//   wmr-tune SPEC --out DIR [--budget N] [--runs N] [--holdout-runs N] [--controller NAME] [-j N] [--progress]
// See tools/tune/README.md.
#include <nlopt.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "firmware/config/robot_config.hpp"
#include "hal/util/strict_number.hpp"
#include "sim/closed_loop.hpp"
#include "tools/campaign/campaign.hpp"
#include "tools/campaign/quantile_sketch.hpp"
#include "tools/tune/slurm_eval.hpp"

namespace {

using namespace wmr;

constexpr int kParams = 4;                   // k1, k2 (both wheels), lambda, kd
constexpr double kBoundFactor = 10.0;        // each gain within [x0 / 10, 10 x0] (log box)
constexpr double kLimitWeight_m = 1.0;       // objective weight of the mean relative command-limit excess
constexpr double kSaturationWeight_m = 1.0;  // objective weight of the mean saturated fraction
constexpr std::uint64_t kHoldoutSeedOffset = 0x9E3779B97F4A7C15ULL;  // holdout seed = seed + this (fresh draws)

void usage(std::FILE* f) {
  std::fprintf(f,
               "usage: wmr-tune SPEC --out DIR [--budget N] [--runs N] [--holdout-runs N] [--controller NAME]\n"
               "                 [-j N] [--progress]\n"
               "  SPEC: a wmr-campaign spec (tools/campaign/README.md): robot, mission, [perturb], the verdict\n"
               "  --budget N in [10, 100000] objective evaluations (default 40; BOBYQA needs 2n+2 = 10 to move)\n"
               "  --runs N in [1, 100000] tuning runs per evaluation (default: [campaign] runs), the same draws\n"
               "    for every candidate (common random numbers); --holdout-runs N in [1, 100000] (default: --runs)\n"
               "    runs on fresh seeds for the reported figures\n"
               "  --controller NAME: the spec's controller to tune (default: the first)\n"
               "  --slurm SHARDS: each evaluation as a Slurm array job of SHARDS tasks and a merge job\n"
               "    (tools/campaign/slurm/submit.sh --wait; DIR, SPEC and this binary on a shared file system);\n"
               "    --slurm-arg ARG (repeatable): an option for submit.sh, e.g. --slurm-arg --partition=P;\n"
               "    --slurm-submit PATH: another submit.sh\n"
               "  Exit 0 ok, 1 run-time error, 2 usage or spec error.\n");
}

struct RunFig {
  double e_window_m = 0.0;
  double u_window_V = 0.0;
  double saturated = 0.0;
  double e_final_m = 0.0;
  double settle_s = 0.0;
  bool success = false;
  bool diverged = false;
};

struct Eval {
  double objective = 0.0;
  double p95_e_window_m = 0.0;
  double p50_e_window_m = 0.0;
  double limit_excess = 0.0;
  double saturated = 0.0;
  double success_rate = 0.0;
  double p95_u_window_V = 0.0;
  std::vector<RunFig> runs;
};

struct Columns {
  long e_window = -1, u_window = -1, sat = -1, ef1 = -1, ef2 = -1, settle = -1, success = -1, diverged = -1;
};

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> f;
  std::string cur;
  for (const char c : line) {
    if (c == ',' || c == '\n') {
      f.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  if (!cur.empty()) f.push_back(cur);
  return f;
}

double field(const std::vector<std::string>& f, long c) {
  if (c < 0 || static_cast<std::size_t>(c) >= f.size() || f[static_cast<std::size_t>(c)].empty()) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  return std::strtod(f[static_cast<std::size_t>(c)].c_str(), nullptr);
}

class Tuner {
 public:
  Tuner(const campaign::CampaignSpec& spec, std::size_t controller, unsigned jobs,
        const tune::SlurmOptions* slurm = nullptr)
      : spec_(spec), ctrl_(controller), jobs_(jobs), slurm_(slurm) {
    const auto head = split(campaign::runs_csv_header(spec));
    auto col = [&](const char* n) {
      const auto it = std::find(head.begin(), head.end(), n);
      return it == head.end() ? -1L : static_cast<long>(it - head.begin());
    };
    cols_.e_window = col("e_window_m");
    cols_.u_window = col("u_window_peak_V");
    cols_.sat = col("saturated_fraction");
    cols_.ef1 = col("e_final1_m");
    cols_.ef2 = col("e_final2_m");
    cols_.settle = col("settle_time_s");
    cols_.success = col("success");
    cols_.diverged = col("diverged");
  }

  [[nodiscard]] bool sofbc() const { return spec_.controllers[ctrl_].config.kind == control::ControllerKind::kSofbc; }

  // The gains as the optimiser sees them: natural logarithms of k1, k2, lambda, kd.
  void get_log_gains(double* x) const {
    const control::ControllerConfig& c = spec_.controllers[ctrl_].config;
    const double g[kParams] = {sofbc() ? c.sofbc.k1(0) : c.ofbc.k1(0), sofbc() ? c.sofbc.k2(0) : c.ofbc.k2(0),
                               sofbc() ? c.sofbc.lambda : c.ofbc.lambda, sofbc() ? c.sofbc.kd : c.ofbc.kd};
    for (int i = 0; i < kParams; ++i) x[i] = std::log(g[i]);
  }
  // A coordinate equal to the start's keeps the start's gain bit for bit (exp(ln 50) is 49.999999999999993):
  // the starting candidate is exactly the spec's controller.
  tune::GainOverrides overrides(const double* x) const {
    double x0[kParams];
    get_log_gains(x0);
    tune::GainOverrides g;
    for (int i = 0; i < kParams; ++i) {
      g.set[i] = x[i] != x0[i];
      g.value[i] = g.set[i] ? std::exp(x[i]) : 0.0;
    }
    return g;
  }
  void set_log_gains(control::ControllerConfig& c, const double* x) const { tune::apply_gains(c, overrides(x)); }

  // The campaign engine's runs 0 .. n-1 of `seed` with the gains x: the same draws for every x.
  Eval evaluate(const double* x, std::uint64_t seed, std::size_t n, std::string& err) const {
    campaign::CampaignSpec s = spec_;
    s.seed = seed;
    set_log_gains(s.controllers[ctrl_].config, x);
    Eval ev;
    ev.runs.resize(n);
    std::vector<std::string> errors(std::max<std::size_t>(1, jobs_));
    std::vector<std::string> slurm_rows;
    if (slurm_ != nullptr && slurm_->shards > 0) {
      const std::string e = tune::slurm_rows(*slurm_, ++slurm_evals_, ctrl_, seed, n, overrides(x), slurm_rows);
      if (!e.empty()) {
        err = e;
        slurm_rows.assign(n, std::string());
      }
    }
    std::atomic<std::size_t> next{0};
    auto work = [&](unsigned w) {
      for (;;) {
        const std::size_t i = next.fetch_add(1);
        if (i >= n) return;
        std::string e;
        const auto f = split(slurm_rows.empty() ? campaign::run_one(s, i, ctrl_, std::string(), e) : slurm_rows[i]);
        if (!e.empty()) errors[w] = e;
        RunFig& r = ev.runs[i];
        r.diverged = field(f, cols_.diverged) != 0.0;
        r.e_window_m = field(f, cols_.e_window);
        if (r.diverged || !std::isfinite(r.e_window_m)) r.e_window_m = s.divergence_m;  // a lost run costs the most
        r.u_window_V = field(f, cols_.u_window);
        if (!std::isfinite(r.u_window_V)) r.u_window_V = 1e4;
        r.saturated = field(f, cols_.sat);
        if (!std::isfinite(r.saturated)) r.saturated = 1.0;
        r.e_final_m = std::max(field(f, cols_.ef1), field(f, cols_.ef2));
        r.settle_s = field(f, cols_.settle);
        r.success = field(f, cols_.success) != 0.0;
      }
    };
    std::vector<std::thread> pool;
    for (unsigned w = 0; w < std::max(1U, jobs_); ++w) pool.emplace_back(work, w);
    for (auto& t : pool) t.join();
    for (const auto& e : errors) {
      if (!e.empty()) err = e;
    }
    // Reduction in run order: the same bytes whatever -j.
    campaign::QuantileSketch ew, uw;
    double excess = 0.0, sat = 0.0, ok = 0.0;
    for (const RunFig& r : ev.runs) {
      ew.add(r.e_window_m);
      uw.add(r.u_window_V);
      excess += std::max(0.0, r.u_window_V / s.command_limit_V - 1.0);
      sat += r.saturated;
      ok += r.success ? 1.0 : 0.0;
    }
    const double nn = static_cast<double>(n);
    ev.p95_e_window_m = ew.percentile(95.0);
    ev.p50_e_window_m = ew.percentile(50.0);
    ev.p95_u_window_V = uw.percentile(95.0);
    ev.limit_excess = excess / nn;
    ev.saturated = sat / nn;
    ev.success_rate = ok / nn;
    ev.objective = ev.p95_e_window_m + kLimitWeight_m * ev.limit_excess + kSaturationWeight_m * ev.saturated;
    return ev;
  }

  const campaign::CampaignSpec& spec_;
  std::size_t ctrl_;
  unsigned jobs_;
  const tune::SlurmOptions* slurm_;
  mutable int slurm_evals_ = 0;  // numbers the Slurm evaluations' folders
  Columns cols_;
};

struct OptState {
  const Tuner* tuner = nullptr;
  std::uint64_t seed = 0;
  std::size_t runs = 0;
  int budget = 0;
  int evals = 0;
  double best = std::numeric_limits<double>::infinity();
  std::string progress_csv;
  std::string err;
  bool progress = false;
  std::chrono::steady_clock::time_point t0;
  nlopt_opt opt = nullptr;  // stopped at the first evaluation that fails (a write, a Slurm job)
};

std::string g17(double x) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", x);
  return b;
}

double objective_cb(unsigned n, const double* x, double* grad, void* data) {
  (void)n;
  (void)grad;  // derivative-free
  auto* st = static_cast<OptState*>(data);
  std::string err;
  const Eval ev = st->tuner->evaluate(x, st->seed, st->runs, err);
  if (!err.empty() && st->err.empty()) st->err = err;
  if (!st->err.empty() && st->opt != nullptr) nlopt_force_stop(st->opt);
  ++st->evals;
  st->best = std::min(st->best, ev.objective);
  st->progress_csv += std::to_string(st->evals) + "," + g17(ev.objective) + "," + g17(ev.p95_e_window_m) + "," +
                      g17(ev.limit_excess) + "," + g17(ev.saturated) + "," + g17(ev.success_rate);
  for (int i = 0; i < kParams; ++i) {
    st->progress_csv += ',';
    st->progress_csv += g17(std::exp(x[i]));
  }
  st->progress_csv += "\n";
  if (st->progress) {
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - st->t0).count();
    std::fprintf(stderr,
                 "\rwmr-tune: eval %d/%d  J %.4f  best %.4f  (p95 |e|_win %.3f m, success %.0f %%)  "
                 "k1 %.3g k2 %.3g lambda %.3g kd %.3g  %.0f s   ",
                 st->evals, st->budget, ev.objective, st->best, ev.p95_e_window_m, 100.0 * ev.success_rate,
                 std::exp(x[0]), std::exp(x[1]), std::exp(x[2]), std::exp(x[3]), el);
  }
  return ev.objective;
}

bool so_tuned(const control::ControllerConfig& c) { return c.kind == control::ControllerKind::kSofbc; }

std::string runs_csv(const Eval& ev) {
  std::string s = "run,e_window_m,u_window_peak_V,saturated_fraction,e_final_m,settle_time_s,success,diverged\n";
  for (std::size_t i = 0; i < ev.runs.size(); ++i) {
    const RunFig& r = ev.runs[i];
    s += std::to_string(i) + "," + g17(r.e_window_m) + "," + g17(r.u_window_V) + "," + g17(r.saturated) + "," +
         g17(r.e_final_m) + "," + (std::isfinite(r.settle_s) ? g17(r.settle_s) : std::string()) + "," +
         (r.success ? "1" : "0") + "," + (r.diverged ? "1" : "0") + "\n";
  }
  return s;
}

std::string row_md(const char* what, const Eval& ev) {
  char b[512];
  std::snprintf(b, sizeof b, "| %s | %.4f | %.1f | %.1f | %.3f | %.4f | %.1f %% | %.2f |\n", what, ev.objective,
                1000.0 * ev.p50_e_window_m, 1000.0 * ev.p95_e_window_m, ev.limit_excess, ev.saturated,
                100.0 * ev.success_rate, ev.p95_u_window_V);
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  // A Slurm shard or merge of one evaluation (wmr-tune --slurm: tools/tune/slurm_eval.hpp).
  if (argc > 1 && std::string(argv[1]) == "--slurm-worker") return tune::slurm_worker_main(argc - 1, argv + 1);
  tune::SlurmOptions slurm;
  slurm.submit = WMR_SLURM_SUBMIT;
  std::string spec_path, out, controller;
  unsigned long long budget = 40, runs = 0, holdout = 0;
  unsigned jobs = std::max(1U, std::thread::hardware_concurrency());
  bool progress = isatty(2) != 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto need = [&](const char* what) -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "wmr-tune: %s needs %s\n", a.c_str(), what);
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--out") {
      out = need("a directory");
    } else if (a == "--budget") {
      if (!util::take_uint("wmr-tune", "--budget", need("N"), 1, 100000, budget)) return 2;
    } else if (a == "--runs") {
      if (!util::take_uint("wmr-tune", "--runs", need("N"), 1, 100000, runs)) return 2;
    } else if (a == "--holdout-runs") {
      if (!util::take_uint("wmr-tune", "--holdout-runs", need("N"), 1, 100000, holdout)) return 2;
    } else if (a == "-j" || a == "--jobs") {
      if (!util::take_uint("wmr-tune", "-j", need("N"), 1, 1024, jobs)) return 2;
    } else if (a == "--controller") {
      controller = need("a name");
    } else if (a == "--slurm") {  // evaluations as Slurm array jobs (tools/tune/slurm_eval.hpp)
      if (!util::take_uint("wmr-tune", "--slurm", need("SHARDS"), 1, 10000, slurm.shards)) return 2;
    } else if (a == "--slurm-submit") {
      slurm.submit = need("the path of submit.sh");
    } else if (a == "--slurm-arg") {
      slurm.submit_args.push_back(need("an option of submit.sh"));
    } else if (a == "--progress") {
      progress = true;
    } else if (a == "--no-progress") {
      progress = false;
    } else if (a == "-h" || a == "--help") {
      usage(stdout);
      return 0;
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "wmr-tune: unknown option %s (see --help)\n", a.c_str());
      return 2;
    } else if (spec_path.empty()) {
      spec_path = a;
    } else {
      std::fprintf(stderr, "wmr-tune: more than one SPEC (%s)\n", a.c_str());
      return 2;
    }
  }
  if (spec_path.empty() || out.empty()) {
    std::fprintf(stderr, "wmr-tune: SPEC and --out DIR are required (see --help)\n");
    return 2;
  }
  // BOBYQA builds a quadratic model from 2n + 1 points before its first step: a budget below 2n + 2 cannot
  // move from the starting gains.
  constexpr unsigned long long kMinBudget = 2 * kParams + 2;
  if (budget < kMinBudget) {
    std::fprintf(stderr,
                 "wmr-tune: --budget: %llu is too small: BOBYQA needs %llu evaluations for its first model "
                 "and a step (expected a whole number in [%llu, 100000])\n",
                 budget, kMinBudget, kMinBudget);
    return 2;
  }
  campaign::CampaignSpec spec;
  const std::string err = campaign::load_campaign_spec(spec_path, spec);
  if (!err.empty()) {
    std::fprintf(stderr, "%s\n", err.c_str());
    return 2;
  }
  std::size_t ci = 0;
  if (!controller.empty()) {
    const auto it = std::find_if(spec.controllers.begin(), spec.controllers.end(),
                                 [&](const campaign::ControllerSpec& c) { return c.name == controller; });
    if (it == spec.controllers.end()) {
      std::fprintf(stderr, "wmr-tune: --controller: %s is not in the spec\n", controller.c_str());
      return 2;
    }
    ci = static_cast<std::size_t>(it - spec.controllers.begin());
  }
  if (runs == 0) runs = std::min<unsigned long long>(spec.runs, 100000);
  if (holdout == 0) holdout = runs;
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec) {
    std::fprintf(stderr, "wmr-tune: cannot create %s: %s\n", out.c_str(), ec.message().c_str());
    return 1;
  }

  if (slurm.shards > 0) {
    slurm.spec_path = std::filesystem::absolute(spec_path).string();
    slurm.dir = std::filesystem::absolute(out + "/slurm").string();
  }
  const Tuner tuner(spec, ci, jobs, &slurm);
  double x0[kParams], lo[kParams], hi[kParams];
  tuner.get_log_gains(x0);
  for (int i = 0; i < kParams; ++i) {
    if (!std::isfinite(x0[i])) {
      std::fprintf(stderr, "wmr-tune: the starting gains must be positive (k1, k2, lambda, kd)\n");
      return 2;
    }
    lo[i] = x0[i] - std::log(kBoundFactor);
    hi[i] = x0[i] + std::log(kBoundFactor);
  }
  OptState st;
  st.tuner = &tuner;
  st.seed = spec.seed;
  st.runs = static_cast<std::size_t>(runs);
  st.budget = static_cast<int>(budget);
  st.progress = progress;
  st.t0 = std::chrono::steady_clock::now();
  st.progress_csv = "eval,objective,p95_e_window_m,limit_excess,saturated_fraction,success_rate,k1,k2,lambda,kd\n";

  nlopt_srand(spec.seed);  // BOBYQA draws nothing; fixed anyway so a run is a function of its inputs
  nlopt_opt opt = nlopt_create(NLOPT_LN_BOBYQA, kParams);
  nlopt_set_lower_bounds(opt, lo);
  nlopt_set_upper_bounds(opt, hi);
  st.opt = opt;
  nlopt_set_min_objective(opt, objective_cb, &st);
  nlopt_set_maxeval(opt, static_cast<int>(budget));
  nlopt_set_xtol_rel(opt, 1e-4);
  double step[kParams];
  for (double& s : step) s = 0.5;  // initial trust region: a factor e^0.5 = 1.65 on each gain
  nlopt_set_initial_step(opt, step);
  double x[kParams];
  std::copy(x0, x0 + kParams, x);
  double best = 0.0;
  const nlopt_result res = nlopt_optimize(opt, x, &best);
  nlopt_destroy(opt);
  if (progress) std::fprintf(stderr, "\n");
  if (!st.err.empty()) {
    std::fprintf(stderr, "wmr-tune: %s\n", st.err.c_str());
    return 1;
  }
  if (res < 0) {
    std::fprintf(stderr, "wmr-tune: the optimiser failed (nlopt code %d)\n", static_cast<int>(res));
    return 1;
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - st.t0).count();

  // Before / after on the tuning draws and on fresh holdout seeds (never seen while tuning).
  std::string e2;
  const Eval before = tuner.evaluate(x0, spec.seed, st.runs, e2);
  const Eval after = tuner.evaluate(x, spec.seed, st.runs, e2);
  const std::uint64_t hseed = spec.seed + kHoldoutSeedOffset;
  const Eval hb = tuner.evaluate(x0, hseed, static_cast<std::size_t>(holdout), e2);
  const Eval ha = tuner.evaluate(x, hseed, static_cast<std::size_t>(holdout), e2);
  if (!e2.empty()) {
    std::fprintf(stderr, "wmr-tune: %s\n", e2.c_str());
    return 1;
  }

  config::RobotConfig tuned = spec.robot;
  tuned.kind = spec.controllers[ci].config.kind;
  {
    control::ControllerConfig c = spec.controllers[ci].config;
    tuner.set_log_gains(c, x);
    tuned.sofbc = c.sofbc;
    tuned.ofbc = c.ofbc;
    // [gains.NAME] overrides other than the tuned four (nu, command_limit_V, eps_t) go into the file too.
    // The tuned keys are marked as set by a program ("flag" in the file's comments), not "default"/"file".
    const char* keys[] = {"controller.kind", "K1", "K2", "Lambda_per_s", "kd_per_s"};
    for (const char* k : keys) {
      const std::string name = k[0] == 'c' ? std::string(k) : std::string(so_tuned(c) ? "sofbc_" : "ofbc_") + k;
      const int i = config::find_key(name.c_str());
      if (i >= 0) tuned.source[i].kind = config::SourceKind::kFlag;
    }
  }
  std::FILE* f = std::fopen((out + "/tuned.ini").c_str(), "w");
  if (f == nullptr || !config::print_config(tuned, f) || std::fclose(f) != 0) {
    std::fprintf(stderr, "wmr-tune: cannot write %s/tuned.ini\n", out.c_str());
    return 1;
  }
  const bool so = tuner.sofbc();
  const control::ControllerConfig& c0 = spec.controllers[ci].config;
  char buf[4096];
  std::string md = "# wmr-tune report\n\n";
  std::snprintf(buf, sizeof buf,
                "Spec `%s` (CRC-32 %08x, robot fingerprint %08x), controller `%s` (%s), scenario %s, T_f %g s.\n"
                "Optimiser: NLopt BOBYQA on ln(k1), ln(k2), ln(lambda), ln(kd), each within a factor %g of the start; "
                "budget %llu evaluations (%d used, nlopt code %d), %zu tuning runs per evaluation (seed %llu, the "
                "same draws for every candidate), holdout %llu runs (seed %llu). Wall time %.1f s on %u threads.\n\n"
                "Objective J = p95 over runs of max |e| over the final window [T_f - %g s, T_f] (m) + %g x mean "
                "relative excess of max |u_a| in the window over %g V + %g x mean saturated fraction; a "
                "diverged run counts as %g m.\n\n",
                spec_path.c_str(), spec.crc32, spec.fingerprint, spec.controllers[ci].name.c_str(),
                so ? "SOFBC" : "OFBC", spec.scenario.name.c_str(), spec.tf_s, kBoundFactor, budget, st.evals,
                static_cast<int>(res), st.runs, static_cast<unsigned long long>(spec.seed), holdout,
                static_cast<unsigned long long>(hseed), wall, jobs, spec.window_s, kLimitWeight_m, spec.command_limit_V,
                kSaturationWeight_m, spec.divergence_m);
  md += buf;
  std::snprintf(buf, sizeof buf,
                "| gain | start | tuned |\n|---|---|---|\n| k1 | %.6g | %.6g |\n| k2 | %.6g | %.6g |\n"
                "| lambda (1/s) | %.6g | %.6g |\n| kd (1/s) | %.6g | %.6g |\n\n",
                so ? c0.sofbc.k1(0) : c0.ofbc.k1(0), std::exp(x[0]), so ? c0.sofbc.k2(0) : c0.ofbc.k2(0),
                std::exp(x[1]), so ? c0.sofbc.lambda : c0.ofbc.lambda, std::exp(x[2]), so ? c0.sofbc.kd : c0.ofbc.kd,
                std::exp(x[3]));
  md += buf;
  md +=
      "| gains, draws | J | max \\|e\\| in the window p50 (mm) | p95 (mm) | limit excess | saturated | success | "
      "max \\|u_a\\| in the window p95 (V) |\n|---|---|---|---|---|---|---|---|\n";
  md += row_md("start, tuning draws", before);
  md += row_md("tuned, tuning draws", after);
  md += row_md("start, holdout draws", hb);
  md += row_md("tuned, holdout draws", ha);
  md += "\nObjective progress: progress.csv (one line per evaluation); progress.png when matplotlib is present.\n";
  if (!sim::write_text_file(out + "/report.md", md) || !sim::write_text_file(out + "/progress.csv", st.progress_csv) ||
      !sim::write_text_file(out + "/runs_before.csv", runs_csv(before)) ||
      !sim::write_text_file(out + "/runs_after.csv", runs_csv(after))) {
    std::fprintf(stderr, "wmr-tune: cannot write into %s\n", out.c_str());
    return 1;
  }
  std::fprintf(stderr,
               "wmr-tune: J %.4f -> %.4f (tuning draws), holdout %.4f -> %.4f, success %.0f %% -> %.0f %% "
               "(holdout), %d evaluations in %.1f s -> %s\n",
               before.objective, after.objective, hb.objective, ha.objective, 100.0 * hb.success_rate,
               100.0 * ha.success_rate, st.evals, wall, out.c_str());
  return 0;
}
