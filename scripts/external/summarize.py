#!/usr/bin/env python3
"""Summarise an external test set's MuJoCo drapes and make PNG previews.

  python3 scripts/external/summarize.py out/ext/test-s2 [--previews out/ext/previews]

Prints, per garment: drapes, at rest within the step budget, mean/max simulated steps and
stepping wall time, mean/max worst edge strain, drapes with layer crossings and their total; and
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


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir")
    ap.add_argument("--previews")
    a = ap.parse_args()
    rows = {}
    for f in sorted(glob.glob(os.path.join(a.dir, "meshes", "*.json"))):
        d = json.load(open(f))
        gid = os.path.basename(f)[:-5]
        rows.setdefault(gid.split("_")[0], []).append((gid, d))
    print("| garment | drapes | at rest | steps mean / max | stepping wall s mean / max | worst strain mean / max % "
          "| with crossings | crossings total |")
    print("|---|---|---|---|---|---|---|---|")
    for g, rs in rows.items():
        st = np.array([d["steps"] for _, d in rs]); w = np.array([d["wall_seconds"] for _, d in rs])
        s = np.array([d["max_strain"] for _, d in rs]); c = np.array([d["crossings"] for _, d in rs])
        print(f"| {g} | {len(rs)} | {sum(d['rest_reached'] for _, d in rs)} | {st.mean():.0f} / {st.max()} | "
              f"{w.mean():.1f} / {w.max():.1f} | {100 * s.mean():.1f} / {100 * s.max():.1f} | {(c > 0).sum()} | {c.sum()} |")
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
            picks = [r for r in rs if "_L" in r[0]][:1] + [r for r in rs if "_v" in r[0]][:1]
            for gid, _ in picks:
                fr = sorted(glob.glob(os.path.join(a.dir, gid, "*.npy")))
                if fr:
                    out = os.path.join(a.previews, f"ext-{name}-{gid}.png")
                    render_depth.preview_png([np.load(p) for p in fr], out)
                    print("preview", out)


if __name__ == "__main__":
    main()
