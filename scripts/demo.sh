#!/usr/bin/env bash
# The README's first command: builds drape (release) and runs its main job on the built-in
# garments, needing only the Rust toolchain (rendering falls back to the CPU without a GPU):
#   1. drapes the paper's three garments at one grasp point label each (coarse 3 cm mesh, so it
#      takes minutes, not hours, on a laptop CPU) and writes PLY/OBJ + drape statistics;
#   2. runs the recognition pipeline end to end — generate, train, evaluate on an unseen noisy
#      test set, write the report — on synthetic stand-in shapes (`drape demo --synthetic`),
#      because a draped dataset of several labels per garment still takes hours on 2 cores.
#      `drape demo` without --synthetic runs the same on real drapes.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$HOME/.cache/drape/target}
cargo build --release --bin drape
bin="$CARGO_TARGET_DIR/release/drape"
out=${1:-out/demo}
for g in "sweater 1" "jeans 1" "shorts 10"; do
  set -- $g
  "$bin" drape --garment "$1" --label "$2" --edge-length 0.03 --out "$out/drapes"
done
"$bin" demo --synthetic --out "$out"
echo "demo: drapes in $out/drapes, report in $out/report/report.md"
