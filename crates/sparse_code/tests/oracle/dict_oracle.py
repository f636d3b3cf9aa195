"""Oracle for sparse_code's online dictionary learning: scikit-learn MiniBatchDictionaryLearning
and SPAMS trainDL.

Usage: dict_oracle.py DIR. DIR holds header.json {k, d, n_train, n_held, lambda, batch_size},
D0.f32 (initial k×d dictionary), train.f32, held.f32 and ours.f32 (our learned dictionary).
Runs sklearn for one pass over train.f32 from D0 (no shuffling, no early stopping, LARS coding),
and SPAMS trainDL for one pass (ceil(n_train / batch_size) mini-batches, which it draws in its
own shuffled order) from D0; ours_shuffled.f32 is our dictionary learned with shuffling, the
setting comparable with trainDL's. Then codes held.f32 with the exact SPAMS lasso against every
dictionary (the same neutral solver for all) and writes DIR/result.json with the mean held-out
objectives.
"""
import json, os, sys, time
import numpy as np
import spams
from sklearn.decomposition import MiniBatchDictionaryLearning

D_ = sys.argv[1]
h = json.load(open(os.path.join(D_, "header.json")))
k, d, lam, b = h["k"], h["d"], h["lambda"], h["batch_size"]
rd = lambda f, m: np.fromfile(os.path.join(D_, f), dtype="<f4").reshape(m, d).astype(np.float64)
D0, Xt, H, Do = rd("D0.f32", k), rd("train.f32", h["n_train"]), rd("held.f32", h["n_held"]), rd("ours.f32", k)
t = time.time()
m = MiniBatchDictionaryLearning(n_components=k, alpha=lam, batch_size=b, max_iter=1, dict_init=D0,
                                shuffle=False, tol=0.0, max_no_improvement=None, fit_algorithm="lars",
                                random_state=0)
m.fit(Xt)
t_sk = time.time() - t
t = time.time()
Ds = spams.trainDL(np.asfortranarray(Xt.T), D=np.asfortranarray(D0.T), lambda1=lam, mode=2, batchsize=b,
                   iter=int(np.ceil(len(Xt) / b)), numThreads=1, verbose=False)
t_sp = time.time() - t
Dos = rd("ours_shuffled.f32", k)


def heldout(Dm):
    W = spams.lasso(np.asfortranarray(H.T), D=np.asfortranarray(Dm.T), lambda1=lam, mode=2,
                    numThreads=1).toarray()
    R = H.T - Dm.T @ W
    return float((0.5 * (R ** 2).sum(0) + lam * np.abs(W).sum(0)).mean())


res = {"heldout_init": heldout(D0), "heldout_ours": heldout(Do), "heldout_sklearn": heldout(m.components_),
       "heldout_ours_shuffled": heldout(Dos), "heldout_spams": heldout(Ds.T), "spams_seconds": t_sp,
       "sklearn_seconds": t_sk, "ours_norms_min": float(np.linalg.norm(Do, axis=1).min()),
       "ours_norms_max": float(np.linalg.norm(Do, axis=1).max())}
json.dump(res, open(os.path.join(D_, "result.json"), "w"), indent=1)
print(json.dumps(res, indent=1))
