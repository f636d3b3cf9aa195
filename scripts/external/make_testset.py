#!/usr/bin/env python3
"""Build an external test set for ``drape eval --test DIR``: MuJoCo drapes + Open3D depth renders.

For each size (``--sizes``, default S and L: drape's exports at ``--edge-length``, default 3 cm),
each cloth (``--cloths``, default ``canvas`` and ``voile``: mujoco_drape.CLOTHS, both outside
every range drape draws its cloths from) and each garment (sweater, jeans, shorts), the grasps
are labels 1,4,8,11,15,18,22,25 (every garment has >= 25 labels) plus ``--random`` (default 2)
random grasp vertices: 2 sizes x 2 cloths x 3 garments x (8 + 2) = 120 grasps by default. Each
is hung in MuJoCo (``mujoco_drape.simulate``: pinning, staged settling and its rest test) and
rendered as one rotating capture of 30 views (``render_depth.py``: its sensor model, gripper
box, camera jitter).

Writes into ``--out DIR``:

* ``garments/SIZE/NAME.obj`` + ``NAME.labels.json``: the meshes used (copied from the export).
* ``GRASPID/NNN.npy``: 30 float32 depth frames in metres, 0 = no return. GRASPID is
  ``NAME_SIZE_CLOTH_Lnn`` (label grasp) or ``NAME_SIZE_CLOTH_vNNNN`` (random grasp vertex).
* ``meshes/GRASPID.obj|.ply|.json``: the rested MuJoCo mesh and its statistics (rest reached,
  steps, strain, layer crossings, size, cloth, the drape key); ``meshes/GRASPID.timing.json``
  the machine-dependent timings.
* ``truth.json``: ``{"grasps": [...]}``, one entry per grasp with ``frames``, ``category``,
  ``garment`` (the copied OBJ), ``size``, ``edge_length`` and ``label`` (label grasps) or
  ``grasp_vertex`` (random grasps; vertex of that size's mesh), ``fx`` (570 px). Rewritten
  after every finished grasp, so a partial set can already be scored; reruns skip finished
  grasps (the command resumes).
* ``capture.json``: the cloths' parameters and, per grasp, the drape statistics, its size and
  cloth (truth.json's reader rejects unknown fields, so the cloth is recorded here) and the
  capture parameters. ``timing.json``: wall/CPU times (the only files that differ between two
  runs of the same seed).

Seeding: ``--seed S`` drives the random grasp vertices, the capture (start angle, distance,
jitter) and the sensor noise; the drapes themselves are deterministic (single-threaded MuJoCo).
Random grasp vertices of seed S are drawn only among vertices with index parity S % 2 (and at
least 5 cm in the flat garment from every label point used), so seeds 12 and 11 never share a
random grasp; label grasps recur in both sets with independent captures, as in drape's own
validation/test split. Their drapes are the same, so ``--reuse-drapes OTHER/meshes`` copies a
rested mesh whose drape key (garment bytes, vertex, cloth, simulation settings) matches instead
of simulating it again.

  python3 scripts/external/make_testset.py --seed 12 --out out/ext2/test-s12 --jobs 2
  python3 scripts/external/make_testset.py --seed 11 --out out/ext2/val-s11 --jobs 2 \
      --reuse-drapes out/ext2/test-s12/meshes          # the external validation set
  python3 scripts/external/make_testset.py --seed 12 --out out/ext2/test-s12-fit \
      --from-meshes out/ext2/test-s12/meshes --fit     # same drapes, framing ablation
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
SIZES = ["S", "L"]
CLOTHS = ["canvas", "voile"]
# Statistics that depend on the machine, not on the seed: kept out of the set's reproducible files
# (meshes/GID.json, capture.json) in meshes/GID.timing.json and timing.json.
N_VIEWS = 30  # render_depth.rotating_capture default
TIMING_KEYS = ("wall_seconds", "cpu_seconds", "wall_at_30_step_window", "cpu_at_30_step_window",
               "render_wall_seconds")


def grasp_id(name, size, cloth, label=None, vertex=None):
    tail = f"L{label:02d}" if label is not None else f"v{vertex:04d}"
    return f"{name}_{size}_{cloth}_{tail}"


def plan(garment_root, seed, n_random, sizes=SIZES, cloths=CLOTHS):
    """The grasps of a set, in the order they are draped: every (size, cloth, garment) gets the
    labels LABELS and n_random random vertices; slots are interleaved so that a partial set covers
    every size, cloth and category."""
    combos = [(s, c, g) for s in sizes for c in cloths for g in GARMENTS]
    per = {}
    for ci, (size, cloth, name) in enumerate(combos):
        # one generator per combination, so adding a size or cloth leaves the others' draws as they were
        rng = np.random.default_rng([seed, 7919, SIZES.index(size) if size in SIZES else 100 + ci,
                                     CLOTHS.index(cloth) if cloth in CLOTHS else 100 + ci, GARMENTS.index(name)])
        v, f, lab = mujoco_drape.load_garment(os.path.join(garment_root, size, name + ".obj"))
        have = set(int(k) for k in lab["labels"])
        missing = [l for l in LABELS if l not in have]
        if missing:
            raise SystemExit(f"{size}/{name} lacks labels {missing} (has {len(have)})")
        lv = [int(lab["labels"][str(l)]["vertex"]) for l in LABELS]
        lp = np.array([lab["labels"][str(l)]["at"] for l in LABELS])
        # parity rule: seeds of different parity never share a random grasp vertex
        ok = [i for i in range(len(v)) if i % 2 == seed % 2 and np.min(np.linalg.norm(lp - v[i, :2], axis=1)) >= 0.05]
        if len(ok) < n_random:
            raise SystemExit(f"{size}/{name}: only {len(ok)} vertices qualify for {n_random} random grasps")
        rv = sorted(int(x) for x in rng.choice(ok, size=n_random, replace=False))
        per[(size, cloth, name)] = dict(labels=list(zip(LABELS, lv)), random=rv)
    jobs = []
    for k in range(len(LABELS) + n_random):
        for size, cloth, name in combos:
            base = dict(garment=name, size=size, cloth=cloth)
            if k < len(LABELS):
                l, vtx = per[(size, cloth, name)]["labels"][k]
                jobs.append(dict(base, id=grasp_id(name, size, cloth, label=l), label=l, vertex=vtx))
            else:
                vtx = per[(size, cloth, name)]["random"][k - len(LABELS)]
                jobs.append(dict(base, id=grasp_id(name, size, cloth, vertex=vtx), label=None, vertex=vtx))
    for j, job in enumerate(jobs):
        job["capture_seed"] = [seed, 104729, j]
    return jobs


def drape_key(obj, job, sim):
    """What a drape depends on: the garment file's bytes, the grasp vertex, the cloth and the
    simulation settings (not the capture). Two sets' grasps with the same key have identical
    MuJoCo drapes (single-threaded MuJoCo is deterministic), so --reuse-drapes may copy one."""
    import hashlib
    h = hashlib.sha256(open(obj, "rb").read()).hexdigest()
    return json.dumps(dict(garment_sha256=h, vertex=job["vertex"], cloth=mujoco_drape.CLOTHS[job["cloth"]],
                           sim=sim), sort_keys=True)


def reused(out, gid):
    p = os.path.join(out, "meshes", gid + ".timing.json")
    return os.path.exists(p) and "drape_reused_from" in json.load(open(p))


def split_timing(st):
    return {k: st.pop(k) for k in TIMING_KEYS if k in st}


def run_one(args):
    job, out, garment_root, sim, from_meshes, fit, reuse = args
    gid = job["id"]
    mdir = os.path.join(out, "meshes")
    os.makedirs(mdir, exist_ok=True)
    stem = os.path.join(mdir, gid)
    fdir = os.path.join(out, gid)
    if os.path.exists(stem + ".json") and os.path.isdir(fdir) and len(os.listdir(fdir)) >= N_VIEWS:
        return gid, json.load(open(stem + ".json"))  # finished in an earlier run
    obj = os.path.join(garment_root, job["size"], job["garment"] + ".obj")
    key = drape_key(obj, job, sim)
    src = from_meshes
    if not src and reuse and os.path.exists(os.path.join(reuse, gid + ".json")):
        if json.load(open(os.path.join(reuse, gid + ".json"))).get("drape_key") == key:
            src = reuse
    timing = {}
    if src:  # the same drape made before (render only): same key, or --from-meshes
        st = json.load(open(os.path.join(src, gid + ".json")))
        x, f = meshcheck.read_obj(os.path.join(src, gid + ".obj"))
        for ext in (".obj", ".ply"):
            if os.path.exists(os.path.join(src, gid + ext)):
                shutil.copy(os.path.join(src, gid + ext), stem + ext)
        # where it came from goes into the timing file: the set's own files stay byte-identical
        # to a set that draped every grasp itself
        timing["drape_reused_from"] = os.path.abspath(src)
    else:
        cl = mujoco_drape.CLOTHS[job["cloth"]]
        x, f, st = mujoco_drape.simulate(obj, job["garment"], job["vertex"], material=cl,
                                         friction=cl["friction"], **sim)
        timing = split_timing(st)
        st.update(label=job["label"], size=job["size"], cloth=job["cloth"], garment=job["garment"],
                  drape_key=key)
        meshcheck.write_obj(stem + ".obj", x, f, f"mujoco_drape {gid}")
        meshcheck.write_ply(stem + ".ply", x, f)
    rng = np.random.default_rng(job["capture_seed"])
    t0 = time.perf_counter()
    st["capture"] = render_depth.rotating_capture(x, f, fdir, rng, fit=fit)
    timing["render_wall_seconds"] = time.perf_counter() - t0
    json.dump(timing, open(stem + ".timing.json", "w"), indent=1)
    json.dump(st, open(stem + ".json.tmp", "w"), indent=1, default=float)
    os.replace(stem + ".json.tmp", stem + ".json")
    return gid, st


def write_truth(out, jobs, edge_length, results):
    grasps = []
    rows = {}
    for job in jobs:  # job order, not completion order: the files are the same for the same seed
        if job["id"] not in results:
            continue
        g = dict(frames=job["id"] + "/", category=job["garment"],
                 garment=f"garments/{job['size']}/{job['garment']}.obj", size=job["size"],
                 edge_length=edge_length, fx=render_depth.SENSOR["fx"])
        if job["label"] is not None:
            g["label"] = job["label"]
        else:
            g["grasp_vertex"] = job["vertex"]
        grasps.append(g)
        rows[job["id"]] = results[job["id"]]
    tmp = os.path.join(out, "truth.json.tmp")
    json.dump({"grasps": grasps}, open(tmp, "w"), indent=1)
    os.replace(tmp, os.path.join(out, "truth.json"))
    # truth.json's reader takes no unknown fields, so the cloth of each grasp (and its size again,
    # rest and mesh statistics) lives here, keyed by the grasp's frames directory
    tmp = os.path.join(out, "capture.json.tmp")
    json.dump(dict(cloths=mujoco_drape.CLOTHS, grasps=rows), open(tmp, "w"), indent=1, default=float)
    os.replace(tmp, os.path.join(out, "capture.json"))
    timing = {}
    for gid in rows:
        p = os.path.join(out, "meshes", gid + ".timing.json")
        if os.path.exists(p):
            timing[gid] = json.load(open(p))
    json.dump(timing, open(os.path.join(out, "timing.json"), "w"), indent=1)


def export_garments(a, gdir):
    """OUT/garments/SIZE/NAME.obj + .labels.json for every size: copied from --garments (a path
    with {size}) or exported now by drape."""
    for size in a.sizes:
        sdir = os.path.join(gdir, size)
        if all(os.path.exists(os.path.join(sdir, n + ".labels.json")) for n in GARMENTS):
            continue
        os.makedirs(sdir, exist_ok=True)
        if a.garments:
            src = a.garments.format(size=size)
            if src == a.garments and len(a.sizes) > 1:
                raise SystemExit("--garments must contain {size} when more than one size is made")
            for n in GARMENTS:
                for ext in (".obj", ".labels.json"):
                    p = os.path.join(src, n + ext)
                    if not os.path.exists(p):
                        raise SystemExit(f"{p} is missing: export it with drape garments --export {src} "
                                         f"--size {size} --edge-length {a.edge_length}")
                    shutil.copy(p, sdir)
        else:
            tmp = sdir + ".export"
            subprocess.run([a.drape, "garments", "--export", tmp, "--size", size,
                            "--edge-length", str(a.edge_length)], check=True, stdout=subprocess.DEVNULL)
            for n in GARMENTS:
                for ext in (".obj", ".labels.json"):
                    shutil.copy(os.path.join(tmp, n + ext), sdir)
            shutil.rmtree(tmp)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--edge-length", type=float, default=0.03)
    ap.add_argument("--garments", help="drape garments --export output per size, with {size} in the path "
                    "(e.g. out/ext2/garments-{size}); default: export now")
    ap.add_argument("--drape", default=meshcheck.default_drape(), help="drape CLI for the export")
    ap.add_argument("--sizes", default=",".join(SIZES), help=f"comma-separated sizes (default {','.join(SIZES)})")
    ap.add_argument("--cloths", default=",".join(CLOTHS),
                    help=f"comma-separated cloths of mujoco_drape.CLOTHS (default {','.join(CLOTHS)})")
    ap.add_argument("--random", type=int, default=2, help="random grasp vertices per garment, size and cloth")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--max-steps", type=int, default=3000, help="step budget per drape (15 s simulated at 5 ms)")
    ap.add_argument("--dt", type=float, default=0.005)
    ap.add_argument("--settle-tau", type=float, default=0.15,
                    help="air-damping time constant while settling, s (0: no staged settling)")
    ap.add_argument("--air-tau", type=float, default=1.0, help="nominal air-damping time constant, s")
    ap.add_argument("--verify-s", type=float, default=0.5, help="rest window under nominal damping, s")
    ap.add_argument("--only", help="comma-separated grasp ids (debugging)")
    ap.add_argument("--reuse-drapes", help="meshes/ directory of another set: grasps with the same drape key "
                    "(garment bytes, vertex, cloth, simulation settings) copy its rested mesh instead of "
                    "draping again (label grasps recur across seeds)")
    ap.add_argument("--from-meshes", help="render only: take rested meshes from this meshes/ directory "
                    "(of a set made with the same --seed); grasps missing there are skipped")
    ap.add_argument("--fit", action="store_true", help="camera backs off until garment + gripper fit the "
                    "frame (framing ablation, see render_depth.rotating_capture)")
    a = ap.parse_args()
    a.sizes = [x for x in a.sizes.split(",") if x]
    cloths = [x for x in a.cloths.split(",") if x]
    for c in cloths:
        if c not in mujoco_drape.CLOTHS:
            raise SystemExit(f"unknown cloth {c!r}: one of {', '.join(mujoco_drape.CLOTHS)}")
    os.makedirs(a.out, exist_ok=True)
    gdir = os.path.join(a.out, "garments")
    export_garments(a, gdir)
    jobs = plan(gdir, a.seed, a.random, a.sizes, cloths)
    if a.only:
        keep = set(a.only.split(","))
        jobs = [j for j in jobs if j["id"] in keep]
    if a.from_meshes:
        jobs = [j for j in jobs if os.path.exists(os.path.join(a.from_meshes, j["id"] + ".json"))]
    sim = dict(dt=a.dt, max_steps=a.max_steps, settle_tau=a.settle_tau, air_tau=a.air_tau, verify_s=a.verify_s)
    results = {}
    args = [(j, a.out, gdir, sim, a.from_meshes, a.fit, a.reuse_drapes) for j in jobs]
    t0 = time.time()
    print(f"{len(jobs)} grasps ({sum(j['label'] is not None for j in jobs)} label, "
          f"{sum(j['label'] is None for j in jobs)} random) into {a.out}", flush=True)
    with mp.Pool(a.jobs) as pool:
        for gid, st in pool.imap_unordered(run_one, args):
            results[gid] = st
            write_truth(a.out, jobs, a.edge_length, results)
            print(f"[{time.time() - t0:7.1f} s] {gid}: rest {st['rest_reached']} steps {st['steps']}"
                  f"{' (drape reused)' if reused(a.out, gid) else ''}, max strain {100 * st['max_strain']:.1f} %, "
                  f"crossings {st['crossings']}  ({len(results)}/{len(jobs)})", flush=True)
    print("done", a.out)


if __name__ == "__main__":
    main()
