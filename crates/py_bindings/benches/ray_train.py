#!/usr/bin/env python3
"""Training on Ray: the same model as ``drape train``, Ray's overhead, and where a cluster's wall
time would go.

1. ``drape.train`` (the code of ``drape train``) on a dataset, timed, phase by phase.
2. ``drape.distributed.train`` on a local Ray instance of ``CPUS`` CPUs, same configuration,
   timed (``ray.init`` apart); the two models' fingerprints compared.
3. Each shard's two tasks (codebook draw, pooled features) run alone, one after another,
   through the functions the Ray tasks call (each on all of this machine's cores, as a task on
   a worker of this size would), timed: the longest-first (LPT) schedule of those times on N
   such workers plus the two steps that stay on the coordinator (learning the codebook, fitting
   the SVMs, as ``drape train`` timed them) gives the expected wall time on a cluster.

    python3 crates/py_bindings/benches/ray_train.py --data out/paper/train --config out/paper/chosen.json
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Any

from ray_overhead import lpt  # the same longest-first schedule (this directory)

import drape
import drape.distributed
from drape import _drape


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True, help="a dataset directory (e.g. scripts/paper-scale.sh's out/paper/train)")
    ap.add_argument("--config", default=None, help="a pipeline configuration JSON file, as `drape train --config`")
    ap.add_argument("--cpus", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=2, help="interleaved pairs of runs (the fastest of each kept)")
    a = ap.parse_args()
    cfg = _drape.train_options_config(a.config)

    import ray

    t = time.monotonic()
    ray.init(num_cpus=a.cpus, include_dashboard=False, logging_level="warning")
    t_init = time.monotonic() - t
    # Interleaved pairs, the fastest of each kind kept: this machine is shared and noisy.
    t_train, t_ray = float("inf"), float("inf")
    for _ in range(a.repeat):
        t = time.monotonic()
        ref = _drape.train(a.data, cfg)
        t_train = min(t_train, time.monotonic() - t)
        t = time.monotonic()
        m = drape.distributed._train(cfg, a.data, None, address=None, max_retries=3, progress=False)
        t_ray = min(t_ray, time.monotonic() - t)
        assert m.fingerprint == ref.fingerprint
    ray.shutdown()
    tr: dict[str, Any] = dict(ref.training)

    # Each shard's tasks alone, through the functions of the Ray tasks.
    run = _drape._Training(a.data, cfg)
    g = run.garments
    path = os.path.abspath(a.data)
    draw: list[float] = []
    for i in range(run.shards):
        t = time.monotonic()
        run.add_sample(i, _drape.train_sample_shard(path, cfg, i, g))
        draw.append(time.monotonic() - t)
    codebook = bytes(run.learn_codebook())
    feats: list[float] = []
    for i in range(run.shards):
        t = time.monotonic()
        _drape.train_features_shard(path, cfg, i, g, codebook)
        feats.append(time.monotonic() - t)

    print(f"shards: {run.shards}; views: {tr['views']}; same model (fingerprint): {m.fingerprint == ref.fingerprint}")
    print(f"fastest of {a.repeat} interleaved pairs")
    print(f"drape.train: {t_train:.1f} s (sift+draw {tr['seconds_sift_sample']:.1f}, codebook "
          f"{tr['seconds_codebook']:.1f}, features {tr['seconds_features']:.1f}, svm {tr['seconds_svm']:.1f})")
    print(f"drape.distributed.train on Ray, {a.cpus} CPUs: {t_ray:.1f} s (ray.init {t_init:.1f} s apart); "
          f"overhead {100 * (t_ray / t_train - 1):+.1f} %")
    print(f"shard tasks one after another: draws {sum(draw):.1f} s (longest {max(draw):.2f} s), features "
          f"{sum(feats):.1f} s (longest {max(feats):.2f} s)")
    fixed = tr["seconds_codebook"] + tr["seconds_svm"]
    one = sum(draw) + sum(feats) + fixed
    print("| workers | expected wall (s) | speed-up | of it, codebook + SVMs on the coordinator |")
    print("|---|---|---|---|")
    for n in [1, 2, 4, 8, 16, 32, 64]:
        w = lpt(draw, n) + lpt(feats, n) + fixed
        print(f"| {n} | {w:.1f} | {one / w:.1f}× | {100 * fixed / w:.0f} % |")


if __name__ == "__main__":
    main()
