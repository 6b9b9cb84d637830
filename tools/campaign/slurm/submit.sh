#!/bin/bash
# submit.sh: run a wmr-campaign campaign as a Slurm array job (one array task per shard, campaign.sbatch),
# then a merge job that starts only when every shard succeeded (--dependency=afterok:ARRAY_JOB,
# merge.sbatch). The merged OUT/runs.csv and OUT/summary.json equal those of one local
# `wmr-campaign SPEC --out OUT` byte for byte (tests/campaign: CTest campaign_slurm checks it).
#
#   submit.sh [options] SPEC OUT
#     --shards N          array tasks (default 4); pick N so one shard runs a few minutes at least
#     --cpus-per-task J   cores per shard, passed to wmr-campaign as -j J (default 1)
#     --partition P       Slurm partition (default: the cluster's default partition)
#     --time T            time limit per shard, sbatch format (default 01:00:00)
#     --merge-time T      time limit of the merge job (default 00:15:00)
#     --account A         Slurm account, when the cluster wants one
#     --campaign PATH     the wmr-campaign binary (default $WMR_CAMPAIGN, else `wmr-campaign` on PATH)
#     --sbatch-arg ARG    one more sbatch option for both jobs (repeatable), e.g. --sbatch-arg=--qos=short
#     --wait              return only when the merge job ended; exit status 0 only when it COMPLETED (a
#                         failed shard cancels the merge: --kill-on-invalid-dep=yes; then exit 1)
#
# On a real cluster: OUT, SPEC and the binary must be on a shared file system (same path on every node);
# wmr-campaign is a static-enough host binary built with `cmake --preset release` on the cluster's OS.
# Example (40 shards of 4 cores, 2 hours each):
#   tools/campaign/slurm/submit.sh --shards 40 --cpus-per-task 4 --partition compute --time 02:00:00 \
#     --campaign $PWD/build/release/tools/campaign/wmr-campaign campaigns/paper-robustness/spec.ini \
#     /scratch/$USER/paper-robustness
# Slurm's logs go to OUT/slurm/ (campaign-JOB_TASK.out, merge-JOB.out). Prints the two job ids.
set -euo pipefail

die() { echo "submit.sh: $*" >&2; exit 2; }
shards=4 cpus=1 partition="" time_limit=01:00:00 merge_time=00:15:00 account="" wait=0
campaign=${WMR_CAMPAIGN:-}
extra=()
positional=()
while (($#)); do
  case "$1" in
    --shards) shards=${2:?}; shift 2 ;;
    --shards=*) shards=${1#*=}; shift ;;
    --cpus-per-task) cpus=${2:?}; shift 2 ;;
    --cpus-per-task=*) cpus=${1#*=}; shift ;;
    --partition) partition=${2:?}; shift 2 ;;
    --partition=*) partition=${1#*=}; shift ;;
    --time) time_limit=${2:?}; shift 2 ;;
    --time=*) time_limit=${1#*=}; shift ;;
    --merge-time) merge_time=${2:?}; shift 2 ;;
    --merge-time=*) merge_time=${1#*=}; shift ;;
    --account) account=${2:?}; shift 2 ;;
    --account=*) account=${1#*=}; shift ;;
    --campaign) campaign=${2:?}; shift 2 ;;
    --campaign=*) campaign=${1#*=}; shift ;;
    --sbatch-arg) extra+=("${2:?}"); shift 2 ;;
    --sbatch-arg=*) extra+=("${1#*=}"); shift ;;
    --wait) wait=1; shift ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed -e '$d' -e 's/^# \{0,1\}//'; exit 0 ;;
    -*) die "unknown option '$1' (--help)" ;;
    *) positional+=("$1"); shift ;;
  esac
done
((${#positional[@]} == 2)) || die "usage: submit.sh [options] SPEC OUT (--help)"
[[ "$shards" =~ ^[1-9][0-9]{0,4}$ ]] || die "--shards: an integer in [1, 99999], not '$shards'"
[[ "$cpus" =~ ^[1-9][0-9]{0,3}$ ]] || die "--cpus-per-task: an integer in [1, 9999], not '$cpus'"
if [[ -z "$campaign" ]]; then campaign=$(command -v wmr-campaign) || die "no wmr-campaign: --campaign PATH"; fi
[[ -x "$campaign" ]] || die "--campaign: '$campaign' is not an executable"
spec=$(realpath -e "${positional[0]}") || die "no campaign spec '${positional[0]}'"
campaign=$(realpath -e "$campaign")
mkdir -p "${positional[1]}/slurm"
out=$(realpath -e "${positional[1]}")
here=$(dirname "$(realpath -e "$0")")

common=(--parsable --chdir="$out")
[[ -n "$partition" ]] && common+=(--partition="$partition")
[[ -n "$account" ]] && common+=(--account="$account")
common+=("${extra[@]}")

array_job=$(sbatch "${common[@]}" --array="0-$((shards - 1))" --cpus-per-task="$cpus" --time="$time_limit" \
  --output="$out/slurm/campaign-%A_%a.out" "$here/campaign.sbatch" "$campaign" "$spec" "$out" "$shards")
array_job=${array_job%%;*}
echo "submit.sh: array job $array_job ($shards shards x $cpus cpus)" >&2

merge=(sbatch "${common[@]}" --dependency="afterok:$array_job" --kill-on-invalid-dep=yes --time="$merge_time"
  --output="$out/slurm/merge-%j.out")
if ((wait)); then
  # sbatch --wait prints the job id first, then blocks; its exit status is the job's.
  set +e
  merge_job=$("${merge[@]}" --wait "$here/merge.sbatch" "$campaign" "$out" "$shards")
  rc=$?
  set -e
  merge_job=${merge_job%%;*}
  # A merge job cancelled because a shard failed never ran, and sbatch --wait then exits 0: ask for the
  # job's final state (kept by slurmctld for MinJobAge, 300 s by default).
  state=$(scontrol show job -o "$merge_job" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p')
  if ((rc == 0)) && [[ -n "$state" && "$state" != COMPLETED ]]; then rc=1; fi
  echo "submit.sh: merge job $merge_job: ${state:-state unknown}, exit $rc" >&2
  if ((rc != 0)); then
    echo "submit.sh: the merge job failed or was cancelled (exit $rc); shard logs in $out/slurm/" >&2
  fi
  exit "$rc"
fi
merge_job=$("${merge[@]}" "$here/merge.sbatch" "$campaign" "$out" "$shards")
echo "submit.sh: merge job ${merge_job%%;*} (after array job $array_job)" >&2
echo "$array_job ${merge_job%%;*}"
