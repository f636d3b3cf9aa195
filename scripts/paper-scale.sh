#!/usr/bin/env bash
# The paper-scale experiment with an honest protocol: three disjoint sets made by drape's own
# generator (2 cm meshes, the resolution chosen on validation by scripts/mesh-resolution.sh;
# all 115 grasp point labels of the sweater, jeans and shorts):
#   training    seed 101: 2 drapes per label and per grasp site (sites 8 cm apart along the
#               cloth over the whole garment, `--grasps labels+dense:0.08`) varied as
#               `--vary train`, 90-camera dome, Kinect noise
#   validation  seeds 102/103: `--vary test` (wider than training), 30 random camera poses (drawn
#               like the test set), label grasps and 8 random-point grasps per garment
#   test        seeds 106/107: `--vary test`, 30 random camera poses, label grasps and 16
#               random-point grasps per garment — used for nothing but the report (seeds
#               104/105 were scored in earlier reports: spent)
# then `drape select` chooses λ, the metric-extent weight, the vote threshold and the grasp
# estimate (label, continuous, or the grasp point estimator's point) on the validation set alone
# and calibrates the estimator's uncertainty radius there, `drape train` trains with the choice, and `drape eval` writes the
# report on the test set (Tables I–III, Fig. 7). About 45 minutes on 2 cores after the build;
# ≈ 2 GB on disk. The report, its tables and the choice are copied to docs/paper-scale/ (the
# committed report is this script's output on the commit it names).
# Usage: [DRAPE_BIN=…] scripts/paper-scale.sh [OUT_DIR]   (default out/paper; a killed run resumes)
# A smaller run of the same protocol (its figures are that run's, not the paper-scale ones):
# EDGE (mesh edge length, default 0.02), DRAPES (drapes per label and site, default 2),
# SPACING (grasp-site spacing, default 0.08), SEED (the sets' seeds are SEED+1 … SEED+7,
# default 100), NO_COPY=1 (leave docs/paper-scale/ alone).
# EXT_VAL: external validation sets (directories with a truth.json, space-separated; e.g. the
# fresh-drape grasps of scripts/external/fresh_subset.py) that `drape select` scores beside
# drape's own, so that the choice also reads other software's cloth.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$HOME/.cache/drape/target}
# DRAPE_BIN: an already built drape to run instead (e.g. a copy that a rebuild cannot replace
# in the middle of the run).
if [[ -z "${DRAPE_BIN:-}" ]]; then
  cargo build --release --bin drape
fi
bin=${DRAPE_BIN:-$CARGO_TARGET_DIR/release/drape}
out=${1:-out/paper}
# The commit the run starts from (the checkout may move while it runs).
commit=$(git rev-parse HEAD 2>/dev/null || echo unknown)
edge=${EDGE:-0.02}; drapes=${DRAPES:-2}; spacing=${SPACING:-0.08}; seed=${SEED:-100}
gen=("$bin" generate --garments sweater,jeans,shorts --edge-length "$edge" --sensor kinect)
"${gen[@]}" --vary train --drapes-per-label "$drapes" --grasps "labels+dense:$spacing" \
  --seed $((seed + 1)) --out "$out/train"
"${gen[@]}" --vary test --views random:30 --seed $((seed + 2)) --out "$out/val"
"${gen[@]}" --vary test --views random:30 --grasps random:8 --seed $((seed + 3)) --out "$out/val-random"
"${gen[@]}" --vary test --views random:30 --seed $((seed + 6)) --out "$out/test"
"${gen[@]}" --vary test --views random:30 --grasps random:16 --seed $((seed + 7)) --out "$out/test-random"
ext=()
for v in ${EXT_VAL:-}; do ext+=(--validation "$v"); done
"$bin" select --data "$out/train" --validation "$out/val" --validation "$out/val-random" \
  "${ext[@]}" --out "$out/chosen.json"
"$bin" train --data "$out/train" --config "$out/chosen.json" --out "$out/model.drape"
"$bin" eval --model "$out/model.drape" --data "$out/train" --test "$out/test" \
  --test "$out/test-random" --out "$out/report"
{
  echo
  echo "## Provenance"
  echo
  echo "- commit: $commit (where the run started)"
  echo "- $("$bin" --version); datasets: $(grep -m1 '"code_version"' "$out/train/manifest.json" | sed 's/^ *//')"
  echo "- Table I: training set \`train\`; Tables II, III, Fig. 7: test sets \`test\`, \`test-random\` (used for no choice)"
  echo "- hyperparameters chosen on \`val\`, \`val-random\`${EXT_VAL:+ and the external ${EXT_VAL}} (\`chosen.md\`)"
} >> "$out/report/report.md"
[[ -n "${NO_COPY:-}" ]] && { echo "paper-scale: report in $out/report/report.md"; exit 0; }
mkdir -p docs/paper-scale
cp "$out"/report/{report.md,fig7.png,fig7.csv,table1.csv,table3.csv} docs/paper-scale/
cp "$out/chosen.md" "$out/chosen.json" docs/paper-scale/
echo "paper-scale: report in $out/report/report.md (choice in $out/chosen.md), copied to docs/paper-scale/"
