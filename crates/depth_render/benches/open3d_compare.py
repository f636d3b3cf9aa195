#!/usr/bin/env python3
"""Side-by-side benchmark: this crate's backends vs Open3D's RaycastingScene, same mesh, same
90 dome cameras at 640 x 480, same pixel-centre convention.

    python3 crates/depth_render/benches/open3d_compare.py [--repeats N] [--dir DIR]

Runs the `bench_scene` example (which writes the scene and times the Rust backends, each both
with `render`, fresh frames per call, and with `render_into`, the same frames reused), then
casts the same rays with Open3D and prints times, ratios and depth agreement. Needs `pip install
open3d` (0.20; Debian `libusb-1.0-0`).
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--dir", default=None)
    args = ap.parse_args()
    try:
        import open3d as o3d
    except ImportError as e:
        sys.exit(f"open3d is not installed ({e}); pip install open3d (needs libusb-1.0-0)")

    out = args.dir or tempfile.mkdtemp(prefix="depth_render_bench_")
    root = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
    subprocess.run(
        ["cargo", "run", "--release", "-q", "-p", "depth_render", "--example", "bench_scene",
         "--", out, str(args.repeats)],
        cwd=root, check=True)

    counts = json.load(open(os.path.join(out, "mesh.json")))
    verts = np.fromfile(os.path.join(out, "vertices.f32"), dtype="<f4").reshape(-1, 3)
    faces = np.fromfile(os.path.join(out, "faces.u32"), dtype="<u4").reshape(-1, 3)
    assert len(verts) == counts["vertices"] and len(faces) == counts["faces"]
    cams = json.load(open(os.path.join(out, "cameras.json")))
    intr, views = cams["intrinsics"], cams["views"]
    w, h = intr["width"], intr["height"]

    # Rays through integer pixel centres (Open3D's create_rays_pinhole would use u + 0.5);
    # directions have unit camera-z, so t_hit is the camera-axis depth.
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    d_cam = np.stack([(u - intr["cx"]) / intr["fx"], (v - intr["cy"]) / intr["fy"],
                      np.ones_like(u)], axis=-1).reshape(-1, 3)
    rays = []
    for view in views:
        r, t = np.array(view["world_from_camera"][0]), np.array(view["world_from_camera"][1])
        d = d_cam @ r.T
        o = np.broadcast_to(t, d.shape)
        rays.append(o3d.core.Tensor(np.concatenate([o, d], axis=1).astype(np.float32)))

    scene = o3d.t.geometry.RaycastingScene()
    mesh = o3d.t.geometry.TriangleMesh()
    mesh.vertex.positions = o3d.core.Tensor(verts)
    mesh.triangle.indices = o3d.core.Tensor(faces.astype(np.int32))
    scene.add_triangles(mesh)
    scene.cast_rays(rays[0])  # builds the BVH outside the timed loop

    best = float("inf")
    depth = None
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        res = [scene.cast_rays(r)["t_hit"].numpy() for r in rays]
        best = min(best, time.perf_counter() - t0)
        depth = res
    o3d_depth = np.stack([d.reshape(h, w) for d in depth[:6]]).astype(np.float32)
    o3d_depth[~np.isfinite(o3d_depth)] = np.nan

    timings = json.load(open(os.path.join(out, "timings.json")))
    print(f"scene: {len(verts)} vertices, {len(faces)} triangles, {len(views)} views {w}x{h}")
    print(f"{'backend':<26}{'90 views (s)':>14}{'ms/view':>10}{'vs Open3D':>12}   agreement with Open3D (first 6 views)")
    print(f"{'open3d':<26}{best:>14.3f}{1000 * best / len(views):>10.2f}{1.0:>11.1f}x")
    for name, t in timings.items():
        if "seconds_90_views" not in t:
            print(f"({name}: {t})")
            continue
        ours = np.fromfile(os.path.join(out, f"depth_{name}.f32"), dtype="<f4").reshape(6, h, w)
        either = ~np.isnan(ours) | ~np.isnan(o3d_depth)
        both = ~np.isnan(ours) & ~np.isnan(o3d_depth)
        close = both & (np.abs(np.nan_to_num(ours) - np.nan_to_num(o3d_depth)) <= 1e-3)
        agreement = (f"{100 * close.sum() / either.sum():.3f} % of {either.sum()} px within 1 mm"
                     f"  [{t['device']}]")
        # `render` allocates fresh frames per call (as Open3D allocates its outputs);
        # `render_into` reuses the caller's frames (no page faults), as dataset generation does.
        for call, key in [("render", "seconds_90_views"),
                          ("render_into", "seconds_90_views_render_into")]:
            if key not in t:
                continue
            s = t[key]
            label = f"{name} {call}"
            print(f"{label:<26}{s:>14.3f}{1000 * s / len(views):>10.2f}{best / s:>11.1f}x   "
                  f"{agreement if call == 'render' else '(same frames)'}")


if __name__ == "__main__":
    main()
