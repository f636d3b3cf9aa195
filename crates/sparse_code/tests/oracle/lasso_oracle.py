"""Oracle for sparse_code's Lasso coding: scikit-learn sparse_encode(lasso_lars) and SPAMS lasso.

Usage: lasso_oracle.py DIR. DIR holds header.json {k, d, n, lambda, non_negative}, D.f32 (k×d),
X.f32 (n×d), codes.indptr (u64), codes.indices (u32), codes.values (f32) written by the Rust test.
Writes DIR/result.json with per-solver mean objectives, worst per-code relative objective excess
of ours, support agreement, and the duality gap of our codes recomputed here in float64.
Convention: P(w) = 0.5||x - D^T w||^2 + lam ||w||_1 = SPAMS lasso(mode=2, lambda1=lam) =
sklearn sparse_encode(alpha=lam) (sklearn divides alpha by n_features for LassoLars, whose loss
is also divided by n_features).
"""
import json, os, sys
import numpy as np
import spams
from sklearn.decomposition import sparse_encode

D_ = sys.argv[1]
h = json.load(open(os.path.join(D_, "header.json")))
k, d, n, lam, pos = h["k"], h["d"], h["n"], h["lambda"], bool(h["non_negative"])
D = np.fromfile(os.path.join(D_, "D.f32"), dtype="<f4").reshape(k, d).astype(np.float64)
X = np.fromfile(os.path.join(D_, "X.f32"), dtype="<f4").reshape(n, d).astype(np.float64)
indptr = np.fromfile(os.path.join(D_, "codes.indptr"), dtype="<u8")
indices = np.fromfile(os.path.join(D_, "codes.indices"), dtype="<u4")
values = np.fromfile(os.path.join(D_, "codes.values"), dtype="<f4").astype(np.float64)
W = np.zeros((n, k))
for i in range(n):
    W[i, indices[indptr[i]:indptr[i + 1]]] = values[indptr[i]:indptr[i + 1]]


def objectives(Wm):
    R = X - Wm @ D
    return 0.5 * (R ** 2).sum(1) + lam * np.abs(Wm).sum(1)


def gaps(Wm):
    R = X - Wm @ D
    C = R @ D.T
    cmax = C.max(1).clip(min=0) if pos else np.abs(C).max(1)
    s = np.minimum(1.0, lam / np.maximum(cmax, 1e-300))
    P = objectives(Wm)
    rr = (R ** 2).sum(1)
    rx = (R * X).sum(1)
    dual = s * rx - 0.5 * s * s * rr
    return (P - dual) / np.maximum(P, 1e-300)


W_sk = sparse_encode(X, D, algorithm="lasso_lars", alpha=lam, positive=pos, max_iter=10000)
W_sp = spams.lasso(np.asfortranarray(X.T), D=np.asfortranarray(D.T), lambda1=lam, mode=2,
                   pos=pos, numThreads=1).toarray().T
P_ours, P_sk, P_sp = objectives(W), objectives(W_sk), objectives(W_sp)
nz = lambda M: np.abs(M) > 1e-10
res = {
    "mean_obj_ours": P_ours.mean(), "mean_obj_sklearn": P_sk.mean(), "mean_obj_spams": P_sp.mean(),
    "max_rel_excess_vs_sklearn": float(((P_ours - P_sk) / P_sk).max()),
    "max_rel_excess_vs_spams": float(((P_ours - P_sp) / P_sp).max()),
    "support_agree_sklearn": float((nz(W) == nz(W_sk)).all(1).mean()),
    "support_agree_spams": float((nz(W) == nz(W_sp)).all(1).mean()),
    "max_gap_ours": float(gaps(W).max()),
    "mean_nnz_ours": float(nz(W).sum(1).mean()), "mean_nnz_spams": float(nz(W_sp).sum(1).mean()),
    "min_code": float(W.min()),
}
json.dump(res, open(os.path.join(D_, "result.json"), "w"), indent=1)
print(json.dumps(res, indent=1))
