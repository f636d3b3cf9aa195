#!/usr/bin/env python3
"""Side-by-side training / prediction timings: this crate vs. LIBLINEAR, scikit-learn
LinearSVC (linear), LIBSVM with one thread and scikit-learn's SVC (RBF), on the same data in
one run.

    cargo build --release -p classifier --example svm_peer
    python3 crates/classifier/scripts/peer_bench.py TARGET_DIR/release/examples/svm_peer [--big] [--skip-digits] [--rbf-only]

Each timing is the best of `REPEATS` runs (the machine is shared and noisy); ratios
are peer time / our time (> 1 means we are faster). Ours is run with RAYON_NUM_THREADS
= 1 and = 2.
"""
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

os.environ["OMP_NUM_THREADS"] = "1"
HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "oracle"))
import numpy as np  # noqa: E402
import svm_oracle  # noqa: E402

REPEATS = 10


def best(fn, repeats=REPEATS):
    t, out = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        t = min(t, time.perf_counter() - t0)
    return t, out


def ours(binary, d, args, threads, repeats=REPEATS):
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    out = subprocess.run([binary, "train", d] + [str(a) for a in args] + [str(repeats)], env=env, check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def linear_peers(d, c, tol, repeats=REPEATS):
    from liblinear.liblinearutil import problem, parameter, train, predict
    from sklearn.svm import LinearSVC
    xtr, ytr, xte, yte = svm_oracle.load(d)
    res = {}
    xs, xts = svm_oracle.to_csr(xtr), svm_oracle.to_csr(xte)
    prob = problem(ytr.astype(np.float64), xs)
    t, m = best(lambda: svm_oracle.captured(lambda: train(prob, parameter(f"-s 1 -c {c} -e {tol} -B 1 -q")))[0], repeats)
    t0 = time.perf_counter()
    (p, acc, _), _, _ = svm_oracle.captured(lambda: predict(yte.astype(np.float64), xts, m, "-q"))
    res["liblinear"] = {"train_seconds": t, "predict_seconds": time.perf_counter() - t0, "accuracy": acc[0]}
    # LinearSVC wraps LIBLINEAR's -s 1 solver; same C and tolerance, dense input.
    svc = LinearSVC(C=c, tol=tol, loss="squared_hinge", dual=True, intercept_scaling=1.0, max_iter=1000)
    t, _ = best(lambda: svc.fit(xtr, ytr), repeats)
    t0 = time.perf_counter()
    acc = 100.0 * float(np.mean(svc.predict(xte) == yte))
    res["sklearn_linearsvc"] = {"train_seconds": t, "predict_seconds": time.perf_counter() - t0, "accuracy": acc}
    return res


def rbf_peer(d, c, g, tol, repeats=REPEATS):
    from libsvm.svmutil import svm_problem, svm_parameter, svm_train, svm_predict
    xtr, ytr, xte, yte = svm_oracle.load(d)
    prob = svm_problem(ytr.astype(np.float64), svm_oracle.to_csr(xtr))
    t, m = best(lambda: svm_oracle.captured(lambda: svm_train(prob, svm_parameter(f"-s 0 -t 2 -c {c} -g {g} -e {tol} -m 200 -q")))[0], repeats)
    t0 = time.perf_counter()
    (p, acc, _), _, _ = svm_oracle.captured(lambda: svm_predict(yte.astype(np.float64), svm_oracle.to_csr(xte), m, "-q"))
    res = {"libsvm_1thread": {"train_seconds": t, "predict_seconds": time.perf_counter() - t0, "accuracy": acc[0], "total_sv": m.get_nr_sv()}}
    # scikit-learn's SVC bundles its own (single-threaded) build of LIBSVM, the one most users
    # have; the OpenMP build of libsvm-official is far slower here even at one thread.
    from sklearn.svm import SVC
    import scipy.sparse
    # Dense or CSR input, whichever trains faster (pooled codes are ~6 % non-zero); each
    # estimator stays fitted on its own input for the prediction timing.
    runs = []
    for x_fit, x_te in ((xtr, xte), (scipy.sparse.csr_matrix(xtr), scipy.sparse.csr_matrix(xte))):
        svc = SVC(C=c, kernel="rbf", gamma=g, tol=tol, cache_size=200, shrinking=True)
        t, _ = best(lambda: svc.fit(x_fit, ytr), repeats)
        runs.append((t, svc, x_te))
    t, svc, x_te = min(runs, key=lambda r: r[0])
    t0 = time.perf_counter()
    acc = 100.0 * float(np.mean(svc.predict(x_te) == yte))
    res["sklearn_svc"] = {"train_seconds": t, "predict_seconds": time.perf_counter() - t0, "accuracy": acc,
                          "total_sv": int(svc.n_support_.sum())}
    return res


def interleaved(peers_fn, ours_fn, reps):
    """Alternates peer and own runs `reps` times and keeps each one's best run, so
    that load changes on the shared machine hit both sides alike."""
    peers, mine = None, None
    for _ in range(reps):
        p, m = peers_fn(), ours_fn()
        if peers is None:
            peers, mine = p, m
        else:
            for acc, new in ((peers, p), (mine, m)):
                for k, v in new.items():
                    if v["train_seconds"] < acc[k]["train_seconds"]:
                        acc[k] = v
    return peers, mine


def report(name, n_test, peers, mine):
    print(f"\n## {name}")
    fastest = min(v["train_seconds"] for v in peers.values())
    for k, v in list(peers.items()) + list(mine.items()):
        extra = f", nSV {v['total_sv']}" if "total_sv" in v else ""
        print(f"  {k:22s} train {v['train_seconds']:8.3f} s  acc {v['accuracy']:6.2f} %  predict {n_test / v['predict_seconds']:10.0f} img/s{extra}")
    for k, v in mine.items():
        print(f"  speed-up of {k} over the faster peer: {fastest / v['train_seconds']:.2f}x")
    sys.stdout.flush()


def main():
    argv = list(sys.argv)
    binary = argv[1]
    big = "--big" in argv
    tmp = tempfile.mkdtemp(prefix="classifier-peer-")
    dg = os.path.join(tmp, "digits")
    svm_oracle.main.__globals__["sys"].argv = ["", "digits", dg]
    svm_oracle.main()
    n_test = svm_oracle.load(dg)[3].shape[0]
    if "--skip-digits" in argv:
        n_test = 0
    else:
        digits_reports(binary, dg, n_test, "--rbf-only" in argv)
    scspm_reports(binary, tmp, big, "--rbf-only" in argv)
    shutil.rmtree(tmp, ignore_errors=True)


def digits_reports(binary, dg, n_test, rbf_only=False):
    if not rbf_only:
        report("digits, linear, C = 1, L2 loss, tol 0.1, bias 1", n_test, linear_peers(dg, 1, 0.1),
               {f"ours_{t}thread": ours(binary, dg, ["linear", 1, 0.1], t) for t in (1, 2)})
    report("digits, RBF, C = 1, gamma = 0.1, tol 1e-3", n_test, rbf_peer(dg, 1, 0.1, 1e-3),
           {f"ours_{t}thread": ours(binary, dg, ["rbf", 1, 0.1, 1e-3], t) for t in (1, 2)})



def scspm_reports(binary, tmp, big, rbf_only=False):
    # ScSPM-shaped: k = 1024 atoms -> 21,504 dims. --big: the paper-scale 3,000 images x 50
    # classes (linear) and 600 x 3 classes (RBF); default: a third of the images.
    n_tr, n_cls = (60, 50) if big else (20, 50)
    reps = 3
    if not rbf_only:
        ds = os.path.join(tmp, "scspm_linear")
        subprocess.run([binary, "gen-scspm", ds, str(n_tr), "10", str(n_cls), "1024", "0.05"], check=True)
        n_test = svm_oracle.load(ds)[3].shape[0]
        peers, mine = interleaved(lambda: linear_peers(ds, 1, 0.1, 1),
                                  lambda: {f"ours_{t}thread": ours(binary, ds, ["linear", 1, 0.1], t, 1) for t in (1, 2)}, reps)
        report(f"ScSPM-shaped {n_tr * n_cls} x 21504, {n_cls} classes, linear, C = 1, tol 0.1", n_test, peers, mine)
    n_rbf = 200 if big else 100
    ds = os.path.join(tmp, "scspm_rbf")
    subprocess.run([binary, "gen-scspm", ds, str(n_rbf), "50", "3", "1024", "0.05"], check=True)
    n_test = svm_oracle.load(ds)[3].shape[0]
    peers, mine = interleaved(lambda: rbf_peer(ds, 1, 1.0, 1e-3, 1),
                              lambda: {f"ours_{t}thread": ours(binary, ds, ["rbf", 1, 1.0, 1e-3], t, 1) for t in (1, 2)}, reps)
    report(f"ScSPM-shaped {3 * n_rbf} x 21504, 3 classes, RBF, C = 1, gamma = 1, tol 1e-3", n_test, peers, mine)


if __name__ == "__main__":
    main()
