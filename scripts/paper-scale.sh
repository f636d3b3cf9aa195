#!/usr/bin/env bash
# The paper-scale experiment: all 115 grasp point labels of the sweater, jeans and shorts (3 cm
# meshes) × the 90-camera dome as the training set; the same labels draped again with another seed
# and ±30 % material, captured rotating (30 views) with the Kinect sensor model as the unseen test
# set; then `drape train` and `drape eval` (Tables I–III, Fig. 7). About 13 minutes on 2 cores
# after the build; ≈ 660 MB on disk. Results of one run: docs/paper-scale/report.md.
# Usage: scripts/paper-scale.sh [OUT_DIR]   (default out/paper; a killed run resumes)
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$HOME/.cache/drape/target}
cargo build --release --bin drape
bin="$CARGO_TARGET_DIR/release/drape"
out=${1:-out/paper}
"$bin" generate --garments sweater,jeans,shorts --edge-length 0.03 --seed 1 --out "$out/dataset"
"$bin" generate --garments sweater,jeans,shorts --edge-length 0.03 --seed 2 --perturb-material 0.3 \
  --sensor kinect --views rotate:30 --out "$out/test"
"$bin" train --data "$out/dataset" --out "$out/model.drape"
"$bin" eval --model "$out/model.drape" --data "$out/dataset" --test "$out/test" --out "$out/report"
echo "paper-scale: report in $out/report/report.md"
