#!/usr/bin/env python3
"""Hang a drape-exported garment in MuJoCo's flex cloth (not drape's solver) until at rest.

Input: ``NAME.obj`` + ``NAME.labels.json`` from ``drape garments --export DIR``. The OBJ's two
layers (front/back panels, 5 mm apart, stitched at the seams) are loaded unchanged, vertex order
kept (checked after compiling), as one MuJoCo 4.0 ``<flexcomp type="mesh" dim="2">``.

Simulation setup (MuJoCo 4.0.0):

* ``integrator="discrete"`` (MuJoCo 4's implicit velocity-stepping integrator; flex elasticity
  is no longer implicit under implicit/implicitfast), ``solver="CG"``, timestep 5 ms
  (``--dt``), 100 solver iterations (tolerance 1e-7). 1 thread (MuJoCo's default, no thread
  pool). Newton was tried first: same drape quality on jeans label 1 (rest after 1305 vs 1647
  steps, strain 1.9 % both, 0 crossings both) but 6x the cost per step on the sweater (158 vs
  27 ms/step with ~1900 cloth-cloth contacts), which made a 36-grasp set infeasible here.
* Elasticity: SVK shell, ``elastic2d="both"`` (stretching + bending), per category below.
* Self-collision on (``selfcollide="auto"`` = sweep-and-prune midphase), vertex radius 1.5 mm
  (layers start 5 mm apart), contact margin 2 mm (``--margin``), constraint-solver contacts,
  condim 3, cloth-cloth friction 0.5
  (typical static cotton/denim on cotton friction, 0.4-0.6). Tried first and rejected:
  ``passive="true"`` contacts (penalty force, 4x cheaper per step, but frictionless and, at
  5-10 ms steps, they left a limit cycle: max vertex speed stuck at 18 mm/s for 20 s simulated,
  never at rest); ``--passive-contacts`` brings them back for experiments. A first full set with
  margin 0 and 50 CG iterations passed through itself (sweater label 1: 9 crossing triangle
  pairs; 640 over 12 sweater drapes, 129 jeans, 60 shorts); margin 2 mm + 100 iterations gave 0
  on sweater label 1 (a 3.5 cm pin radius instead did not help: 17). Those are the defaults now.
* Damping: material Rayleigh stiffness damping (``elasticity/damping``, 2 ms) plus a
  mass-proportional (air) damping on every vertex dof, ``b = m_vertex / tau`` with
  tau = 1 s (``--air-tau``): without it the garment keeps swinging as a pendulum for
  minutes; drape's XPBD has its own velocity damping, so both solvers damp artificially.
* Holding: every vertex within 2 cm (``--pin-radius``, 3-D distance in the flat rest state, so
  both layers) of the grasp vertex is pinned (``<pin id=...>``: fixed to the world, the gripper).
  MuJoCo 4 does not support mocap welds for elastic flexes, so pinning is the holding method.
* Start: the flat garment is rotated in its own plane about the grasp point so that its centroid
  is straight below the grasp point, then stood up vertically (plane = world x-z, layers along y)
  with the grasp point at the world origin. It then swings/falls into its drape under gravity.
* Rest criterion, legacy (same as drape's; ``settle_tau=None``): max vertex speed (finite
  difference of positions per step) below 1 mm/s on every step of a window of 30 consecutive
  steps; step budget ``--max-steps``. It reached rest on 11 of the first set's 36 drapes within
  3000 steps: with tau = 1 s the garment swings for many seconds, and a few vertices in contact
  chatter at a few mm/s per step while the shape is static.
* Staged settling (``--settle-tau``, make_testset.py's default 0.15 s): the drape first falls
  with the heavier air damping tau = 0.15 s (about critical for a 0.3-0.6 m garment's pendulum
  swing, 1 / (2 sqrt(g / l)) = 0.09-0.12 s; drape's presets use 4/s = 0.25 s) until its shape is
  calm over 30 steps; then the damping returns to the nominal tau = 1 s and rest is declared once
  the shape stays calm for ``--verify-s`` (0.5 s = drape's 30 x 1/60 s) under that damping; if a
  vertex moves faster than 2 cm/s meanwhile, it settles again (``resettles``). "Calm" is the max
  vertex displacement over the window divided by its duration below 1 mm/s (the shape's mean
  speed, immune to per-step chatter). Damping changes only the path to a static equilibrium, and
  the verification under nominal damping keeps a drape that was merely slowed from passing.
  Rejected while choosing it: a 10 ms step with 30 CG iterations (cost per simulated second
  halved, but the sweater still moved at 1-1.7 m/s after 2-3 s simulated, 3400 contacts).

Materials (chosen from cloth literature for realism, not from drape's presets; the first set's
cloths, one per category, ``MATERIALS``; make_testset.py now uses ``CLOTHS`` below for every
garment, ``--cloth`` here):

============ =========== ========== ============ =========== ==========================
category     fabric      areal mass thickness t  Young E     E*t (stretch) / D (bend)
============ =========== ========== ============ =========== ==========================
jeans        12 oz denim 0.40 kg/m2 0.60 mm      3.3 MPa     2000 N/m / 6.5e-5 N m
shorts       cotton twill 0.27 kg/m2 0.45 mm     2.2 MPa     1000 N/m / 1.8e-5 N m
sweater      wool/cotton knit 0.28 kg/m2 0.80 mm 0.25 MPa    200 N/m  / 1.2e-5 N m
============ =========== ========== ============ =========== ==========================

Poisson's ratio 0.3 for all. Rationale: areal masses are the usual fabric weights (12 oz/yd2
denim = 407 g/m2; 8 oz twill = 271 g/m2; mid-weight knit 250-300 g/m2). Stretch stiffnesses are
of the order measured for woven (~10^3 N/m) and knit (~10^2 N/m) fabrics in small strain (e.g.
Wang, O'Brien, Ramamoorthi 2011, "Data-driven elastic models for cloth"; Kawabata KES-F
tensile data), and the thickness was chosen so the shell bending rigidity D = E t^3 / (12 (1 -
nu^2)) lands in the Kawabata bending-rigidity range (denim ~2-6e-5 N m, light wovens and knits
~0.5-2e-5 N m). These are order-of-magnitude literature values, not fits.

Usage::

  python3 scripts/external/mujoco_drape.py --garment out/ext/garments03/jeans.obj --label 1 \
      --out out/ext/cmp/mujoco-jeans-1

writes ``NAME_LLL.obj/.ply`` (rested mesh, world metres, grasp point at the origin, z up) and
``NAME_LLL.json`` (steps, simulated/wall seconds, rest reached, final speeds, max strain, max
compression, mean |strain|, layer crossings by meshcheck.count_crossings, pinned vertices,
material).
"""
import argparse
import json
import os
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import meshcheck  # noqa: E402

