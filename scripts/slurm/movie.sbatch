#!/bin/bash
# After the render shards (sbatch --dependency=afterok:JOBID): merge their stats into
# OUTDIR/stats.json, which fails (exit 2, naming them) when a shard's stats or a frame are
# missing, and only then make the movie from the PNG frames.
#
#   sbatch --dependency=afterok:$jid scripts/slurm/movie.sbatch OUTDIR [FRAME_RATE]
#SBATCH --job-name=hv-movie
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=4
#SBATCH --time=00:30:00
#SBATCH --output=hv-movie-%j.log
set -euo pipefail
out=${1:?usage: movie.sbatch OUTDIR [FRAME_RATE]}
rate=${2:-24}
hv-render --merge-stats "$out/stats.json"
ffmpeg -y -loglevel error -framerate "$rate" -i "$out/frames/f.%04d.png" \
  -c:v libx264 -pix_fmt yuv420p -crf 18 "$out/movie.mp4"
echo "$out/movie.mp4"
