#!/usr/bin/env bash
# The README's main job: headtrackd tracks a replay of the built-in phantom (Lee Perry-Smith head
# rendered by headtrack-sim, pet4 rig, clinical motion; rendered on first use), headtrack-listen
# prints every pose it publishes over UDP live, and headtrack-eval reports the accuracy against
# the ground truth at the end. Installs and builds what is missing.
#
#   RIG=mri2 MOTION=robot-steps-z FRAMES=60 tools/demo.sh   # another phantom
#   SPEED=1 tools/demo.sh    # replay at real-time pace (frames are skipped when the CPU is slow)
set -euo pipefail
cd "$(dirname "$0")/.."
tools/build.sh >/dev/null
BIN=${BUILD_DIR:-build}/bin
RIG=${RIG:-pet4}
MOTION=${MOTION:-clinical}
FRAMES=${FRAMES:-60}
SPEED=${SPEED:-0}   # 0: as fast as the tracker goes, every frame set tracked
PORT=${PORT:-27500}
DATA=data-cache/demo-$RIG-$MOTION-$FRAMES
STATE=data-cache/state
if [ ! -f "$DATA/head_groundtruth/data.csv" ]; then
  echo "headtrack demo: rendering the phantom replay into $DATA (first use only)" >&2
  rm -rf "$DATA"
  "$BIN/headtrack-sim" --rig "$RIG" --motion "$MOTION" --frames "$FRAMES" --seed 1 --out "$DATA"
fi
mkdir -p "$STATE"
rm -f "$STATE/poses.csv"

"$BIN/headtrack-listen" --udp "127.0.0.1:$PORT" --timeout 600 &
LISTEN=$!
trap 'kill $LISTEN 2>/dev/null || true' EXIT

latest_wins=true
[ "$SPEED" = 0 ] && latest_wins=false
"$BIN/headtrackd" --config config/headtrackd.yaml \
  --set replay.dataset="$DATA" --set replay.speed="$SPEED" \
  --set pipeline.latest_frame_wins=$latest_wins \
  --set udp.destinations="[\"127.0.0.1:$PORT\"]" \
  --set shm.name=/headtrack-demo \
  --set pose_log.enabled=true --set pose_log.path=poses.csv \
  --set daemon.state_dir="$STATE" --set daemon.control_socket="$STATE/control.sock" \
  --set daemon.log_status_every_s=5

sleep 0.3
kill -INT $LISTEN 2>/dev/null || true
wait $LISTEN 2>/dev/null || true
trap - EXIT
"$BIN/headtrack-eval" --dataset "$DATA" --poses "$STATE/poses.csv" --plot "$DATA/accuracy.png"
echo "headtrack demo: poses in $STATE/poses.csv, accuracy plot in $DATA/accuracy.png" >&2