MATERIALS = {
    "jeans": dict(fabric="12 oz denim", density=0.40, thickness=0.60e-3, young=3.3e6, poisson=0.3),
    "shorts": dict(fabric="cotton twill", density=0.27, thickness=0.45e-3, young=2.2e6, poisson=0.3),
    "sweater": dict(fabric="knit", density=0.28, thickness=0.80e-3, young=0.25e6, poisson=0.3),
}
for _m in MATERIALS.values():
    _m["bending_rigidity_Nm"] = _m["young"] * _m["thickness"] ** 3 / (12 * (1 - _m["poisson"] ** 2))
    _m["stretch_stiffness_N_per_m"] = _m["young"] * _m["thickness"]


def shell_from(stretch_N_per_m, bending_Nm, poisson=0.3):
    """SVK shell thickness t and Young's modulus E that give a stretch stiffness E t and a bending
    rigidity D = E t^3 / (12 (1 - nu^2)): t = sqrt(12 (1 - nu^2) D / (E t)), E = (E t) / t. The
    shell thickness is then a fit parameter, not the fabric's measured thickness (a woven's
    bending is much softer than a solid plate of its thickness would be)."""
    t = float(np.sqrt(12 * (1 - poisson ** 2) * bending_Nm / stretch_N_per_m))
    return t, stretch_N_per_m / t


def _cloth(fabric, density, stretch, bending, friction, why):
    t, e = shell_from(stretch, bending)
    return dict(fabric=fabric, density=density, thickness=t, young=e, poisson=0.3, friction=friction,
                stretch_stiffness_N_per_m=stretch, bending_rigidity_Nm=bending, outside_drape=why)


