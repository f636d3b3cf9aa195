"""`drape.distributed.generate` on a local Ray cluster writes the files `generate_dataset` (the
code path of `drape generate`) writes, byte for byte; a worker killed mid-shard is retried; a
shard that keeps failing is named while the others are written and the manifest stays
incomplete."""

import hashlib
import json
import os
import subprocess
import sys

import numpy as np
import pytest

import drape
from drape import distributed

try:
    import ray
except ImportError:
    # A failure wherever the tests run, never a skip: the README's test command installs Ray.
    pytest.fail("Ray is not installed: run scripts/install-test-deps.sh (drape.distributed's tests need it)",
                pytrace=False)

# A seconds-cheap dataset: coarse shorts, two labels, three small views each.
CFG = {
    "garments": ["shorts"], "labels": [1, 7], "edge_length": 0.04, "views": {"rotate": 3}, "sensor": "kinect",
    "seed": 5, "perturb_material": 0.3, "drape": {"max_steps": 60},
    "intrinsics": {"width": 80, "height": 60, "fx": 66.0, "fy": 66.0, "cx": 39.5, "cy": 29.5},
}
RENDER = {"backend": "reference"}
FILES = ["manifest.json", "shorts_001.mcap", "shorts_007.mcap"]


def digests(d):
    """SHA-256 of every file but the lock (which holds its last holder's PID)."""
    return {f: hashlib.sha256((d / f).read_bytes()).hexdigest() for f in sorted(os.listdir(d))
            if f != ".drape.lock" and (d / f).is_file()}


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    kill_dir = tmp_path_factory.mktemp("kill") / "armed"
    # Workers inherit the driver's environment; the hook does nothing until the directory exists.
    os.environ[distributed._KILL_ONCE] = str(kill_dir)
    if ray.is_initialized():
        ray.shutdown()
    ray.init(num_cpus=2, include_dashboard=False, logging_level="warning", log_to_driver=False)
    yield kill_dir
    ray.shutdown()
    os.environ.pop(distributed._KILL_ONCE, None)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("reference")
    rep = drape.generate_dataset(out, CFG, render=RENDER, jobs=2)
    assert rep["written"] == 2
    return digests(out)


def test_same_bytes_as_generate_dataset(cluster, reference, tmp_path, capsys):
    assert sorted(reference) == FILES
    rep = distributed.generate(CFG, tmp_path, render=RENDER)
    assert rep["written"] == 2 and rep["skipped"] == 0 and isinstance(rep["not_at_rest"], list)
    assert digests(tmp_path) == reference
    assert json.loads((tmp_path / "manifest.json").read_text())["complete"] is True
    assert "2/2 shards done, 0 failed" in capsys.readouterr().err
    # A rerun keeps the finished shards and rewrites the same manifest.
    again = distributed.generate(CFG, tmp_path, render=RENDER, progress=False)
    assert again["written"] == 0 and again["skipped"] == 2
    assert digests(tmp_path) == reference


def test_a_killed_worker_is_retried_and_the_bytes_are_the_same(cluster, reference, tmp_path):
    cluster.mkdir()
    rep = distributed.generate(CFG, tmp_path, render=RENDER, max_retries=2, progress=False)
    killed = (cluster / "killed").read_text()
    assert killed in FILES
    assert rep["written"] == 2
    # The partial file the dead worker left was overwritten by the retry, and renamed.
    assert digests(tmp_path) == reference


def test_a_failing_shard_is_named_and_the_manifest_stays_incomplete(cluster, reference, tmp_path):
    (tmp_path / "shorts_007.mcap").mkdir()  # the shard's rename can never land
    with pytest.raises(distributed.GenerationFailed) as e:
        distributed.generate(CFG, tmp_path, render=RENDER, force=True, progress=False)
    assert list(e.value.failures) == ["shorts_007.mcap"]
    assert "directory" in e.value.failures["shorts_007.mcap"].lower()
    assert "shorts_007.mcap" in str(e.value) and isinstance(e.value, drape.DrapeError)
    got = digests(tmp_path)
    assert got["shorts_001.mcap"] == reference["shorts_001.mcap"]
    assert not [f for f in os.listdir(tmp_path) if f.endswith(".partial")]
    assert json.loads((tmp_path / "manifest.json").read_text())["complete"] is False
    # The lock was released: another writer may take the directory now.
    with drape._drape.DatasetLock(tmp_path) as lock:
        assert lock.held
    assert not lock.held


