// wmr-campaign: many perturbed closed-loop runs (in-process plant + the control core, as wmr-sim) on all cores.
//   wmr-campaign SPEC --out DIR [-j N] [--shard I/N] [--run I [--controller NAME] [--plots]] [--progress] [--check-config]
//   wmr-campaign merge --out DIR SHARD_DIR...
// Outputs: DIR/runs.csv, DIR/summary.json, DIR/shard.ini; with --run I also DIR/<controller>/log.csv + metrics.json.
// See tools/campaign/README.md.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "firmware/config/robot_config.hpp"
#include "hal/util/strict_number.hpp"
#include "hal/util/version.hpp"
#include "sim/closed_loop.hpp"
#include "tools/campaign/campaign.hpp"

#ifndef WMR_CAMPAIGN_PLOT_SCRIPT
#define WMR_CAMPAIGN_PLOT_SCRIPT "tools/campaign/plot_campaign.py"
#endif
#ifndef WMR_PLOT_SCRIPT
#define WMR_PLOT_SCRIPT "tools/plot/plot_run.py"
#endif

namespace {

using namespace wmr;

void usage(std::FILE* f) {
  std::fprintf(
      f,
      "usage: wmr-campaign SPEC --out DIR [-j N] [--shard I/N] [--run I] [--controller NAME] [--plots|--no-plots]\n"
      "                    [--progress] [--check-config] [--print-config]   (--config SPEC = SPEC)\n"
      "       wmr-campaign merge --out DIR SHARD_DIR...\n"
      "  -j N in [1, 1024] (default: all cores)   --shard I/N: the runs with index %% N == I, 0 <= I < N <= 1000000\n"
      "  --run I in [0, runs-1]: that run alone, with DIR/<controller>/log.csv and metrics.json\n"
      "  Spec format: tools/campaign/README.md. Exit 2: usage or spec error (SPEC:LINE: message).\n");
}

bool write_file(const std::string& path, const std::string& text) { return sim::write_text_file(path, text); }

// Shortest of %.15g..%.17g that reads back exactly.
std::string g(double x) {
  char buf[40];
  for (int prec = 15; prec <= 17; ++prec) {
    std::snprintf(buf, sizeof buf, "%.*g", prec, x);
    if (std::strtod(buf, nullptr) == x) break;
  }
  return buf;
}

std::string fmt_eta(double s) {
  char buf[32];
  if (!(s >= 0.0) || s > 1e7) return "--";
  const auto t = static_cast<long>(s + 0.5);
  std::snprintf(buf, sizeof buf, "%ldm%02lds", t / 60, t % 60);
  return buf;
}

// runs.csv written as the rows come (in output order) into OUT/runs.csv.tmp, summary.json accumulated from
// the same lines (campaign::SummaryBuilder): nothing grows with the run count. finish() writes summary.json
// and shard.ini and renames runs.csv into place; a failure leaves no runs.csv.
class RowStream {
 public:
  RowStream(const std::string& out, const campaign::Manifest& m) : out_(out), m_(m), summary_(m) {}
  ~RowStream() {
    if (f_ != nullptr) {
      std::fclose(f_);
      std::remove((out_ + "/runs.csv.tmp").c_str());
    }
  }
  bool open(const std::string& header_line) {  // without '\n'
    f_ = std::fopen((out_ + "/runs.csv.tmp").c_str(), "wb");
    if (f_ == nullptr) return fail("cannot write into " + out_);
    std::setvbuf(f_, nullptr, _IOFBF, std::size_t{1} << 20);
    const std::string e = summary_.header(header_line);
    if (!e.empty()) return fail(e);
    return put(header_line);
  }
  bool add(const std::string& line) {  // without '\n'
    const std::string e = summary_.add(line);
    if (!e.empty()) return fail(e);
    return put(line);
  }
  bool finish() {
    if (!err_.empty()) return false;
    std::string e;
    const std::string summary = summary_.json(e);
    if (!e.empty()) return fail(e);
    const bool closed = std::fclose(f_) == 0;
    f_ = nullptr;
    if (!closed || std::rename((out_ + "/runs.csv.tmp").c_str(), (out_ + "/runs.csv").c_str()) != 0 ||
        !write_file(out_ + "/summary.json", summary) ||
        !write_file(out_ + "/shard.ini", campaign::format_manifest(m_))) {
      std::remove((out_ + "/runs.csv.tmp").c_str());
      return fail("cannot write into " + out_);
    }
    return true;
  }
  [[nodiscard]] const std::string& error() const { return err_; }
  [[nodiscard]] std::size_t summary_bytes() const { return summary_.memory_bytes(); }

