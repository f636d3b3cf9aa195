#!/usr/bin/env bash
# Which mesh resolution to train on, chosen on validation against its cost: the training set of
# scripts/paper-scale.sh (seed 101, 2 drapes per label, `--vary train`, dome, Kinect) made at
# each edge length, a model trained on each with the validation's choice of hyperparameters
# (docs/paper-scale/chosen.json), and each scored on validation sets made finer than every
# candidate (2 cm meshes, seeds 102/103 as in paper-scale.sh, `--vary test`). Nothing here
# looks at a test set. Writes OUT/mesh-resolution.md (a table: generation time, training
# time, validation figures) and copies it to docs/paper-scale/. About 40 minutes on 2 cores.
# Usage: [DRAPE_BIN=…] [EDGES="0.02 0.03 0.04"] scripts/mesh-resolution.sh [OUT_DIR]   (default out/mesh)
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$HOME/.cache/drape/target}
if [[ -z "${DRAPE_BIN:-}" ]]; then
  cargo build --release --bin drape
fi
bin=${DRAPE_BIN:-$CARGO_TARGET_DIR/release/drape}
out=${1:-out/mesh}
edges=${EDGES:-0.02 0.03 0.04}
mkdir -p "$out"
gen=("$bin" generate --garments sweater,jeans,shorts --sensor kinect)
"${gen[@]}" --edge-length 0.02 --vary test --views rotate:30 --seed 102 --out "$out/val"
"${gen[@]}" --edge-length 0.02 --vary test --views rotate:30 --grasps random:8 --seed 103 --out "$out/val-random"
table="$out/mesh-resolution.md"
{
  echo "# Mesh resolution of the training set, chosen on validation"
  echo
  echo "- training: seed 101, 2 drapes per label, \`--vary train\`, dome, Kinect (scripts/paper-scale.sh's set at each edge length)"
  echo "- model: docs/paper-scale/chosen.json (the validation's hyperparameters)"
  echo "- validation: 2 cm meshes, seeds 102 / 103, \`--vary test\`, rotating capture of 30 views, label grasps and 8 random-point grasps per garment"
  echo "- times: wall on this machine's 2 cores"
  echo
  echo "| edge | generate (s) | drapes not at rest | train (s) | category accuracy (decided) | discarded | within 15 cm |"
  echo "|---|---|---|---|---|---|---|"
} > "$table.partial"
for e in $edges; do
  d="$out/train-$e"
  t0=$(date +%s.%N)
  "${gen[@]}" --edge-length "$e" --vary train --drapes-per-label 2 --seed 101 --out "$d"
  t1=$(date +%s.%N)
  "$bin" train --data "$d" --config docs/paper-scale/chosen.json --out "$out/model-$e.drape"
  t2=$(date +%s.%N)
  "$bin" eval --model "$out/model-$e.drape" --data "$d" --model-only --test "$out/val" \
    --test "$out/val-random" --out "$out/report-$e" > "$out/eval-$e.txt"
  # The "All" row of Table II (every height group) from the report's summary lines.
  row=$(grep -m1 'Table II All' "$out/eval-$e.txt" || true)
  acc=$(sed -E 's/.*accuracy ([0-9.]+ %).*/\1/' <<< "$row")
  disc=$(sed -E 's/.*discarded ([0-9.]+ %).*/\1/' <<< "$row")
  within=$(sed -E 's/.*within 15 cm ([0-9.]+ %).*/\1/' <<< "$row")
  rest=$(python3 -c "import json,sys; m=json.load(open(sys.argv[1])); print(sum(not s['drape']['at_rest'] for s in m['shards']), 'of', len(m['shards']))" "$d/manifest.json")
  printf '| %s cm | %.0f | %s | %.0f | %s | %s | %s |\n' "$(python3 -c "print(round($e*100, 1))")" \
    "$(echo "$t1 - $t0" | bc)" "$rest" "$(echo "$t2 - $t1" | bc)" "$acc" "$disc" "$within" >> "$table.partial"
done
{
  echo
  echo "- commit: $(git rev-parse HEAD 2>/dev/null || echo unknown); $("$bin" --version)"
} >> "$table.partial"
mv "$table.partial" "$table"
mkdir -p docs/paper-scale
cp "$table" docs/paper-scale/mesh-resolution.md
cat "$table"
