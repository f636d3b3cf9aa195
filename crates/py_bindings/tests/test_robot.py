"""A robot's round trip: `drape recognize --out results.mcap` read back with the official MCAP
readers (`mcap`, `mcap-ros2-support`), its Foxglove messages checked against Foxglove's own
message definitions (`foxglove-schemas-protobuf`: every field name and type must parse into
the official message), the intrinsics options, and the live paths (`--each` on a stream of
frames on standard input, `drape.recognize_stream`) against the single-frame answers.
"""

import datetime
import io
import json
import os
import subprocess

import jsonschema
import numpy as np
import pytest
from foxglove_schemas_protobuf.ImageAnnotations_pb2 import ImageAnnotations
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from google.protobuf import json_format
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from test_recognize_cli import cli, fx, run_cli  # noqa: F401  (the shared model fixture)

import drape


def results(path):
    """Every message of a results file: (topic, schema name, encoding, decoded, log_time)."""
    out = []
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages(
            topics=["/drape/grasp_point", "/drape/regrasp_target"]
        ):
            out.append((channel.topic, schema.name, channel.message_encoding, decoded, message.log_time))
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if channel.message_encoding == "json":
                out.append((channel.topic, schema.name, "json", (schema, json.loads(message.data)), message.log_time))
    return out


def to_protobuf_json(v):
    """Foxglove's JSON encoding → protobuf's: times `{sec, nsec}` become RFC 3339 strings,
    durations (`lifetime`) seconds with an `s` suffix; the rest is the same."""
    if isinstance(v, list):
        return [to_protobuf_json(x) for x in v]
    if not isinstance(v, dict):
        return v
    out = {}
    for k, x in v.items():
        if isinstance(x, dict) and set(x) == {"sec", "nsec"}:
            if k == "lifetime":
                out[k] = f"{x['sec'] + x['nsec'] / 1e9:.9f}s"
            else:
                t = datetime.datetime.fromtimestamp(x["sec"], datetime.timezone.utc)
                out[k] = t.strftime("%Y-%m-%dT%H:%M:%S") + f".{x['nsec']:09d}Z"
        else:
            out[k] = to_protobuf_json(x)
    return out


def test_results_mcap_reads_back_with_the_official_readers(fx, tmp_path):  # noqa: F811
    shard = sorted(p for p in os.listdir(fx["test"]) if p.endswith(".mcap"))[0]
    shard = os.path.join(fx["test"], shard)
    out = tmp_path / "results.mcap"
    lines = run_cli("recognize", "--model", str(fx["model"]), shard, "--each", "--json", "--out", str(out))
    answers = [json.loads(x) for x in lines.splitlines() if x.strip()]
    assert len(answers) == 4
    # The shard carries its CameraInfo beside the depth topic: nothing is assumed.
    assert all(not a["intrinsics_assumed"] and a["intrinsics_source"].startswith("CameraInfo on") for a in answers)
    msgs = results(out)
    by_topic = {}
    for topic, name, enc, decoded, t in msgs:
        by_topic.setdefault(topic, []).append((name, enc, decoded, t))
    assert {t: len(v) for t, v in by_topic.items() if t != "/drape/grasp_point"} == {
        "/drape/scene": 4, "/drape/annotations": 4, "/drape/recognition": 4}
    located = [a for a in answers if a["grasp_in_camera"]]
    # The ROS 2 point of each located answer, with the input message's frame id and stamp.
    points = by_topic.get("/drape/grasp_point", [])
    assert len(points) == len(located) > 0
    for (name, enc, p, t), a in zip(points, located):
        assert (name, enc) == ("geometry_msgs/msg/PointStamped", "cdr")
        g = a["grasp_in_camera"]
        assert [p.point.x, p.point.y, p.point.z] == pytest.approx(g["camera_xyz"], abs=1e-12)
        assert p.header.frame_id == g["frame_id"] == a["stamp"]["frame_id"]
        assert p.header.stamp.sec * 10**9 + p.header.stamp.nanosec == g["stamp_ns"] == t
    for name, enc, (schema, value), _ in by_topic["/drape/recognition"]:
        assert (name, enc, schema.encoding) == ("drape.Recognition", "json", "jsonschema")
        jsonschema.validate(value, json.loads(schema.data))
    assert [v for _, _, (_, v), _ in by_topic["/drape/recognition"]] == answers
    for topic, cls in [("/drape/scene", SceneUpdate), ("/drape/annotations", ImageAnnotations)]:
        for name, enc, (schema, value), t in by_topic[topic]:
            assert (name, enc, schema.encoding) == (cls.DESCRIPTOR.full_name, "json", "jsonschema")
            jsonschema.validate(value, json.loads(schema.data))
            # Foxglove's own definition: an unknown field or a wrong type fails to parse.
            msg = json_format.ParseDict(to_protobuf_json(value), cls())
            if topic == "/drape/annotations":
                assert len(msg.points) == 1 and len(msg.points[0].points) >= 3
                assert msg.points[0].type == 2  # LINE_LOOP
                stamp = msg.points[0].timestamp
                assert stamp.seconds * 10**9 + stamp.nanos == t
            else:
                assert msg.entities[0].frame_id == answers[0]["stamp"]["frame_id"]
    # Each located grasp point is drawn where it is: the circle's centre is its pixel.
    for (_, _, (_, value), _), a in zip(by_topic["/drape/annotations"], answers):
        if a["grasp_in_camera"]:
            c = value["circles"][0]["position"]
            assert [c["x"], c["y"]] == pytest.approx(a["grasp_in_camera"]["pixel"])


