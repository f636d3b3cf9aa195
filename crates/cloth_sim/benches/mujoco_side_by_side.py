#!/usr/bin/env python3
"""MuJoCo flex cloth vs drape's XPBD on the same scenario.

A 0.6 m x 0.6 m, 40 x 40-vertex cloth at 200 g/m^2, laid flat, pinned at one vertex near a
corner (grid vertex (1, 1)), released under gravity until the largest vertex speed stays below
1 mm/s (MUJOCO_REST_STEPS consecutive steps). MuJoCo: flexcomp grid, Euler, dt 2 ms, edge
equality constraints made stiff (solref "0.004 1" = the shortest time constant Euler at 2 ms
allows, solimp "0.99 0.999 0.001"; with MuJoCo's default softness the pinned sheet keeps
stretching past 100 %), per-dof damping 4/s x vertex mass (the same drag as drape's presets).
drape: examples/mujoco_cloth.rs (built in release mode, run as a subprocess; its wall time is
the solver's own `wall_seconds`). Prints the wall-time ratio, both max edge strains (stretch)
and the mean vertex distance between the two rest shapes with the pins aligned.

    python3 crates/cloth_sim/benches/mujoco_side_by_side.py [--max-wall 400]
"""
import argparse, json, os, subprocess, sys, time

try:
    import mujoco
    import numpy as np
except ImportError as e:  # fail loudly, never pretend
    sys.exit(f"mujoco_side_by_side: missing Python package ({e}); run `pip install mujoco numpy`")

N, L, GSM = 40, 0.6, 0.200
S = L / (N - 1)
MASS = GSM * L * L
DAMP = 4.0
REST_SPEED = 1e-3


def run_mujoco(max_wall, rest_steps, solref, solimp):
    xml = f"""<mujoco><option timestep="0.002" integrator="Euler" gravity="0 0 -9.81"/>
<worldbody><flexcomp name="cloth" type="grid" count="{N} {N} 1" spacing="{S} {S} {S}"
 mass="{MASS}" radius="0.001" dim="2"><edge equality="true" solref="{solref}" solimp="{solimp}"/>
 <pin gridrange="1 1 1 1"/></flexcomp>
</worldbody></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    m.dof_damping[:] = DAMP * MASS / (N * N - 1)
    mujoco.mj_forward(m, d)
    rest = d.flexvert_xpos.copy()
    t0 = time.perf_counter()
    calm, steps, reached = 0, 0, False
    while time.perf_counter() - t0 < max_wall:
        mujoco.mj_step(m, d)
        steps += 1
        vmax = np.abs(d.qvel).reshape(-1, 3)
        vmax = np.sqrt((vmax ** 2).sum(1)).max() if vmax.size else 0.0
        calm = calm + 1 if vmax < REST_SPEED else 0
        if calm >= rest_steps:
            reached = True
            break
    wall = time.perf_counter() - t0
    edges = m.flex_edge.reshape(-1, 2)
    return dict(rest=rest, x=d.flexvert_xpos.copy(), edges=edges, wall=wall, steps=steps,
                sim_s=steps * m.opt.timestep, reached=reached)


def max_stretch(rest, x, edges):
    l0 = np.linalg.norm(rest[edges[:, 0]] - rest[edges[:, 1]], axis=1)
    l = np.linalg.norm(x[edges[:, 0]] - x[edges[:, 1]], axis=1)
    return float((l / l0 - 1).max())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--max-wall", type=float, default=400.0)
    ap.add_argument("--mujoco-rest-steps", type=int, default=50, help="consecutive 2 ms steps")
    ap.add_argument("--solref", default="0.004 1", help="MuJoCo edge equality solref")
    ap.add_argument("--solimp", default="0.99 0.999 0.001", help="MuJoCo edge equality solimp")
    ap.add_argument("--drape-env", default="", help="extra environment for drape's side, e.g. TE=0")
    a = ap.parse_args()
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
    mj = run_mujoco(a.max_wall, a.mujoco_rest_steps, a.solref, a.solimp)
    # Match MuJoCo's vertices to drape's grid by rest position (drape's grid has its corner at
    # the origin, vertex (i, j) = j*N + i).
    lo = mj["rest"].min(0)
    ij = np.rint((mj["rest"][:, :2] - lo[:2]) / S).astype(int)
    ours_index = ij[:, 1] * N + ij[:, 0]
    pin_mj = int(np.argmin(np.abs(mj["x"] - mj["rest"]).sum(1)))  # the pinned vertex did not move
    pin = int(ours_index[pin_mj])
    target = os.environ.get("CARGO_TARGET_DIR", os.path.join(root, "target"))
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "cloth_sim", "--example", "mujoco_cloth"],
                   cwd=root, check=True)
    env = dict(os.environ, **dict(kv.split("=", 1) for kv in a.drape_env.split()))
    out = subprocess.run([os.path.join(target, "release", "examples", "mujoco_cloth"), str(pin)],
                         check=True, capture_output=True, text=True, env=env).stdout
    ours = json.loads(out)
    x_ours = np.array(ours["vertices"], dtype=float)
    st = ours["stats"]
    # Rest shapes with the pins aligned (both pins translated to the origin).
    a_mj = mj["x"] - mj["x"][pin_mj]
    a_ours = x_ours[ours_index] - x_ours[pin]
    dist = float(np.linalg.norm(a_mj - a_ours, axis=1).mean())
    res = {
        "mujoco": {"version": mujoco.__version__, "wall_s": mj["wall"], "simulated_s": mj["sim_s"],
                   "rest_reached": mj["reached"], "max_edge_stretch": max_stretch(mj["rest"], mj["x"], mj["edges"])},
        "drape": {"env": a.drape_env, "wall_s": st["wall_seconds"], "simulated_s": st["simulated_seconds"],
                  "rest_reached": st["rest_reached"], "max_edge_stretch": st["max_strain"]},
        "wall_ratio_mujoco_over_drape": mj["wall"] / st["wall_seconds"],
        "mean_rest_shape_distance_m": dist,
        "pin_vertex_drape": pin,
    }
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
