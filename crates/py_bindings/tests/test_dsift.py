"""Dense SIFT from Python equals the Rust `features` crate's result bit for bit.

The reference is `examples/dsift_reference.rs` (built by scripts/test-python.sh, path in
DRAPE_DSIFT_REFERENCE), which calls `features::DenseSift::extract` directly on the same bytes.
"""

import os
import pathlib
import subprocess

import numpy as np
import pytest

import drape


def _reference_tool() -> str:
    path = os.environ.get("DRAPE_DSIFT_REFERENCE")
    if not path:
        target = os.environ.get("CARGO_TARGET_DIR", str(pathlib.Path.home() / ".cache/drape/target"))
        path = os.path.join(target, "release", "examples", "dsift_reference")
    if not os.path.exists(path):
        pytest.fail(
            f"the Rust reference tool {path} is missing: build it with "
            "`cargo build --release -p py_bindings --example dsift_reference` (scripts/test-python.sh does)"
        )
    return path


def _rust_dsift(tmp_path, image: np.ndarray, config: dict):
    img = tmp_path / "image.f32"
    img.write_bytes(np.ascontiguousarray(image, dtype="<f4").tobytes())
    cfg = tmp_path / "config.json"
    cfg.write_text(drape.config_json("dsift", config))
    out = tmp_path / "out"
    subprocess.run([_reference_tool(), str(img), str(image.shape[1]), str(image.shape[0]), str(cfg), str(out)], check=True)
    frames = np.fromfile(f"{out}.frames.f32", dtype="<f4").reshape(-1, 3)
    descr = np.fromfile(f"{out}.descr.f32", dtype="<f4").reshape(-1, 128)
    sizes = np.fromfile(f"{out}.sizes.f32", dtype="<f4")
    return frames, descr, sizes


CONFIGS = [
    {},  # the paper's: fast mode, bin 4, step 4
    {"fast": False, "bin_size": 5, "step": 3},  # Gaussian window
    {"bounds": [3, 2, 50, 40], "smoothing_sigma": 1.2},
    {"multiscale": {"sizes": [4, 6], "magnif": 6.0, "contrast_threshold": 0.005}},
]


@pytest.mark.parametrize("config", CONFIGS, ids=["fast", "gaussian", "bounds+smooth", "multiscale"])
def test_dense_sift_is_bit_identical_to_rust(tmp_path, textured, config):
    rng = np.random.default_rng(0)
    image = np.ascontiguousarray(textured + 0.05 * rng.standard_normal(textured.shape).astype(np.float32))
    frames, descr, sizes = drape.DenseSift(config).extract(image)
    rf, rd, rs = _rust_dsift(tmp_path, image, config)
    assert descr.dtype == np.float32 and descr.shape == rd.shape and len(rd) > 10
    np.testing.assert_array_equal(frames.view(np.uint32), rf.view(np.uint32))
    np.testing.assert_array_equal(descr.view(np.uint32), rd.view(np.uint32))
    np.testing.assert_array_equal(sizes.view(np.uint32), rs.view(np.uint32))


def test_frame_layout_and_descriptor_normalisation(textured):
    frames, descr, sizes = drape.DenseSift().extract(textured)
    # vl_dsift: first centre at bound_min + 1.5 · bin_size, then every `step` while it fits.
    xs = np.unique(frames[:, 0])
    np.testing.assert_array_equal(xs, 6.0 + 4.0 * np.arange(len(xs)))
    assert xs.max() + 6 <= 63
    norms = np.linalg.norm(descr, axis=1)
    np.testing.assert_allclose(norms[norms > 0], 1.0, rtol=1e-5)
    assert descr.max() <= 0.2 / 0.2 and (sizes == 4).all()
    _, d8, _ = drape.DenseSift().extract_u8(textured)
    np.testing.assert_array_equal(d8, np.minimum(512 * descr, 255).astype(np.uint8))


def test_on_object_and_depth_paths(textured):
    mask = np.zeros(textured.shape, np.uint8)
    mask[:, :32] = 255
    s = drape.DenseSift()
    f_all, _, _ = s.extract(textured)
    f_obj, d_obj, _ = s.extract_on_object(textured, mask, 0.5)
    assert 0 < len(f_obj) < len(f_all)
    assert (f_obj[:, 0] <= 32).all()
    depth = np.where(mask > 0, 1.0 + 0.1 * textured, np.nan).astype(np.float32)
    f_d, d_d, _ = s.extract_depth(depth, mask)
    intensity = drape.depth_to_intensity(depth, mask)
    f_i, d_i, _ = s.extract_on_object(intensity, mask, 0.5)
    np.testing.assert_array_equal(d_d, d_i)
    batch = s.extract_batch([textured, textured[:40, :40]])
    np.testing.assert_array_equal(batch[0][1], s.extract(textured)[1])
