#!/usr/bin/env bash
# The README's first command: builds drape (release) and runs its main job on the built-in
# garments, needing only the Rust toolchain (rendering falls back to the CPU without a GPU):
# `drape demo` drapes the paper's three garments at 6 grasp point labels each (3 cm meshes),
# photographs every drape with the 90-camera dome (ideal sensor) and, as an unseen test set,
# drapes them again with another seed and ±30 % material, captured rotating with the Kinect
# sensor model; then trains the two-layer model, evaluates it and writes the Markdown report
# (Tables I–III, Fig. 7). About 1–2 minutes on 2 cores after the build.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$HOME/.cache/drape/target}
cargo build --release --bin drape
bin="$CARGO_TARGET_DIR/release/drape"
out=${1:-out/demo}
"$bin" demo --out "$out"
echo "demo: datasets in $out/dataset and $out/test, model $out/model.drape, report in $out/report/report.md"
