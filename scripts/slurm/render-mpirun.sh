#!/bin/bash
# Without Slurm: Open MPI's mpirun starts N hv-render processes on this host (or on a
# --hostfile's hosts); each reads OMPI_COMM_WORLD_RANK/SIZE for its block of frames and
# OMPI_COMM_WORLD_LOCAL_RANK for its GPU. hv links no MPI; mpirun only launches.
#
#   scripts/slurm/render-mpirun.sh 4 run.hvs shot.toml out [--device cuda]
# As root (containers, CI) Open MPI needs --allow-run-as-root; --oversubscribe allows more
# ranks than cores.
set -euo pipefail
ranks=${1:?usage: render-mpirun.sh RANKS STORE SCENE OUTDIR [hv-render flags]}
store=${2:?}; scene=${3:?}; out=${4:?}
shift 4
mkdir -p "$out/frames"
extra=()
[ "$(id -u)" -eq 0 ] && extra+=(--allow-run-as-root)
mpirun --oversubscribe "${extra[@]}" -np "$ranks" \
  hv-render "$store" --scene "$scene" -o "$out/frames/f.%04d.png" --stats "$out/stats.json" \
  --progress never "$@"
hv-render --merge-stats "$out/stats.json"