# The external set's two cloths, deliberately outside every range drape draws from
# (crates/cloth_sim/src/material.rs: the presets knit/denim/twill and ClothRange::of for
# sweater, jeans, shorts: density 0.18-0.54 kg/m2 over the three, stretch stiffness 1200-16000
# N/m, bending rigidity 1.47e-6 - 1.18e-4 N m (KES 0.015-1.2 gf cm2/cm), friction 0.3-0.9).
# The same cloth is used for all three garments, so a sweater of canvas is far outside the
# sweater's range (its bending x6.8 above the knit range's top) and jeans of voile far below the
# denim range. Values: fabric weights as for the presets (Kadolph, Textiles, ch. 13), KES-FB2
# bending of heavy canvas / felted wool (2-5 gf cm2/cm) and of voile/chiffon (< 0.01).
CLOTHS = {
    "canvas": _cloth(
        "heavy cotton duck canvas / felted boiled-wool knit (~18 oz/yd2)", density=0.60,
        stretch=20000.0, bending=3.0e-4, friction=0.6,
        why="density 0.60 > 0.54 (denim top), stretch 20000 > 16000 N/m (denim top), bending "
            "3.0e-4 > 1.18e-4 N m (denim top, KES 1.2) -- above every category's range; for the "
            "sweater (knit top 4.4e-5 N m) x6.8: hangs in broad flat panels"),
    "voile": _cloth(
        "thin cotton voile / viscose chiffon (~80 g/m2)", density=0.08, stretch=500.0, bending=3.0e-7,
        friction=0.25,
        why="density 0.08 < 0.18 (knit/twill bottom), stretch 500 < 1200 N/m (knit bottom), bending "
            "3.0e-7 < 1.47e-6 N m (knit bottom, KES 0.015), friction 0.25 < 0.3 -- below every "
            "category's range: a soft thin cloth that crumples and clings"),
}


def load_garment(obj_path):
    v, f = meshcheck.read_obj(obj_path)
    lab_path = obj_path[:-4] + ".labels.json"
    labels = json.load(open(lab_path))
    return v, f, labels


def hanging_pose(v, f, g):
    """Rotate the flat garment in-plane so its (area-weighted) centroid is straight below vertex g,
    stand it up (flat x -> world x, flat y -> world z, flat z (layer) -> world -y), grasp at 0."""
    tri = v[f]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    c = (tri.mean(axis=1) * area[:, None]).sum(0) / area.sum()
    d = c[:2] - v[g, :2]
    ang = np.arctan2(d[1], d[0])
    rot = -np.pi / 2 - ang  # bring direction d to (0, -1)
    cr, sr = np.cos(rot), np.sin(rot)
    p = v - v[g]
    x = cr * p[:, 0] - sr * p[:, 1]
    y = sr * p[:, 0] + cr * p[:, 1]
    w = np.stack([x, -p[:, 2], y], axis=1)
    return w, float(area.sum())


def build_xml(mesh_file, mat, mass, pins, dt, iterations, radius, solver_contacts, rayleigh, margin=0.0,
              friction=0.5):
    passive = "" if solver_contacts else ' passive="true"'
    pin_ids = " ".join(str(i) for i in pins)
    return f"""
<mujoco model="drape-external">
 <compiler autolimits="true"/>
 <option timestep="{dt}" solver="CG" iterations="{iterations}" tolerance="1e-7"
         integrator="discrete" gravity="0 0 -9.81"/>
 <size memory="800M"/>
 <worldbody>
  <flexcomp name="cloth" type="mesh" file="{mesh_file}" dim="2" radius="{radius}" mass="{mass}">
   <elasticity young="{mat['young']}" poisson="{mat['poisson']}" thickness="{mat['thickness']}"
               damping="{rayleigh}" elastic2d="both"/>
   <contact selfcollide="auto" condim="3" friction="{friction}" margin="{margin}"{passive}/>
   <pin id="{pin_ids}"/>
  </flexcomp>
 </worldbody>
</mujoco>"""


