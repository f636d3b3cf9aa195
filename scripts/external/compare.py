#!/usr/bin/env python3
"""Wall-time and quality comparison: MuJoCo flex cloth vs drape's XPBD on the same garment mesh.

For each (garment, label) (default jeans 1 and sweater 1, drape's 3 cm size-M export), one after
the other, each on one core (``taskset -c 0``; MuJoCo runs single-threaded by default, drape is
pinned to one core by the taskset):

1. ``drape hang --garment PATH.obj --label L --edge-length 0.03`` (timed by ``/usr/bin/time``,
   and drape's own ``wall_seconds``, which excludes start-up and file output);
2. ``mujoco_drape.py --garment PATH.obj --label L`` (``wall_seconds`` = the stepping loop only,
   plus ``/usr/bin/time`` of the whole process including Python/MuJoCo start-up and compile).

Both hold the same label's vertex (drape: its gripper; MuJoCo: pins within 2 cm), both stop at
max vertex speed < 1 mm/s over 30 consecutive steps (drape: 30 x 1/60 s = 0.5 s; MuJoCo:
30 x 5 ms = 0.15 s, and, run on, also 0.5 s = 100 steps, the time-equivalent window: the
table gives MuJoCo's steps/wall at both; the final mesh is the 0.5 s one). Strain (vs the exported flat edge lengths) and layer crossings are
recomputed with meshcheck.py on both final meshes, so both sides are counted the same way.

  python3 scripts/external/compare.py --garments out/ext/garments03 --out out/ext/cmp

writes ``OUT/compare.json`` and ``OUT/compare.md``.
"""
import argparse
import json
import os
import re
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import meshcheck  # noqa: E402


def timed(cmd):
    r = subprocess.run(["/usr/bin/time", "-f", "TIME %e %U %S"] + cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"{cmd} failed: {r.stderr[-2000:]}")
    m = re.findall(r"TIME ([\d.]+) ([\d.]+) ([\d.]+)", r.stderr)[-1]
    return float(m[0]), float(m[1]), r.stdout + r.stderr


def mesh_stats(obj, rest_obj):
    v, f = meshcheck.read_obj(obj)
    rv, rf = meshcheck.read_obj(rest_obj)
    s = meshcheck.edge_strain(v, rv, meshcheck.edges(rf))
    return dict(max_strain=float(s.max()), max_compression=float(-s.min()),
                crossings=meshcheck.count_crossings(v, f))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--garments", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--drape", default=meshcheck.default_drape())
    ap.add_argument("--cases", default="jeans:1,sweater:1")
    ap.add_argument("--core", default="0")
    ap.add_argument("--max-steps", type=int, default=6000)
    ap.add_argument("--md-only", action="store_true", help="rewrite compare.md from compare.json")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    if a.md_only:
        write_md(json.load(open(os.path.join(a.out, "compare.json"))), a.out)
        print(open(os.path.join(a.out, "compare.md")).read())
        return
    rows = []
    for case in a.cases.split(","):
        name, label = case.split(":")
        obj = os.path.join(a.garments, name + ".obj")
        dd = os.path.join(a.out, f"drape-{name}-{label}")
        md = os.path.join(a.out, f"mujoco-{name}-{label}")
        load0 = os.getloadavg()[0]
        dw, du, _ = timed(["taskset", "-c", a.core, a.drape, "hang", "--garment", obj, "--label", label,
                           "--edge-length", "0.03", "--out", dd])
        djs = json.load(open(os.path.join(dd, f"{name}_{int(label):03d}.json")))
        mw, mu, _ = timed(["taskset", "-c", a.core, sys.executable, os.path.join(HERE, "mujoco_drape.py"),
                           "--garment", obj, "--label", label, "--out", md, "--max-steps", str(a.max_steps), "--window-s", "0.5"])
        mjs = json.load(open(os.path.join(md, f"{name}_{int(label):03d}.json")))
        load1 = os.getloadavg()[0]
        ds = mesh_stats(os.path.join(dd, f"{name}_{int(label):03d}.obj"), obj)
        ms = mesh_stats(os.path.join(md, f"{name}_{int(label):03d}.obj"), obj)
        rows.append(dict(
            garment=name, label=int(label), load_avg_before=load0, load_avg_after=load1,
            drape=dict(process_wall_s=dw, process_user_s=du, loop_wall_s=djs["wall_seconds"], steps=djs["steps"],
                       simulated_s=djs["simulated_seconds"], rest=djs["rest_reached"],
                       own_max_strain=djs["max_strain"], own_crossings=djs["crossings"], **ds),
            mujoco=dict(process_wall_s=mw, process_user_s=mu, loop_wall_s=mjs["wall_seconds"], steps=mjs["steps"],
                        simulated_s=mjs["simulated_seconds"], rest=mjs["rest_reached"],
                        final_max_speed=mjs["final_max_speed"],
                        steps_30_step_window=mjs["steps_at_30_step_window"], loop_cpu_s=mjs["cpu_seconds"],
                        loop_cpu_30_step_window_s=mjs["cpu_at_30_step_window"],
                        loop_wall_30_step_window_s=mjs["wall_at_30_step_window"], **ms),
        ))
        rows[-1]["ratio_loop_wall"] = mjs["wall_seconds"] / max(djs["wall_seconds"], 1e-9)
        rows[-1]["ratio_process_wall"] = mw / max(dw, 1e-9)
        rows[-1]["ratio_cpu_user"] = mu / max(du, 1e-9)
        rows[-1]["ratio_loop_cpu_mujoco_over_drape_user"] = mjs["cpu_seconds"] / max(du, 1e-9)
        print(json.dumps(rows[-1], indent=1), flush=True)
    json.dump(rows, open(os.path.join(a.out, "compare.json"), "w"), indent=1)
    write_md(rows, a.out)
    print(open(os.path.join(a.out, "compare.md")).read())


