#!/usr/bin/env bash
# The README's first command: builds drape (release) and runs its main job on the built-in
# garments, needing only the Rust toolchain (rendering falls back to the CPU without a GPU):
# `drape demo` runs the paper-scale protocol of scripts/paper-scale.sh at a small scale: the
# paper's three garments at 6 grasp point labels each (3 cm meshes, Kinect sensor model), a
# training set of varied drapes photographed by the 90-camera dome, a validation set (wider
# variation, rotating capture) and a test set (30 random camera poses, label grasps and grasps
# at random points) with other seeds; then trains the two-layer model, scores it on the
# validation set and writes the test report (Tables I–III, Fig. 7). About three minutes on 2 cores
# after the build.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$HOME/.cache/drape/target}
cargo build --release --bin drape
bin="$CARGO_TARGET_DIR/release/drape"
out=${1:-out/demo}
"$bin" demo --out "$out"
echo "demo: datasets in $out/{dataset,validation,test,test-random}, model $out/model.drape, report in $out/report/report.md"
