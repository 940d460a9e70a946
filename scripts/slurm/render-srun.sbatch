#!/bin/bash
# One job of several tasks instead of an array: srun starts one hv-render per task (each reads
# SLURM_PROCID/SLURM_STEP_NUM_TASKS for its block of frames and SLURM_LOCALID for its GPU
# unless --gpus-per-task already gave it one), then the stats are merged and the movie made in
# the same job once every task succeeded.
#
#   sbatch scripts/slurm/render-srun.sbatch run.hvs shot.toml out
#SBATCH --job-name=hv-render-srun
#SBATCH --nodes=2
#SBATCH --ntasks-per-node=4
#SBATCH --gpus-per-node=4
#SBATCH --cpus-per-task=8
#SBATCH --time=02:00:00
#SBATCH --output=hv-render-srun-%j.log
set -euo pipefail
store=${1:?usage: render-srun.sbatch STORE SCENE OUTDIR}
scene=${2:?usage: render-srun.sbatch STORE SCENE OUTDIR}
out=${3:?usage: render-srun.sbatch STORE SCENE OUTDIR}
mkdir -p "$out/frames"
srun hv-render "$store" --scene "$scene" -o "$out/frames/f.%04d.exr" --png \
  --stats "$out/stats.json" --device cuda -j "$SLURM_CPUS_PER_TASK" --progress never
# The batch script itself is one process: hv-render --merge-stats reads no shard.
hv-render --merge-stats "$out/stats.json"
ffmpeg -y -loglevel error -framerate 24 -i "$out/frames/f.%04d.png" \
  -c:v libx264 -pix_fmt yuv420p -crf 18 "$out/movie.mp4"
