//! One XPBD step with substeps ("small steps", Macklin et al. 2019).
//!
//! Each step of length Δt is split into n substeps of h = Δt/n. A substep predicts
//! `x* = x + h·v + h²·g`, then projects every constraint once (Gauss–Seidel, in a fixed order)
//! with the XPBD update `Δλ = −C / (Σ wᵢ|∇ᵢC|² + α/h²)`, `Δxᵢ = wᵢ ∇ᵢC Δλ` (Macklin et al.
//! 2016, eq. 18 with one iteration, so λ starts at 0 every substep), and finally sets
//! `v = (x − x_prev)/h`. Constraints, in projection order:
//! 1. stretch: `C = |xᵢ − xⱼ| − L` on every edge, compliance α_e;
//! 2. bending: `C = θ − θ₀` on every hinge (signed dihedral angle), compliance α_h;
//! 3. long-range attachments (Kim et al. 2012): `|xᵢ − a| ≤ d` where `a` is the nearest held
//!    vertex and `d` the rest geodesic (edge-path) distance — the strain limit that keeps a
//!    hanging garment from stretching under its own weight far from the hold;
//! 4. self-collision pairs (see [`super::collision`]) and the gripper's collision shapes
//!    (hard, last, so nothing ends a substep inside the gripper or through a layer).
//!
//! Velocities decay as `e^{−c·h}` per substep (air drag / material damping `c`, 1/s) and are
//! capped so that no vertex moves more than the collision margin in one step.

use super::collision::{EdgePair, Pair, closest_on_triangle, closest_segments};
use super::topology::{Topology, dihedral, wrap_angle};
use glam::DVec3;
use parry3d::math::{Pose, Vector};
use parry3d::shape::SharedShape;

pub struct State {
    pub x: Vec<DVec3>,
    pub v: Vec<DVec3>,
    pub prev: Vec<DVec3>,
    /// Inverse masses; 0 for held vertices.
    pub w: Vec<f64>,
}

pub struct Tether {
    pub vertex: u32,
    pub anchor: u32,
    pub length: f64,
}

pub struct StepParams<'a> {
    pub h: f64,
    pub substeps: usize,
    pub gravity: DVec3,
    pub damping: f64,
    pub max_speed: f64,
    pub faces: &'a [[u32; 3]],
    pub thickness: &'a [f64],
    pub colliders: &'a [(Pose, SharedShape)],
    /// Vertices near enough to the gripper to test against it this step.
    pub near_gripper: &'a [u32],
    pub gripper_gap: f64,
    pub tethers: &'a [Tether],
}

