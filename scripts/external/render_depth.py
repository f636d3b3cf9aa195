#!/usr/bin/env python3
"""Depth renders of a rested garment mesh with Open3D's ray caster and an own sensor model.

Scene: the rested mesh from ``mujoco_drape.py`` (grasp point at the world origin, z up) plus a
gripper: a box 3 x 3 x 5 cm whose bottom face is 0.5 cm above the grasp point (no arm/rod
above it). No background (rays that miss return nothing). A *rotating capture*: the garment and
gripper turn about the vertical axis through the grasp point, 30 views every 12 degrees from a
random start angle. The camera looks horizontally at the garment's mid-height (bounding box
centre) from a random distance in [1.3, 1.7] m, with per-view elevation jitter N(0, 2 deg) and
roll jitter N(0, 1.5 deg) and +-1 cm position jitter.

Sensor model ("ext-stereo", deliberately not drape's Kinect model, see
crates/depth_render/src/sensor.rs there): an active-stereo / structured-light camera

* 640 x 480, fx = fy = 570 px, principal point (319.5 + N(0,2), 239.5 + N(0,2)) px.
* Triangulation with baseline b = 5.5 cm, projector/second camera on the camera's **-x** side,
  disparity d = fx b / z.
* Axial noise: Gaussian in disparity, sigma_d = 0.06 px (so sigma_z = z^2 sigma_d / (fx b),
  4.3 mm at 1.5 m, growing with z^2), then disparity quantisation to 1/10 px
  (depth step z^2 / (10 fx b) = 7.2 mm at 1.5 m).
* Missing returns: (a) projector shadow: the surface point cannot see the projector (exact,
  shadow ray cast in the scene); (b) grazing incidence: drop probability logistic in the angle
  between the viewing ray and the surface normal, 50 % at 78 deg, scale 2.5 deg; (c) depth edges:
  pixels whose 4-neighbourhood has a depth jump > 3 cm: the far-side pixel is lost with
  probability 0.3, and edge pixels become "flying pixels" (depth linearly mixed between the two
  sides with a uniform weight) with probability 0.15; (d) random isolated holes, 0.3 % of
  pixels; (e) range 0.4-4.0 m.
* No return is written as 0 (float32 metres otherwise), as a real Kinect/RealSense does.

Usage::

  python3 scripts/external/render_depth.py --mesh out/ext/cmp/mujoco-jeans-1/jeans_001.obj \
      --out out/ext/frames --seed 3 [--ideal] [--preview out/ext/previews/x.png]
"""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import meshcheck  # noqa: E402

W, H = 640, 480
SENSOR = dict(fx=570.0, baseline=0.055, sigma_disp=0.06, subpixel=10, graze50_deg=78.0,
              graze_scale_deg=2.5, edge_jump=0.03, edge_drop=0.3, flying=0.15, holes=0.003,
              zmin=0.4, zmax=4.0)
GRIPPER = dict(size=(0.03, 0.03, 0.05), gap=0.005)


def gripper_mesh():
    sx, sy, sz = GRIPPER["size"]
    z0 = GRIPPER["gap"]
    c = np.array([[x, y, z] for x in (-sx / 2, sx / 2) for y in (-sy / 2, sy / 2) for z in (z0, z0 + sz)])
    f = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    return c, f


def rotz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def look_rotation(cam, target, roll):
    """World->camera rotation (rows = camera x right, y down, z forward)."""
    fwd = target - cam
    fwd /= np.linalg.norm(fwd)
    up = np.array([0, 0, 1.0])
    right = np.cross(fwd, up)
    right /= np.linalg.norm(right)
    down = np.cross(fwd, right)
    R = np.stack([right, down, fwd])
    cr, sr = np.cos(roll), np.sin(roll)
    Rr = np.array([[cr, -sr, 0], [sr, cr, 0], [0, 0, 1]])
    return Rr @ R


