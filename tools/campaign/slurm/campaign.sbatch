#!/bin/bash
# campaign.sbatch: one array task = one shard of a wmr-campaign campaign. Submit it with submit.sh (which
# also queues the dependent merge job); by hand:
#   sbatch --array=0-$((N-1)) --cpus-per-task=J campaign.sbatch WMR_CAMPAIGN SPEC OUT N
# Array task i runs `WMR_CAMPAIGN SPEC --shard i/N --out OUT/shard-i -j J`, J = the task's
# --cpus-per-task (SLURM_CPUS_PER_TASK). Paths must be absolute and on a file system every node sees:
# Slurm runs a copy of this script from its spool directory.
# The #SBATCH lines are defaults; the options of submit.sh / sbatch override them.
#SBATCH --job-name=wmr-campaign
#SBATCH --cpus-per-task=1
#SBATCH --ntasks=1
#SBATCH --nodes=1
#SBATCH --time=01:00:00
set -euo pipefail
if (($# != 4)); then
  echo "usage: sbatch --array=0-N-1 campaign.sbatch WMR_CAMPAIGN SPEC OUT N" >&2
  exit 2
fi
campaign=$1 spec=$2 out=$3 shards=$4
shard=${SLURM_ARRAY_TASK_ID:?campaign.sbatch: not an array task (sbatch --array=0-$((shards - 1)))}
jobs=${SLURM_CPUS_PER_TASK:-1}
echo "campaign.sbatch: shard $shard/$shards on $(hostname -s), -j $jobs, job ${SLURM_JOB_ID:-?}" >&2
exec "$campaign" "$spec" --shard "$shard/$shards" --out "$out/shard-$shard" -j "$jobs"
