#!/bin/bash
# merge.sbatch: the job after the array (submit.sh queues it with --dependency=afterok:ARRAY_JOB): merges
# OUT/shard-0 .. OUT/shard-(N-1) into OUT/runs.csv and OUT/summary.json, the files one local
# `wmr-campaign SPEC --out OUT` gives. Every shard is named (no glob), so a missing one fails the merge.
#SBATCH --job-name=wmr-campaign-merge
#SBATCH --cpus-per-task=1
#SBATCH --ntasks=1
#SBATCH --nodes=1
#SBATCH --time=00:15:00
set -euo pipefail
if (($# != 3)); then
  echo "usage: sbatch merge.sbatch WMR_CAMPAIGN OUT N" >&2
  exit 2
fi
campaign=$1 out=$2 shards=$3
dirs=()
for ((i = 0; i < shards; ++i)); do dirs+=("$out/shard-$i"); done
exec "$campaign" merge --out "$out" "${dirs[@]}"