def simulate(obj_path, category, grasp_vertex, dt=0.005, max_steps=3000, pin_radius=0.02,
             air_tau=1.0, iterations=100, radius=0.0015, solver_contacts=True, rayleigh=0.002,
             rest_speed=1e-3, window=30, window_s=None, margin=0.002, verbose=False,
             material=None, friction=0.5, settle_tau=None, verify_s=0.5):
    """window: consecutive calm steps for rest; window_s (optional): keep stepping until also
    calm for this many simulated seconds (e.g. 0.5 s = drape's 30 x 1/60 s), recording both.

    material: a dict like MATERIALS' entries (default: MATERIALS[category]); friction: the
    cloth-cloth friction coefficient.

    settle_tau (optional, s): staged settling. The drape first runs with the heavier air damping
    b = m / settle_tau until it is calm for ``window`` steps; then the damping goes back to the
    nominal b = m / air_tau and rest is declared only once the garment stays calm under that
    for ``verify_s`` simulated seconds (if it moves off again by more than 5x the rest speed it
    goes back to settling). Damping changes only the path to a static equilibrium, not the
    equilibrium, and the verification under nominal damping keeps a drape that was merely slowed
    (still sliding, or swinging with a long period) from passing as rested."""
    import mujoco

    v0, f, labels = load_garment(obj_path)
    mat = dict(material) if material is not None else MATERIALS[category]
    w, area = hanging_pose(v0, f, grasp_vertex)
    mass = mat["density"] * area  # area of all triangles (both layers)
    pins = np.nonzero(np.linalg.norm(v0 - v0[grasp_vertex], axis=1) <= pin_radius)[0]
    with tempfile.TemporaryDirectory() as td:
        mf = os.path.join(td, "garment.obj")
        meshcheck.write_obj(mf, w, f)
        xml = build_xml(mf, mat, mass, pins, dt, iterations, radius, solver_contacts, rayleigh, margin,
                        friction=friction)
        m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    x = d.flexvert_xpos.copy()
    if m.nflexvert != len(w) or np.abs(x - w).max() > 1e-5:
        raise RuntimeError(f"MuJoCo changed the vertex order/count ({m.nflexvert} vs {len(w)}, "
                           f"max diff {np.abs(x - w).max() if m.nflexvert == len(w) else 'n/a'})")
    # mass-proportional (air) damping on the vertex dofs: b = m / tau
    dofs = np.array([m.jnt_dofadr[j] for j in range(m.njnt)], dtype=int)
    dof_mass = np.array([m.body_mass[m.jnt_bodyid[j]] for j in range(m.njnt)])

    def set_air(tau):
        if tau and tau > 0:
            m.dof_damping[dofs] = dof_mass / tau
        else:
            m.dof_damping[dofs] = 0.0

    staged = bool(settle_tau) and settle_tau > 0
    set_air(settle_tau if staged else air_tau)
    verifying = not staged
    # Rest test. "speed": drape's criterion, the per-step max vertex speed below rest_speed on
    # `window` consecutive steps. "displacement" (staged settling): the max vertex displacement
    # over the trailing window, divided by the window's duration, below rest_speed -- the mesh's
    # shape is static to 1 mm/s on average over the window, while single vertices in contact
    # may chatter by a few micrometres per step (a chattering vertex reads as a few mm/s of
    # per-step speed and kept MuJoCo drapes from ever passing the per-step test).
    settle_w = window
    verify_w = max(int(np.ceil(verify_s / dt)), window) if staged else 0
    ring = np.empty((max(settle_w, verify_w) + 1, len(w), 3))
    ring[0] = x
    t0 = time.perf_counter()
    c0 = time.process_time()
    calm = 0
    steps = 0
    since = 0  # steps since the current phase began (windows do not straddle a damping switch)
    vmax = np.inf
    vwin = np.inf
    rest = False
    first_rest = None
    settle_steps = None
    resettles = 0
    need_s = int(np.ceil(window_s / dt)) if window_s else 0
    while steps < max_steps:
        mujoco.mj_step(m, d)
        steps += 1
        since += 1
        xn = d.flexvert_xpos
        if not np.all(np.isfinite(xn)):
            raise RuntimeError(f"simulation diverged at step {steps}")
        vmax = float(np.linalg.norm(xn - x, axis=1).max() / dt)
        x = xn.copy()
        ring[steps % len(ring)] = x
        calm = calm + 1 if vmax < rest_speed else 0
        if staged:
            wlen = verify_w if verifying else settle_w
            if since >= wlen:
                vwin = float(np.linalg.norm(x - ring[(steps - wlen) % len(ring)], axis=1).max() / (wlen * dt))
            else:
                vwin = np.inf
        if verbose and steps % 100 == 0:
            print(f"  step {steps}  max speed {vmax:.4f} m/s  window speed {vwin:.4f} m/s  ncon {d.ncon}  "
                  f"{'verify' if verifying else 'settle'}  wall {time.perf_counter() - t0:.1f} s", flush=True)
        if not staged:
            if calm >= window and first_rest is None:
                first_rest = (steps, time.perf_counter() - t0, time.process_time() - c0)
            if calm >= max(window, need_s):
                rest = True
                break
            continue
        if not verifying:
            if vwin < rest_speed:
                verifying = True
                settle_steps = steps if settle_steps is None else settle_steps
                set_air(air_tau)
                since = 0
            continue
        if vmax > 20 * rest_speed:  # moving off under nominal damping (not chatter): settle again
            verifying = False
            resettles += 1
            set_air(settle_tau)
            since = 0
            continue
        if vwin < rest_speed:
            rest = True
            break
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    e = meshcheck.edges(f)
    s = meshcheck.edge_strain(x, v0, e)
    crossings = meshcheck.count_crossings(x, f)
    stats = dict(
        solver="mujoco " + mujoco.__version__, steps=steps, timestep=dt, simulated_seconds=steps * dt,
        rest_reached=rest, final_max_speed=vmax, wall_seconds=wall, cpu_seconds=cpu,
        max_strain=float(s.max()), max_compression=float(-s.min()), mean_abs_strain=float(np.abs(s).mean()),
        crossings=crossings, grasp_vertex=int(grasp_vertex), pinned_vertices=[int(i) for i in pins],
        mass_kg=mass, area_m2=area, material=mat, friction=friction, air_tau_s=air_tau,
        settle_tau_s=settle_tau if staged else None, settle_steps=settle_steps, resettles=resettles,
        verify_window_s=verify_s if staged else None, rest_speed_m_per_s=rest_speed,
        rest_test="displacement" if staged else "speed", final_window_speed=vwin if staged else None,
        rayleigh_damping_s=rayleigh,
        contact="solver" if solver_contacts else "passive", vertex_radius_m=radius, contact_margin_m=margin,
        rest_window_steps=window, rest_window_s=window_s,
        steps_at_30_step_window=first_rest[0] if first_rest else None,
        wall_at_30_step_window=first_rest[1] if first_rest else None,
        cpu_at_30_step_window=first_rest[2] if first_rest else None,
        solver_iterations=iterations, nflexvert=int(m.nflexvert), nflexelem=int(m.nflexelem),
    )
    return x, f, stats