def test_a_bad_config_is_refused_before_the_directory_is_made(cluster, tmp_path):
    out = tmp_path / "never"
    with pytest.raises(ValueError, match="edge_length"):
        distributed.generate({**CFG, "edge_length": -1.0}, out)
    assert not out.exists()


def test_import_without_ray_and_the_cli_help():
    code = (
        "import sys; sys.modules['ray'] = None\n"
        "import drape, drape.distributed\n"
        "try:\n"
        "    drape.distributed.generate({}, 'unused')\n"
        "except ImportError as e:\n"
        "    assert 'pip install' in str(e), e\n"
        "    print('ok')\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr
    h = subprocess.run([sys.executable, "-m", "drape.distributed", "generate", "--help"], capture_output=True, text=True)
    assert h.returncode == 0, h.stderr
    for opt in ("--out", "--garments", "--labels", "--edge-length", "--seed", "--sensor", "--views", "--address", "--force",
                "--vary", "--drapes-per-label", "--grasps", "--perturb-material", "--all-edge-pairs"):
        assert opt in h.stdout
    h = subprocess.run([sys.executable, "-m", "drape.distributed", "train", "--help"], capture_output=True, text=True)
    assert h.returncode == 0, h.stderr
    for opt in ("--data", "--out", "--config", "--seed", "--codebook-size", "--lambda", "--step", "--bin",
                "--crop-size", "--groups", "--small", "--address", "--max-retries"):
        assert opt in h.stdout


def test_the_cli_writes_what_drape_generate_writes(tmp_path):
    """`python -m drape.distributed generate` takes `drape generate`'s options by the same names
    and writes its files (a Ray cluster of its own, in a fresh process)."""
    from test_recognize_cli import cli

    args = ["--garments", "shorts", "--labels", "1,7", "--edge-length", "0.04", "--views", "rotate:2",
            "--sensor", "kinect", "--seed", "3", "--backend", "reference", "--vary", "train",
            "--drapes-per-label", "1", "--perturb-material", "0.2", "--grasps", "labels"]
    a, b = tmp_path / "cli", tmp_path / "ray"
    subprocess.run([cli(), "generate", "--out", str(a), *args], check=True, capture_output=True)
    env = {k: v for k, v in os.environ.items() if k != distributed._KILL_ONCE}
    r = subprocess.run([sys.executable, "-m", "drape.distributed", "generate", "--out", str(b), *args], env=env,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout.strip().splitlines()[-1])["written"] == 2
    assert sorted(digests(b)) == FILES and digests(b) == digests(a)


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    """A seconds-cheap trainable dataset: three categories, three labels each."""
    return drape.synthetic_dataset(tmp_path_factory.mktemp("synthetic"), labels=(1, 2, 3))


def test_train_gives_the_model_of_drape_train(cluster, synthetic, tmp_path, capsys):
    ref = drape.train(synthetic, small=True, seed=4)
    m = distributed.train(synthetic, tmp_path / "model.drape", small=True, seed=4)
    assert m.fingerprint == ref.fingerprint
    assert np.array_equal(m.codebook, ref.codebook)
    assert m.training["views"] == ref.training["views"] and m.training["shards"] == 9
    assert drape.load_model(tmp_path / "model.drape").fingerprint == ref.fingerprint
    err = capsys.readouterr().err
    assert "9/9 codebook draws done, 0 failed" in err and "9/9 shard features done, 0 failed" in err
    # Another seed is another model (the fingerprint is not blind).
    assert distributed.train(synthetic, small=True, seed=5, progress=False).fingerprint != ref.fingerprint


def test_dataset_features_are_the_recognizers(cluster, synthetic):
    rec = drape.train(synthetic, small=True)
    want = rec.dataset_features(synthetic)
    got = distributed.dataset_features(rec, synthetic, progress=False)
    assert sorted(got) == sorted(want)
    for k in ("x", "category", "label", "height_group", "shard"):
        assert got[k].dtype == want[k].dtype and np.array_equal(got[k], want[k]), k
    assert got["skipped"] == want["skipped"]


def test_a_failing_training_shard_is_named_and_no_model_is_written(cluster, synthetic, tmp_path):
    import shutil

    data = tmp_path / "data"
    shutil.copytree(synthetic, data)
    manifest = json.loads((data / "manifest.json").read_text())
    bad = manifest["shards"][4]["file"]
    raw = bytearray((data / bad).read_bytes())
    raw[len(raw) // 2] ^= 0xFF  # the shard no longer matches its recorded hash
    (data / bad).write_bytes(bytes(raw))
    with pytest.raises(distributed.TrainingFailed) as e:
        distributed.train(data, tmp_path / "model.drape", small=True, progress=False, max_retries=0)
    assert list(e.value.failures) == [bad] and bad in str(e.value)
    assert isinstance(e.value, drape.DrapeError)
    assert not (tmp_path / "model.drape").exists()


def test_the_train_cli_writes_what_drape_train_writes(synthetic, tmp_path):
    """`python -m drape.distributed train` takes `drape train`'s options by the same names and
    writes its model (equal fingerprints; a Ray cluster of its own, in a fresh process)."""
    from test_recognize_cli import cli

    args = ["--small", "--seed", "2", "--codebook-size", "48", "--lambda", "0.2", "--groups", "2,3,4"]
    a, b = tmp_path / "cli.drape", tmp_path / "ray.drape"
    subprocess.run([cli(), "train", "--data", str(synthetic), "--out", str(a), *args], check=True,
                   capture_output=True)
    env = {k: v for k, v in os.environ.items() if k != distributed._KILL_ONCE}
    r = subprocess.run([sys.executable, "-m", "drape.distributed", "train", "--data", str(synthetic), "--out", str(b),
                        *args], env=env, capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stderr
    want = drape.load_model(a)
    assert want.n_atoms == 48
    assert json.loads(r.stdout.strip().splitlines()[-1])["fingerprint"] == want.fingerprint
    assert drape.load_model(b).fingerprint == want.fingerprint


def test_a_damaged_or_mismatched_part_is_a_typed_error(synthetic):
    """The parts cross in the core's checksummed wire format: a flipped byte is DrapeError naming
    what was read, another kind of part ValueError naming the kind expected."""
    from drape import _drape

    rec = drape.train(synthetic, small=True)
    cfg, garments, codebook = _drape.features_task_args(rec)
    part = bytes(_drape.train_features_shard(synthetic, cfg, 0, garments, codebook))
    assert part[:8] == b"DRAPEFTR" and bytes(codebook)[:8] == b"DRAPECBK"
    # A good part decodes; the same part with one payload byte flipped does not.
    assert len(_drape.merge_features([part])["x"]) > 0
    bad = bytearray(part)
    bad[-3] ^= 0x40
    with pytest.raises(drape.DrapeError, match="feature part of a drape training task: checksum mismatch"):
        _drape.merge_features([bytes(bad)])
    cb = bytearray(codebook)
    cb[-1] ^= 0x01
    with pytest.raises(drape.DrapeError, match="codebook of a drape training task: checksum mismatch"):
        _drape.train_features_shard(synthetic, cfg, 0, garments, bytes(cb))
    # A codebook where a feature part is expected: refused before anything is decoded.
    with pytest.raises(ValueError, match="feature part of a drape training task"):
        _drape.merge_features([bytes(codebook)])
