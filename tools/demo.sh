#!/usr/bin/env bash
# The README's main job: renders the built-in phantom (Lee Perry-Smith head, pet4 rig, clinical
# motion) on first use, tracks it, prints every pose live, and ends with the accuracy against
# ground truth. Installs and builds what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/build.sh >/dev/null
BIN=${BUILD_DIR:-build}/bin
RIG=${RIG:-pet4}
MOTION=${MOTION:-clinical}
FRAMES=${FRAMES:-60}
DATA=data-cache/demo-$RIG-$MOTION-$FRAMES
if [ ! -f "$DATA/head_groundtruth/data.csv" ]; then
  echo "headtrack demo: rendering the phantom replay into $DATA (first use only)" >&2
  rm -rf "$DATA"
  "$BIN/headtrack-sim" --rig "$RIG" --motion "$MOTION" --frames "$FRAMES" --seed 1 --out "$DATA"
fi
"$BIN/headtrack-process" --dataset "$DATA" --out "$DATA/poses.csv" --print-poses
"$BIN/headtrack-eval" --dataset "$DATA" --poses "$DATA/poses.csv" --plot "$DATA/accuracy.png"
echo "headtrack demo: accuracy plot in $DATA/accuracy.png" >&2
