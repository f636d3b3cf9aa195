#!/usr/bin/env bash
# The same bytes for the same seed, as one digest: a small varied dataset (three garments, two
# labels each and dense grasp sites, six views per turn, training variation, 4 cm meshes) made
# by `drape generate`, a small model trained on it and scored on it; the digest covers every
# file of the dataset (manifest included; not the lock, which names its holder) and the report's tables (the model file itself holds
# its training times). A refactoring that keeps behaviour keeps the digest.
#   scripts/same-bytes.sh [OUT_DIR]        (default out/same-bytes; prints the digest)
# DRAPE selects the binary (default: the release build in CARGO_TARGET_DIR).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/same-bytes}
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$HOME/.cache/drape/target}
if [ -z "${DRAPE:-}" ]; then
  cargo build --release --workspace --quiet --bin drape
  DRAPE="$CARGO_TARGET_DIR/release/drape"
fi
rm -rf "$out"
mkdir -p "$out"
"$DRAPE" generate --garments sweater,jeans,shorts --labels 1,2 --grasps labels+dense:0.2 \
  --views rotate:6 --vary train --edge-length 0.04 --seed 5 --out "$out/data" >/dev/null 2>&1
"$DRAPE" train --data "$out/data" --small --seed 3 --out "$out/model.drape" >/dev/null 2>&1
"$DRAPE" eval --model "$out/model.drape" --model-only --test "$out/data" --out "$out/report" \
  >/dev/null 2>&1
(cd "$out" && find data -type f ! -name .drape.lock | LC_ALL=C sort | xargs sha256sum \
  && sha256sum report/table1.csv report/table3.csv report/fig7.csv) > "$out/files.sha256"
echo "$(sha256sum < "$out/files.sha256" | cut -d' ' -f1)  ($(wc -l < "$out/files.sha256") files: $out/files.sha256)"
