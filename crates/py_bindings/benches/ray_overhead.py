#!/usr/bin/env python3
"""Ray's overhead on dataset generation, and the scaling to N workers that the shard times imply.

1. ``drape.generate_dataset`` (the code of ``drape generate``) with ``jobs = CPUS``, timed.
2. ``drape.distributed.generate`` on a local Ray instance of ``CPUS`` CPUs, same config, timed
   (Ray's start-up is timed apart: a cluster is started once, not per dataset); the two
   directories are compared file by file (sha256).
3. Each shard made alone, one after another, through the same per-shard function the Ray tasks
   call, timed: the longest-first (LPT) schedule of those times on N workers gives the expected
   wall time and speed-up on a cluster, bounded below by the longest shard.

    python3 crates/py_bindings/benches/ray_overhead.py --out out/ray-bench            # paper-scale 3 cm
    python3 crates/py_bindings/benches/ray_overhead.py --out out/ray-bench --labels 1,8 --tiny
"""

from __future__ import annotations

import argparse
import hashlib
import heapq
import os
import pathlib
import shutil
import time

import drape
import drape.distributed
from drape import _drape


def digest(d: pathlib.Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(d.iterdir()) if p.is_file()}


def lpt(times: list[float], n: int) -> float:
    """Makespan of the longest-first greedy schedule of `times` on `n` workers."""
    loads = [0.0] * n
    heapq.heapify(loads)
    for t in sorted(times, reverse=True):
        heapq.heappush(loads, heapq.heappop(loads) + t)
    return max(loads)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, type=pathlib.Path)
    ap.add_argument("--cpus", type=int, default=2)
    ap.add_argument("--labels", default=None, help="comma-separated labels (default: all)")
    ap.add_argument("--tiny", action="store_true", help="shorts only, 80 x 60 rotate:3 views (a smoke run)")
    a = ap.parse_args()
    cfg: dict = {"garments": ["sweater", "jeans", "shorts"], "edge_length": 0.03}
    if a.labels:
        cfg["labels"] = [int(x) for x in a.labels.split(",")]
    if a.tiny:
        cfg.update(garments=["shorts"], edge_length=0.04, views={"rotate": 3},
                   intrinsics={"width": 80, "height": 60, "fx": 66.0, "fy": 66.0, "cx": 39.5, "cy": 29.5})
    shutil.rmtree(a.out, ignore_errors=True)
    a.out.mkdir(parents=True)

    t = time.monotonic()
    drape.generate_dataset(a.out / "generate", cfg, jobs=a.cpus)
    t_gen = time.monotonic() - t

    import ray

    t = time.monotonic()
    ray.init(num_cpus=a.cpus, include_dashboard=False)
    t_init = time.monotonic() - t
    t = time.monotonic()
    drape.distributed.generate(cfg, a.out / "ray", progress=False)
    t_ray = time.monotonic() - t
    ray.shutdown()
    same = digest(a.out / "generate") == digest(a.out / "ray")

    # Each shard alone, through the per-shard function of the Ray tasks.
    c = drape._generate_cfg(cfg)
    r = drape._config_json("render", None)
    seq = a.out / "sequential"
    times: list[float] = []
    with _drape.DatasetLock(os.fspath(seq)) as lock:
        plan = bytes(_drape.generate_plan(lock, c, False))
        results = []
        for _file, s in _drape.plan_todo(plan)[0]:
            t = time.monotonic()
            results.append(bytes(_drape.generate_one(os.fspath(seq), c, s, r)))
            times.append(time.monotonic() - t)
        _drape.generate_finish(lock, c, plan, results)
    total = sum(times)

    print(f"shards: {len(times)}; byte-identical (generate vs Ray): {same}")
    print(f"generate_dataset, jobs={a.cpus}: {t_gen:.1f} s")
    print(f"drape.distributed on Ray, {a.cpus} CPUs: {t_ray:.1f} s (ray.init {t_init:.1f} s apart); "
          f"overhead {100 * (t_ray / t_gen - 1):+.1f} %")
    print(f"shards one after another: {total:.1f} s in all; longest {max(times):.2f} s, median "
          f"{sorted(times)[len(times) // 2]:.2f} s, shortest {min(times):.2f} s")
    print("| workers | LPT wall (s) | speed-up | bound: longest shard (s) |")
    print("|---|---|---|---|")
    for n in [1, 2, 4, 8, 16, 32, 64, 128]:
        m = lpt(times, n)
        print(f"| {n} | {m:.1f} | {total / m:.1f}× | {max(times):.2f} |")


if __name__ == "__main__":
    main()