def render_view(scene_mesh, R, cam, cx, cy, rng, ideal=False, s=SENSOR):
    import open3d as o3d

    v, f = scene_mesh
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(v.astype(np.float32)), o3d.core.Tensor(f.astype(np.uint32)))
    fx = s["fx"]
    u, w = np.meshgrid(np.arange(W), np.arange(H))
    dc = np.stack([(u - cx) / fx, (w - cy) / fx, np.ones_like(u, dtype=float)], axis=-1)  # camera frame, z=1
    dw = dc @ R  # to world (R rows are camera axes)
    rays = np.concatenate([np.broadcast_to(cam, dw.shape), dw], axis=-1).reshape(-1, 6).astype(np.float32)
    ans = scene.cast_rays(o3d.core.Tensor(rays))
    t = ans["t_hit"].numpy().reshape(H, W).astype(np.float64)  # = z depth (direction has z=1)
    hit = np.isfinite(t)
    z = np.where(hit, t, 0.0)
    if ideal:
        return z.astype(np.float32)
    nrm = ans["primitive_normals"].numpy().reshape(H, W, 3)
    dn = dw / np.linalg.norm(dw, axis=-1, keepdims=True)
    cosang = np.abs(np.einsum("ijk,ijk->ij", nrm, dn))
    ang = np.degrees(np.arccos(np.clip(cosang, 0, 1)))
    valid = hit.copy()
    # (b) grazing incidence
    pg = 1.0 / (1.0 + np.exp(-(ang - s["graze50_deg"]) / s["graze_scale_deg"]))
    valid &= rng.random((H, W)) >= pg
    # (a) projector shadow: projector at camera + (-b) * camera x axis
    proj = cam - s["baseline"] * R[0]
    P = cam + dw * z[..., None]
    idx = np.nonzero(hit.ravel())[0]
    if len(idx):
        Pf = P.reshape(-1, 3)[idx]
        dirp = proj - Pf
        dist = np.linalg.norm(dirp, axis=1, keepdims=True)
        dirp = dirp / dist
        orig = Pf + dirp * 2e-3
        sr = np.concatenate([orig, dirp], axis=1).astype(np.float32)
        occ = scene.test_occlusions(o3d.core.Tensor(sr), tnear=0.0, tfar=float(dist.max())).numpy()
        th = scene.cast_rays(o3d.core.Tensor(sr))["t_hit"].numpy()
        shadow = np.isfinite(th) & (th < dist[:, 0] - 4e-3) & occ
        vv = valid.ravel()
        vv[idx[shadow]] = False
        valid = vv.reshape(H, W)
    # (c) depth edges
    zz = np.where(hit, z, 1e3)
    out = z.copy()
    for dy, dx in ((0, 1), (0, -1), (1, 0), (-1, 0)):
        nb = np.roll(np.roll(zz, dy, axis=0), dx, axis=1)
        jump = np.abs(nb - zz) > s["edge_jump"]
        far = jump & (zz > nb)
        valid &= ~(far & (rng.random((H, W)) < s["edge_drop"] / 2))  # two sides at most -> ~0.3
        fly = jump & hit & (nb < 1e2) & (rng.random((H, W)) < s["flying"] / 2)
        wgt = rng.random((H, W))
        out = np.where(fly, (1 - wgt) * out + wgt * np.where((nb < 1e2), nb, out), out)
    # (d) random holes
    valid &= rng.random((H, W)) >= s["holes"]
    # axial noise in disparity + quantisation
    fb = fx * s["baseline"]
    disp = fb / np.where(valid, out, 1.0)
    disp = disp + rng.normal(0.0, s["sigma_disp"], size=disp.shape)
    disp = np.round(disp * s["subpixel"]) / s["subpixel"]
    zq = fb / np.maximum(disp, 1e-6)
    valid &= (zq >= s["zmin"]) & (zq <= s["zmax"])
    return np.where(valid, zq, 0.0).astype(np.float32)


