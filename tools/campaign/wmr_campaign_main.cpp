// wmr-campaign: many perturbed closed-loop runs (in-process plant + the control core, as wmr-sim) on all cores.
//   wmr-campaign SPEC --out DIR [-j N] [--shard I/N] [--run I [--controller NAME] [--plots]] [--progress] [--check-config]
//   wmr-campaign merge --out DIR SHARD_DIR...
// Outputs: DIR/runs.csv, DIR/summary.json, DIR/shard.ini; with --run I also DIR/<controller>/log.csv + metrics.json.
// See tools/campaign/README.md.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "firmware/config/robot_config.hpp"
#include "hal/util/strict_number.hpp"
#include "sim/closed_loop.hpp"
#include "tools/campaign/campaign.hpp"
#include "hal/util/version.hpp"

#ifndef WMR_PLOT_SCRIPT
#define WMR_PLOT_SCRIPT "tools/plot/plot_run.py"
#endif

namespace {

using namespace wmr;

void usage(std::FILE* f) {
  std::fprintf(f,
               "usage: wmr-campaign SPEC --out DIR [-j N] [--shard I/N] [--run I] [--controller NAME] [--plots]\n"
               "                    [--progress] [--check-config] [--print-config]   (--config SPEC = SPEC)\n"
               "       wmr-campaign merge --out DIR SHARD_DIR...\n"
               "  -j N in [1, 1024] (default: all cores)   --shard I/N: the runs with index %% N == I, 0 <= I < N <= 1000000\n"
               "  --run I in [0, runs-1]: that run alone, with DIR/<controller>/log.csv and metrics.json\n"
               "  Spec format: tools/campaign/README.md. Exit 2: usage or spec error (SPEC:LINE: message).\n");
}

bool write_file(const std::string& path, const std::string& text) { return sim::write_text_file(path, text); }

bool read_file(const std::string& path, std::string& out) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return false;
  std::stringstream ss;
  ss << f.rdbuf();
  out = ss.str();
  return !f.bad();
}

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

