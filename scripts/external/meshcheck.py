#!/usr/bin/env python3
"""Mesh statistics shared by the external (non-drape) test-set harness.

* ``read_obj`` / ``write_obj`` / ``write_ply``: minimal triangle-mesh I/O (``v`` and ``f`` lines).
* ``edges`` / ``edge_strain``: unique mesh edges and the strain of each edge against the rest
  (flat, exported) lengths: ``len / rest - 1`` (positive = stretched).
* ``count_crossings``: layer crossings = the number of *non-local* triangle pairs (pairs that share
  no vertex) that intersect. Own numpy implementation: an AABB prefilter (all pairs, chunked),
  then an exact test: two non-coplanar triangles intersect iff one of the six edges of one
  crosses the other triangle (Moeller-Trumbore segment/triangle test, vectorised). Coplanar
  overlaps (measure zero for a simulated mesh) are not counted.

``python3 scripts/external/meshcheck.py --selftest`` checks the counter on constructed cases
(two crossing triangles -> 1, two parallel triangles -> 0, a flat grid -> 0, a grid folded
through itself -> >0). ``python3 scripts/external/meshcheck.py MESH.obj [--rest FLAT.obj]``
prints crossings (and strain against FLAT.obj's edge lengths).
"""
import argparse
import sys

import numpy as np


def default_drape() -> str:
    """The drape CLI: $DRAPE_CLI, else the release build of scripts/test.sh's target directory, else `drape` on PATH."""
    import os
    import shutil
    if os.environ.get("DRAPE_CLI"):
        return os.environ["DRAPE_CLI"]
    target = os.environ.get("CARGO_TARGET_DIR", os.path.expanduser("~/.cache/drape/target"))
    built = os.path.join(target, "release", "drape")
    return built if os.path.exists(built) else (shutil.which("drape") or "drape")


def read_obj(path):
    vs, fs = [], []
    with open(path) as fh:
        for line in fh:
            if line.startswith("v "):
                vs.append([float(x) for x in line.split()[1:4]])
            elif line.startswith("f "):
                idx = [int(t.split("/")[0]) for t in line.split()[1:]]
                idx = [i - 1 if i > 0 else len(vs) + i for i in idx]
                for k in range(1, len(idx) - 1):  # fan-triangulate polygons
                    fs.append([idx[0], idx[k], idx[k + 1]])
    return np.asarray(vs, dtype=np.float64), np.asarray(fs, dtype=np.int64)


def write_obj(path, v, f, comment=""):
    with open(path, "w") as fh:
        for line in comment.splitlines():
            fh.write(f"# {line}\n")
        for p in v:
            fh.write(f"v {p[0]:.6f} {p[1]:.6f} {p[2]:.6f}\n")
        for t in f:
            fh.write(f"f {t[0] + 1} {t[1] + 1} {t[2] + 1}\n")


def write_ply(path, v, f):
    with open(path, "w") as fh:
        fh.write("ply\nformat ascii 1.0\n")
        fh.write(f"element vertex {len(v)}\nproperty float x\nproperty float y\nproperty float z\n")
        fh.write(f"element face {len(f)}\nproperty list uchar int vertex_indices\nend_header\n")
        for p in v:
            fh.write(f"{p[0]:.6f} {p[1]:.6f} {p[2]:.6f}\n")
        for t in f:
            fh.write(f"3 {t[0]} {t[1]} {t[2]}\n")


def edges(f):
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    e.sort(axis=1)
    return np.unique(e, axis=0)


def edge_strain(v, rest_v, e):
    rest = np.linalg.norm(rest_v[e[:, 0]] - rest_v[e[:, 1]], axis=1)
    cur = np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1)
    return cur / np.maximum(rest, 1e-12) - 1.0


def _seg_tri(p0, p1, a, b, c, eps=1e-12):
    """Vectorised: does segment p0-p1 cross triangle abc (strictly, interior of the segment)."""
    d = p1 - p0
    e1 = b - a
    e2 = c - a
    h = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, h)
    ok = np.abs(det) > eps
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = p0 - a
    u = inv * np.einsum("ij,ij->i", s, h)
    q = np.cross(s, e1)
    w = inv * np.einsum("ij,ij->i", d, q)
    t = inv * np.einsum("ij,ij->i", e2, q)
    return ok & (u >= 0) & (w >= 0) & (u + w <= 1) & (t >= 0) & (t <= 1)


