// wmr-tune --slurm: an objective evaluation's runs as a Slurm array job, through the campaigns' own
// tools/campaign/slurm/submit.sh (one array task per shard, runs i with i % N == I, then a merge job that
// runs only when every shard succeeded). The shards are this binary again (`wmr-tune --slurm-worker ...`,
// called by a two-line wrapper that speaks wmr-campaign's `SPEC --shard I/N --out DIR -j J` and
// `merge --out OUT DIR...`), so each run's row is the one the local evaluation computes, byte for byte.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "firmware/control/tracking_controller.hpp"

namespace wmr::tune {

// The candidate's gains k1, k2 (both wheels), lambda, kd: set[i] false keeps the spec controller's own value.
struct GainOverrides {
  bool set[4] = {false, false, false, false};
  double value[4] = {0.0, 0.0, 0.0, 0.0};
};
void apply_gains(control::ControllerConfig& c, const GainOverrides& g);

struct SlurmOptions {
  unsigned shards = 0;                   // 0: evaluate locally
  std::string submit;                    // submit.sh
  std::vector<std::string> submit_args;  // more options for submit.sh (e.g. --partition=P)
  std::string spec_path;                 // the spec, as the shards read it
  std::string dir;                       // OUT/slurm: one eval-K folder per evaluation
};

// Rows (run_one lines without '\n') of runs 0 .. n-1 of controller ci with seed and the overrides, through
// Slurm. Returns "" or an error.
[[nodiscard]] std::string slurm_rows(const SlurmOptions& o, int eval_index, std::size_t ci, std::uint64_t seed,
                                     std::size_t n, const GainOverrides& g, std::vector<std::string>& rows);

// `wmr-tune --slurm-worker CI SEED N G0 G1 G2 G3` then `SPEC --shard I/N --out DIR -j J` (a shard: DIR/rows.csv)
// or `merge --out OUT DIR...` (OUT/rows.csv, every run once, in run order). Exit 0 ok, 1 error, 2 usage.
int slurm_worker_main(int argc, char** argv);

}  // namespace wmr::tune
