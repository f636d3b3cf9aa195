#!/usr/bin/env bash
# A robot's round trip on synthetic data: trains a small model on Kinect-like views of real
# drapes, makes a robot recording (a RealSense-D435-like camera with its CameraInfo, a lab
# around the garment, a gripper turning it, TF), recognises every frame with the gripper's
# position from TF, locates a regrasp target (grasp point label REGRASP_LABEL, default 8) in
# every frame, and writes the answers as an MCAP file to open in Foxglove beside the
# recording. Prints where the files are; OUT (default out/robot) holds them.
# Uses CARGO_TARGET_DIR when set. PYTHON (default python3), when it has the mcap readers,
# lists what the results file holds.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-out/robot}
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$HOME/.cache/drape/target}
export CARGO_TERM_COLOR=never
cargo build --release --bin drape --example robot_recording
drape="$CARGO_TARGET_DIR/release/drape"
mkdir -p "$OUT"

if [ ! -f "$OUT/model.drape" ]; then
  "$drape" generate --garments sweater,jeans,shorts --labels 1,8,15 --views rotate:16 \
    --edge-length 0.04 --vary train --drapes-per-label 2 --sensor kinect --seed 21 \
    --camera 320,240,262.5,262.5,159.5,119.5 --out "$OUT/train"
  "$drape" train --data "$OUT/train" --out "$OUT/model.drape" --small
fi

"$CARGO_TARGET_DIR/release/examples/robot_recording" "$OUT/recording.mcap" 12 sweater 1 > "$OUT/truth.json"
"$drape" recognize --model "$OUT/model.drape" "$OUT/recording.mcap" \
  --topic /camera/depth/image_rect_raw --gripper-frame gripper --target-frame world \
  --regrasp "label:${REGRASP_LABEL:-8}" --each --json --out "$OUT/results.mcap" > "$OUT/answers.jsonl"

PY=${PYTHON:-python3}
if "$PY" -c "import mcap_ros2" >/dev/null 2>&1; then
  "$PY" - "$OUT" "${REGRASP_LABEL:-8}" <<'PYEOF'
import json, sys
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
out = sys.argv[1]
truth = json.load(open(f"{out}/truth.json"))
answers = [json.loads(x) for x in open(f"{out}/answers.jsonl")]
right = sum(a["category"] == truth["category"] for a in answers)
print(f"{right} of {len(answers)} frames answered {truth['category']!r}")
with open(f"{out}/results.mcap", "rb") as f:
    for schema, channel, message, msg in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=["/drape/grasp_point"]):
        pass
with open(f"{out}/results.mcap", "rb") as f:
    counts = {}
    for schema, channel, message in make_reader(f).iter_messages():
        counts[(channel.topic, schema.name)] = counts.get((channel.topic, schema.name), 0) + 1
for (t, s), n in sorted(counts.items()):
    print(f"  {t}: {n} × {s}")
err = [max(abs(a - b) for a, b in zip(a["grasp_in_camera"]["target_xyz"], t["hold_world"]))
       for a, t in zip(answers, truth["frames"]) if a["grasp_in_camera"]]
if err:
    print(f"grasp point in the world frame: largest coordinate error {100 * max(err):.1f} cm over {len(err)} frames")
label = sys.argv[2]
reg = []
for a, t in zip(answers, truth["frames"]):
    if a.get("regrasp"):
        p = a["regrasp"]["located"]["target_xyz"]
        reg.append(min(sum((x - y) ** 2 for x, y in zip(p, q)) ** 0.5 for q in t["labels_world"][label]))
if reg:
    reg.sort()
    print(f"regrasp target (label {label}) in the world frame: median {100 * reg[len(reg) // 2]:.1f} cm from the "
          f"label's nearest symmetric image on the drape, {sum(e <= 0.10 for e in reg)} of {len(reg)} within 10 cm")
PYEOF
fi
echo "recording: $OUT/recording.mcap   results: $OUT/results.mcap   answers: $OUT/answers.jsonl"
