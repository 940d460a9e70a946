#!/bin/bash
# Render a movie with a Slurm job array, one GPU per task: task I renders the I-th contiguous
# block of the output frames (hv-render reads SLURM_ARRAY_TASK_ID and _MIN/_MAX itself) and
# writes stats.shard_I_of_N.json; movie.sbatch, run after every task succeeded, merges the
# stats, checks that every frame exists and makes the movie (docs/cluster.md).
#
#   jid=$(sbatch --parsable --array=0-7 scripts/slurm/render-array.sbatch run.hvs shot.toml out)
#   sbatch --dependency=afterok:$jid scripts/slurm/movie.sbatch out 24
#
# A failed task is rerun alone (frames already there are kept); an array of that one task is
# task 0 of 1 to Slurm, so HV_SHARDS gives the count of the first run:
#   sbatch --array=3 --export=ALL,HV_SHARDS=8 scripts/slurm/render-array.sbatch run.hvs shot.toml out
#SBATCH --job-name=hv-render
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=8
#SBATCH --gpus-per-task=1
#SBATCH --mem=64G
#SBATCH --time=02:00:00
#SBATCH --output=hv-render-%A_%a.log
set -euo pipefail
store=${1:?usage: render-array.sbatch STORE SCENE OUTDIR}
scene=${2:?usage: render-array.sbatch STORE SCENE OUTDIR}
out=${3:?usage: render-array.sbatch STORE SCENE OUTDIR}
mkdir -p "$out/frames"
args=("$store" --scene "$scene" -o "$out/frames/f.%04d.exr" --png --stats "$out/stats.json"
      --device cuda -j "${SLURM_CPUS_PER_TASK:-1}" --progress never)
# HV_SHARDS=N: the shard is this task's id of N, whatever the array (a rerun of one task).
[ -n "${HV_SHARDS:-}" ] && args+=(--shard "$SLURM_ARRAY_TASK_ID/$HV_SHARDS")
exec hv-render "${args[@]}"
