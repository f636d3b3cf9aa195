#!/usr/bin/env python3
"""Overhead of the Python layer on `drape.recognize` for one frame.

Trains a model the way `drape train` does (`--config default`: the default pipeline, k = 256,
96-pixel crops, SIFT step 3 — what `drape train` writes without options; `--config small`:
`drape train --small`, k = 64, 64-pixel crops, step 4) on a small synthetic dataset
(`drape.synthetic_dataset`, 3 garments × 3 labels × 12 dome views at 160 × 120), loads the
model file, then times, interleaved in one process on one unseen 160 × 120 frame:

* rust:   `Recognizer._time_rust_recognize` (a private benchmark hook) — `drape::pipeline::Recognizer::recognize` timed
          inside Rust on a ready `DepthImage` (what `drape recognize` calls; it also times
          the conversion of the array into that `DepthImage`, reported separately);
* pyo3:   `Recognizer.recognize(depth)` — the extension call (borrow the array, copy it into a
          `DepthImage`, release the GIL, build the result dict);
* python: `drape.recognize(model, depth)` — the public function (input checks and conversion,
          then the extension call).

Reports medians (and minima) of `--rounds` rounds of `--reps` calls each, and the overhead
ratios (x / rust − 1). The figures are recorded in BENCHMARKS.md (section "Python").

    python crates/py_bindings/benches/overhead.py [--config default|small] [--rounds 150] [--reps 5] [--frames 1]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

import numpy as np

import drape


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=150)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--frames", type=int, default=1, help="frames of the grasp recognised per call")
    ap.add_argument("--config", choices=["default", "small"], default="default",
                    help="the pipeline configuration the model is trained with")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        train_dir = drape.synthetic_dataset(os.path.join(tmp, "train"), seed=1)
        test_dir = drape.synthetic_dataset(os.path.join(tmp, "test"), views="rotate:4", kinect=True,
                                           perturb=0.05, seed=2)
        path = os.path.join(tmp, "model.drape")
        t = time.perf_counter()
        drape.train(train_dir, out=path, small=a.config == "small")
        print(f"trained ({a.config} configuration) in {time.perf_counter() - t:.1f} s")
        model = drape.load_model(path)
        depth = np.ascontiguousarray(drape.Dataset(test_dir)[4]["depth"][: a.frames])
    if a.frames == 1:
        depth = depth[0]
    print("answer:", drape.recognize(model, depth))

    def per_call(f) -> float:
        t = time.perf_counter()
        for _ in range(a.reps):
            f()
        return (time.perf_counter() - t) / a.reps

    rust, pyo3, python, convert = [], [], [], []
    for _ in range(a.rounds):
        r, c = model._time_rust_recognize(depth, None, a.reps)
        rust.append(r)
        convert.append(c)
        pyo3.append(per_call(lambda: model.recognize(depth)))
        python.append(per_call(lambda: drape.recognize(model, depth)))
    h, w = depth.shape[-2:]
    print(f"{a.frames} frame(s) of {w}×{h}, k = {model.n_atoms}, {a.rounds} rounds × {a.reps} calls")
    for stat in (statistics.median, min):
        r, p3, py = (stat(v) for v in (rust, pyo3, python))
        print(f"[{stat.__name__} of rounds]")
        print(f"rust   (pipeline::Recognizer)    {1e3 * r:8.3f} ms")
        print(f"pyo3   (Recognizer.recognize)    {1e3 * p3:8.3f} ms   overhead {100 * (p3 / r - 1):+.2f} %")
        print(f"python (drape.recognize)         {1e3 * py:8.3f} ms   overhead {100 * (py / r - 1):+.2f} %")
    # Rounds are interleaved, so the ratio within a round compares calls made under the same
    # load; its median over rounds is the least noisy figure on a shared machine.
    ratios = sorted(py / r - 1 for py, r in zip(python, rust))
    q = statistics.quantiles(ratios, n=4)
    print(f"python vs rust, per-round ratio: median {100 * statistics.median(ratios):+.2f} % "
          f"(quartiles {100 * q[0]:+.2f} % … {100 * q[2]:+.2f} %)")
    # The Python layer's own cost without recognition work: the checks, the borrow, the
    # extension call and a raised exception on a frame refused in Rust before any work (32 × 32,
    # no valid depth); the copy of the frame into the CLI's `DepthImage` (no-return values
    # mapped to NaN), timed in Rust; and as a cross-check both together plus the root crate's
    # crop of an empty mask (a call refused once the crop finds no garment).
    tiny = np.full((32, 32), np.nan, np.float32)
    no_garment = np.zeros(depth.shape, np.uint8)

    def refused(x, m=None) -> None:
        try:
            drape.recognize(model, x, m)
        except ValueError:
            pass

    t = min(per_call(lambda: refused(tiny)) for _ in range(a.rounds))
    print(f"python layer + FFI round trip alone (refused 32×32 call): {1e6 * t:.1f} µs")
    print(f"copy of the {a.frames} × {w}×{h} frame(s) into DepthImages (in Rust): {1e6 * min(convert):.1f} µs (min), "
          f"{1e6 * statistics.median(convert):.1f} µs (median)")
    t = min(per_call(lambda: refused(depth, no_garment)) for _ in range(a.rounds))
    print(f"cross-check, refused call after the copy and an empty-mask crop: {1e6 * t:.1f} µs")


if __name__ == "__main__":
    main()
