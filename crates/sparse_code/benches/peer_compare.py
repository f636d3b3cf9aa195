#!/usr/bin/env python3
"""Side-by-side peer comparison of sparse_code against SPAMS (single-threaded, same data).

1. Coding: SPAMS lasso(mode=2) vs our active-set solver on the same D, X and lambda.
2. Dictionary learning: one pass of SPAMS trainDL vs ours (batch 256) from the same initial
   dictionary, each shuffling the training descriptors with its own seeded generator (SPAMS
   always does; ours by default, `DictConfig::shuffle`); held-out objective of both evaluated
   with the same exact coder (SPAMS lasso).

Data: SIFT-like synthetic descriptors from the crate's generator (`peer_bench gen`) unless
--descriptors FILE (raw little-endian float32, 128 per descriptor, e.g. real VLFeat dense SIFT)
is given. Ratios are reported because the machine is shared and noisy.

    cargo build --release -p sparse_code --example peer_bench
    python3 crates/sparse_code/benches/peer_compare.py --bin TARGET/release/examples/peer_bench
"""
import argparse, json, os, subprocess, tempfile, time
# Single-threaded peers: SPAMS' OpenBLAS (OpenMP build) and numpy's BLAS would otherwise run
# their GEMMs on every core, which also makes them erratic on a loaded machine.
for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")
import numpy as np
import spams

ap = argparse.ArgumentParser()
ap.add_argument("--bin", required=True)
ap.add_argument("--descriptors", default=None)
ap.add_argument("--k", type=int, default=1024)
ap.add_argument("--lam", type=float, default=0.15)
ap.add_argument("--n-code", type=int, default=20000)
ap.add_argument("--n-train", type=int, default=100000)
ap.add_argument("--n-held", type=int, default=5000)
ap.add_argument("--skip-dl", action="store_true")
ap.add_argument("--repeat", type=int, default=1,
                help="coding runs of each solver, alternating; the minimum time is reported")
a = ap.parse_args()
d, k, lam = 128, a.k, a.lam
tmp = tempfile.mkdtemp(prefix="sc_peer_")
p = lambda f: os.path.join(tmp, f)
need = k + a.n_code + (0 if a.skip_dl else a.n_train + a.n_held)
if a.descriptors:
    A = np.fromfile(a.descriptors, dtype="<f4").reshape(-1, d)
    assert len(A) >= need, f"need {need} descriptors, file has {len(A)}"
    source = a.descriptors
else:
    subprocess.run([a.bin, "gen", f"n={need}", "seed=7", f"out={p('all.f32')}"], check=True)
    A = np.fromfile(p("all.f32"), dtype="<f4").reshape(-1, d)
    source = "SIFT-like synthetic (sparse_code::synth, seed 7)"
D0 = A[:k] / np.linalg.norm(A[:k], axis=1, keepdims=True)
D0 = D0.astype(np.float32)
X = A[k:k + a.n_code]
D0.tofile(p("D0.f32")); X.tofile(p("X.f32"))
F = lambda M: np.asfortranarray(M.T.astype(np.float64))


def objective(Xr, Dm, W):
    R = F(Xr) - F(Dm) @ W
    return float((0.5 * (R ** 2).sum(0) + lam * np.abs(W).sum(0)).mean())


out = {"data": source, "k": k, "lambda": lam}
# --- coding --- (alternating runs; the minimum is the least disturbed by other load)
t_sp, t_o = [], []
for _ in range(a.repeat):
    t = time.perf_counter()
    W = spams.lasso(F(X), D=F(D0), lambda1=lam, mode=2, numThreads=1)
    t_sp.append(time.perf_counter() - t)
    r = subprocess.run([a.bin, "encode", f"dict={p('D0.f32')}", f"k={k}", f"x={p('X.f32')}", f"lambda={lam}",
                        "threads=1", f"out={p('codes')}"], check=True, capture_output=True, text=True)
    ours = json.loads(r.stdout)
    t_o.append(ours["seconds"])
W = W.toarray()
obj_sp = objective(X, D0, W)
indptr = np.fromfile(p("codes.indptr"), dtype="<u8"); idx = np.fromfile(p("codes.indices"), dtype="<u4")
val = np.fromfile(p("codes.values"), dtype="<f4").astype(np.float64)
Wo = np.zeros((k, len(X)))
for i in range(len(X)):
    Wo[idx[indptr[i]:indptr[i + 1]], i] = val[indptr[i]:indptr[i + 1]]
obj_o = objective(X, D0, Wo)
out["coding"] = {"n": len(X), "runs": a.repeat, "spams_s": min(t_sp), "ours_s": min(t_o),
                 "speedup": min(t_sp) / min(t_o), "spams_s_all": t_sp, "ours_s_all": t_o,
                 "spams_obj": obj_sp, "ours_obj": obj_o, "rel_obj_diff": (obj_o - obj_sp) / obj_sp,
                 "spams_nnz": float((W != 0).sum(0).mean()), "ours_nnz": ours["mean_nnz"]}
print(json.dumps(out["coding"], indent=1), flush=True)
# --- dictionary learning ---
if not a.skip_dl:
    T = A[k + a.n_code:k + a.n_code + a.n_train]; H = A[k + a.n_code + a.n_train:need]
    T.tofile(p("T.f32"))
    it = int(np.ceil(len(T) / 256))
    t = time.perf_counter()
    Ds = spams.trainDL(F(T), D=F(D0), lambda1=lam, mode=2, batchsize=256, iter=it, numThreads=1, verbose=False)
    t_sp = time.perf_counter() - t
    r = subprocess.run([a.bin, "learn", f"x={p('T.f32')}", f"init={p('D0.f32')}", f"k={k}", f"lambda={lam}",
                        "batch=256", "threads=1", f"out={p('Dours.f32')}"], check=True, capture_output=True, text=True)
    ours = json.loads(r.stdout)
    Do = np.fromfile(p("Dours.f32"), dtype="<f4").reshape(k, d)

    def heldout(Dm):
        Wh = spams.lasso(F(H), D=F(Dm), lambda1=lam, mode=2, numThreads=1).toarray()
        return objective(H, Dm, Wh)

    out["dictionary"] = {"n_train": len(T), "n_held": len(H), "spams_trainDL_s": t_sp, "ours_s": ours["seconds"],
                         "speedup": t_sp / ours["seconds"], "ours_resampled": ours["resampled"], "heldout_init": heldout(D0),
                         "heldout_spams": heldout(Ds.T), "heldout_ours": heldout(Do)}
    print(json.dumps(out["dictionary"], indent=1), flush=True)
print(json.dumps(out))
