#!/bin/bash
# slurm_campaign_check.sh WMR_CAMPAIGN SPEC SUBMIT_SH [SHARDS]: the CTest campaign_slurm, run inside the
# private cluster of slurm_cluster.sh (SLURM_CONF set):
#   1. the local reference: WMR_CAMPAIGN SPEC --out REF -j 1;
#   2. SUBMIT_SH --wait --shards SHARDS (default 3): the array job + the dependent merge job;
#      the merged runs.csv and summary.json must equal REF's byte for byte;
#   3. the dependency really guards the merge: with a wrapper that fails shard 1, submit.sh --wait must exit
#      non-zero and no merged runs.csv may appear.
# Exit 0 ok, 1 a check failed.
set -uo pipefail
campaign=$1 spec=$2 submit=$3 shards=${4:-3}
fail() { echo "FAIL: slurm_campaign_check.sh: $*" >&2; exit 1; }
[[ -n "${SLURM_CONF:-}" ]] || fail "SLURM_CONF is not set: run me through slurm_cluster.sh"
work=$(mktemp -d /tmp/wmr-slurm-check.XXXXXX)
trap 'rm -rf "$work"' EXIT
t0=$(date +%s.%N)

"$campaign" "$spec" --out "$work/ref" -j 1 2>"$work/ref.err" || { cat "$work/ref.err" >&2; fail "local run failed"; }
t1=$(date +%s.%N)
"$submit" --wait --shards "$shards" --cpus-per-task 1 --time 00:10:00 --campaign "$campaign" "$spec" "$work/slurm" ||
  { tail -n 20 "$work"/slurm/slurm/*.out >&2; fail "submit.sh --wait exited $?"; }
t2=$(date +%s.%N)
for f in runs.csv summary.json; do
  [[ -s "$work/ref/$f" ]] || fail "the local run wrote no $f"
  cmp "$work/ref/$f" "$work/slurm/$f" || { diff "$work/ref/$f" "$work/slurm/$f" | head -n 10 >&2;
    fail "$f of the Slurm run differs from the local run"; }
done
for ((i = 0; i < shards; ++i)); do
  [[ -s "$work/slurm/shard-$i/runs.csv" ]] || fail "no shard-$i/runs.csv: the array did not run $shards shards"
done
rows=$(($(wc -l <"$work/ref/runs.csv") - 1))
echo "slurm_campaign_check.sh: $shards shards via sbatch, merged == local ($rows rows): ok" >&2

cat >"$work/failing-campaign" <<WRAP
#!/bin/bash
# wmr-campaign, except that shard 1 fails (the merge must then never run).
for a in "\$@"; do [[ "\$a" == 1/* ]] && { echo "failing shard 1 on purpose" >&2; exit 3; }; done
exec "$campaign" "\$@"
WRAP
chmod +x "$work/failing-campaign"
if "$submit" --wait --shards "$shards" --time 00:10:00 --campaign "$work/failing-campaign" "$spec" "$work/failing" \
  2>"$work/failing.err"; then
  cat "$work/failing.err" >&2
  fail "submit.sh --wait exited 0 although shard 1 failed"
fi
[[ ! -e "$work/failing/runs.csv" ]] || fail "the merge ran although shard 1 failed"
t3=$(date +%s.%N)
awk -v a="$t0" -v b="$t1" -v c="$t2" -v d="$t3" 'BEGIN { printf "slurm_campaign_check.sh: a failed shard \
cancels the merge: ok (local %.1f s, sbatch %.1f s, failing shard %.1f s)\n", b - a, c - b, d - c }' >&2