int write_outputs(const std::string& out, const campaign::Manifest& m, const std::string& csv) {
  std::string err;
  const std::string summary = campaign::summary_json(m, csv, err);
  if (!err.empty()) {
    std::fprintf(stderr, "wmr-campaign: %s\n", err.c_str());
    return 1;
  }
  if (!write_file(out + "/runs.csv", csv) || !write_file(out + "/summary.json", summary) ||
      !write_file(out + "/shard.ini", campaign::format_manifest(m))) {
    std::fprintf(stderr, "wmr-campaign: cannot write into %s\n", out.c_str());
    return 1;
  }
  return 0;
}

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
  struct Key {
    unsigned long long run;
    std::size_t ctrl;
    bool operator<(const Key& o) const { return run != o.run ? run < o.run : ctrl < o.ctrl; }
  };
  std::map<Key, std::string> rows;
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
    } else if (m.spec_crc32 != first.spec_crc32 || m.robot_fingerprint != first.robot_fingerprint || m.seed != first.seed || m.runs != first.runs ||
               m.controllers != first.controllers || m.scenario != first.scenario || m.tf_s != first.tf_s ||
               sn != n_shards) {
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
    std::string csv;
    if (!read_file(dirs[d] + "/runs.csv", csv)) {
      std::fprintf(stderr, "wmr-campaign merge: cannot read %s/runs.csv\n", dirs[d].c_str());
      return 1;
    }
    std::istringstream in(csv);
    std::string line;
    std::getline(in, line);
    if (d == 0) {
      header = line;
    } else if (line != header) {
      std::fprintf(stderr, "wmr-campaign merge: %s/runs.csv has another header\n", dirs[d].c_str());
      return 1;
    }
    std::size_t ln = 1;
    while (std::getline(in, line)) {
      ++ln;
      const auto c1 = line.find(',');
      const auto c2 = c1 == std::string::npos ? c1 : line.find(',', c1 + 1);
      unsigned long long run = 0;
      const std::string run_text = c1 == std::string::npos ? std::string() : line.substr(0, c1);
      const std::string ctrl = c2 == std::string::npos ? std::string() : line.substr(c1 + 1, c2 - c1 - 1);
      const auto ci = std::find(first.controllers.begin(), first.controllers.end(), ctrl);
      if (util::parse_uint(run_text.c_str(), 0, first.runs - 1, run) != util::NumberError::kOk ||
          ci == first.controllers.end() || run % n_shards != si) {
        std::fprintf(stderr, "wmr-campaign merge: %s/runs.csv:%zu: not a row of this shard\n", dirs[d].c_str(), ln);
        return 1;
      }
      const Key k{run, static_cast<std::size_t>(ci - first.controllers.begin())};
      if (!rows.emplace(k, line).second) {
        std::fprintf(stderr, "wmr-campaign merge: %s/runs.csv:%zu: run %llu %s twice\n", dirs[d].c_str(), ln, run,
                     ctrl.c_str());
        return 1;
      }
    }
  }
  for (unsigned long long i = 0; i < n_shards; ++i) {
    if (!shard_seen[i]) {
      std::fprintf(stderr, "wmr-campaign merge: shard %llu/%llu is missing\n", i, n_shards);
      return 1;
    }
  }
  if (rows.size() != first.runs * first.controllers.size()) {
    std::fprintf(stderr, "wmr-campaign merge: %zu rows, the campaign has %llu (runs x controllers)\n", rows.size(),
                 static_cast<unsigned long long>(first.runs * first.controllers.size()));
    return 1;
  }
  std::string csv = header + "\n";
  for (const auto& [k, line] : rows) csv += line + "\n";
  first.selection = "all";
  if (!make_dir(out)) return 1;
  return write_outputs(out, first, csv);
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
    std::printf("\n[campaign]   # %s, spec CRC-32 %08x, robot fingerprint %08x\nruns = %llu\nseed = %llu\n"
                "scenario = %s\ntf_s = %s\ncontrollers =",
                spec_path.c_str(), spec.crc32, spec.fingerprint, static_cast<unsigned long long>(spec.runs),
                static_cast<unsigned long long>(spec.seed), spec.scenario.name.c_str(), g(spec.tf_s).c_str());
    for (const auto& c : spec.controllers) std::printf(" %s", c.name.c_str());
    std::printf("\nwire_quantisation = %s\ntol_m = %s\ndivergence_m = %s\n",
                spec.wire_quantisation ? "on" : "off", g(spec.tol_m).c_str(), g(spec.divergence_m).c_str());
    for (const auto& c : spec.controllers) {
      if (c.name == "sofbc" || c.name == "ofbc") continue;  // [controller]'s gains with that kind
      const control::ControllerConfig& cc = c.config;
      const bool so = cc.kind == control::ControllerKind::kSofbc;
      const control::Vec2& k1 = so ? cc.sofbc.k1 : cc.ofbc.k1;
      const control::Vec2& k2 = so ? cc.sofbc.k2 : cc.ofbc.k2;
      std::printf("\n[gains.%s]\nkind = %s\n", c.name.c_str(), so ? "sofbc" : "ofbc");
      if (so) std::printf("nu = %s\ncommand_limit_V = %s\n", g(cc.sofbc.nu).c_str(), g(cc.sofbc.command_limit_V).c_str());
      std::printf("%sk1 = %s\n%sk2 = %s\nlambda = %s\nkd = %s\neps_t = %s\n", k1(0) == k1(1) ? "" : "# per wheel: ",
                  g(k1(0)).c_str(), k2(0) == k2(1) ? "" : "# per wheel: ", g(k2(0)).c_str(),
                  g(so ? cc.sofbc.lambda : cc.ofbc.lambda).c_str(), g(so ? cc.sofbc.kd : cc.ofbc.kd).c_str(),
                  g(so ? cc.sofbc.eps_t : cc.ofbc.eps_t).c_str());
    }
    std::printf("\n[plant]   # the nominal plant truth\n");
    for (const char* k : {"r_m", "b_m", "d_m", "L_m", "mc_kg", "mw_kg", "Ic_kgm2", "Im_kgm2", "ka1", "ka2", "u_max_V",
                          "viscous_friction", "coulomb_friction", "disturbance_amp", "disturbance_omega_radps",
                          "noise_sigma_m", "heading_noise_sigma_rad", "mismatch_pct"}) {
      std::printf("%s = %s\n", k, g(campaign::plant_value(spec.plant, k)).c_str());
    }
    const sim::PlantOptions& po = spec.plant.options;
    std::printf("friction = %s\ndisturbance = %s\nintegrator = %s\nstep_s = %s\nx0_m = %s\ny0_m = %s\nphi0_rad = %s\n"
                "# seed: per run (the noise_seed column)\n\n[perturb]\n",
                po.model.friction ? "on" : "off", po.model.disturbance ? "on" : "off",
                po.integrator == sim::Integrator::kRk4 ? "rk4" : "euler", g(po.step_s).c_str(),
                g(spec.initial_pose(0)).c_str(), g(spec.initial_pose(1)).c_str(), g(spec.initial_pose(2)).c_str());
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

  // Tasks (run, controller) in output order: run index, then controller.
  std::vector<unsigned long long> runs;
  if (have_run) {
    runs.push_back(run_i);
  } else {
    for (unsigned long long r = shard_i; r < spec.runs; r += shard_n) runs.push_back(r);
  }
  const std::size_t n_tasks = runs.size() * ctrls.size();
  std::vector<std::string> rows(n_tasks);
  std::vector<std::string> errors(n_tasks);
  std::atomic<std::size_t> next{0};
  std::atomic<std::size_t> done{0};
  auto worker = [&]() {
    for (;;) {
      const std::size_t t = next.fetch_add(1);
      if (t >= n_tasks) return;
      const unsigned long long r = runs[t / ctrls.size()];
      const std::size_t c = ctrls[t % ctrls.size()];
      const std::string log_dir = have_run ? out + "/" + spec.controllers[c].name : std::string();
      rows[t] = campaign::run_one(spec, r, c, log_dir, errors[t]);
      done.fetch_add(1);
    }
  };
  const unsigned n_threads = static_cast<unsigned>(std::min<std::size_t>(jobs, std::max<std::size_t>(1, n_tasks)));
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::thread> pool;
  for (unsigned k = 0; k < n_threads; ++k) pool.emplace_back(worker);
  if (progress) {
    while (done.load() < n_tasks) {
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
      const std::size_t d = done.load();
      const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const double rate = el > 0.0 ? static_cast<double>(d) / el : 0.0;
      const double eta = rate > 0.0 ? static_cast<double>(n_tasks - d) / rate : -1.0;
      std::fprintf(stderr, "\rwmr-campaign: %zu/%zu runs  %.1f runs/s  ETA %s   ", d, n_tasks, rate, fmt_eta(eta).c_str());
    }
  }
  for (auto& th : pool) th.join();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (progress) std::fprintf(stderr, "\n");
  for (const std::string& e : errors) {
    if (!e.empty()) {
      std::fprintf(stderr, "wmr-campaign: %s\n", e.c_str());
      return 1;
    }
  }
  std::string csv = campaign::runs_csv_header(spec);
  for (const std::string& r : rows) csv += r;
  const std::string selection = have_run ? "run " + std::to_string(run_i)
                                : have_shard ? "shard " + std::to_string(shard_i) + "/" + std::to_string(shard_n)
                                             : std::string("all");
  campaign::Manifest m = campaign::manifest_of(spec, selection);
  if (!only_controller.empty()) m.controllers = {only_controller};
  const int rc = write_outputs(out, m, csv);
  if (rc != 0) return rc;
  std::fprintf(stderr, "wmr-campaign: %zu runs (%zu x %zu controllers) in %.2f s on %u threads: %.2f runs/s -> %s\n",
               n_tasks, runs.size(), ctrls.size(), wall, n_threads, wall > 0 ? static_cast<double>(n_tasks) / wall : 0.0,
               out.c_str());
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
