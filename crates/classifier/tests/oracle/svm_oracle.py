#!/usr/bin/env python3
"""Reference runs of LIBLINEAR / LIBSVM for the classifier crate's oracle tests.

Data exchange (all little-endian): DIR/meta.json {"n_train", "n_test", "d"},
DIR/X_train.f32, DIR/y_train.u32, DIR/X_test.f32, DIR/y_test.u32.

  svm_oracle.py digits DIR                 write scikit-learn's bundled digits (X / 16), 70/30 split
  svm_oracle.py liblinear DIR PARAMS_JSON  {"s", "c", "B", "e"} -> DIR/liblinear_out.json
  svm_oracle.py libsvm DIR PARAMS_JSON     {"c", "g", "e", "h", "b"} -> DIR/libsvm_out.json

The C libraries print their objective values to fd 1; they are captured by
redirecting that descriptor into a file around the train call.
"""
import json
import os
import re
import sys
import tempfile
import time

import numpy as np


def load(d):
    meta = json.load(open(os.path.join(d, "meta.json")))
    n, m, dim = meta["n_train"], meta["n_test"], meta["d"]
    xtr = np.fromfile(os.path.join(d, "X_train.f32"), dtype="<f4").reshape(n, dim)
    ytr = np.fromfile(os.path.join(d, "y_train.u32"), dtype="<u4")
    xte = np.fromfile(os.path.join(d, "X_test.f32"), dtype="<f4").reshape(m, dim)
    yte = np.fromfile(os.path.join(d, "y_test.u32"), dtype="<u4")
    return xtr, ytr, xte, yte


def save(d, xtr, ytr, xte, yte):
    os.makedirs(d, exist_ok=True)
    xtr.astype("<f4").tofile(os.path.join(d, "X_train.f32"))
    ytr.astype("<u4").tofile(os.path.join(d, "y_train.u32"))
    xte.astype("<f4").tofile(os.path.join(d, "X_test.f32"))
    yte.astype("<u4").tofile(os.path.join(d, "y_test.u32"))
    json.dump({"n_train": len(ytr), "n_test": len(yte), "d": xtr.shape[1]}, open(os.path.join(d, "meta.json"), "w"))


def captured(fn):
    """Runs fn() with C-level stdout captured; returns (result, text, seconds)."""
    sys.stdout.flush()
    saved = os.dup(1)
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), 1)
        try:
            t0 = time.perf_counter()
            res = fn()
            dt = time.perf_counter() - t0
        finally:
            sys.stdout.flush()
            os.dup2(saved, 1)
            os.close(saved)
        tmp.seek(0)
        text = tmp.read().decode("utf-8", "replace")
    return res, text, dt


def to_csr(x):
    import scipy.sparse as sp
    return sp.csr_matrix(x.astype(np.float64))


def run_liblinear(d, p):
    from liblinear.liblinearutil import problem, parameter, train, predict
    xtr, ytr, xte, yte = load(d)
    prob = problem(ytr.astype(np.float64), to_csr(xtr))
    opts = f"-s {p['s']} -c {p['c']} -e {p['e']} -B {p['B']}"
    model, text, dt = captured(lambda: train(prob, parameter(opts)))
    objs = [float(v) for v in re.findall(r"Objective value = (\S+)", text)]
    labels = [int(v) for v in model.get_labels()]
    (pred, acc, _), _, pdt = captured(lambda: predict(yte.astype(np.float64), to_csr(xte), model, "-q"))
    out = {
        "accuracy": acc[0],
        "objectives": objs,
        "labels": labels,
        "predictions": [int(v) for v in pred],
        "train_seconds": dt,
        "predict_seconds": pdt,
    }
    if int(p["s"]) == 4:
        # Crammer-Singer primal from LIBLINEAR's weights (bias weight = b / B).
        ws, bs = [], []
        for m in range(len(labels)):
            w, b = model.get_decfun(m)
            ws.append(w)
            bs.append(b)
        W = np.array(ws)  # k x d
        wb = np.array(bs) / float(p["B"]) if float(p["B"]) > 0 else np.zeros(len(labels))
        scores = xtr.astype(np.float64) @ W.T + (np.array(bs) if float(p["B"]) > 0 else 0.0)
        yi = np.array([labels.index(int(v)) for v in ytr])
        e = np.ones_like(scores)
        e[np.arange(len(yi)), yi] = 0.0
        hinge = np.max(e + scores - scores[np.arange(len(yi)), yi][:, None], axis=1)
        out["primal_cs"] = 0.5 * (float(np.sum(W * W)) + float(np.sum(wb * wb))) + float(p["c"]) * float(np.sum(hinge))
    json.dump(out, open(os.path.join(d, "liblinear_out.json"), "w"))


def run_libsvm(d, p):
    from libsvm.svmutil import svm_problem, svm_parameter, svm_train, svm_predict
    xtr, ytr, xte, yte = load(d)
    prob = svm_problem(ytr.astype(np.float64), to_csr(xtr))
    opts = f"-s 0 -t 2 -c {p['c']} -g {p['g']} -e {p['e']} -h {p['h']} -b {p.get('b', 0)} -m {p.get('m', 200)}"
    model, text, dt = captured(lambda: svm_train(prob, svm_parameter(opts)))
    objs = [float(v) for v in re.findall(r"obj = (\S+),", text)]
    labels = [int(v) for v in model.get_labels()]
    popt = "-q -b 1" if p.get("b", 0) else "-q"
    (pred, acc, prob_est), _, pdt = captured(lambda: svm_predict(yte.astype(np.float64), to_csr(xte), model, popt))
    out = {
        "accuracy": acc[0],
        "objectives": objs,
        "labels": labels,
        "total_sv": int(model.get_nr_sv()),
        "predictions": [int(v) for v in pred],
        "train_seconds": dt,
        "predict_seconds": pdt,
    }
    if p.get("b", 0):
        out["probabilities"] = [[float(v) for v in row] for row in prob_est]
    json.dump(out, open(os.path.join(d, "libsvm_out.json"), "w"))


def main():
    mode, d = sys.argv[1], sys.argv[2]
    if mode == "digits":
        from sklearn.datasets import load_digits
        from sklearn.model_selection import train_test_split
        x, y = load_digits(return_X_y=True)
        x = (x / 16.0).astype(np.float32)
        xtr, xte, ytr, yte = train_test_split(x, y, test_size=0.3, random_state=0, stratify=y)
        save(d, xtr, ytr.astype(np.uint32), xte, yte.astype(np.uint32))
    elif mode == "liblinear":
        run_liblinear(d, json.loads(sys.argv[3]))
    elif mode == "libsvm":
        run_libsvm(d, json.loads(sys.argv[3]))
    else:
        sys.exit(f"unknown mode {mode}")


if __name__ == "__main__":
    main()
