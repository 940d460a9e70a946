#!/bin/bash
# Preprocess a series into one store on a shared filesystem with a Slurm job array: task I of
# the array writes shard I of the steps (hv-preprocess reads SLURM_ARRAY_TASK_ID and _MIN/_MAX
# itself), and the last task to finish writes the manifest (docs/cluster.md).
#
#   sbatch --array=0-15 scripts/slurm/preprocess-array.sbatch /shared/case/series.pvd /shared/run.hvs
#
# A task that failed is rerun alone, keeping the chunks it finished; an array of that one task
# is task 0 of 1 to Slurm, so HV_SHARDS gives the count of the first run:
#   sbatch --array=7 --export=ALL,HV_SHARDS=16,HV_RESUME=1 scripts/slurm/preprocess-array.sbatch ...
# `hv-preprocess --finalize -o STORE` says which shards are still missing.
#SBATCH --job-name=hv-preprocess
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=8
#SBATCH --mem=32G
#SBATCH --time=04:00:00
#SBATCH --output=hv-preprocess-%A_%a.log
set -euo pipefail
series=${1:?usage: sbatch --array=0-N preprocess-array.sbatch SERIES STORE}
store=${2:?usage: sbatch --array=0-N preprocess-array.sbatch SERIES STORE}
args=("$series" -o "$store" -j "${SLURM_CPUS_PER_TASK:-1}" --progress never)
# HV_SHARDS=N: the shard is this task's id of N, whatever the array (a rerun of one task).
[ -n "${HV_SHARDS:-}" ] && args+=(--shard "$SLURM_ARRAY_TASK_ID/$HV_SHARDS")
[ -n "${HV_RESUME:-}" ] && args+=(--resume)
exec hv-preprocess "${args[@]}"
