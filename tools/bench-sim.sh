#!/usr/bin/env bash
# Benchmarks headtrack-sim: renders FRAMES frame sets of RIG (default 60 pet4 laser) RUNS times
# and prints the median rendering rate (frame sets/s, start-up excluded) and the median rate
# including start-up. Usage: tools/bench-sim.sh [--rig pet4|mri2] [--frames N] [--runs N]
#                                               [--threads N] [-- extra headtrack-sim options]
set -euo pipefail
cd "$(dirname "$0")/.."
. tools/bench-lib.sh
RIG=pet4 FRAMES=60 RUNS=3 THREADS=0 MOTION=laser
BIN=${HEADTRACK_SIM:-}
EXTRA=()
while [ $# -gt 0 ]; do
  case "$1" in
    --rig) RIG=$2; shift 2 ;;
    --frames) FRAMES=$2; shift 2 ;;
    --runs) RUNS=$2; shift 2 ;;
    --threads) THREADS=$2; shift 2 ;;
    --motion) MOTION=$2; shift 2 ;;
    --bin) BIN=$2; shift 2 ;;
    --) shift; EXTRA=("$@"); break ;;
    *) echo "bench-sim.sh: unknown option $1" >&2; exit 64 ;;
  esac
done
if [ -z "$BIN" ]; then
  for cand in build-sim/bin/headtrack-sim build/bin/headtrack-sim; do
    [ -x "$cand" ] && BIN=$cand && break
  done
fi
[ -n "$BIN" ] && [ -x "$BIN" ] || { echo "bench-sim.sh: headtrack-sim not built (set HEADTRACK_SIM or --bin)" >&2; exit 1; }

TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
rates=() totals=()
for i in $(seq 1 "$RUNS"); do
  out="$TMP/run$i"
  start=$(date +%s.%N)
  "$BIN" --rig "$RIG" --motion "$MOTION" --frames "$FRAMES" --seed "$i" --threads "$THREADS" \
    --out "$out" --quiet "${EXTRA[@]}"
  end=$(date +%s.%N)
  rate=$(sed -n 's/^ *frame_sets_per_s: *//p' "$out/sim.yaml")
  total=$(awk -v f="$FRAMES" -v a="$start" -v b="$end" 'BEGIN { printf "%.2f", f / (b - a) }')
  echo "run $i: $rate frame sets/s rendering, $total frame sets/s including start-up"
  rates+=("$rate") totals+=("$total")
  rm -rf "$out"
done
echo "$RIG $MOTION, $FRAMES frames x $RUNS runs, $(nproc) cores: median $(printf %.2f "$(median "${rates[@]}")") frame sets/s" \
     "(start-up included: $(printf %.2f "$(median "${totals[@]}")"))"