def rotating_capture(v, f, out_dir, rng, n_views=30, step_deg=12.0, ideal=False, with_gripper=True, fit=False):
    """Renders n_views frames into out_dir/NNN.npy; returns the capture parameters.
    fit: after drawing the distance in [1.3, 1.7] m, move the camera back (if needed) until the
    garment and gripper fit the vertical field of view with 10 % margin (an ablation: the default
    fixed-distance capture cuts long garments off, as a fixed real camera would)."""
    os.makedirs(out_dir, exist_ok=True)
    if with_gripper:
        gv, gf = gripper_mesh()
        sv = np.concatenate([v, gv]); sf = np.concatenate([f, gf + len(v)])
    else:
        sv, sf = v, f
    start = rng.uniform(0, 360)
    dist = rng.uniform(1.3, 1.7)
    lo, hi = v.min(0), v.max(0)
    zc = 0.5 * (lo[2] + hi[2])
    if fit:
        top = GRIPPER["gap"] + GRIPPER["size"][2] if with_gripper else hi[2]
        half = 0.5 * (top - lo[2])
        zc = 0.5 * (top + lo[2])
        radius = float(np.max(np.linalg.norm(v[:, :2], axis=1)))
        need = 1.1 * half * SENSOR["fx"] / (H / 2) + radius
        dist = max(dist, need)
    cx = 319.5 + rng.normal(0, 2); cy = 239.5 + rng.normal(0, 2)
    params = dict(start_deg=start, distance_m=dist, target_height_m=zc, cx=cx, cy=cy, fit=fit, views=[])
    for k in range(n_views):
        a = np.radians(start + k * step_deg)
        Rz = rotz(a)
        vw = sv @ Rz.T
        elev = np.radians(rng.normal(0, 2.0)); roll = np.radians(rng.normal(0, 1.5))
        cam = np.array([0.0, -dist, zc]) + rng.normal(0, 0.01, 3)
        target = np.array([0.0, 0.0, zc + dist * np.tan(elev)])
        R = look_rotation(cam, target, roll)
        frame = render_view((vw, sf), R, cam, cx, cy, rng, ideal=ideal)
        np.save(os.path.join(out_dir, f"{k:03d}.npy"), frame)
        params["views"].append(dict(angle_deg=(start + k * step_deg) % 360, elev_deg=float(np.degrees(elev)),
                                    roll_deg=float(np.degrees(roll))))
    return params


def preview_png(frames, path, cols=6):
    """Contact sheet of depth frames (near = bright, no return = black)."""
    from PIL import Image
    tiles = []
    for fr in frames:
        z = fr.copy()
        m = z > 0
        img = np.zeros(z.shape, np.uint8)
        if m.any():
            lo, hi = np.percentile(z[m], 1), np.percentile(z[m], 99)
            img[m] = np.clip(255 - 200 * (z[m] - lo) / max(hi - lo, 1e-3), 30, 255).astype(np.uint8)
        tiles.append(img[::2, ::2])
    rows = [np.concatenate(tiles[i:i + cols] + [np.zeros_like(tiles[0])] * (cols - len(tiles[i:i + cols])), axis=1)
            for i in range(0, len(tiles), cols)]
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    Image.fromarray(np.concatenate(rows, axis=0)).save(path)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mesh", required=True, help="rested mesh OBJ (mujoco_drape.py output)")
    ap.add_argument("--out", required=True, help="directory for NNN.npy frames")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--views", type=int, default=30)
    ap.add_argument("--ideal", action="store_true", help="no sensor model")
    ap.add_argument("--no-gripper", action="store_true")
    ap.add_argument("--preview", help="write a PNG contact sheet here")
    a = ap.parse_args()
    v, f = meshcheck.read_obj(a.mesh)
    rng = np.random.default_rng(a.seed)
    p = rotating_capture(v, f, a.out, rng, n_views=a.views, ideal=a.ideal, with_gripper=not a.no_gripper)
    if a.preview:
        preview_png([np.load(os.path.join(a.out, f"{k:03d}.npy")) for k in range(a.views)], a.preview)
    print(f"{a.views} views, start {p['start_deg']:.1f} deg, distance {p['distance_m']:.2f} m -> {a.out}")


if __name__ == "__main__":
    main()
