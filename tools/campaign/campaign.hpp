// wmr-campaign core: draws, one run, runs.csv rows, summary.json, shard manifests (tools/campaign/README.md).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "tools/campaign/campaign_spec.hpp"

namespace wmr::campaign {

// Run i's draws: one value per perturbation (spec order), each from its own stream
// Rng(derive_seed(seed, i, fnv1a64(name))), plus the plant-noise and pose-loss seeds
// (streams "noise" and "pose_loss"). Depends only on (spec, i).
struct RunDraws {
  std::vector<double> values;
  std::uint64_t noise_seed = 0;
  std::uint64_t loss_seed = 0;
};
[[nodiscard]] RunDraws draw_run(const CampaignSpec& spec, std::uint64_t run);

// One closed-loop run of controller c on run i's draws. log_dir non-empty: also DIR/log.csv (streamed)
// and DIR/metrics.json. Returns the runs.csv line (with '\n'); err receives a write error.
[[nodiscard]] std::string run_one(const CampaignSpec& spec, std::uint64_t run, std::size_t controller,
                                  const std::string& log_dir, std::string& err);

[[nodiscard]] std::string runs_csv_header(const CampaignSpec& spec);

// What identifies a set of rows: written as DIR/shard.ini, read back by merge.
struct Manifest {
  std::uint32_t spec_crc32 = 0;
  std::uint32_t robot_fingerprint = 0;  // config::fingerprint of the robot sections
  std::uint64_t seed = 0;
  std::uint64_t runs = 0;  // runs in the whole campaign
  std::string scenario;
  double tf_s = 0.0;
  std::vector<std::string> controllers;
  std::string selection;  // "all", "shard I/N", "run I"
  // The verdict (CampaignSpec): what summary.json's success counts and curves use.
  double tol_m = 0.05;
  double window_s = 126.0;
  double command_limit_V = 24.0;
  std::vector<double> tol_curve_m;
  std::string controller_reset = "observer";  // [supervisor] controller_reset of the robot configuration
};
[[nodiscard]] Manifest manifest_of(const CampaignSpec& spec, const std::string& selection);
[[nodiscard]] std::string format_manifest(const Manifest& m);
[[nodiscard]] std::string read_manifest(const std::string& path, Manifest& out);  // "" or an error

// summary.json, streamed: header(first line of runs.csv), then add(line) for every row in file order, then
// json(). Memory O(1) in the number of rows (counts and QuantileSketch per figure), so a 10^7-run campaign
// summarises in the same memory as a 10-run one; fed the same rows in the same order it gives the same
// bytes (a merged set as a single run). Errors (a malformed runs.csv) as "runs.csv:LINE: ...".
class SummaryBuilder {
 public:
  explicit SummaryBuilder(const Manifest& m);
  ~SummaryBuilder();
  SummaryBuilder(const SummaryBuilder&) = delete;
  SummaryBuilder& operator=(const SummaryBuilder&) = delete;
  [[nodiscard]] std::string header(const std::string& line);  // without '\n'
  [[nodiscard]] std::string add(const std::string& line);     // without '\n'
  [[nodiscard]] std::string json(std::string& err) const;
  [[nodiscard]] std::size_t memory_bytes() const;  // the sketches' heap bytes

 private:
  struct PerController;
  Manifest m_;
  std::vector<PerController> per_;
  std::vector<std::string> head_;
  std::vector<long> cols_;
  std::vector<long> curve_cols_;
  std::vector<double> tf_points_;
  std::uint64_t rows_ = 0;
  std::size_t line_no_ = 0;
  bool have_header_ = false;
};

// summary.json from runs.csv text (header + rows), through SummaryBuilder.
[[nodiscard]] std::string summary_json(const Manifest& m, const std::string& runs_csv, std::string& err);

// Wilson score interval (95 %, z = 1.959963984540054) for k successes in n trials; n = 0: [0, 1].
void wilson_interval(std::uint64_t k, std::uint64_t n, double& lo, double& hi);
// Percentile p in [0, 100] of sorted finite values, linear interpolation (numpy's default); empty: 0.
[[nodiscard]] double percentile(const std::vector<double>& sorted, double p);

}  // namespace wmr::campaign