 private:
  bool put(const std::string& line) {
    if (std::fwrite(line.data(), 1, line.size(), f_) != line.size() || std::fputc('\n', f_) == EOF) {
      return fail("cannot write into " + out_);
    }
    return true;
  }
  bool fail(const std::string& e) {
    if (err_.empty()) err_ = e;
    return false;
  }
  std::string out_;
  campaign::Manifest m_;
  campaign::SummaryBuilder summary_;
  std::FILE* f_ = nullptr;
  std::string err_;
};

bool make_dir(const std::string& out) {
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec) {
    std::fprintf(stderr, "wmr-campaign: cannot create %s: %s\n", out.c_str(), ec.message().c_str());
    return false;
  }
  return true;
}

// merge: shards of one campaign (same spec, seed, runs, controllers; selections shard I/N with one N and
// every I once) -> the files a single run writes. Rows ordered by run index, then controller (spec order).
int merge(int argc, char** argv) {
  std::string out;
  std::vector<std::string> dirs;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--out" && i + 1 < argc) {
      out = argv[++i];
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "wmr-campaign merge: unknown option %s\n", a.c_str());
      return 2;
    } else {
      dirs.push_back(a);
    }
  }
  if (out.empty() || dirs.empty()) {
    std::fprintf(stderr, "wmr-campaign merge: needs --out DIR and at least one SHARD_DIR\n");
    return 2;
  }
  campaign::Manifest first;
  std::string header;
  unsigned long long n_shards = 0;
  std::vector<bool> shard_seen;
  std::vector<std::string> shard_dir;  // by shard index
  for (std::size_t d = 0; d < dirs.size(); ++d) {
    campaign::Manifest m;
    std::string err = campaign::read_manifest(dirs[d] + "/shard.ini", m);
    if (!err.empty()) {
      std::fprintf(stderr, "wmr-campaign merge: %s\n", err.c_str());
      return 1;
    }
    unsigned long long si = 0, sn = 0;
    if (std::sscanf(m.selection.c_str(), "shard %llu/%llu", &si, &sn) != 2 && m.selection != "all") {
      std::fprintf(stderr, "wmr-campaign merge: %s is '%s', not a shard\n", dirs[d].c_str(), m.selection.c_str());
      return 1;
    }
    if (m.selection == "all") {
      si = 0;
      sn = 1;
    }
    if (d == 0) {
      first = m;
      n_shards = sn;
      shard_seen.assign(sn, false);
      shard_dir.assign(sn, std::string());
    } else if (m.spec_crc32 != first.spec_crc32 || m.robot_fingerprint != first.robot_fingerprint ||
               m.seed != first.seed || m.runs != first.runs || m.controllers != first.controllers ||
               m.scenario != first.scenario || m.tf_s != first.tf_s || sn != n_shards) {
      std::fprintf(stderr, "wmr-campaign merge: %s belongs to another campaign or sharding than %s\n", dirs[d].c_str(),
                   dirs[0].c_str());
      return 1;
    }
    if (si >= sn || shard_seen[si]) {
      std::fprintf(stderr, "wmr-campaign merge: shard %llu/%llu given twice or out of range (%s)\n", si, sn,
                   dirs[d].c_str());
      return 1;
    }
    shard_seen[si] = true;
    shard_dir[si] = dirs[d];
  }
  for (unsigned long long i = 0; i < n_shards; ++i) {
    if (!shard_seen[i]) {
      std::fprintf(stderr, "wmr-campaign merge: shard %llu/%llu is missing\n", i, n_shards);
      return 1;
    }
  }
  // Every shard's rows are in run order, then controller (spec order); run r lives in shard r % N. So the
  // merged file is read off the shards in turn, one line at a time (memory O(shards), not O(rows)).
  std::vector<std::ifstream> in(n_shards);
  std::vector<std::size_t> line_no(n_shards, 1);
  for (unsigned long long i = 0; i < n_shards; ++i) {
    in[i].open(shard_dir[i] + "/runs.csv", std::ios::binary);
    std::string line;
    if (!in[i] || !std::getline(in[i], line)) {
      std::fprintf(stderr, "wmr-campaign merge: cannot read %s/runs.csv\n", shard_dir[i].c_str());
      return 1;
    }
    if (i == 0) {
      header = line;
    } else if (line != header) {
      std::fprintf(stderr, "wmr-campaign merge: %s/runs.csv has another header\n", shard_dir[i].c_str());
      return 1;
    }
  }
  first.selection = "all";
  if (!make_dir(out)) return 1;
  RowStream rs(out, first);
  if (!rs.open(header)) {
    std::fprintf(stderr, "wmr-campaign merge: %s\n", rs.error().c_str());
    return 1;
  }
  std::string line;
  for (unsigned long long r = 0; r < first.runs; ++r) {
    const unsigned long long si = r % n_shards;
    for (std::size_t c = 0; c < first.controllers.size(); ++c) {
      const std::string where = shard_dir[si] + "/runs.csv:" + std::to_string(line_no[si] + 1);
      if (!std::getline(in[si], line)) {
        std::fprintf(stderr, "wmr-campaign merge: %s: run %llu %s is missing\n", where.c_str(), r,
                     first.controllers[c].c_str());
        return 1;
      }
      ++line_no[si];
      const auto c1 = line.find(',');
      const auto c2 = c1 == std::string::npos ? c1 : line.find(',', c1 + 1);
      const std::string run_text = c1 == std::string::npos ? std::string() : line.substr(0, c1);
      const std::string ctrl = c2 == std::string::npos ? std::string() : line.substr(c1 + 1, c2 - c1 - 1);
      if (run_text != std::to_string(r) || ctrl != first.controllers[c]) {
        std::fprintf(stderr, "wmr-campaign merge: %s: expected run %llu %s (a missing, repeated or foreign row)\n",
                     where.c_str(), r, first.controllers[c].c_str());
        return 1;
      }
      if (!rs.add(line)) {
        std::fprintf(stderr, "wmr-campaign merge: %s\n", rs.error().c_str());
        return 1;
      }
    }
  }
  for (unsigned long long i = 0; i < n_shards; ++i) {
    if (std::getline(in[i], line)) {
      std::fprintf(stderr, "wmr-campaign merge: %s/runs.csv:%zu: a row beyond the campaign's\n", shard_dir[i].c_str(),
                   line_no[i] + 1);
      return 1;
    }
  }
  if (!rs.finish()) {
    std::fprintf(stderr, "wmr-campaign merge: %s\n", rs.error().c_str());
    return 1;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (wmr::util::version_requested(argc, argv)) return wmr::util::print_version("wmr-campaign");
  if (argc >= 2 && std::string(argv[1]) == "merge") return merge(argc, argv);
  std::string spec_path, out, only_controller;
  unsigned jobs = std::max(1U, std::thread::hardware_concurrency());
  unsigned long long shard_i = 0, shard_n = 1, run_i = 0;
  bool have_run = false, have_shard = false, plots = false, check = false, print = false;
  bool progress = isatty(2) != 0;
  const bool plots_default = isatty(2) != 0;
  bool no_plots = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto need = [&](const char* what) -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "wmr-campaign: %s needs %s\n", a.c_str(), what);
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--out") {
      out = need("a directory");
    } else if (a == "-j" || a == "--jobs") {
      if (!util::take_uint("wmr-campaign", "-j", need("N"), 1, 1024, jobs)) return 2;
    } else if (a == "--shard") {
      const std::string v = need("I/N");
      const auto slash = v.find('/');
      const std::string si = slash == std::string::npos ? v : v.substr(0, slash);
      const std::string sn = slash == std::string::npos ? "" : v.substr(slash + 1);
      if (util::parse_uint(sn.c_str(), 1, 1000000, shard_n) != util::NumberError::kOk ||
          util::parse_uint(si.c_str(), 0, shard_n - 1, shard_i) != util::NumberError::kOk) {
        std::fprintf(stderr, "wmr-campaign: --shard: '%s' is not I/N with 0 <= I < N <= 1000000\n", v.c_str());
        return 2;
      }
      have_shard = true;
    } else if (a == "--run") {
      if (!util::take_uint("wmr-campaign", "--run", need("I"), 0, 9999999, run_i)) return 2;
      have_run = true;
    } else if (a == "--controller") {
      only_controller = need("a name");
    } else if (a == "--plots") {
      plots = true;
    } else if (a == "--no-plots") {
      no_plots = true;
    } else if (a == "--progress") {
      progress = true;
    } else if (a == "--no-progress") {
      progress = false;
    } else if (a == "--check-config") {
      check = true;
    } else if (a == "--print-config") {
      print = true;
    } else if (a == "--config") {
      const std::string v = need("a file");
      if (!spec_path.empty()) {
        std::fprintf(stderr, "wmr-campaign: more than one SPEC (%s)\n", v.c_str());
        return 2;
      }
      spec_path = v;
    } else if (a == "-h" || a == "--help") {
      usage(stdout);
      return 0;
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "wmr-campaign: unknown option %s (see --help)\n", a.c_str());
      return 2;
    } else if (spec_path.empty()) {
      spec_path = a;
    } else {
      std::fprintf(stderr, "wmr-campaign: more than one SPEC (%s)\n", a.c_str());
      return 2;
    }
  }
  if (spec_path.empty()) {
    std::fprintf(stderr, "wmr-campaign: SPEC is required (see --help)\n");
    return 2;
  }
  campaign::CampaignSpec spec;
  const std::string err = campaign::load_campaign_spec(spec_path, spec);
  if (!err.empty()) {
    std::fprintf(stderr, "%s\n", err.c_str());
    return 2;
  }
  if (print) {
    // The robot part as the robot configuration prints it (a valid configuration file), then the campaign's.
    if (!config::print_config(spec.robot, stdout)) return 1;
    std::printf(
        "\n[campaign]   # %s, spec CRC-32 %08x, robot fingerprint %08x\nruns = %llu\nseed = %llu\n"
        "scenario = %s\ntf_s = %s\ncontrollers =",
        spec_path.c_str(), spec.crc32, spec.fingerprint, static_cast<unsigned long long>(spec.runs),
        static_cast<unsigned long long>(spec.seed), spec.scenario.name.c_str(), g(spec.tf_s).c_str());
    for (const auto& c : spec.controllers) std::printf(" %s", c.name.c_str());
    std::printf("\nwire_quantisation = %s\ntol_m = %s\ndivergence_m = %s\nwindow_s = %s\ncommand_limit_V = %s\n",
                spec.wire_quantisation ? "on" : "off", g(spec.tol_m).c_str(), g(spec.divergence_m).c_str(),
                g(spec.window_s).c_str(), g(spec.command_limit_V).c_str());
    for (const auto* list : {&spec.tf_curve_s, &spec.tol_curve_m}) {
      if (list->empty()) continue;
      std::printf("%s = ", list == &spec.tf_curve_s ? "tf_curve_s" : "tol_curve_m");
      for (std::size_t i = 0; i < list->size(); ++i) std::printf("%s%s", i == 0 ? "" : ", ", g((*list)[i]).c_str());
      std::printf("\n");
    }
    for (const auto& c : spec.controllers) {
      if (c.name == "sofbc" || c.name == "ofbc") continue;  // [controller]'s gains with that kind
      const control::ControllerConfig& cc = c.config;
      const bool so = cc.kind == control::ControllerKind::kSofbc;
      const control::Vec2& k1 = so ? cc.sofbc.k1 : cc.ofbc.k1;
      const control::Vec2& k2 = so ? cc.sofbc.k2 : cc.ofbc.k2;
      std::printf("\n[gains.%s]\nkind = %s\n", c.name.c_str(), so ? "sofbc" : "ofbc");
      if (so)
        std::printf("nu = %s\ncommand_limit_V = %s\n", g(cc.sofbc.nu).c_str(), g(cc.sofbc.command_limit_V).c_str());
      std::printf("%sk1 = %s\n%sk2 = %s\nlambda = %s\nkd = %s\neps_t = %s\n",
                  k1(0) == k1(1) ? "" : "# per wheel: ", g(k1(0)).c_str(),
                  k2(0) == k2(1) ? "" : "# per wheel: ", g(k2(0)).c_str(),
                  g(so ? cc.sofbc.lambda : cc.ofbc.lambda).c_str(), g(so ? cc.sofbc.kd : cc.ofbc.kd).c_str(),
                  g(so ? cc.sofbc.eps_t : cc.ofbc.eps_t).c_str());
    }
    std::printf("\n[plant]   # the nominal plant truth\n");
    for (const char* k : {"r_m", "b_m", "d_m", "L_m", "mc_kg", "mw_kg", "Ic_kgm2", "Im_kgm2", "ka1", "ka2", "u_max_V",
                          "viscous_friction", "coulomb_friction", "disturbance_amp", "disturbance_omega_radps",
                          "noise_sigma_m", "heading_noise_sigma_rad", "mismatch_pct", "disturbance_phase_rad"}) {
      std::printf("%s = %s\n", k, g(campaign::plant_value(spec.plant, k)).c_str());
    }
    const sim::PlantOptions& po = spec.plant.options;
    std::printf(
        "friction = %s\ndisturbance = %s\nintegrator = %s\nstep_s = %s\nx0_m = %s\ny0_m = %s\nphi0_rad = %s\n"
        "# seed: per run (the noise_seed column)\n\n[perturb]\n",
        po.model.friction ? "on" : "off", po.model.disturbance ? "on" : "off",
        po.integrator == sim::Integrator::kRk4 ? "rk4" : "euler", g(po.step_s).c_str(), g(spec.initial_pose(0)).c_str(),
        g(spec.initial_pose(1)).c_str(), g(spec.initial_pose(2)).c_str());
    for (const auto& p : spec.perturbations) {
      const campaign::Distribution& d = p.dist;
      if (d.kind == campaign::DistKind::kUniform) {
        std::printf("%s = uniform(%s, %s)\n", p.name.c_str(), g(d.a).c_str(), g(d.b).c_str());
      } else if (d.kind == campaign::DistKind::kNormal) {
        std::printf("%s = normal(%s, %s, %s, %s)\n", p.name.c_str(), g(d.a).c_str(), g(d.b).c_str(), g(d.lo).c_str(),
                    g(d.hi).c_str());
      } else {
        std::printf("%s = %s\n", p.name.c_str(), g(d.a).c_str());
      }
    }
    return std::fflush(stdout) == 0 && !std::ferror(stdout) ? 0 : 1;
  }
  if (check) {
    std::printf("%s: ok: %llu runs x %zu controllers, %zu perturbations, scenario %s, tf %g s\n", spec_path.c_str(),
                static_cast<unsigned long long>(spec.runs), spec.controllers.size(), spec.perturbations.size(),
                spec.scenario.name.c_str(), spec.tf_s);
    return 0;
  }
  if (out.empty()) {
    std::fprintf(stderr, "wmr-campaign: --out DIR is required (see --help)\n");
    return 2;
  }
  if (have_run && have_shard) {
    std::fprintf(stderr, "wmr-campaign: --run and --shard exclude each other\n");
    return 2;
  }
  if (have_run && run_i >= spec.runs) {
    std::fprintf(stderr, "wmr-campaign: --run: %llu is not a run of %s (0 .. %llu)\n", run_i, spec_path.c_str(),
                 static_cast<unsigned long long>(spec.runs - 1));
    return 2;
  }
  std::vector<std::size_t> ctrls;
  for (std::size_t c = 0; c < spec.controllers.size(); ++c) {
    if (only_controller.empty() || spec.controllers[c].name == only_controller) ctrls.push_back(c);
  }
  if (ctrls.empty()) {
    std::fprintf(stderr, "wmr-campaign: --controller: %s is not in the spec\n", only_controller.c_str());
    return 2;
  }
  if (!only_controller.empty() && !have_run) {
    std::fprintf(stderr, "wmr-campaign: --controller needs --run\n");
    return 2;
  }
  if (!make_dir(out)) return 1;

  // Tasks (run, controller) in output order: run index, then controller. Task t is run
  // first_run + (t / controllers) * stride; rows are written in task order as they finish (a finished
  // row waits in `pending` until the ones before it are written; a worker more than kMaxAhead tasks ahead
  // of the writer waits), so memory does not grow with the run count.
  const unsigned long long first_run = have_run ? run_i : shard_i;
  const unsigned long long stride = have_run ? 1 : shard_n;
  const unsigned long long n_runs =
      have_run ? 1 : (spec.runs > shard_i ? (spec.runs - shard_i + shard_n - 1) / shard_n : 0);
  const std::size_t n_tasks = static_cast<std::size_t>(n_runs) * ctrls.size();
  const std::string selection = have_run     ? "run " + std::to_string(run_i)
                                : have_shard ? "shard " + std::to_string(shard_i) + "/" + std::to_string(shard_n)
                                             : std::string("all");
  campaign::Manifest m = campaign::manifest_of(spec, selection);
  if (!only_controller.empty()) m.controllers = {only_controller};
  RowStream rs(out, m);
  std::string header = campaign::runs_csv_header(spec);
  header.pop_back();
  if (!rs.open(header)) {
    std::fprintf(stderr, "wmr-campaign: %s\n", rs.error().c_str());
    return 1;
  }
  constexpr std::size_t kMaxAhead = 4096;
  std::mutex mu;
  std::condition_variable cv;
  std::map<std::size_t, std::string> pending;
  std::size_t written = 0;
  std::string first_error;
  std::atomic<std::size_t> next{0};
  std::atomic<std::size_t> done{0};
  auto worker = [&]() {
    for (;;) {
      const std::size_t t = next.fetch_add(1);
      if (t >= n_tasks) return;
      {
        std::unique_lock<std::mutex> lk(mu);
        cv.wait(lk, [&] { return t < written + kMaxAhead || !first_error.empty(); });
        if (!first_error.empty()) return;
      }
      const unsigned long long r = first_run + (t / ctrls.size()) * stride;
      const std::size_t c = ctrls[t % ctrls.size()];
      const std::string log_dir = have_run ? out + "/" + spec.controllers[c].name : std::string();
      std::string run_err;
      std::string row = campaign::run_one(spec, r, c, log_dir, run_err);
      {
        std::lock_guard<std::mutex> lk(mu);
        if (!run_err.empty() && first_error.empty()) first_error = run_err;
        pending.emplace(t, std::move(row));
        while (first_error.empty() && !pending.empty() && pending.begin()->first == written) {
          std::string& line = pending.begin()->second;
          line.pop_back();  // the '\n'
          if (!rs.add(line)) first_error = rs.error();
          pending.erase(pending.begin());
          ++written;
        }
      }
      cv.notify_all();
      done.fetch_add(1);
    }
  };
  const unsigned n_threads = static_cast<unsigned>(std::min<std::size_t>(jobs, std::max<std::size_t>(1, n_tasks)));
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::thread> pool;
  for (unsigned k = 0; k < n_threads; ++k) pool.emplace_back(worker);
  if (progress) {
    while (done.load() < n_tasks) {
      {
        std::lock_guard<std::mutex> lk(mu);
        if (!first_error.empty()) break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
      const std::size_t d = done.load();
      const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const double rate = el > 0.0 ? static_cast<double>(d) / el : 0.0;
      const double eta = rate > 0.0 ? static_cast<double>(n_tasks - d) / rate : -1.0;
      std::fprintf(stderr, "\rwmr-campaign: %zu/%zu runs  %.1f runs/s  ETA %s   ", d, n_tasks, rate,
                   fmt_eta(eta).c_str());
    }
  }
  for (auto& th : pool) th.join();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (progress) std::fprintf(stderr, "\n");
  if (!first_error.empty()) {
    std::fprintf(stderr, "wmr-campaign: %s\n", first_error.c_str());
    return 1;
  }
  if (!rs.finish()) {
    std::fprintf(stderr, "wmr-campaign: %s\n", rs.error().c_str());
    return 1;
  }
  std::fprintf(stderr, "wmr-campaign: %zu runs (%llu x %zu controllers) in %.2f s on %u threads: %.2f runs/s -> %s\n",
               n_tasks, n_runs, ctrls.size(), wall, n_threads, wall > 0 ? static_cast<double>(n_tasks) / wall : 0.0,
               out.c_str());
  // A whole campaign (or a shard): its plots when asked (--plots) or when run from a terminal, if
  // /usr/bin/python3 has matplotlib; otherwise one line saying how (--no-plots: never).
  if (!have_run && (plots || (plots_default && !no_plots))) {
    if (std::system("/usr/bin/python3 -c 'import matplotlib' >/dev/null 2>&1") == 0) {
      const std::string cmd =
          std::string("/usr/bin/python3 '") + WMR_CAMPAIGN_PLOT_SCRIPT + "' '" + out + "' >/dev/null";
      if (std::system(cmd.c_str()) != 0) {
        std::fprintf(stderr, "wmr-campaign: plotting %s failed\n", out.c_str());
        return 1;
      }
      std::fprintf(stderr,
                   "wmr-campaign: plots in %s (cdf_e_f, success_vs, peak_voltage, success_vs_tf, success_vs_tol)\n",
                   out.c_str());
    } else {
      std::fprintf(stderr,
                   "wmr-campaign: no plots: /usr/bin/python3 lacks matplotlib (apt-get install python3-matplotlib, "
                   "then %s %s)\n",
                   WMR_CAMPAIGN_PLOT_SCRIPT, out.c_str());
    }
  }
  if (plots && have_run) {
    for (const std::size_t c : ctrls) {
      const std::string dir = out + "/" + spec.controllers[c].name;
      const std::string cmd = std::string("/usr/bin/python3 '") + WMR_PLOT_SCRIPT + "' '" + dir + "'";
      if (std::system(cmd.c_str()) != 0) {
        std::fprintf(stderr, "wmr-campaign: plotting %s failed\n", dir.c_str());
        return 1;
      }
    }
  }
  return 0;
}
