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
  std::uint64_t runs = 0;        // runs in the whole campaign
  std::string scenario;
  double tf_s = 0.0;
  std::vector<std::string> controllers;
  std::string selection;         // "all", "shard I/N", "run I"
};
[[nodiscard]] Manifest manifest_of(const CampaignSpec& spec, const std::string& selection);
[[nodiscard]] std::string format_manifest(const Manifest& m);
[[nodiscard]] std::string read_manifest(const std::string& path, Manifest& out);  // "" or an error

// summary.json from runs.csv text (header + rows), so a merged set gives the same bytes as a single run.
// err receives a parse error (a malformed runs.csv).
[[nodiscard]] std::string summary_json(const Manifest& m, const std::string& runs_csv, std::string& err);

// Wilson score interval (95 %, z = 1.959963984540054) for k successes in n trials; n = 0: [0, 1].
void wilson_interval(std::uint64_t k, std::uint64_t n, double& lo, double& hi);
// Percentile p in [0, 100] of sorted finite values, linear interpolation (numpy's default); empty: 0.
[[nodiscard]] double percentile(const std::vector<double>& sorted, double p);

}  // namespace wmr::campaign
