#!/usr/bin/env python3
"""Held-out objective of dictionary-learning variants on the peer_compare.py split.

Same data layout as peer_compare.py (first 1,024 descriptors: initial dictionary; skip 20,000;
then N_TRAIN training and, 100,000 after the training start, 5,000 held out). Each VARIANT is
`spams` (trainDL, one pass, batch 256, 1 thread) or a comma-separated list of `peer_bench
learn` options (e.g. `shuffle=0`, `warmup=0,rule=worst`, `sweeps=1,seed=2`; `ours` = defaults).
Held-out descriptors are coded by SPAMS lasso for every dictionary. One JSON line per variant.

    python3 crates/sparse_code/benches/dl_ablation.py --bin TARGET/release/examples/peer_bench \
        --descriptors out/desc/real.f32 --n-train 100000 ours shuffle=0 seed=1
"""
import argparse, json, os, subprocess, tempfile, time

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")
import numpy as np
import spams

ap = argparse.ArgumentParser()
ap.add_argument("--bin", required=True)
ap.add_argument("--descriptors", required=True)
ap.add_argument("--n-train", type=int, default=100000)
ap.add_argument("variants", nargs="+")
a = ap.parse_args()
d, k, lam = 128, 1024, 0.15
A = np.fromfile(a.descriptors, dtype="<f4").reshape(-1, d)
D0 = (A[:k] / np.linalg.norm(A[:k], axis=1, keepdims=True)).astype(np.float32)
T = A[k + 20000:k + 20000 + a.n_train]
H = A[k + 120000:k + 125000]
tmp = tempfile.mkdtemp(prefix="sc_abl_")
D0.tofile(f"{tmp}/D0.f32"); T.tofile(f"{tmp}/T.f32")
F = lambda M: np.asfortranarray(M.T.astype(np.float64))


def heldout(Dm):
    W = spams.lasso(F(H), D=F(Dm), lambda1=lam, mode=2, numThreads=1).toarray()
    R = F(H) - F(Dm) @ W
    return float((0.5 * (R ** 2).sum(0) + lam * np.abs(W).sum(0)).mean())


for v in a.variants:
    if v == "spams":
        t = time.perf_counter()
        Ds = spams.trainDL(F(T), D=F(D0), lambda1=lam, mode=2, batchsize=256,
                           iter=int(np.ceil(len(T) / 256)), numThreads=1, verbose=False)
        print(json.dumps({"variant": v, "seconds": time.perf_counter() - t, "heldout": heldout(Ds.T)}), flush=True)
        continue
    opts = [] if v == "ours" else v.split(",")
    r = subprocess.run([a.bin, "learn", f"x={tmp}/T.f32", f"init={tmp}/D0.f32", f"k={k}", f"lambda={lam}",
                        "batch=256", "threads=1", f"out={tmp}/Do.f32"] + opts,
                       check=True, capture_output=True, text=True)
    o = json.loads(r.stdout)
    Do = np.fromfile(f"{tmp}/Do.f32", dtype="<f4").reshape(k, d)
    print(json.dumps({"variant": v, "seconds": o["seconds"], "resampled": o["resampled"],
                      "heldout": heldout(Do)}), flush=True)
