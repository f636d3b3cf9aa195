#!/usr/bin/env bash
# The same drapes through two depth cameras: a held-out test set (garment families and cloths
# drawn from the test shell, 30 random poses a grasp, the paper's labels) generated twice with
# one seed, once through a Kinect v1 (640 × 480, 525 px) and once through a RealSense D435
# (848 × 480, 87° horizontal field of view) — the drapes are the same, shard for shard — and
# MODEL scored on each with the frames' own CameraInfo. Prints the two Table II / grasp point
# lines; the reports are in OUT/report-kinect and OUT/report-d435.
#   scripts/camera-transfer.sh MODEL [OUT]     (EDGE, default 0.03, must be the model's; SEED, default 410)
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$HOME/.cache/drape/target}
model=${1:?usage: scripts/camera-transfer.sh MODEL [OUT]}
out=${2:-out/camera-transfer}
edge=${EDGE:-0.03}; seed=${SEED:-410}
if [[ -z "${DRAPE_BIN:-}" ]]; then
  cargo build --release --bin drape
fi
bin=${DRAPE_BIN:-$CARGO_TARGET_DIR/release/drape}
for cam in kinect d435; do
  "$bin" generate --garments sweater,jeans,shorts --edge-length "$edge" --sensor kinect --vary test \
    --views random:30 --seed "$seed" --camera "$cam" --out "$out/test-$cam"
done
for cam in kinect d435; do
  "$bin" eval --model "$model" --model-only --test "$out/test-$cam" --out "$out/report-$cam" |
    sed "s/^/$cam: /" | grep "Table II"
done
