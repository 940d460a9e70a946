#!/usr/bin/env bash
# Sharded preprocessing against one process (issue 21, docs/cluster.md): the store of SERIES
# made by 1 process, then by N shards at once (--shard I/N, each -j THREADS), for each N given;
# prints the wall time, the CPU time (user + system of all processes), the share of the ideal
# (T1 / N / TN) and checks that every sharded store equals the single-process one, file for
# file. Run it niced on a shared machine:
#   nice -n 10 bench/preprocess_shards.sh SERIES.pvd OUTDIR "1 2 4" [THREADS] [hv-preprocess flags]
set -euo pipefail
series=${1:?usage: preprocess_shards.sh SERIES OUTDIR "1 2 4" [THREADS] [flags]}
out=${2:?}
counts=${3:-"1 2 4"}
threads=${4:-1}
shift $(( $# < 4 ? $# : 4 ))
bin=${HV_BIN_DIR:-$(dirname "$0")/../build/bin}
mkdir -p "$out"
t1=""
for n in $counts; do
  store="$out/shards$n.hvs"
  rm -rf "$store"
  start=$(date +%s.%N)
  cpu_before=$(awk '{print $14+$15+$16+$17}' /proc/$$/stat)
  pids=()
  for ((i = 0; i < n; i++)); do
    shard=()
    [ "$n" -gt 1 ] && shard=(--shard "$i/$n")
    "$bin/hv-preprocess" "$series" -o "$store" -q --progress never -j "$threads" "${shard[@]}" "$@" &
    pids+=($!)
  done
  for p in "${pids[@]}"; do wait "$p"; done
  end=$(date +%s.%N)
  # Children's CPU (cutime + cstime) of this shell, in clock ticks.
  cpu_after=$(awk '{print $14+$15+$16+$17}' /proc/$$/stat)
  ticks=$(getconf CLK_TCK)
  wall=$(echo "$end - $start" | bc -l)
  cpu=$(echo "($cpu_after - $cpu_before) / $ticks" | bc -l)
  [ -z "$t1" ] && t1=$wall
  share=$(echo "$t1 / $n / $wall" | bc -l)
  same="-"
  if [ "$n" -gt 1 ] && [ -d "$out/shards1.hvs" ]; then
    same=$(diff -r -q "$out/shards1.hvs" "$store" >/dev/null && echo identical || echo DIFFERENT)
  fi
  printf "shards %d: wall %.2f s, CPU %.2f s, share of ideal %.2f, store %s\n" "$n" "$wall" "$cpu" "$share" "$same"
done