def test_intrinsics_and_the_live_paths_agree(fx, tmp_path):  # noqa: F811
    frames = drape.Dataset(fx["test"])[0]["depth"]
    k = (100.0, 101.0, 63.5, 47.5)
    # A ROS camera_calibration file says the same as the numbers.
    yaml = tmp_path / "camera.yaml"
    yaml.write_text(
        f"image_width: {frames.shape[2]}\nimage_height: {frames.shape[1]}\ncamera_name: test\n"
        "camera_matrix:\n  rows: 3\n  cols: 3\n"
        f"  data: [{k[0]}, 0, {k[2]}, 0, {k[1]}, {k[3]}, 0, 0, 1]\n"
    )
    one = tmp_path / "f0.npy"
    np.save(one, frames[0])
    via_numbers = json.loads(run_cli("recognize", "--model", str(fx["model"]), str(one), "--json",
                                     "--intrinsics", ",".join(map(str, k))))
    via_file = json.loads(run_cli("recognize", "--model", str(fx["model"]), str(one), "--json",
                                  "--intrinsics", str(yaml)))
    assert via_numbers["intrinsics"] == via_file["intrinsics"] == dict(zip(["fx", "fy", "cx", "cy"], k))
    assert not via_numbers["intrinsics_assumed"]
    py = drape.recognize(fx["model"], frames[0], intrinsics=k)
    # The same answer; only where the intrinsics came from is named after the keyword.
    assert py["intrinsics_source"] == "intrinsics=" and via_numbers["intrinsics_source"] == "--intrinsics"
    assert {**py, "intrinsics_source": None} == {**via_numbers, "intrinsics_source": None}
    bare = drape.recognize(fx["model"], frames[0])
    assert bare["intrinsics_assumed"] and bare["intrinsics_source"].startswith("assumed")
    with pytest.raises(ValueError, match="4 numbers"):
        drape.recognize(fx["model"], frames[0], intrinsics=(1.0, 2.0))
    # The live paths: a stream of .npy frames on standard input, and recognize_stream.
    buf = io.BytesIO()
    for f in frames:
        np.save(buf, f)
    r = subprocess.run([cli(), "recognize", "--model", str(fx["model"]), "-", "--each", "--json"],
                       input=buf.getvalue(), capture_output=True, timeout=600)
    assert r.returncode == 0, r.stderr.decode()[-2000:]
    streamed = [json.loads(x) for x in r.stdout.decode().splitlines() if x.strip()]
    single = [drape.recognize(fx["model"], f) for f in frames]
    live = list(drape.recognize_stream(fx["model"], iter(frames)))
    assert len(streamed) == len(frames)
    for s, o, lv in zip(streamed, single, live):
        # The CLI names each frame by its place in the stream; the rest is the same answer.
        s = {k: v for k, v in s.items() if k != "skipped"}
        assert s == {k: v for k, v in o.items() if k != "skipped"}
        assert lv == o


@pytest.fixture(scope="module")
def drapes(tmp_path_factory):
    """Real drapes (4 cm meshes, sweater and jeans at labels 1, 8, 15, 8 rotating views of
    160 × 120), a small model trained on them by the CLI, and a held-out grasp of each garment
    at label 8 (other cuts and cloths)."""
    root = tmp_path_factory.mktemp("drapes")
    gen = ("generate", "--garments", "sweater,jeans", "--views", "rotate:8", "--edge-length", "0.04",
           "--camera", "160,120,131.25,131.25,79.5,59.5")
    run_cli(*gen, "--labels", "1,8,15", "--seed", "3", "--out", str(root / "train"))
    model = root / "model.drape"
    run_cli("train", "--data", str(root / "train"), "--out", str(model), "--small")
    run_cli(*gen, "--labels", "8", "--vary", "test", "--seed", "4", "--out", str(root / "test"))
    return {"model": model, "test": root / "test"}


