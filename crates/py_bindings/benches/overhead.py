#!/usr/bin/env python3
"""Overhead of the Python layer on `drape.recognize` for one frame.

Builds a small recognizer (codebook learned from the frames' descriptors, a two-layer
classifier trained on their pooled features), then times, interleaved in one process:

* rust:   `Recognizer.time_rust_recognize` — the recognition path timed inside Rust;
* pyo3:   `Recognizer.recognize(depth, mask)` — the extension call itself;
* python: `drape.recognize(model, depth, mask)` — the public function (conversion checks,
          default-argument handling, the result dict).

Reports medians of `--rounds` rounds and the overhead ratios (python / rust − 1).

    python crates/py_bindings/benches/overhead.py [--rounds 15] [--reps 20]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import drape


def frame(rng: np.random.Generator, h: int = 120, w: int = 160) -> tuple[np.ndarray, np.ndarray]:
    """A synthetic hanging-garment-like depth frame: a wavy surface inside an elliptic mask."""
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    mask = (((x - w / 2) / (w / 3)) ** 2 + ((y - h / 2) / (h / 2.4)) ** 2 < 1).astype(np.uint8) * 255
    depth = 1.5 + 0.03 * np.sin(x / 5 + rng.uniform(0, 6)) * np.cos(y / 7) + 0.01 * rng.standard_normal((h, w))
    depth = np.where(mask > 0, depth, np.nan).astype(np.float32)
    return depth, mask


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--reps", type=int, default=20)
    a = ap.parse_args()
    rng = np.random.default_rng(0)
    frames = [frame(rng) for _ in range(24)]
    sift = drape.DenseSift()
    desc = np.concatenate([sift.extract_depth(d, m)[1] for d, m in frames[:6]])
    codebook = drape.DictionaryLearner(n_components=64, alpha=0.15, n_passes=2).fit(desc).components_
    rec = drape.Recognizer(codebook)
    X = np.concatenate([rec.features(d, m) for d, m in frames])
    y = np.array([[i % 2, 1 + (i // 2) % 2] for i in range(len(frames))])
    geo = {0: np.array([[0, 0, 0], [0.3, 0, 0]], float), 1: np.array([[0, 0, 0], [0.3, 0, 0]], float)}
    clf = drape.TwoLayerClassifier(C1=10.0, gamma=1.0).fit(X, y, geo)
    model = rec.with_classifier(clf._model)
    depth, mask = frames[0]

    def per_call(f) -> float:
        t = time.perf_counter()
        for _ in range(a.reps):
            f()
        return (time.perf_counter() - t) / a.reps

    rust, pyo3, python = [], [], []
    for _ in range(a.rounds):
        rust.append(model.time_rust_recognize(depth, mask, a.reps))
        pyo3.append(per_call(lambda: model.recognize(depth, mask)))
        python.append(per_call(lambda: drape.recognize(model, depth, mask)))
    print(f"one {depth.shape[1]}×{depth.shape[0]} frame, k = 64, {a.rounds} rounds × {a.reps} calls")
    for stat in (statistics.median, min):
        r, p3, py = (stat(v) for v in (rust, pyo3, python))
        print(f"[{stat.__name__} of rounds]")
        print(f"rust   (inside Rust)             {1e3 * r:8.3f} ms")
        print(f"pyo3   (Recognizer.recognize)    {1e3 * p3:8.3f} ms   overhead {100 * (p3 / r - 1):+.2f} %")
        print(f"python (drape.recognize)         {1e3 * py:8.3f} ms   overhead {100 * (py / r - 1):+.2f} %")
    # The Python layer's own cost, without the recognition work: the wrapper's checks and the
    # extension call on a frame whose mask is empty (fails fast in Rust with ValueError).
    empty = np.zeros_like(mask)

    def fail_fast() -> None:
        try:
            drape.recognize(model, depth, empty)
        except ValueError:
            pass

    t = min(per_call(fail_fast) for _ in range(a.rounds))
    print(f"python layer + FFI round trip alone (empty-mask call): {1e6 * t:.1f} µs")


if __name__ == "__main__":
    main()
