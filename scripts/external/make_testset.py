#!/usr/bin/env python3
"""Build an external test set for ``drape eval --test DIR``: MuJoCo drapes + Open3D depth renders.

For each garment (sweater, jeans, shorts; size M, drape's export at ``--edge-length``, default
3 cm) and each grasp — labels 1,4,8,11,15,18,22,25 (every garment has >= 25 labels) plus
``--random`` (default 4) random grasp vertices per garment — the garment is hung in MuJoCo
(``mujoco_drape.py``: its materials, pinning, rest criterion) and rendered as one rotating
capture of 30 views (``render_depth.py``: its sensor model, gripper box, camera jitter).

Writes into ``--out DIR``:

* ``garments/NAME.obj`` + ``NAME.labels.json``: the meshes used (copied from the export).
* ``GRASPID/NNN.npy``: 30 float32 depth frames in metres, 0 = no return.
* ``meshes/GRASPID.obj|.ply|.json``: the rested MuJoCo mesh and its statistics.
* ``truth.json``: ``{"grasps": [...]}``, one entry per grasp with ``frames``, ``category``,
  ``garment`` (the copied OBJ), ``edge_length`` and ``label`` (label grasps) or
  ``grasp_vertex`` (random grasps; vertex of the 3 cm mesh), ``fx`` (570 px). Rewritten after
  every finished grasp, so a partial set can already be scored; reruns skip finished grasps.
* ``capture.json``: per grasp, the capture parameters and the drape statistics.

Seeding: ``--seed S`` drives the random grasp vertices, the capture (start angle, distance,
jitter) and the sensor noise. Random grasp vertices of seed S are drawn only among vertices with
index parity S % 2 (and at least 5 cm in the flat garment from every label point used), so seeds
1 and 2 never share a random grasp; label grasps recur in both sets with independent captures,
as in drape's own validation/test split.

  python3 scripts/external/make_testset.py --seed 2 --out out/ext/test-s2 --jobs 2
  python3 scripts/external/make_testset.py --seed 1 --out out/ext/val-s1 --jobs 2
  python3 scripts/external/make_testset.py --seed 2 --out out/ext/test-s2-fit \
      --from-meshes out/ext/test-s2/meshes --fit     # same drapes, framing ablation
  drape eval --test out/ext/test-s2 --model out/p2/model.drape --out out/ext/report-s2
"""
import argparse
import json
import multiprocessing as mp
import os
import shutil
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import meshcheck  # noqa: E402
import mujoco_drape  # noqa: E402
import render_depth  # noqa: E402

GARMENTS = ["sweater", "jeans", "shorts"]
LABELS = [1, 4, 8, 11, 15, 18, 22, 25]


def plan(garment_dir, seed, n_random):
    rng = np.random.default_rng([seed, 7919])
    jobs = []
    per = {}
    for gi, name in enumerate(GARMENTS):
        v, f, lab = mujoco_drape.load_garment(os.path.join(garment_dir, name + ".obj"))
        have = set(int(k) for k in lab["labels"])
        missing = [l for l in LABELS if l not in have]
        if missing:
            raise SystemExit(f"{name} lacks labels {missing} (has {len(have)})")
        lv = [int(lab["labels"][str(l)]["vertex"]) for l in LABELS]
        lp = np.array([lab["labels"][str(l)]["at"] for l in LABELS])
        ok = [i for i in range(len(v)) if i % 2 == seed % 2 and np.min(np.linalg.norm(lp - v[i, :2], axis=1)) >= 0.05]
        rv = sorted(int(x) for x in rng.choice(ok, size=n_random, replace=False))
        per[name] = dict(labels=list(zip(LABELS, lv)), random=rv)
    # interleave garments so a partial set covers every category
    for k in range(len(LABELS) + n_random):
        for name in GARMENTS:
            if k < len(LABELS):
                l, vtx = per[name]["labels"][k]
                jobs.append(dict(id=f"{name}_L{l:02d}", garment=name, label=l, vertex=vtx))
            else:
                vtx = per[name]["random"][k - len(LABELS)]
                jobs.append(dict(id=f"{name}_v{vtx:04d}", garment=name, label=None, vertex=vtx))
    for j, job in enumerate(jobs):
        job["capture_seed"] = [seed, 104729, j]
    return jobs


