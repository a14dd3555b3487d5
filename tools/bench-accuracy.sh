#!/usr/bin/env bash
# Accuracy over several seeds: renders one sequence per seed (cached in data-cache/bench/), tracks
# each with headtrack-process and scores it with headtrack-eval (brain RMSE, Kyme 2018 eq. 1),
# then prints per-seed figures and the median and mean. With --baseline-set (or --baseline-bin)
# every seed is also tracked by the baseline, side by side, with the per-seed ratio and its
# median: a change is judged on fresh seeds, not on the few sequences it was developed on.
#
# Usage: tools/bench-accuracy.sh [--rig mri2|pet4] [--motion M] [--frames N] [--seeds "1 2 3"]
#          [--set key=value]... [--baseline-set key=value]... [--baseline-bin PATH]
#          [--bin DIR] [-- extra headtrack-sim options]
# Example: tools/bench-accuracy.sh --rig mri2 --motion robot-steps-rot --frames 24 \
#            --seeds "41 42 43 44 45" --baseline-set pose.measured_template_precision=false
set -euo pipefail
cd "$(dirname "$0")/.."
. tools/bench-lib.sh
RIG=mri2 MOTION=clinical FRAMES=60 SEEDS="31 32 33 34 35"
BIN=build/bin BASE_BIN=""
SETS=() BASE_SETS=() SIM_EXTRA=()
while [ $# -gt 0 ]; do
  case "$1" in
    --rig) RIG=$2; shift 2 ;;
    --motion) MOTION=$2; shift 2 ;;
    --frames) FRAMES=$2; shift 2 ;;
    --seeds) SEEDS=$2; shift 2 ;;
    --set) SETS+=(--set "$2"); shift 2 ;;
    --baseline-set) BASE_SETS+=(--set "$2"); shift 2 ;;
    --baseline-bin) BASE_BIN=$2; shift 2 ;;
    --bin) BIN=$2; shift 2 ;;
    --) shift; SIM_EXTRA=("$@"); break ;;
    *) echo "bench-accuracy.sh: unknown option $1" >&2; exit 64 ;;
  esac
done
for tool in headtrack-sim headtrack-process headtrack-eval; do
  [ -x "$BIN/$tool" ] || { echo "bench-accuracy.sh: $BIN/$tool not built (tools/build.sh)" >&2; exit 1; }
done
BASELINE=0
if [ ${#BASE_SETS[@]} -gt 0 ] || [ -n "$BASE_BIN" ]; then BASELINE=1; fi
[ -n "$BASE_BIN" ] || BASE_BIN=$BIN/headtrack-process
[ -x "$BASE_BIN" ] || { echo "bench-accuracy.sh: baseline $BASE_BIN is not executable" >&2; exit 1; }

TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
tag=$(printf '%s' "${SIM_EXTRA[*]:-}" | md5sum | cut -c1-8)

# track PROCESS_BIN DATASET OUT [--set ...]: prints "rmse tracked fps"
track() {
  local bin=$1 data=$2 out=$3
  shift 3
  "$bin" --dataset "$data" --out "$out.csv" --quiet "$@" > "$out.log" 2>&1 ||
    { echo "bench-accuracy.sh: headtrack-process failed on $data, see below" >&2; cat "$out.log" >&2; exit 1; }
  local rmse tracked fps
  rmse=$("$BIN/headtrack-eval" --dataset "$data" --poses "$out.csv" | sed -n 's/.*global \([0-9.]*\) mm.*/\1/p' | head -1)
  tracked=$(sed -n 's/.*tracked \([0-9.]*\) %.*/\1/p' "$out.log" | head -1)
  fps=$(sed -n 's/^speed: \([0-9.]*\) frame sets.*/\1/p' "$out.log" | head -1)
  echo "${rmse:-nan} ${tracked:-nan} ${fps:-nan}"
}

# Per-seed columns: ours, then the baseline's and the ratio.
col_rmse=() col_tracked=() col_fps=() col_brmse=() col_btracked=() col_bfps=() col_ratio=()
printf '%-6s %10s %9s %7s' seed rmse_mm tracked fps
[ "$BASELINE" = 1 ] && printf ' | %10s %9s %7s | %6s' base_rmse tracked fps ratio
printf '\n'
for seed in $SEEDS; do
  data=data-cache/bench/$RIG-$MOTION-$FRAMES-s$seed-$tag
  if [ ! -f "$data/sim.yaml" ]; then
    rm -rf "$data"
    "$BIN/headtrack-sim" --rig "$RIG" --motion "$MOTION" --frames "$FRAMES" --seed "$seed" \
      --out "$data" --quiet "${SIM_EXTRA[@]}"
  fi
  res=$(track "$BIN/headtrack-process" "$data" "$TMP/new$seed" "${SETS[@]}")
  read -r rmse tracked fps <<< "$res"
  printf '%-6s %10s %9s %7s' "$seed" "$rmse" "$tracked" "$fps"
  col_rmse+=("$rmse") col_tracked+=("$tracked") col_fps+=("$fps")
  if [ "$BASELINE" = 1 ]; then
    res=$(track "$BASE_BIN" "$data" "$TMP/base$seed" "${BASE_SETS[@]}")
    read -r brmse btracked bfps <<< "$res"
    ratio=$(awk -v a="$rmse" -v b="$brmse" 'BEGIN { if (b > 0) printf "%.3f", a / b; else print "nan" }')
    printf ' | %10s %9s %7s | %6s' "$brmse" "$btracked" "$bfps" "$ratio"
    col_brmse+=("$brmse") col_btracked+=("$btracked") col_bfps+=("$bfps") col_ratio+=("$ratio")
  fi
  printf '\n'
done
# summary NAME STAT: one row, STAT (median or mean, tools/bench-lib.sh) of each column.
summary() {
  local stat=$2
  printf '%-6s %10.3f %9.1f %7.2f' "$1" "$($stat "${col_rmse[@]}")" "$($stat "${col_tracked[@]}")" "$($stat "${col_fps[@]}")"
  if [ "$BASELINE" = 1 ]; then
    printf ' | %10.3f %9.1f %7.2f | %6.3f' "$($stat "${col_brmse[@]}")" "$($stat "${col_btracked[@]}")" \
      "$($stat "${col_bfps[@]}")" "$($stat "${col_ratio[@]}")"
  fi
  printf '\n'
}
summary median median
summary mean mean
desc="$RIG $MOTION, $FRAMES frames, seeds $SEEDS, $(nproc) cores; tracked with: ${SETS[*]:-defaults}"
[ "$BASELINE" = 1 ] && desc="$desc; baseline $BASE_BIN with: ${BASE_SETS[*]:-defaults}"
echo "$desc"
