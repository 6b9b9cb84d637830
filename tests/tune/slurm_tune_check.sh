#!/bin/bash
# slurm_tune_check.sh WMR_TUNE: the CTest tune_slurm, run inside the private one-node cluster of
# tests/campaign/slurm_cluster.sh (SLURM_CONF set):
#   1. a local tuning run (a 4-run, 30 s campaign, budget 10, 4 holdout runs, -j 1);
#   2. the same with --slurm 2: every evaluation an array job of 2 shards plus its merge job
#      (tools/campaign/slurm/submit.sh --wait); progress.csv, tuned.ini, runs_before.csv, runs_after.csv and
#      report.md (but its wall-time line) must equal the local run's byte for byte, and each evaluation's
#      shards must have run (OUT/slurm/eval-K/shard-0 and shard-1);
#   3. a submit.sh that fails: wmr-tune --slurm exits 1 and names the evaluation.
# Exit 0 ok, 1 a check failed.
set -uo pipefail
tune=$1
fail() { echo "FAIL: slurm_tune_check.sh: $*" >&2; exit 1; }
[[ -n "${SLURM_CONF:-}" ]] || fail "SLURM_CONF is not set: run me through slurm_cluster.sh"
work=$(mktemp -d /tmp/wmr-slurm-tune.XXXXXX)
trap 'rm -rf "$work"' EXIT
cat >"$work/spec.ini" <<'SPEC'
[campaign]
runs = 4
seed = 7
scenario = s1
tf_s = 30
controllers = sofbc
tol_m = 30
window_s = 10

[perturb]
mc_kg_factor = uniform(0.7, 1.3)
noise_sigma_m = uniform(0, 0.01)
delay_cycles = uniform(0, 1)
SPEC
args=("$work/spec.ini" --budget 10 --runs 4 --holdout-runs 4 -j 1 --no-progress)
t0=$(date +%s.%N)
"$tune" "${args[@]}" --out "$work/local" 2>"$work/local.err" || { cat "$work/local.err" >&2; fail "local run failed"; }
t1=$(date +%s.%N)
"$tune" "${args[@]}" --out "$work/slurm" --slurm 2 --slurm-arg --time=00:10:00 2>"$work/slurm.err" ||
  { cat "$work/slurm.err" >&2; tail -n 20 "$work"/slurm/slurm/eval-*/submit.log >&2; fail "wmr-tune --slurm failed"; }
t2=$(date +%s.%N)
for f in progress.csv tuned.ini runs_before.csv runs_after.csv; do
  [[ -s "$work/local/$f" ]] || fail "the local run wrote no $f"
  cmp "$work/local/$f" "$work/slurm/$f" || { diff "$work/local/$f" "$work/slurm/$f" | head -n 10 >&2;
    fail "$f of the Slurm run differs from the local run"; }
done
cmp <(grep -v "Wall time" "$work/local/report.md") <(grep -v "Wall time" "$work/slurm/report.md") ||
  fail "report.md of the Slurm run differs from the local run (beyond the wall time)"
evals=$(($(wc -l <"$work/local/progress.csv") - 1 + 4))  # the optimiser's evaluations + before/after x 2 seeds
for ((k = 1; k <= evals; ++k)); do
  for i in 0 1; do
    [[ -f "$work/slurm/slurm/eval-$k/shard-$i/rows.csv" ]] || fail "evaluation $k: shard $i did not run through Slurm"
  done
  [[ $(wc -l <"$work/slurm/slurm/eval-$k/rows.csv") -eq 4 ]] || fail "evaluation $k: the merge did not write 4 rows"
done
[[ ! -d "$work/slurm/slurm/eval-$((evals + 1))" ]] || fail "more Slurm evaluations than evaluations"
echo "slurm_tune_check.sh: $evals evaluations as array jobs of 2 shards, files == the local run: ok" >&2

if "$tune" "${args[@]}" --out "$work/failing" --slurm 2 --slurm-submit /bin/false 2>"$work/failing.err"; then
  fail "wmr-tune --slurm exited 0 although submit.sh failed"
fi
grep -q "Slurm evaluation 1 failed" "$work/failing.err" || { cat "$work/failing.err" >&2; fail "no message naming the evaluation"; }
awk -v a="$t0" -v b="$t1" -v c="$t2" 'BEGIN { printf "slurm_tune_check.sh: a failing submit.sh fails the run: ok \
(local %.1f s, Slurm %.1f s)\n", b - a, c - b }' >&2
