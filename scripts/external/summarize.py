#!/usr/bin/env python3
"""Summarise an external test set's MuJoCo drapes and make PNG previews.

  python3 scripts/external/summarize.py out/ext/test-s2 [--previews out/ext/previews]

Prints, per garment, per size and cloth, and for the whole set: drapes, at rest within the step
budget, median/max simulated steps and stepping wall time, median/max worst edge strain, median
mean |strain|, drapes with layer crossings and their total (``--per-grasp``: one line each); and
counts frames whose garment touches the top/bottom image border (cut off); writes a contact sheet ``PREVIEWS/ext-<set>-<grasp>.png`` of the 30 frames of the first label
and first random grasp of each garment.
"""
import argparse
import glob
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))


def load_rows(d):
    """(grasp id, drape statistics, timing) per grasp of set d, in truth.json's order when present."""
    paths = sorted(p for p in glob.glob(os.path.join(d, "meshes", "*.json")) if not p.endswith(".timing.json"))
    rows = []
    for f in paths:
        gid = os.path.basename(f)[:-5]
        st = json.load(open(f))
        tp = f[:-5] + ".timing.json"
        tm = json.load(open(tp)) if os.path.exists(tp) else {k: st[k] for k in ("wall_seconds",) if k in st}
        rows.append((gid, st, tm))
    return rows


def table(groups, head):
    print(f"| {head} | drapes | at rest | steps median / max | stepping wall s median / max "
          "| worst strain median / max % | mean abs strain median % | with crossings | crossings total |")
    print("|---|---|---|---|---|---|---|---|---|")
    for g, rs in groups.items():
        st = np.array([d["steps"] for _, d, _ in rs])
        w = np.array([t.get("wall_seconds", np.nan) for _, d, t in rs if "drape_reused_from" not in t] or [np.nan])
        s = np.array([d["max_strain"] for _, d, _ in rs]); c = np.array([d["crossings"] for _, d, _ in rs])
        ms = np.array([d["mean_abs_strain"] for _, d, _ in rs])
        print(f"| {g} | {len(rs)} | {sum(bool(d['rest_reached']) for _, d, _ in rs)} | {np.median(st):.0f} / {st.max()} | "
              f"{np.median(w):.1f} / {np.max(w):.1f} | {100 * np.median(s):.1f} / {100 * s.max():.1f} | "
              f"{100 * np.median(ms):.2f} | {(c > 0).sum()} | {c.sum()} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir")
    ap.add_argument("--previews")
    ap.add_argument("--per-grasp", action="store_true", help="also one line per grasp")
    a = ap.parse_args()
    all_rows = load_rows(a.dir)
    if not all_rows:
        raise SystemExit(f"{a.dir}/meshes holds no finished grasp")
    rows = {}
    for r in all_rows:
        rows.setdefault(r[0].split("_")[0], []).append(r)
    table(rows, "garment")
    # size and cloth (recorded per grasp by make_testset.py; absent in sets made before them)
    by = {}
    for r in all_rows:
        key = f"{r[1].get('size', 'M')} {r[1].get('cloth', 'default')}"
        by.setdefault(key, []).append(r)
    print()
    table(by, "size cloth")
    print()
    table({"all": all_rows}, "set")
    if a.per_grasp:
        print("\n| grasp | at rest | steps | worst strain % | mean abs strain % | crossings |\n|---|---|---|---|---|---|")
        for gid, d, _ in all_rows:
            print(f"| {gid} | {d['rest_reached']} | {d['steps']} | {100 * d['max_strain']:.1f} | "
                  f"{100 * d['mean_abs_strain']:.2f} | {d['crossings']} |")
    rows = {g: [(gid, d) for gid, d, _ in rs] for g, rs in rows.items()}
    # framing: frames whose garment pixels touch the top / bottom image border
    print("\n| garment | frames | touching top border | touching bottom border | mean valid px |\n|---|---|---|---|---|")
    for g, rs in rows.items():
        n = top = bot = 0; px = []
        for gid, _ in rs:
            for p in sorted(glob.glob(os.path.join(a.dir, gid, "*.npy"))):
                z = np.load(p); n += 1
                top += bool((z[:3] > 0).any()); bot += bool((z[-3:] > 0).any()); px.append((z > 0).sum())
        print(f"| {g} | {n} | {top} | {bot} | {np.mean(px):.0f} |")
    if a.previews:
        import render_depth
        name = os.path.basename(os.path.normpath(a.dir))
        for g, rs in rows.items():
            picks = ([r for r in rs if r[1].get("label") is not None][:1]
                     + [r for r in rs if r[1].get("label") is None][:1])
            for gid, _ in picks:
                fr = sorted(glob.glob(os.path.join(a.dir, gid, "*.npy")))
                if fr:
                    out = os.path.join(a.previews, f"ext-{name}-{gid}.png")
                    render_depth.preview_png([np.load(p) for p in fr], out)
                    print("preview", out)


if __name__ == "__main__":
    main()
