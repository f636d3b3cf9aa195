"""The drape, a generated shard (as `drape generate` makes it), dataset writing and lazy
reading."""

import json

import numpy as np
import pytest

import drape

FAST_DRAPE = {"max_steps": 40, "substeps": 4, "self_collision": False}


def test_drape_hangs_the_held_label_at_the_origin(towel):
    out = drape.drape(towel, 1, FAST_DRAPE)
    v = out["vertices"]
    assert v.shape == towel.vertices.shape and v.dtype == np.float32
    np.testing.assert_allclose(v[towel.label_vertices[0]], 0.0, atol=1e-4)
    assert v[:, 2].max() < 0.05 and v[:, 2].min() < -0.1  # it hangs below the gripper
    assert out["stats"]["steps"] <= 40
    with pytest.raises(ValueError, match="label 99 out of range"):
        drape.drape(towel, 99, FAST_DRAPE)


@pytest.fixture(scope="module")
def shard(towel):
    cfg = {"drape": FAST_DRAPE, "views": {"rotate": 4}, "intrinsics": {"width": 80, "height": 60, "fx": 65.0, "fy": 65.0, "cx": 39.5, "cy": 29.5},
           "sensor": "kinect", "seed": 5}
    return drape.generate_shard(towel, 2, cfg, render={"backend": "Reference"})


def test_generated_shard_is_deterministic(towel, shard):
    assert shard["depth"].shape == (4, 60, 80) and shard["mask"].shape == (4, 60, 80)
    assert (shard["mask"] > 0).sum() > 50
    assert shard["meta"]["label"] == 2 and shard["meta"]["garment"] == "towel"
    assert set(shard) == set(drape.types.Shard.__annotations__)  # with generate_shard's rest_reached
    assert set(shard["meta"]) == set(drape.types.ShardMeta.__annotations__)
    cfg = {"drape": FAST_DRAPE, "views": {"rotate": 4}, "intrinsics": {"width": 80, "height": 60, "fx": 65.0, "fy": 65.0, "cx": 39.5, "cy": 29.5},
           "sensor": "kinect", "seed": 5}
    again = drape.generate_shard(towel, 2, cfg, render={"backend": "Reference"})
    np.testing.assert_array_equal(np.nan_to_num(again["depth"], nan=-1), np.nan_to_num(shard["depth"], nan=-1))


def test_write_then_read_shard_and_dataset(shard, tmp_path):
    path = tmp_path / "towel_002.mcap"
    drape.write_shard(path, shard["meta"], shard["depth"], shard["mask"], shard["position"], shard["orientation"],
                      shard["height_group"], shard["azimuth_deg"], shard["intrinsics"], shard["mesh_ply"])
    back = drape.read_shard(path)
    np.testing.assert_array_equal(np.isnan(back["depth"]), np.isnan(shard["depth"]))
    np.testing.assert_array_equal(np.nan_to_num(back["depth"]), np.nan_to_num(shard["depth"]))
    np.testing.assert_array_equal(back["mask"], shard["mask"])
    np.testing.assert_array_equal(back["orientation"], shard["orientation"])
    assert back["meta"] == shard["meta"] and back["mesh_ply"] == shard["mesh_ply"]
    # A dataset directory: manifest + shards, read lazily one shard at a time.
    manifest = {"format": 1, "code_version": drape.__version__, "config": {}, "complete": True,
                "shards": [{"file": "towel_002.mcap", "garment": "towel", "category": "towel", "label": 2, "views": 4}]}
    (tmp_path / "manifest.json").write_text(json.dumps(manifest))
    ds = drape.Dataset(tmp_path)
    assert len(ds) == 1 and ds.shards[0]["label"] == 2
    np.testing.assert_array_equal(ds[0]["mask"], shard["mask"])
    assert [s["meta"]["label"] for s in ds] == [2]
    with pytest.raises(ValueError, match=r"\[n, 60, 80\]"):
        drape.write_shard(tmp_path / "x.mcap", shard["meta"], shard["depth"][:, :10], shard["mask"], shard["position"],
                          shard["orientation"], shard["height_group"], shard["azimuth_deg"], shard["intrinsics"])


def test_shard_equals_the_dataset_generator(towel, shard, tmp_path):
    """`generate_shard` gives what `drape generate` (drape.generate_dataset, the CLI's code path)
    writes for the same configuration and seed."""
    cfg = {"garments": ["towel"], "labels": [2], "size": "S", "edge_length": 0.05, "drape": FAST_DRAPE,
           "views": {"rotate": 4}, "intrinsics": {"width": 80, "height": 60, "fx": 65.0, "fy": 65.0, "cx": 39.5, "cy": 29.5},
           "sensor": "kinect", "seed": 5}
    rep = drape.generate_dataset(tmp_path / "ds", cfg, render={"backend": "Reference"}, jobs=1)
    assert rep["written"] == 1
    ds = drape.Dataset(tmp_path / "ds")
    got = ds[0]
    np.testing.assert_array_equal(np.nan_to_num(got["depth"], nan=-1), np.nan_to_num(shard["depth"], nan=-1))
    np.testing.assert_array_equal(got["mask"], shard["mask"])
    # The same shard; only the digest of the configuration that made it differs (this one lists
    # the garment and its labels, generate_shard's is given the garment).
    digest = "config_sha256"
    assert got["meta"][digest] != shard["meta"][digest]
    assert {k: v for k, v in got["meta"].items() if k != digest} == {
        k: v for k, v in shard["meta"].items() if k != digest}