def test_a_regrasp_target_reaches_the_results_file(drapes, tmp_path):
    shards = sorted(p for p in os.listdir(drapes["test"]) if p.endswith(".mcap"))
    assert len(shards) == 2
    shard = os.path.join(drapes["test"], shards[0])
    out = tmp_path / "results.mcap"
    a = json.loads(run_cli("recognize", "--model", str(drapes["model"]), shard, "--regrasp", "label:1",
                           "--json", "--out", str(out)))
    assert a["category"] is not None, a["reason"]
    t = a["regrasp"]
    assert a["regrasp_unavailable"] is None and t is not None
    assert t["target"] == "label 1" and t["flat_xyz"] in [i["flat_xyz"] for i in t["images"]]
    assert 0.75 <= t["scale"] <= 1.33 and 0.0 <= t["yaw_deg"] < 360.0
    # Python answers as the CLI does on the same frames (as .npy files) and intrinsics.
    s = drape.Dataset(drapes["test"])[0]
    frames_dir = tmp_path / "frames"
    frames_dir.mkdir()
    for j, f in enumerate(s["depth"]):
        np.save(frames_dir / f"frame{j}.npy", f)
    k = (131.25, 131.25, 79.5, 59.5)
    on_files = json.loads(run_cli("recognize", "--model", str(drapes["model"]), str(frames_dir), "--json",
                                  "--intrinsics", ",".join(map(str, k)), "--regrasp", "label:1"))
    py = drape.recognize(drapes["model"], s["depth"], intrinsics=k, regrasp="label:1")
    assert py["regrasp"] == on_files["regrasp"] and py["regrasp"] is not None
    by_topic = {}
    for topic, name, enc, decoded, _ in results(out):
        by_topic.setdefault(topic, []).append((name, enc, decoded))
    (name, enc, p), = by_topic["/drape/regrasp_target"]
    assert (name, enc) == ("geometry_msgs/msg/PointStamped", "cdr")
    assert [p.point.x, p.point.y, p.point.z] == pytest.approx(t["located"]["camera_xyz"], abs=1e-12)
    (_, _, (schema, rec)), = by_topic["/drape/recognition"]
    jsonschema.validate(rec, json.loads(schema.data))
    (_, _, (schema, ann)), = by_topic["/drape/annotations"]
    msg = json_format.ParseDict(to_protobuf_json(ann), ImageAnnotations())
    # The grasp point's circle, then the target's, at its pixel.
    assert len(msg.circles) == 2
    assert [msg.circles[1].position.x, msg.circles[1].position.y] == pytest.approx(t["located"]["pixel"])
    (_, _, (schema, scene)), = by_topic["/drape/scene"]
    sc = json_format.ParseDict(to_protobuf_json(scene), SceneUpdate())
    assert len(sc.entities[0].spheres) == 2
    # A target that is not one is refused, naming the forms it takes.
    r = subprocess.run([cli(), "recognize", "--model", str(drapes["model"]), shard, "--regrasp", "label:0"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode != 0 and "label:N" in r.stderr
    with pytest.raises(ValueError, match="label:N"):
        drape.recognize(drapes["model"], s["depth"], regrasp="1,2,sideways")
    # The hold found in the frame: Python as the CLI.
    held_cli = json.loads(run_cli("recognize", "--model", str(drapes["model"]), str(frames_dir), "--json",
                                  "--intrinsics", ",".join(map(str, k)), "--hold-from-frame"))
    held_py = drape.recognize(drapes["model"], s["depth"], intrinsics=k, hold_from_frame=True)
    assert {**held_py, "intrinsics_source": None} == {**held_cli, "intrinsics_source": None}
    # Without a garment in view there is no target, and the answer says why.
    empty = drape.recognize(drapes["model"], np.full((120, 160), np.nan, np.float32), regrasp="label:1")
    assert empty["regrasp"] is None and empty["regrasp_unavailable"].startswith("no garment")
    # A label the garment does not have is not located, and the answer says why.
    far = drape.recognize(drapes["model"], s["depth"], regrasp="label:99")
    assert far["regrasp"] is None and "has labels 1–" in far["regrasp_unavailable"]
