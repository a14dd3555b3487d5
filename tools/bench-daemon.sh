#!/usr/bin/env bash
# Benchmarks headtrackd on a rendered replay: tracked-frame rate, latency from mid-exposure to
# the published pose (p50/p99), peak RSS and the brain RMSE of the poses it published (its pose
# log scored by headtrack-eval), median over REPEATS runs. At real-time pace the sets a run
# tracks depend on timing, so runs differ in accuracy too: compare medians.
#   tools/bench-daemon.sh RIG MOTION FRAMES SPEED [REPEATS] [-- headtrackd options...]
#   SPEED 1 = real-time pace (latest frame wins), 0 = maximum pace (every frame set tracked)
#   e.g. tools/bench-daemon.sh mri2 clinical 120 1 3 -- --set detector.interval=4
set -euo pipefail
cd "$(dirname "$0")/.."
. tools/bench-lib.sh
RIG=${1:-mri2} MOTION=${2:-clinical} FRAMES=${3:-120} SPEED=${4:-1} REPEATS=${5:-3}
EXTRA=()
while [ $# -gt 0 ]; do
  if [ "$1" = -- ]; then shift; EXTRA=("$@"); break; fi
  shift
done
BIN=${BUILD_DIR:-build}/bin
DATA=data-cache/bench-$RIG-$MOTION-$FRAMES
[ -f "$DATA/head_groundtruth/data.csv" ] || "$BIN/headtrack-sim" --rig "$RIG" --motion "$MOTION" --frames "$FRAMES" --seed 1 --out "$DATA" >/dev/null
latest=true; [ "$SPEED" = 0 ] && latest=false
STATE=$(mktemp -d)
trap 'rm -rf "$STATE"' EXIT
rates=() p50s=() p99s=() rss=() tracked=() rmses=()
for i in $(seq "$REPEATS"); do
  /usr/bin/time -f "%M" -o "$STATE/rss" "$BIN/headtrackd" \
    --set replay.dataset="$DATA" --set replay.speed="$SPEED" --set pipeline.latest_frame_wins=$latest \
    --set udp.destinations='["127.0.0.1:9"]' --set shm.name=/headtrack-bench-$$ \
    --set daemon.state_dir="$STATE" --set daemon.control_socket="$STATE/c.sock" \
    --set pose_log.enabled=true --set pose_log.path="$STATE/poses.csv" "${EXTRA[@]}" 2> "$STATE/log"
  line=$(grep "tracked-frame rate" "$STATE/log")
  stop=$(grep "stopped after" "$STATE/log")
  rates+=("$(sed -E 's/.*tracked-frame rate ([0-9.]+).*/\1/' <<<"$line")")
  p50s+=("$(sed -E 's/.*p50 ([0-9.]+) ms, p99.*/\1/' <<<"$line")")
  p99s+=("$(sed -E 's/.*p99 ([0-9.]+) ms, max.*/\1/' <<<"$line")")
  tracked+=("$(sed -E 's/.*\(([0-9]+) ok.*/\1/' <<<"$stop")")
  rss+=("$(cat "$STATE/rss")")
  rmse=$("$BIN/headtrack-eval" --dataset "$DATA" --poses "$STATE/poses.csv" | sed -nE 's/^RMSE.*global ([0-9.]+) mm.*/\1/p')
  rmses+=("${rmse:-nan}")
  rm -f "$STATE"/poses*.csv
  echo "run $i: $line | $(sed -E 's/.*info: //' <<<"$stop") | peak RSS $(cat "$STATE/rss") KiB | brain RMSE ${rmse:-n/a} mm" >&2
done
echo "$RIG $MOTION $FRAMES frames, speed $SPEED, $REPEATS runs (median): $(median "${rates[@]}") tracked poses/s," \
     "latency p50 $(median "${p50s[@]}") ms, p99 $(median "${p99s[@]}") ms, ok poses $(median "${tracked[@]}")," \
     "peak RSS $(( $(median "${rss[@]}") / 1024 )) MiB, brain RMSE $(median "${rmses[@]}") mm (runs: ${rmses[*]})"