/// Advances the state by one step of `substeps` substeps. Returns the first vertex whose
/// velocity stopped being finite (the step is abandoned then), `None` otherwise.
pub fn step(
    topo: &Topology,
    s: &mut State,
    p: &StepParams,
    pairs: &mut [Pair],
    edge_pairs: &mut [EdgePair],
) -> Option<usize> {
    let h = p.h;
    let inv_h2 = 1.0 / (h * h);
    let decay = (-p.damping * h).exp();
    let n = s.x.len();
    for _ in 0..p.substeps {
        for i in 0..n {
            s.prev[i] = s.x[i];
            if s.w[i] == 0.0 {
                continue;
            }
            let mut v = (s.v[i] + p.gravity * h) * decay;
            let sp = v.length();
            if !sp.is_finite() {
                return Some(i);
            }
            if sp > p.max_speed {
                v *= p.max_speed / sp;
            }
            s.v[i] = v;
            s.x[i] += v * h;
        }
        // 1. stretch
        for (k, e) in topo.edges.iter().enumerate() {
            let (i, j) = (e[0] as usize, e[1] as usize);
            let (wi, wj) = (s.w[i], s.w[j]);
            let wsum = wi + wj;
            if wsum == 0.0 {
                continue;
            }
            let d = s.x[j] - s.x[i];
            let l = d.length();
            if l < 1e-12 {
                continue;
            }
            let c = l - topo.edge_rest[k];
            let dl = -c / (wsum + topo.edge_compliance[k] * inv_h2);
            let g = d / l;
            s.x[i] -= g * (wi * dl);
            s.x[j] += g * (wj * dl);
        }
        // 2. bending
        for (k, hg) in topo.hinges.iter().enumerate() {
            let idx = hg.map(|v| v as usize);
            let ws = idx.map(|v| s.w[v]);
            if ws.iter().all(|&w| w == 0.0) {
                continue;
            }
            let Some((theta, g)) = dihedral(idx.map(|v| s.x[v])) else {
                continue;
            };
            let c = wrap_angle(theta - topo.hinge_rest[k]);
            let mut denom = topo.hinge_compliance[k] * inv_h2;
            for m in 0..4 {
                denom += ws[m] * g[m].length_squared();
            }
            if denom < 1e-30 {
                continue;
            }
            let dl = -c / denom;
            for m in 0..4 {
                s.x[idx[m]] += g[m] * (ws[m] * dl);
            }
        }
        // 3. long-range attachments
        for t in p.tethers {
            let (i, a) = (t.vertex as usize, t.anchor as usize);
            let d = s.x[i] - s.x[a];
            let l = d.length();
            if l > t.length {
                s.x[i] -= d * ((l - t.length) / l);
            }
        }
        // 4a. self-collision
        for pr in pairs.iter_mut() {
            let vi = pr.vertex as usize;
            let f = p.faces[pr.tri as usize];
            let [a, b, c] = f.map(|v| v as usize);
            let (xp, xa, xb, xc) = (s.x[vi], s.x[a], s.x[b], s.x[c]);
            let (bw, inside) = closest_on_triangle(xp, xa, xb, xc);
            let q = xa * bw[0] + xb * bw[1] + xc * bw[2];
            let thick = p.thickness[vi];
            let nrm = (xb - xa).cross(xc - xa);
            let nl = nrm.length();
            if nl < 1e-20 {
                continue;
            }
            // The side only matters inside the triangle's prism, and a vertex can only reach
            // the other side by passing through the face there (forbidden) or around the
            // border outside it (allowed): so track the side outside, freeze it inside.
            if !inside {
                let sd = nrm.dot(xp - q);
                if sd != 0.0 {
                    pr.side = sd.signum();
                }
            }
            let (dir, dist) = if inside {
                let nrm = nrm * (pr.side / nl);
                (nrm, nrm.dot(xp - q))
            } else {
                let d = xp - q;
                let dl = d.length();
                if dl < 1e-12 || dl >= thick {
                    continue;
                }
                (d / dl, dl)
            };
            if dist >= thick {
                continue;
            }
            let cval = dist - thick;
            let wp = s.w[vi];
            let denom =
                wp + bw[0] * bw[0] * s.w[a] + bw[1] * bw[1] * s.w[b] + bw[2] * bw[2] * s.w[c];
            if denom < 1e-30 {
                continue;
            }
            let dl = -cval / denom;
            s.x[vi] += dir * (wp * dl);
            s.x[a] -= dir * (s.w[a] * bw[0] * dl);
            s.x[b] -= dir * (s.w[b] * bw[1] * dl);
            s.x[c] -= dir * (s.w[c] * bw[2] * dl);
        }
        // 4b. edge–edge (boundary edges)
        for ep in edge_pairs.iter_mut() {
            let idx = [ep.a[0], ep.a[1], ep.b[0], ep.b[1]].map(|v| v as usize);
            let [p0, p1, q0, q1] = idx.map(|v| s.x[v]);
            let (sa, tb) = closest_segments(p0, p1, q0, q1);
            let n = (p1 - p0).cross(q1 - q0);
            let nl = n.length();
            if nl < 0.1 * (p1 - p0).length() * (q1 - q0).length() {
                continue;
            }
            let sep = p0 + (p1 - p0) * sa - q0 - (q1 - q0) * tb;
            // As for vertex–triangle pairs: the side is tracked while the edges pass beside
            // each other and frozen while they overlap.
            if sa <= 0.0 || sa >= 1.0 || tb <= 0.0 || tb >= 1.0 {
                let sd = sep.dot(n);
                if sd != 0.0 {
                    ep.side = sd.signum();
                }
                continue;
            }
            let n = n * (ep.side / nl);
            let thick = p.thickness[idx[0]].min(p.thickness[idx[2]]);
            let d = sep.dot(n);
            if d >= thick || sep.length() >= thick {
                continue;
            }
            let wts = [1.0 - sa, sa, -(1.0 - tb), -tb];
            let mut denom = 0.0;
            for m in 0..4 {
                denom += s.w[idx[m]] * wts[m] * wts[m];
            }
            if denom < 1e-30 {
                continue;
            }
            let dl = -(d - thick) / denom;
            for m in 0..4 {
                s.x[idx[m]] += n * (s.w[idx[m]] * wts[m] * dl);
            }
        }
        // 4c. gripper
        for &vi in p.near_gripper {
            let vi = vi as usize;
            for (pose, shape) in p.colliders {
                let x = s.x[vi];
                let pt = Vector::new(x.x as f32, x.y as f32, x.z as f32);
                let proj = shape.project_point(pose, pt, false);
                let q = DVec3::new(
                    proj.point.x as f64,
                    proj.point.y as f64,
                    proj.point.z as f64,
                );
                let d = x - q;
                let dl = d.length();
                if proj.is_inside {
                    // Leave through the nearest face, then keep the gap.
                    if dl > 1e-9 {
                        s.x[vi] = q - d / dl * p.gripper_gap;
                    } else {
                        s.x[vi] = q;
                    }
                } else if dl < p.gripper_gap && dl > 1e-9 {
                    s.x[vi] = q + d / dl * p.gripper_gap;
                }
            }
        }
        let inv_h = 1.0 / h;
        for i in 0..n {
            if s.w[i] != 0.0 {
                s.v[i] = (s.x[i] - s.prev[i]) * inv_h;
            }
        }
    }
    None
}
