#!/usr/bin/env python3
"""Reproduces Table I and Fig. 7 of Li, Chen & Allen on a small generated dataset.

Table I ranks the second layer's grasp point estimate by leave-one-label-out: for each garment
and each grasp point label l, a linear SVM over the garment's labels is trained on the depth
images of all *other* labels (from one height group of the dome, or a combination), the images
of l are classified, Algorithm 1 reduces their predictions to one label, and the rank is the
position of that label among the garment's labels sorted by their distance to l on the flat
garment (rank 1 = the nearest other label; rank 0 when Algorithm 1's final lookup lands on l
itself, which the paper's leave-one-out cannot score otherwise). Fig. 7 plots, per training height group, the fraction of
held-out labels whose estimate lies within each error distance (cm).

The pipeline is drape's, from Python: templates → XPBD drape at every label → dome rendering
(+ Kinect noise), as `drape generate` writes it; then `drape.train`, the code of `drape train`
(crop and resize → dense SIFT → codebook by online dictionary learning → Lasso codes → spatial
pyramid max pooling → both SVM layers), whose model gives every view's feature vector
(`Recognizer.dataset_features`, what `drape eval` computes); the leave-one-label-out linear
SVMs (`drape.LinearSVC`) and Algorithm 1 (`drape.label_pruning`) run here. `drape eval` computes
the same protocol in Rust; this script shows it with the Python estimators.

    python crates/py_bindings/examples/table1.py --out table1            # a small dataset (minutes)
    python crates/py_bindings/examples/table1.py --tiny --out /tmp/t1    # the test suite's configuration
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

import drape

GROUP_SETS = [("Group 1", [1]), ("Group 2", [2]), ("Group 3", [3]), ("Group 4", [4]), ("Group 5", [5]),
              ("Group 2, 3, 4", [2, 3, 4]), ("All", [1, 2, 3, 4, 5])]


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, help="output directory (dataset, table1.json, fig7.png)")
    p.add_argument("--garments", default="sweater,jeans,shorts")
    p.add_argument("--labels", type=int, default=0, help="use the first N labels of each garment (0 = all)")
    p.add_argument("--edge-length", type=float, default=0.03, help="mesh edge length, metres")
    p.add_argument("--width", type=int, default=160, help="image width (height = 3/4 of it)")
    p.add_argument("--max-steps", type=int, default=300, help="drape step budget")
    p.add_argument("--atoms", type=int, default=64, help="codebook size k")
    p.add_argument("--sensor", default="kinect", choices=["ideal", "kinect"])
    p.add_argument("--backend", default="auto", choices=["auto", "wgpu", "reference"], help="renderer")
    p.add_argument("--tiny", action="store_true", help="the test suite's configuration (seconds)")
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args(argv)
    if a.tiny:
        # Two garments: layer 1 of the trained model needs two categories.
        a.garments, a.labels, a.edge_length, a.width, a.max_steps, a.atoms = "shorts,towel", 4, 0.05, 96, 30, 16
        a.backend = "reference"
    return a


def generate(a: argparse.Namespace) -> str:
    """The dataset, via drape.generate_dataset (what `drape generate` writes)."""
    w = a.width
    h = w * 3 // 4
    f = 525.0 * w / 640
    labels = None
    if a.labels:
        labels = list(range(1, a.labels + 1))
    cfg = {
        "garments": a.garments.split(","), "labels": labels, "edge_length": a.edge_length, "sensor": a.sensor,
        "seed": a.seed, "intrinsics": {"width": w, "height": h, "fx": f, "fy": f, "cx": (w - 1) / 2, "cy": (h - 1) / 2},
        "drape": {"max_steps": a.max_steps, "substeps": 8 if a.tiny else 20, "self_collision": not a.tiny},
    }
    out = os.path.join(a.out, "dataset")
    t = time.time()
    rep = drape.generate_dataset(out, cfg, render={"backend": a.backend}, force=True)
    print(f"dataset: {rep['written']} shards written, {rep['skipped']} kept, in {time.time() - t:.1f} s", file=sys.stderr)
    return out


def features(data: str, a: argparse.Namespace):
    """Per-view pooled features of the model `drape train` would train on the dataset, with the
    garment, label and height group of each view."""
    k = a.atoms
    t = time.time()
    model = drape.train(data, out=os.path.join(a.out, "model.drape"), small=True, seed=a.seed, n_atoms=k,
                        config={"classifier": {"layer1_features": {"columns": {"start": 0, "len": k}}}})
    fs = model.dataset_features(data)
    print(f"model: k = {model.n_atoms}, trained in {time.time() - t:.1f} s; {len(fs['label'])} views "
          f"({fs['skipped']} without a usable garment crop)", file=sys.stderr)
    names = [g["name"] for g in model.garments]
    meta = [(names[c], int(lab), int(g)) for c, lab, g in zip(fs["category"], fs["label"], fs["height_group"])]
    return fs["x"], meta


def table1(X: np.ndarray, meta: list, garments: dict[str, drape.Garment]):
    garment = np.array([m[0] for m in meta])
    label = np.array([m[1] for m in meta])
    group = np.array([m[2] for m in meta])
    ranks: dict[str, dict[str, float]] = {}
    errors: dict[str, dict[str, list[float]]] = {}
    for name, g in garments.items():
        geo = g.geometry
        dist = geo["euclidean_cm"]
        L = len(geo["flat"])
        for set_name, groups in GROUP_SETS:
            sel = (garment == name) & np.isin(group, groups)
            present = sorted(set(label[sel].tolist()))
            if len(present) < 3:
                continue
            r, e = [], []
            for held in present:
                train = sel & (label != held)
                test = sel & (label == held)
                svm = drape.LinearSVC(C=1.0).fit(X[train], label[train])
                pred = svm.predict(X[test]).astype(np.uint32)
                est = drape.label_pruning(pred, geo["flat"], xi=0.01)
                # Rank of the estimate among the garment's labels sorted by distance to the
                # held-out one (rank 1 = its nearest neighbour; Algorithm 1 ends on the
                # table's label nearest its mean, which may be the held-out label: rank 0).
                order = sorted(range(1, L + 1), key=lambda lab: (dist[held - 1, lab - 1], lab != held, lab))
                r.append(order.index(est))
                e.append(float(dist[held - 1, est - 1]))
            ranks.setdefault(set_name, {})[name] = float(np.mean(r))
            errors.setdefault(name, {})[set_name] = e
    return ranks, errors


def plot_fig7(errors: dict, garments: dict, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(errors), figsize=(5 * len(errors), 4), squeeze=False)
    for ax, (name, per_set) in zip(axes[0], errors.items()):
        dmax = garments[name].max_label_distance_cm
        xs = np.linspace(0, dmax, 200)
        for set_name, e in per_set.items():
            curve = drape.fig7_curve(e, xs)  # drape eval's Fig. 7 curve, as data
            ax.plot(curve.tolerance_cm, 100 * curve.fraction, label=set_name)
        ax.set_title(f"{name} (max label distance {dmax:.0f} cm)")
        ax.set_xlabel("error offset distance (cm)")
        ax.set_ylabel("grasp points within distance (%)")
        ax.set_ylim(0, 100)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def main(argv: list[str] | None = None) -> int:
    a = parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    X, meta = features(generate(a), a)
    garments = {n: drape.template(n, edge_length=a.edge_length) for n in a.garments.split(",")}
    ranks, errors = table1(X, meta, garments)
    names = list(garments)
    print("Height Group      " + "".join(f"{n:>10}" for n in names))
    for set_name, _ in GROUP_SETS:
        if set_name in ranks:
            print(f"{set_name:<18}" + "".join(f"{ranks[set_name].get(n, float('nan')):>10.2f}" for n in names))
    with open(os.path.join(a.out, "table1.json"), "w") as f:
        json.dump({"rank1": ranks, "errors_cm": errors, "images": len(meta), "features": X.shape[1]}, f, indent=1)
    plot_fig7(errors, garments, os.path.join(a.out, "fig7.png"))
    print(f"wrote {os.path.join(a.out, 'table1.json')} and fig7.png", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
