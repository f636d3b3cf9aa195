#!/usr/bin/env bash
# Which mesh resolution (and grasp-site spacing) to train on, chosen on validation against its
# cost: the training set of scripts/paper-scale.sh (2 drapes per label and grasp site,
# `--grasps labels+dense:SPACING`, `--vary train`, dome, Kinect) made at each candidate edge
# length and each candidate site spacing (SPACINGS); for each, `drape select`
# chooses its own hyperparameters on the validation sets and `drape train` trains with them;
# every candidate is scored on the same validation sets, draped finer than every candidate
# (VAL_EDGE, default 1.5 cm) and drawn like the test set (`--vary test`: half the garments and
# cloths held out; 30 random camera poses; label grasps and 8 random-point grasps per garment).
# Nothing here looks at a test set. Writes OUT/mesh-resolution.md (a table: generation time,
# training time, the choice, validation figures) and copies it to docs/paper-scale/. Several
# hours on 2 cores at the default candidates.
# Usage: [DRAPE_BIN=…] [EDGES="0.02 0.03 0.04"] [SPACINGS="0.08"] [VAL_EDGE=0.015] [SEED=100]
#        scripts/mesh-resolution.sh [OUT_DIR]   (default out/mesh; a killed run resumes)
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$HOME/.cache/drape/target}
if [[ -z "${DRAPE_BIN:-}" ]]; then
  cargo build --release --bin drape
fi
bin=${DRAPE_BIN:-$CARGO_TARGET_DIR/release/drape}
out=${1:-out/mesh}
edges=${EDGES:-0.02 0.03 0.04}
val_edge=${VAL_EDGE:-0.015}; spacings=${SPACINGS:-0.08}; seed=${SEED:-100}
for e in $edges; do
  if python3 -c "import sys; sys.exit(0 if float(sys.argv[1]) < float(sys.argv[2]) else 1)" "$e" "$val_edge"; then
    echo "mesh-resolution: candidate $e m is finer than the validation sets' $val_edge m; the validation must be draped finer than every candidate" >&2
    exit 2
  fi
done
mkdir -p "$out"
gen=("$bin" generate --garments sweater,jeans,shorts --sensor kinect)
"${gen[@]}" --edge-length "$val_edge" --vary test --views random:30 --seed $((seed + 2)) --out "$out/val"
"${gen[@]}" --edge-length "$val_edge" --vary test --views random:30 --grasps random:8 --seed $((seed + 3)) --out "$out/val-random"
table="$out/mesh-resolution.md"
{
  echo "# Mesh resolution of the training set, chosen on validation"
  echo
  echo "- training: seed $((seed + 1)), 2 drapes per label and grasp site (\`labels+dense:SPACING\`), \`--vary train\`, dome, Kinect (scripts/paper-scale.sh's set at each edge length and spacing)"
  echo "- model: each candidate's own \`drape select\` choice on the validation sets"
  echo "- validation: $val_edge m meshes, seeds $((seed + 2)) / $((seed + 3)), \`--vary test\`, 30 random camera poses, label grasps and 8 random-point grasps per garment"
  echo "- times: wall on this machine's 2 cores"
  echo
  echo "| edge | site spacing | generate (s) | drapes not at rest | train (s) | choice | category accuracy (decided) | discarded | within 15 cm |"
  echo "|---|---|---|---|---|---|---|---|---|"
} > "$table.partial"
for e in $edges; do for spacing in $spacings; do
  d="$out/train-$e-$spacing"
  t0=$(date +%s.%N)
  "${gen[@]}" --edge-length "$e" --vary train --drapes-per-label 2 --grasps "labels+dense:$spacing" \
    --seed $((seed + 1)) --out "$d"
  t1=$(date +%s.%N)
  "$bin" select --data "$d" --validation "$out/val" --validation "$out/val-random" \
    --out "$out/chosen-$e-$spacing.json"
  "$bin" train --data "$d" --config "$out/chosen-$e-$spacing.json" --out "$out/model-$e-$spacing.drape"
  t2=$(date +%s.%N)
  "$bin" eval --model "$out/model-$e-$spacing.drape" --data "$d" --model-only --test "$out/val" \
    --test "$out/val-random" --out "$out/report-$e-$spacing" > "$out/eval-$e-$spacing.txt"
  # The "All" row of Table II (every height group) from the report's summary lines.
  row=$(grep -m1 'Table II All' "$out/eval-$e-$spacing.txt" || true)
  acc=$(sed -E 's/.*accuracy ([0-9.]+ %).*/\1/' <<< "$row")
  disc=$(sed -E 's/.*discarded ([0-9.]+ %).*/\1/' <<< "$row")
  within=$(sed -E 's/.*within 15 cm ([0-9.]+ %).*/\1/' <<< "$row")
  rest=$(python3 -c "import json,sys; m=json.load(open(sys.argv[1])); print(sum(not s['drape']['at_rest'] for s in m['shards']), 'of', len(m['shards']))" "$d/manifest.json")
  choice=$(python3 -c "import json,sys; c=json.load(open(sys.argv[1])); print(f\"λ {c['dict']['lambda']}, weight {c['metric_weight']}, {c['grasp_estimate']}\")" "$out/chosen-$e-$spacing.json")
  printf '| %s cm | %s cm | %.0f | %s | %.0f | %s | %s | %s | %s |\n' "$(python3 -c "print(round($e*100, 1))")" \
    "$(python3 -c "print(round($spacing*100, 1))")" \
    "$(echo "$t1 - $t0" | bc)" "$rest" "$(echo "$t2 - $t1" | bc)" "$choice" "$acc" "$disc" "$within" >> "$table.partial"
done; done
{
  echo
  echo "- commit: $(git rev-parse HEAD 2>/dev/null || echo unknown); $("$bin" --version)"
} >> "$table.partial"
mv "$table.partial" "$table"
mkdir -p docs/paper-scale
cp "$table" docs/paper-scale/mesh-resolution.md
cat "$table"