def label_vertex(labels, label):
    return int(labels["labels"][str(label)]["vertex"])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--garment", required=True, help="NAME.obj exported by drape garments --export")
    ap.add_argument("--category", help="material category (default: from the labels file)")
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--label", type=int)
    g.add_argument("--vertex", type=int)
    ap.add_argument("--out", required=True)
    ap.add_argument("--dt", type=float, default=0.005)
    ap.add_argument("--max-steps", type=int, default=3000)
    ap.add_argument("--pin-radius", type=float, default=0.02)
    ap.add_argument("--air-tau", type=float, default=1.0)
    ap.add_argument("--iterations", type=int, default=100)
    ap.add_argument("--radius", type=float, default=0.0015)
    ap.add_argument("--passive-contacts", action="store_true")
    ap.add_argument("--window", type=int, default=30, help="rest window, steps")
    ap.add_argument("--margin", type=float, default=0.002, help="contact margin, m")
    ap.add_argument("--window-s", type=float, help="also require rest over this many simulated seconds")
    ap.add_argument("--cloth", choices=sorted(CLOTHS), help="one of CLOTHS (default: the category's MATERIALS entry)")
    ap.add_argument("--settle-tau", type=float, help="staged settling: air-damping time constant while settling, s")
    ap.add_argument("--verify-s", type=float, default=0.5, help="staged settling: rest window under nominal damping, s")
    ap.add_argument("-v", "--verbose", action="store_true")
    a = ap.parse_args()
    _, _, labels = load_garment(a.garment)
    cat = a.category or labels["category"]
    gv = label_vertex(labels, a.label) if a.label is not None else a.vertex
    x, f, st = simulate(a.garment, cat, gv, dt=a.dt, max_steps=a.max_steps, pin_radius=a.pin_radius,
                        air_tau=a.air_tau, iterations=a.iterations, radius=a.radius,
                        solver_contacts=not a.passive_contacts, window=a.window, margin=a.margin,
                        window_s=a.window_s, verbose=a.verbose,
                        material=CLOTHS[a.cloth] if a.cloth else None,
                        friction=CLOTHS[a.cloth]["friction"] if a.cloth else 0.5,
                        settle_tau=a.settle_tau, verify_s=a.verify_s)
    st["label"] = a.label
    os.makedirs(a.out, exist_ok=True)
    stem = os.path.join(a.out, f"{labels['name']}_{a.label:03d}" if a.label is not None else f"{labels['name']}_v{gv}")
    meshcheck.write_obj(stem + ".obj", x, f, f"mujoco_drape: {labels['name']} grasp vertex {gv}")
    meshcheck.write_ply(stem + ".ply", x, f)
    json.dump(st, open(stem + ".json", "w"), indent=1)
    print(f"{labels['name']} grasp vertex {gv}: rest {st['rest_reached']} after {st['steps']} steps "
          f"({st['simulated_seconds']:.2f} s simulated, {st['wall_seconds']:.2f} s wall), max strain "
          f"{100 * st['max_strain']:.2f} %, crossings {st['crossings']} -> {stem}.obj")


if __name__ == "__main__":
    main()