def write_md(rows, out):
    with open(os.path.join(out, "compare.md"), "w") as fh:
        fh.write("| garment | label | solver | steps | simulated s | rest | loop wall s | loop CPU s | process wall s "
                 "| process user CPU s | max strain % | max compression % | crossings |\n"
                 "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n")
        for r in rows:
            d, m = r["drape"], r["mujoco"]
            fh.write(f"| {r['garment']} | {r['label']} | drape XPBD | {d['steps']} | {d['simulated_s']:.2f} | {d['rest']} | "
                     f"{d['loop_wall_s']:.2f} | | {d['process_wall_s']:.2f} | {d['process_user_s']:.2f} | "
                     f"{100 * d['max_strain']:.2f} | {100 * d['max_compression']:.1f} | {d['crossings']} |\n")
            if m.get("steps_30_step_window"):
                fh.write(f"| {r['garment']} | {r['label']} | MuJoCo, rest over 30 steps (0.15 s) | {m['steps_30_step_window']} | "
                         f"{m['steps_30_step_window'] * 0.005:.2f} | True | {m['loop_wall_30_step_window_s']:.2f} | "
                         f"{m['loop_cpu_30_step_window_s']:.2f} | | | | | |\n")
            fh.write(f"| {r['garment']} | {r['label']} | MuJoCo, rest over 0.5 s (final) | {m['steps']} | {m['simulated_s']:.2f} | "
                     f"{m['rest']} | {m['loop_wall_s']:.2f} | {m['loop_cpu_s']:.2f} | {m['process_wall_s']:.2f} | "
                     f"{m['process_user_s']:.2f} | {100 * m['max_strain']:.2f} | {100 * m['max_compression']:.1f} | "
                     f"{m['crossings']} |\n")
            fh.write(f"| {r['garment']} | {r['label']} | **ratio MuJoCo / drape** | | | | {r['ratio_loop_wall']:.0f}x | | "
                     f"{r['ratio_process_wall']:.0f}x | {r['ratio_cpu_user']:.0f}x | | | |\n")
        fh.write("\nload average (1 min) before / after each case: "
                 + ", ".join(f"{r['garment']} {r['load_avg_before']:.1f}/{r['load_avg_after']:.1f}" for r in rows) + "\n")



if __name__ == "__main__":
    main()
