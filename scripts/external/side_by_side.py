#!/usr/bin/env python3
"""Side-by-side ideal depth renders of two rested meshes of the same grasp (e.g. drape's
``drape hang`` OBJ and mujoco_drape.py's OBJ; both put the grasp point at the origin, z up),
same cameras: 6 views, 60 degrees apart, 1.5 m, no sensor noise. Top row = first mesh.

  drape hang --garment out/ext/garments03/jeans.obj --label 1 --edge-length 0.03 --out out/ext/cmp/dh
  python3 scripts/external/side_by_side.py out/ext/cmp/dh/jeans_001.obj \
      out/ext/test-s2/meshes/jeans_L01.obj out/ext/previews/side-jeans_L01.png
"""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import meshcheck  # noqa: E402
import render_depth as rd  # noqa: E402


def views(v, f, zc, n=6):
    gv, gf = rd.gripper_mesh()
    sv = np.concatenate([v, gv]); sf = np.concatenate([f, gf + len(v)])
    out = []
    for k in range(n):
        vw = sv @ rd.rotz(np.radians(360.0 * k / n)).T
        cam = np.array([0.0, -1.5, zc])
        R = rd.look_rotation(cam, np.array([0.0, 0.0, zc]), 0.0)
        out.append(rd.render_view((vw, sf), R, cam, 319.5, 239.5, None, ideal=True))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("first"); ap.add_argument("second"); ap.add_argument("png")
    a = ap.parse_args()
    A = meshcheck.read_obj(a.first); B = meshcheck.read_obj(a.second)
    zc = 0.5 * min(A[0][:, 2].min(), B[0][:, 2].min())
    frames = views(*A, zc) + views(*B, zc)
    rd.preview_png(frames, a.png, cols=6)
    for name, (v, _) in (("first", A), ("second", B)):
        ext = v.max(0) - v.min(0)
        print(f"{name}: extent x {ext[0]:.2f} y {ext[1]:.2f} z {ext[2]:.2f} m")
    print("->", a.png)


if __name__ == "__main__":
    main()
