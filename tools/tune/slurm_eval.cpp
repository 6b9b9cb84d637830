#include "tools/tune/slurm_eval.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "hal/util/strict_number.hpp"
#include "tools/campaign/campaign.hpp"

namespace wmr::tune {

void apply_gains(control::ControllerConfig& c, const GainOverrides& g) {
  const bool so = c.kind == control::ControllerKind::kSofbc;
  control::Vec2& k1 = so ? c.sofbc.k1 : c.ofbc.k1;
  control::Vec2& k2 = so ? c.sofbc.k2 : c.ofbc.k2;
  double& lambda = so ? c.sofbc.lambda : c.ofbc.lambda;
  double& kd = so ? c.sofbc.kd : c.ofbc.kd;
  if (g.set[0]) k1 = control::Vec2::Constant(g.value[0]);
  if (g.set[1]) k2 = control::Vec2::Constant(g.value[1]);
  if (g.set[2]) lambda = g.value[2];
  if (g.set[3]) kd = g.value[3];
}

namespace {

std::string quote(const std::string& s) {  // for /bin/sh
  std::string q = "'";
  for (const char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

bool read_lines(const std::string& path, std::vector<std::string>& out) {
  std::ifstream in(path);
  if (!in) return false;
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty()) out.push_back(line);
  }
  return !in.bad();
}

bool write_file(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f << text;
  f.close();
  return static_cast<bool>(f);
}

// The run index of a run_one line ("I,controller,...").
bool run_of(const std::string& line, unsigned long long& run) {
  const std::string first = line.substr(0, line.find(','));
  char* end = nullptr;
  errno = 0;
  run = std::strtoull(first.c_str(), &end, 10);
  return !first.empty() && errno == 0 && end != nullptr && *end == '\0';
}

std::string gain_arg(const GainOverrides& g, int i) {
  if (!g.set[i]) return "-";
  char b[48];
  std::snprintf(b, sizeof b, "%a", g.value[i]);  // exact: read back with strtod
  return b;
}

int worker_usage() {
  std::fprintf(stderr,
               "usage: wmr-tune --slurm-worker CI SEED N G0 G1 G2 G3 (SPEC --shard I/N --out DIR [-j J] | "
               "merge --out OUT DIR...)\n");
  return 2;
}

}  // namespace

std::string slurm_rows(const SlurmOptions& o, int eval_index, std::size_t ci, std::uint64_t seed, std::size_t n,
                       const GainOverrides& g, std::vector<std::string>& rows) {
  const std::string dir = o.dir + "/eval-" + std::to_string(eval_index);
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  std::filesystem::create_directories(dir, ec);
  if (ec) return "cannot create " + dir + ": " + ec.message();
  const std::string self = std::filesystem::read_symlink("/proc/self/exe", ec).string();
  if (ec) return "cannot find this binary (/proc/self/exe): " + ec.message();
  std::string script = "#!/bin/sh\n# one wmr-tune evaluation's shard / merge (tools/tune/slurm_eval.hpp)\nexec ";
  script += quote(self);
  for (const std::string& a : {std::string("--slurm-worker"), std::to_string(ci), std::to_string(seed),
                               std::to_string(n), gain_arg(g, 0), gain_arg(g, 1), gain_arg(g, 2), gain_arg(g, 3)}) {
    script += ' ';
    script += a;
  }
  script += " \"$@\"\n";
  const std::string worker = dir + "/worker.sh";
  if (!write_file(worker, script) || ::chmod(worker.c_str(), 0755) != 0) return "cannot write " + worker;
  std::string cmd = quote(o.submit);
  std::vector<std::string> args = {"--wait", "--shards", std::to_string(o.shards), "--campaign", worker};
  args.insert(args.end(), o.submit_args.begin(), o.submit_args.end());
  args.push_back(o.spec_path);
  args.push_back(dir);
  for (const std::string& a : args) {
    cmd += ' ';
    cmd += quote(a);
  }
  cmd += " >";
  cmd += quote(dir + "/submit.log");
  cmd += " 2>&1";
  const int st = std::system(cmd.c_str());
  if (st != 0) return "Slurm evaluation " + std::to_string(eval_index) + " failed (" + dir + "/submit.log)";
  rows.clear();
  if (!read_lines(dir + "/rows.csv", rows) || rows.size() != n) {
    return "Slurm evaluation " + std::to_string(eval_index) + ": " + dir + "/rows.csv does not hold " +
           std::to_string(n) + " rows";
  }
  return {};
}

int slurm_worker_main(int argc, char** argv) {
  // argv[0] = "--slurm-worker"
  if (argc < 8) return worker_usage();
  const char* prog = "wmr-tune --slurm-worker";
  unsigned long long ci = 0, seed = 0, n = 0;
  if (!util::take_uint(prog, "CI", argv[1], 0, 1000, ci) || !util::take_uint(prog, "SEED", argv[2], 0, ~0ULL, seed) ||
      !util::take_uint(prog, "N", argv[3], 1, 100000, n)) {
    return 2;
  }
  GainOverrides g;
  for (int i = 0; i < 4; ++i) {
    const std::string v = argv[4 + i];
    if (v == "-") continue;
    char* end = nullptr;
    g.value[i] = std::strtod(v.c_str(), &end);
    if (end == v.c_str() || *end != '\0' || !(g.value[i] > 0.0)) {
      std::fprintf(stderr, "%s: G%d: '%s' is not a positive number\n", prog, i, v.c_str());
      return 2;
    }
    g.set[i] = true;
  }
  std::vector<std::string> rest(argv + 8, argv + argc);
  if (!rest.empty() && rest[0] == "merge") {
    if (rest.size() < 4 || rest[1] != "--out") return worker_usage();
    std::vector<std::string> byrun(n);
    for (std::size_t d = 3; d < rest.size(); ++d) {
      std::vector<std::string> lines;
      if (!read_lines(rest[d] + "/rows.csv", lines)) {
        std::fprintf(stderr, "%s: cannot read %s/rows.csv\n", prog, rest[d].c_str());
        return 1;
      }
      for (const std::string& l : lines) {
        unsigned long long r = 0;
        if (!run_of(l, r) || r >= n || !byrun[r].empty()) {
          std::fprintf(stderr, "%s: %s/rows.csv: a foreign or repeated row\n", prog, rest[d].c_str());
          return 1;
        }
        byrun[r] = l;
      }
    }
    std::string all;
    for (unsigned long long r = 0; r < n; ++r) {
      if (byrun[r].empty()) {
        std::fprintf(stderr, "%s: run %llu is missing\n", prog, r);
        return 1;
      }
      all += byrun[r] + "\n";
    }
    return write_file(rest[2] + "/rows.csv", all) ? 0 : 1;
  }
  // SPEC --shard I/N --out DIR [-j J]
  if (rest.size() != 5 && rest.size() != 7) return worker_usage();
  if (rest[1] != "--shard" || rest[3] != "--out" || (rest.size() == 7 && rest[5] != "-j")) return worker_usage();
  unsigned long long si = 0, sn = 0, jobs = 1;
  const std::string shard = rest[2];
  const auto slash = shard.find('/');
  if (slash == std::string::npos ||
      !util::take_uint(prog, "--shard I", shard.substr(0, slash).c_str(), 0, 1000000, si) ||
      !util::take_uint(prog, "--shard N", shard.substr(slash + 1).c_str(), 1, 1000000, sn) || si >= sn) {
    return 2;
  }
  if (rest.size() == 7 && !util::take_uint(prog, "-j", rest[6].c_str(), 1, 1024, jobs)) return 2;
  campaign::CampaignSpec spec;
  const std::string err = campaign::load_campaign_spec(rest[0], spec);
  if (!err.empty()) {
    std::fprintf(stderr, "%s\n", err.c_str());
    return 2;
  }
  if (ci >= spec.controllers.size()) {
    std::fprintf(stderr, "%s: CI %llu: the spec has %zu controllers\n", prog, ci, spec.controllers.size());
    return 2;
  }
  spec.seed = seed;
  apply_gains(spec.controllers[ci].config, g);
  std::vector<unsigned long long> mine;
  for (unsigned long long r = si; r < n; r += sn) mine.push_back(r);
  std::vector<std::string> lines(mine.size()), errors(jobs);
  std::atomic<std::size_t> next{0};
  std::vector<std::thread> pool;
  for (unsigned long long w = 0; w < jobs; ++w) {
    pool.emplace_back([&, w] {
      for (std::size_t k = next.fetch_add(1); k < mine.size(); k = next.fetch_add(1)) {
        std::string e;
        lines[k] = campaign::run_one(spec, mine[k], ci, std::string(), e);
        if (!e.empty()) errors[w] = e;
      }
    });
  }
  for (auto& t : pool) t.join();
  for (const auto& e : errors) {
    if (!e.empty()) {
      std::fprintf(stderr, "%s: %s\n", prog, e.c_str());
      return 1;
    }
  }
  std::string text;
  for (const auto& l : lines) text += l;
  std::error_code ec;
  std::filesystem::create_directories(rest[4], ec);
  if (ec || !write_file(rest[4] + "/rows.csv", text)) {
    std::fprintf(stderr, "%s: cannot write %s/rows.csv\n", prog, rest[4].c_str());
    return 1;
  }
  return 0;
}

}  // namespace wmr::tune