def run_one(args):
    job, out, garment_dir, max_steps, dt, from_meshes, fit = args
    gid = job["id"]
    if from_meshes:  # render only, from another set's rested meshes (same seed -> same grasps)
        st = json.load(open(os.path.join(from_meshes, gid + ".json")))
        x, f = meshcheck.read_obj(os.path.join(from_meshes, gid + ".obj"))
        os.makedirs(os.path.join(out, "meshes"), exist_ok=True)
        for ext in (".obj", ".json"):
            shutil.copy(os.path.join(from_meshes, gid + ext), os.path.join(out, "meshes", gid + ext))
        rng = np.random.default_rng(job["capture_seed"])
        st["capture"] = render_depth.rotating_capture(x, f, os.path.join(out, gid), rng, fit=fit)
        return gid, st
    done = os.path.join(out, "meshes", gid + ".json")
    if os.path.exists(done) and len(os.listdir(os.path.join(out, gid))) >= 30 if os.path.isdir(os.path.join(out, gid)) else False:
        return gid, json.load(open(done))
    obj = os.path.join(garment_dir, job["garment"] + ".obj")
    x, f, st = mujoco_drape.simulate(obj, job["garment"], job["vertex"], dt=dt, max_steps=max_steps)
    st["label"] = job["label"]
    os.makedirs(os.path.join(out, "meshes"), exist_ok=True)
    stem = os.path.join(out, "meshes", gid)
    meshcheck.write_obj(stem + ".obj", x, f, f"mujoco_drape {gid}")
    meshcheck.write_ply(stem + ".ply", x, f)
    rng = np.random.default_rng(job["capture_seed"])
    t0 = time.perf_counter()
    cap = render_depth.rotating_capture(x, f, os.path.join(out, gid), rng, fit=fit)
    st["render_wall_seconds"] = time.perf_counter() - t0
    st["capture"] = cap
    json.dump(st, open(stem + ".json.tmp", "w"), indent=1)
    os.replace(stem + ".json.tmp", stem + ".json")
    return gid, st


def write_truth(out, jobs, edge_length, results):
    grasps = []
    for job in jobs:
        if job["id"] not in results:
            continue
        g = dict(frames=job["id"] + "/", category=job["garment"], garment=f"garments/{job['garment']}.obj",
                 edge_length=edge_length, fx=render_depth.SENSOR["fx"])
        if job["label"] is not None:
            g["label"] = job["label"]
        else:
            g["grasp_vertex"] = job["vertex"]
        grasps.append(g)
    tmp = os.path.join(out, "truth.json.tmp")
    json.dump({"grasps": grasps}, open(tmp, "w"), indent=1)
    os.replace(tmp, os.path.join(out, "truth.json"))
    cap = {k: results[k] for k in results}
    json.dump(cap, open(os.path.join(out, "capture.json"), "w"), indent=1, default=float)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--edge-length", type=float, default=0.03)
    ap.add_argument("--garments", help="directory with drape garments --export output (default: export now)")
    ap.add_argument("--drape", default=meshcheck.default_drape(), help="drape CLI for the export")
    ap.add_argument("--random", type=int, default=4, help="random grasp vertices per garment")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--max-steps", type=int, default=3000)
    ap.add_argument("--dt", type=float, default=0.005)
    ap.add_argument("--only", help="comma-separated grasp ids (debugging)")
    ap.add_argument("--from-meshes", help="render only: take rested meshes from this meshes/ directory "
                    "(of a set made with the same --seed); grasps missing there are skipped")
    ap.add_argument("--fit", action="store_true", help="camera backs off until garment + gripper fit the "
                    "frame (framing ablation, see render_depth.rotating_capture)")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    gdir = os.path.join(a.out, "garments")
    if not os.path.isdir(gdir) or not os.path.exists(os.path.join(gdir, "shorts.obj")):
        os.makedirs(gdir, exist_ok=True)
        if a.garments:
            for n in GARMENTS:
                for ext in (".obj", ".labels.json"):
                    shutil.copy(os.path.join(a.garments, n + ext), gdir)
        else:
            subprocess.run([a.drape, "garments", "--export", gdir, "--size", "M",
                            "--edge-length", str(a.edge_length)], check=True)
    jobs = plan(gdir, a.seed, a.random)
    if a.only:
        keep = set(a.only.split(","))
        jobs = [j for j in jobs if j["id"] in keep]
    if a.from_meshes:
        jobs = [j for j in jobs if os.path.exists(os.path.join(a.from_meshes, j["id"] + ".json"))]
    results = {}
    args = [(j, a.out, gdir, a.max_steps, a.dt, a.from_meshes, a.fit) for j in jobs]
    t0 = time.time()
    with mp.Pool(a.jobs) as pool:
        for gid, st in pool.imap_unordered(run_one, args):
            results[gid] = st
            write_truth(a.out, jobs, a.edge_length, results)
            print(f"[{time.time() - t0:7.1f} s] {gid}: rest {st['rest_reached']} steps {st['steps']} "
                  f"sim wall {st['wall_seconds']:.1f} s, max strain {100 * st['max_strain']:.1f} %, "
                  f"crossings {st['crossings']}  ({len(results)}/{len(jobs)})", flush=True)
    print("done", a.out)


if __name__ == "__main__":
    main()
