"""Camera layouts, rendering (reference rasterizer) against the analytic depth of a plane, the
sensor model, and the crop."""

import numpy as np
import pytest

import drape


def test_dome_is_the_paper_layout():
    v = drape.dome((0.0, 0.0, -0.45))
    assert v["rotation"].shape == (90, 3, 3)
    np.testing.assert_array_equal(np.bincount(v["height_group"])[1:], [9, 18, 36, 18, 9])
    # Every camera is 1.5 m from the target and its optical axis (column 2) points at it.
    d = v["translation"] - np.array([0.0, 0.0, -0.45])
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.5, rtol=1e-12)
    np.testing.assert_allclose(v["rotation"][:, :, 2], -d / 1.5, atol=1e-12)
    r = drape.rotation_capture(views_per_turn=12)
    assert r["rotation"].shape == (12, 3, 3) and (r["height_group"] == 0).all()


def test_render_plane_matches_analytic_depth(plane_scene):
    v, f, views = plane_scene
    r = drape.Renderer(backend="Reference", intrinsics={"width": 64, "height": 48, "fx": 50.0, "fy": 50.0, "cx": 31.5, "cy": 23.5})
    depth, mask = r.render([(v, f, True)], views)
    assert depth.shape == (1, 48, 64) and depth.dtype == np.float32 and mask.dtype == np.uint8
    # The plate's plane: z = 1.5 + x / 3 (x from −0.3 → 1.4 to 0.3 → 1.6). Along the ray of
    # pixel (u, v): x = z (u − cx) / fx ⇒ z = 1.5 / (1 − (u − cx) / (3 fx)).
    vv, uu = np.nonzero(mask[0])
    assert len(uu) > 100
    z = 1.5 / (1 - (uu - 31.5) / (3 * 50.0))
    np.testing.assert_allclose(depth[0, vv, uu], z, rtol=1e-5)
    assert np.isnan(depth[0][mask[0] == 0]).all()


def test_kinect_sensor_is_seeded_and_noisy(plane_scene):
    v, f, views = plane_scene
    intr = {"width": 64, "height": 48, "fx": 50.0, "fy": 50.0, "cx": 31.5, "cy": 23.5}
    depth, mask = drape.Renderer(backend="Reference", intrinsics=intr).render([(v, f, True)], views)
    a = drape.apply_sensor(depth, mask, "kinect", seed=3, intrinsics=intr)
    b = drape.apply_sensor(depth, mask, "kinect", seed=3, intrinsics=intr)
    c = drape.apply_sensor(depth, mask, "kinect", seed=4, intrinsics=intr)
    np.testing.assert_array_equal(a[0], b[0])
    assert not np.array_equal(np.nan_to_num(a[0]), np.nan_to_num(c[0]))
    ok = ~np.isnan(a[0]) & ~np.isnan(depth)
    err = a[0][ok] - depth[ok]
    # Axial σ(z) = 0.0012 + 0.0019 (z − 0.4)² ≈ 3.5 mm at 1.5 m, plus disparity quantisation of
    # step q = z² / (8 · fx · baseline) = 75 mm at this tiny focal length (q/√12 ≈ 22 mm).
    z = 1.5
    sigma = 0.0012 + 0.0019 * (z - 0.4) ** 2
    q = z * z / (8 * 50.0 * 0.075)
    bound = np.hypot(sigma, q / np.sqrt(12))
    assert 0.3 * bound < err.std() < 1.5 * bound
    ideal = drape.apply_sensor(depth, mask, "ideal", intrinsics=intr)
    np.testing.assert_array_equal(ideal[0], depth)


def test_crop_to_mask():
    d = np.full((10, 20), np.nan, np.float32)
    m = np.zeros((10, 20), np.uint8)
    m[3, 5] = m[6, 9] = 255
    d[3, 5], d[6, 9] = 1.0, 2.0
    cd, cm, x0, y0 = drape.crop_to_mask(d, m, margin=2)
    assert (x0, y0, cd.shape) == (3, 1, (8, 9))
    assert cd[6 - 1, 9 - 3] == 2.0
    assert drape.crop_to_mask(d, np.zeros_like(m)) is None


def test_render_rejects_bad_meshes(plane_scene):
    v, f, views = plane_scene
    r = drape.Renderer(backend="Reference")
    bad = f.copy()
    bad[0, 0] = 99
    with pytest.raises(ValueError, match="references vertex 99"):
        r.render([(v, bad, True)], views)
    vn = v.copy()
    vn[1, 2] = np.nan
    with pytest.raises(ValueError, match="not finite"):
        r.render([(vn, f, True)], views)