def tri_tri_intersect(A, B):
    """A, B: (n,3,3) triangle pairs -> bool (n,). Non-coplanar intersection test."""
    hit = np.zeros(len(A), dtype=bool)
    for T, S in ((A, B), (B, A)):
        for i, j in ((0, 1), (1, 2), (2, 0)):
            hit |= _seg_tri(T[:, i], T[:, j], S[:, 0], S[:, 1], S[:, 2])
    return hit


def candidate_pairs(v, f, chunk=512):
    """Non-local triangle pairs (i<j, no shared vertex) whose AABBs overlap."""
    tri = v[f]
    lo = tri.min(axis=1)
    hi = tri.max(axis=1)
    n = len(f)
    out = []
    for s in range(0, n, chunk):
        e = min(n, s + chunk)
        ov = np.all((lo[s:e, None, :] <= hi[None, :, :]) & (hi[s:e, None, :] >= lo[None, :, :]), axis=2)
        ii, jj = np.nonzero(ov)
        ii = ii + s
        keep = jj > ii
        ii, jj = ii[keep], jj[keep]
        fi, fj = f[ii], f[jj]
        share = np.zeros(len(ii), dtype=bool)
        for a in range(3):
            for b in range(3):
                share |= fi[:, a] == fj[:, b]
        out.append(np.stack([ii[~share], jj[~share]], axis=1))
    return np.concatenate(out) if out else np.zeros((0, 2), dtype=np.int64)


def count_crossings(v, f, return_pairs=False):
    pairs = candidate_pairs(v, f)
    hits = np.zeros(len(pairs), dtype=bool)
    for s in range(0, len(pairs), 200000):
        p = pairs[s:s + 200000]
        hits[s:s + 200000] = tri_tri_intersect(v[f[p[:, 0]]], v[f[p[:, 1]]])
    n = int(hits.sum())
    return (n, pairs[hits]) if return_pairs else n


def _grid(nx, ny, h=0.03):
    xs, ys = np.meshgrid(np.arange(nx) * h, np.arange(ny) * h, indexing="ij")
    v = np.stack([xs.ravel(), ys.ravel(), np.zeros(nx * ny)], axis=1)
    f = []
    for i in range(nx - 1):
        for j in range(ny - 1):
            a, b, c, d = i * ny + j, (i + 1) * ny + j, (i + 1) * ny + j + 1, i * ny + j + 1
            f += [[a, b, c], [a, c, d]]
    return v, np.asarray(f)


def selftest():
    ok = True
    # two crossing triangles (one pierces the other) -> 1
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.2, 0.2, -0.5], [0.3, 0.2, 0.5], [0.2, 0.3, 0.5]], float)
    f = np.array([[0, 1, 2], [3, 4, 5]])
    n = count_crossings(v, f); print("crossing pair:", n, "(expect 1)"); ok &= n == 1
    # two parallel triangles 5 mm apart -> 0
    v2 = v.copy(); v2[3:] = v[:3] + [0, 0, 0.005]
    n = count_crossings(v2, f); print("parallel pair:", n, "(expect 0)"); ok &= n == 0
    # flat grid -> 0 (neighbours share vertices, others are coplanar-disjoint)
    gv, gf = _grid(12, 12)
    n = count_crossings(gv, gf); print("flat grid:", n, "(expect 0)"); ok &= n == 0
    # two-layer grid 5 mm apart -> 0; then push a bump of the lower layer through the upper -> > 0
    lv = np.concatenate([gv, gv + [0, 0, 0.005]]); lf = np.concatenate([gf, gf + len(gv)])
    n = count_crossings(lv, lf); print("two layers:", n, "(expect 0)"); ok &= n == 0
    r = np.linalg.norm(lv[:len(gv), :2] - [0.165, 0.165], axis=1)
    lv[:len(gv), 2] += 0.02 * np.exp(-(r / 0.05) ** 2)
    n = count_crossings(lv, lf); print("bump through other layer:", n, "(expect > 0)"); ok &= n > 0
    print("selftest", "OK" if ok else "FAILED")
    return ok


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mesh", nargs="?")
    ap.add_argument("--rest", help="flat rest mesh (same vertex order) for edge strain")
    ap.add_argument("--selftest", action="store_true")
    a = ap.parse_args()
    if a.selftest:
        sys.exit(0 if selftest() else 1)
    if not a.mesh:
        ap.error("give MESH.obj or --selftest")
    v, f = read_obj(a.mesh)
    print("crossings", count_crossings(v, f))
    if a.rest:
        rv, rf = read_obj(a.rest)
        s = edge_strain(v, rv, edges(rf))
        print(f"max strain {s.max():.4f}  max compression {-s.min():.4f}  mean |strain| {np.abs(s).mean():.4f}")


if __name__ == "__main__":
    main()
