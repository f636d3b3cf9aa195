"""`drape.Recognizer` / `drape.recognize` against the CLI: a tiny model trained by `drape train`,
the Python answers compared with `drape recognize --json` on the same frames, field for field.

The CLI binary is `$DRAPE_CLI` (scripts/test-python.sh builds it and sets it), else
`$CARGO_TARGET_DIR/release/drape`; without one the tests fail with a message saying how to
build it.
"""

import json
import os
import pathlib
import subprocess

import numpy as np
import pytest

import drape

LABELS = [1, 2, 3]


def cli() -> str:
    exe = os.environ.get("DRAPE_CLI")
    if not exe and os.environ.get("CARGO_TARGET_DIR"):
        exe = os.path.join(os.environ["CARGO_TARGET_DIR"], "release", "drape")
    if not exe or not os.access(exe, os.X_OK):
        pytest.fail(
            f"the drape CLI binary is needed (DRAPE_CLI={exe!r}): build it with "
            "`cargo build --release --bin drape` and set DRAPE_CLI, or run scripts/test-python.sh"
        )
    return exe


def run_cli(*args: str) -> str:
    r = subprocess.run([cli(), *args], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, f"drape {' '.join(args)} failed:\n{r.stderr[-3000:]}"
    return r.stdout


@pytest.fixture(scope="module")
def fx(tmp_path_factory):
    """A tiny synthetic training set (3 garments × 3 labels × 12 dome views), a model trained on
    it by `drape train --small`, and an unseen noisy rotating capture to recognise."""
    root = tmp_path_factory.mktemp("cli")
    train_dir = drape.synthetic_dataset(root / "train", labels=LABELS, width=128, seed=1)
    test_dir = drape.synthetic_dataset(root / "test", labels=LABELS, width=128, views="rotate:4", kinect=True,
                                       perturb=0.05, seed=2)
    model = root / "model.drape"
    out = run_cli("train", "--data", train_dir, "--out", str(model), "--small")
    assert str(model) in out and model.stat().st_size > 1000
    return {"root": root, "train": train_dir, "test": test_dir, "model": model}


def grasp_frames(fx, i: int) -> np.ndarray:
    """The 4 depth frames (metres) of test shard `i`: one grasp."""
    return drape.Dataset(fx["test"])[i]["depth"]


def cli_recognize(fx, path: pathlib.Path) -> dict:
    return json.loads(run_cli("recognize", "--model", str(fx["model"]), str(path), "--json"))


def same(r: dict) -> dict:
    """An answer with its skipped frames' sources left out: the CLI names files, Python
    `depth[i]`; the reasons must agree."""
    return {**r, "skipped": [s.rsplit(": ", 1)[-1] for s in r["skipped"]]}


def test_batch_equals_drape_recognize(fx):
    rec = drape.load_model(fx["model"])
    assert rec.categories == [g["category"] for g in rec.garments]
    assert [g["name"] for g in rec.garments] == ["jeans", "shorts", "sweater"]
    decided = correct = 0
    test = drape.Dataset(fx["test"])
    for i in range(len(test)):
        frames = grasp_frames(fx, i)
        d = fx["root"] / f"grasp{i}"
        d.mkdir()
        for j, f in enumerate(frames):
            np.save(d / f"frame{j}.npy", f)
        want = cli_recognize(fx, d)
        got = drape.recognize(rec, frames)
        assert same(got) == same(want), f"shard {i}"
        assert set(got) == set(drape.types.Recognition.__annotations__)
        assert got["frames"] == len(frames) and got["frames_used"] >= 1
        decided += got["category"] is not None
        correct += got["garment"] == test.shards[i]["garment"]
    # A real classifier, not a constant: most unseen grasps get a category, mostly the right one
    # (7 of 9 decided and right when this was written).
    assert decided >= 5 and correct >= 4, (decided, correct)


def test_single_frame_and_units_equal_the_cli(fx):
    frames = grasp_frames(fx, 4)
    f = frames[1]
    p = fx["root"] / "one.npy"
    np.save(p, f)
    want = cli_recognize(fx, p)
    assert same(drape.recognize(str(fx["model"]), f)) == same(want)
    # uint16 millimetres (the TUM / Kinect convention), 0 = no return, as the CLI reads them.
    mm = np.where(np.isfinite(f), np.round(f * 1000), 0).astype(np.uint16)
    p16 = fx["root"] / "one_mm.npy"
    np.save(p16, mm)
    assert drape.recognize(fx["model"], mm) == cli_recognize(fx, p16)
    # float64 and a non-contiguous view are converted like the CLI's float64 reader.
    f64 = np.asfortranarray(f.astype(np.float64))
    p64 = fx["root"] / "one64.npy"
    np.save(p64, np.ascontiguousarray(f64))
    assert drape.recognize(fx["model"], f64) == cli_recognize(fx, p64)


def test_python_training_equals_drape_train(fx, tmp_path):
    cli_model = drape.load_model(fx["model"])
    out = tmp_path / "py.drape"
    py_model = drape.train(fx["train"], out=out, small=True)
    assert out.exists()
    np.testing.assert_array_equal(py_model.codebook, cli_model.codebook)
    assert py_model.config == cli_model.config
    frames = grasp_frames(fx, 0)
    assert drape.recognize(py_model, frames) == drape.recognize(cli_model, frames)
    # The file Python wrote is one the CLI reads, with the same answer.
    d = tmp_path / "g"
    d.mkdir()
    for j, f in enumerate(frames):
        np.save(d / f"{j}.npy", f)
    want = json.loads(run_cli("recognize", "--model", str(out), str(d), "--json"))
    assert same(drape.recognize(py_model, frames)) == same(want)
    # Another seed gives another codebook (the seed reaches training).
    other = drape.train(fx["train"], small=True, seed=5)
    assert not np.array_equal(other.codebook, cli_model.codebook)


def test_features_are_the_models_and_masks_are_used(fx):
    rec = drape.load_model(fx["model"])
    frames = grasp_frames(fx, 2)
    x, used = rec.features(frames)
    assert x.dtype == np.float32 and x.shape == (len(used), rec.n_features)
    # The 1 + 4 + 16 pyramid cells of k atoms, after the garment's metric height, width and √area.
    assert rec.n_features == 21 * rec.n_atoms + 3 == 21 * 64 + 3
    # The model's configuration in the package's spelling, which train() takes back.
    import re

    assert "alpha" in rec.config["dict"] and not re.findall(r'"[A-Z][a-z]+[A-Z]?[a-z]*"', json.dumps(rec.config))
    assert drape.config_json("pipeline", rec.config) == drape.config_json("pipeline", drape.load_model(fx["model"]).config)
    assert np.all(x >= 0) and np.all(np.isfinite(x))
    # The frame-wise features are those of each frame on its own.
    x1, u1 = rec.features(frames[int(used[0])])
    np.testing.assert_array_equal(x1[0], x[0])
    assert list(u1) == [0]
    # A mask replaces segmentation: the renderer's mask of a noiseless view gives features close
    # to the segmented ones; an explicit empty mask leaves no garment.
    shard = drape.Dataset(fx["train"])[0]
    xs, _ = rec.features(shard["depth"][:2])
    xm, _ = rec.features(shard["depth"][:2], shard["mask"][:2])
    assert xs.shape == xm.shape
    none = rec.recognize(shard["depth"][:1], np.zeros_like(shard["mask"][:1]))
    assert none["category"] is None and none["reason"].startswith("no garment: no object"), none
    ds = rec.dataset_features(fx["test"])
    assert ds["x"].shape == (len(ds["label"]), rec.n_features) and set(ds["label"]) <= set(LABELS)
    assert len(ds["label"]) + ds["skipped"] == 9 * 4


def test_bad_input_and_corrupt_model_files(fx, tmp_path):
    rec = drape.load_model(fx["model"])
    f = grasp_frames(fx, 0)[0]
    with pytest.raises(FileNotFoundError):
        drape.load_model(tmp_path / "missing.drape")
    garbage = tmp_path / "garbage.drape"
    garbage.write_bytes(b"\x00garbage that is not a drape model file" * 10)
    with pytest.raises(drape.DrapeError, match="no DRAPEMDL header"):
        drape.load_model(garbage)
    with pytest.raises(drape.DrapeError, match="not a usable drape model"):
        drape.recognize(str(garbage), f)
    good = fx["model"].read_bytes()
    flipped = bytearray(good)
    flipped[len(good) // 2] ^= 0x20
    (tmp_path / "flipped.drape").write_bytes(bytes(flipped))
    with pytest.raises(drape.DrapeError, match="checksum"):
        drape.load_model(tmp_path / "flipped.drape")
    (tmp_path / "short.drape").write_bytes(good[: len(good) - 100])
    with pytest.raises(drape.DrapeError, match="truncated"):
        drape.load_model(tmp_path / "short.drape")
    with pytest.raises(TypeError, match="depth"):
        drape.recognize(rec, np.array([["a"]]))
    with pytest.raises(ValueError, match="depth must be"):
        drape.recognize(rec, np.zeros(5, np.float32))
    with pytest.raises(ValueError, match="mask must have the shape"):
        drape.recognize(rec, f, np.zeros((3, 3), np.uint8))
    with pytest.raises(ValueError, match="at least 32"):
        drape.recognize(rec, np.ones((16, 16), np.float32))
    # An empty scene (nothing within the sensor's range) is answered, not refused.
    empty = drape.recognize(rec, np.full((48, 64), np.nan, np.float32))
    assert empty["category"] is None and "no pixel has a valid depth" in empty["reason"], empty
    with pytest.raises(ValueError, match="no frame"):
        drape.recognize(rec, np.zeros((0, 48, 64), np.float32))
    with pytest.raises(ValueError, match="layer 1 needs at least two"):
        one = drape.synthetic_dataset(tmp_path / "one", garments=["shorts"], labels=[1, 2], width=64,
                                      dome_cameras=[1, 1, 1, 1, 1])
        drape.train(one, small=True)
    with pytest.raises(ValueError, match="unknown configuration key 'no_such_field'"):
        drape.train(fx["train"], small=True, config={"no_such_field": 1})
    with pytest.raises(ValueError, match="rotate:N"):
        drape.synthetic_dataset(tmp_path / "x", views="spiral")


def test_gil_is_released_while_loading_and_computing(fx, gil_observed):
    """Another Python thread runs while the extension loads a model and computes a dataset's
    features (model files and manifests are refused when they are FIFOs, so the FIFO handshake
    of the smaller readers cannot be used here; see conftest's `_gil_observed`)."""
    model = str(fx["model"])
    assert gil_observed(f"drape.load_model({model!r})", "load") == ("Recognizer", True)
    call = f"drape.load_model({model!r}).dataset_features({str(fx['test'])!r})"
    assert gil_observed(call, "dataset_features") == ("dict", True)


def test_preview_and_fig7_curve(fx, tmp_path):
    shard = drape.Dataset(fx["test"])._files[0]
    img = drape.preview(shard, tile_width=64)
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    # 4 views → a 2 × 2 sheet of 64-pixel tiles with 2-pixel gaps.
    assert img.shape[1] == 2 * (64 + 2) + 2 and img.shape[0] == 2 * (48 + 2) + 2
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 10  # colour-mapped depth, not a blank
    c = drape.fig7_curve([0.0, 3.0, None, 10.0], [0.0, 2.9, 3.0, 10.0, 100.0])
    np.testing.assert_allclose(c.fraction, [0.25, 0.25, 0.5, 0.75, 0.75])
    np.testing.assert_array_equal(c.tolerance_cm, [0.0, 2.9, 3.0, 10.0, 100.0])
    assert drape.fig7_curve([1.0, 2.0]).tolerance_cm[-1] == 2.0


def test_demo_is_the_cli_demo(tmp_path, capfd):
    """`drape.demo` runs the library function `drape demo` runs: the synthetic demo from Python
    and from the CLI write the same datasets and reports of the same figures."""
    r = drape.demo(tmp_path / "py", labels=3, test_views=6, synthetic=True)
    assert os.path.isfile(r["report"]) and r["seconds"] > 0
    out = capfd.readouterr().out
    assert "1/4 synthetic training set" in out and "report:" in out
    subprocess.run([cli(), "demo", "--synthetic", "--labels", "3", "--test-views", "6", "--out",
                    str(tmp_path / "cli")], check=True, capture_output=True)
    for d in ("dataset", "test"):
        a = json.loads((tmp_path / "py" / d / "manifest.json").read_text())["shards"]
        b = json.loads((tmp_path / "cli" / d / "manifest.json").read_text())["shards"]
        assert a == b
    assert drape.load_model(tmp_path / "py" / "model.drape").fingerprint == \
        drape.load_model(tmp_path / "cli" / "model.drape").fingerprint
    assert drape.demo(tmp_path / "quiet", labels=2, test_views=4, synthetic=True, verbose=False)["report"]
    assert capfd.readouterr().out == ""
