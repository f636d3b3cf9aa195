//! One XPBD step with substeps ("small steps", Macklin et al. 2019).
//!
//! Each step of length Δt is split into n substeps of h = Δt/n. A substep predicts
//! `x* = x + h·v + h²·g`, then projects every constraint once (Gauss–Seidel, in a fixed order)
//! with the XPBD update `Δλ = −C / (Σ wᵢ|∇ᵢC|² + α/h²)`, `Δxᵢ = wᵢ ∇ᵢC Δλ` (Macklin et al.
//! 2016, eq. 18 with one iteration, so λ starts at 0 every substep), and finally sets
//! `v = (x − x_prev)/h`. Constraints, in projection order:
//! 1. long-range attachments (Kim et al. 2012): `|xᵢ − a| ≤ d` where `a` is the nearest held
//!    vertex and `d` the rest geodesic (edge-path) distance — they carry the weight of the
//!    whole garment to the hold in one projection instead of one edge per substep;
//! 2. stretch: `C = |xᵢ − xⱼ| − L` on every edge, compliance α_e, swept from the hold outwards
//!    and back (a symmetric Gauss–Seidel sweep: see `project_stretch` for why);
//! 3. bending. Hinges that are flat at rest (every hinge inside a panel) use the isometric
//!    bending model (Bergou et al. 2006): `C = Σₖ Kₖ xₖ`, a vector that is linear in the four
//!    positions, with constant weights `K` spanning the affine dependency of the flat rest
//!    hinge (`Σ K = 0`, `Σ K x̄ = 0`) scaled so that `|C| = l·θ` to first order — the same
//!    energy `½·3l²B/(A₁+A₂)·θ²` as the dihedral model, without trigonometry. Hinges folded
//!    at rest (the seams where the two layers meet) keep `C = θ − θ₀` on the signed dihedral
//!    angle, compliance α_h;
//! 4. self-collision pairs (see [`super::collision`]), linearised once per step: a vertex
//!    stays `thickness` off the plane through the closest point of its triangle (barycentric
//!    weights and normal fixed for the step, oriented to the side the vertex started on),
//!    with Coulomb friction on the relative tangential motion (Macklin et al. 2014, §6:
//!    static when the slip is below μ times the correction, else reduced by it); then
//!    boundary edge–edge pairs, and the gripper's surfaces (tangent planes, with friction);
//! 5. strain limiting: `|xᵢ − xⱼ| ≤ (1 + s)L` with the material's locking strain s (hard,
//!    last, so that no contact ends a substep with an edge pulled past it).
//!
//! Every constraint's denominator depends only on inverse masses, rest data and h, so it is
//! computed once per drape ([`Constraints`]) or once per step (contacts).
//!
//! Velocities decay as `e^{−c·h}` per substep (air drag / material damping `c`, 1/s) and are
//! capped so that no vertex moves more than the collision margin in one step.

use super::collision::{EdgePair, Pair, closest_on_triangle, closest_segments, near_parallel};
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

/// A stretch constraint: the XPBD factor `k = (wᵢ + wⱼ)/(wᵢ + wⱼ + α/h²)` of the length
/// error it removes, the mass split `rᵢ = wᵢ/(wᵢ + wⱼ)`, and the locking length.
struct Stretch {
    i: u32,
    j: u32,
    rest: f64,
    limit: f64,
    k: f64,
    ri: f64,
}

/// An isometric bending constraint: `C = Σ K x`, `Δxₖ = −coefₖ C`.
struct FlatHinge {
    v: [u32; 4],
    k: [f64; 4],
    coef: [f64; 4],
}

/// A hinge folded at rest, on the dihedral angle.
struct FoldHinge {
    v: [u32; 4],
    rest: f64,
    alpha: f64,
}

/// Hinges whose rest dihedral angle is below this are treated as flat.
const FLAT_HINGE: f64 = 0.05;

/// The per-drape constraint set, with every denominator precomputed for the substep h.
pub struct Constraints {
    stretch: Vec<Stretch>,
    /// The stretch constraints at each vertex (CSR: `edges_at[at[v]..at[v + 1]]`), for the
    /// strain limit's bookkeeping of which edges a projection disturbed.
    at: Vec<u32>,
    edges_at: Vec<u32>,
    flat: Vec<FlatHinge>,
    fold: Vec<FoldHinge>,
    inv_h2: f64,
}

/// Isometric bending weights of the flat rest hinge (x0, x1 | x2, x3), scaled so that
/// `|Σ K x| = l·θ` to first order when the hinge folds by θ; `None` when degenerate.
pub fn isometric_weights(x: [DVec3; 4]) -> Option<[f64; 4]> {
    let e = x[1] - x[0];
    let l = e.length();
    if l < 1e-12 {
        return None;
    }
    let u = e / l;
    let a2 = x[2] - x[0];
    let mut vdir = a2 - u * a2.dot(u);
    let vl = vdir.length();
    if vl < 1e-12 {
        return None;
    }
    vdir /= vl;
    let (u2, v2) = (a2.dot(u), a2.dot(vdir));
    let a3 = x[3] - x[0];
    let (u3, v3) = (a3.dot(u), a3.dot(vdir));
    // x0 = (0, 0), x1 = (l, 0): Σ K = 0, Σ K u = 0, Σ K v = 0 with K₃ = 1.
    if v2.abs() < 1e-12 || v3.abs() < 1e-12 {
        return None;
    }
    let k3 = 1.0;
    let k2 = -v3 / v2;
    let k1 = -(u2 * k2 + u3 * k3) / l;
    let k0 = -(k1 + k2 + k3);
    // Folding triangle B by θ moves x3 by |v3|·θ along the normal: |C| = K₃|v3|θ.
    let s = l / v3.abs();
    Some([k0 * s, k1 * s, k2 * s, k3 * s])
}

impl Constraints {
    pub fn new(topo: &Topology, rest: &[DVec3], w: &[f64], h: f64, strain_limit: f64) -> Self {
        let inv_h2 = 1.0 / (h * h);
        let mut stretch = Vec::with_capacity(topo.edges.len());
        for (k, e) in topo.edges.iter().enumerate() {
            let (wi, wj) = (w[e[0] as usize], w[e[1] as usize]);
            if wi + wj == 0.0 {
                continue;
            }
            let d = wi + wj + topo.edge_compliance[k] * inv_h2;
            stretch.push(Stretch {
                i: e[0],
                j: e[1],
                rest: topo.edge_rest[k],
                limit: topo.edge_rest[k] * (1.0 + strain_limit),
                k: (wi + wj) / d,
                ri: wi / (wi + wj),
            });
        }
        let mut flat = Vec::new();
        let mut fold = Vec::new();
        for (k, hg) in topo.hinges.iter().enumerate() {
            let ws = hg.map(|v| w[v as usize]);
            if ws.iter().all(|&x| x == 0.0) {
                continue;
            }
            let p = hg.map(|v| rest[v as usize]);
            let weights = if topo.hinge_rest[k].abs() < FLAT_HINGE {
                isometric_weights(p)
            } else {
                None
            };
            match weights {
                Some(kw) => {
                    let l2 = (p[1] - p[0]).length_squared();
                    let alpha = topo.hinge_compliance[k] * l2;
                    let denom: f64 =
                        (0..4).map(|m| ws[m] * kw[m] * kw[m]).sum::<f64>() + alpha * inv_h2;
                    flat.push(FlatHinge {
                        v: *hg,
                        k: kw,
                        coef: std::array::from_fn(|m| ws[m] * kw[m] / denom),
                    });
                }
                None => fold.push(FoldHinge {
                    v: *hg,
                    rest: topo.hinge_rest[k],
                    alpha: topo.hinge_compliance[k],
                }),
            }
        }
        let n = rest.len();
        let mut at = vec![0u32; n + 1];
        for c in &stretch {
            at[c.i as usize + 1] += 1;
            at[c.j as usize + 1] += 1;
        }
        for v in 0..n {
            at[v + 1] += at[v];
        }
        let mut fill = at.clone();
        let mut edges_at = vec![0u32; at[n] as usize];
        for (k, c) in stretch.iter().enumerate() {
            for v in [c.i, c.j] {
                edges_at[fill[v as usize] as usize] = k as u32;
                fill[v as usize] += 1;
            }
        }
        Self {
            stretch,
            at,
            edges_at,
            flat,
            fold,
            inv_h2,
        }
    }
}

/// A vertex–triangle contact linearised for one step: `n·(x_p − Σ bₖ xₖ) ≥ thickness`.
pub struct Contact {
    p: u32,
    t: [u32; 3],
    b: [f64; 3],
    n: DVec3,
    thick: f64,
    /// Correction factors `w_p/D` and `wₖbₖ/D`, `D = w_p + Σ bₖ² wₖ`.
    cp: f64,
    ct: [f64; 3],
}

/// Linearises the step's vertex–triangle pairs at the current positions. Pairs whose vertex
/// lies outside the triangle's prism push along the direction from the closest point; inside,
/// along the face normal on the side the vertex was last seen on. A vertex found on the other
/// side by more than `trust` (the thickness plus what one step can cover) cannot have got there
/// through the face within the step: it went around the border unseen, and its side is taken
/// from the geometry again. Pairs farther apart than the thickness plus what the step can close
/// (`travel`: each vertex's bound on its travel over the step) are left out of this step.
pub fn linearise_contacts(
    x: &[DVec3],
    w: &[f64],
    faces: &[[u32; 3]],
    thickness: &[f64],
    pairs: &mut [Pair],
    trust: f64,
    travel: &[f64],
    out: &mut Vec<Contact>,
) {
    out.clear();
    for pr in pairs.iter_mut() {
        let vi = pr.vertex as usize;
        let t = faces[pr.tri as usize];
        let [a, b, c] = t.map(|v| v as usize);
        let (xp, xa, xb, xc) = (x[vi], x[a], x[b], x[c]);
        let (bw, inside) = closest_on_triangle(xp, xa, xb, xc);
        let q = xa * bw[0] + xb * bw[1] + xc * bw[2];
        let nrm = (xb - xa).cross(xc - xa);
        let nl = nrm.length();
        if nl < 1e-20 {
            continue;
        }
        let n = if inside {
            let sd = nrm.dot(xp - q) / nl;
            if sd * pr.side < -trust {
                pr.side = sd.signum();
            }
            nrm * (pr.side / nl)
        } else {
            // Outside the prism the vertex may pass around the border: track its side.
            let sd = nrm.dot(xp - q);
            if sd != 0.0 {
                pr.side = sd.signum();
            }
            let d = xp - q;
            let dl = d.length();
            if dl < 1e-12 {
                continue;
            }
            d / dl
        };
        // Farther than this step can close: nothing to project until the next linearisation.
        let closing = travel[vi] + travel[a].max(travel[b]).max(travel[c]);
        if n.dot(xp - q) > thickness[vi] + closing {
            continue;
        }
        let denom = w[vi] + bw[0] * bw[0] * w[a] + bw[1] * bw[1] * w[b] + bw[2] * bw[2] * w[c];
        if denom < 1e-30 {
            continue;
        }
        out.push(Contact {
            p: pr.vertex,
            t,
            b: bw,
            n,
            thick: thickness[vi],
            cp: w[vi] / denom,
            ct: [
                w[a] * bw[0] / denom,
                w[b] * bw[1] / denom,
                w[c] * bw[2] / denom,
            ],
        });
    }
}

/// A cloth vertex near a gripper surface, linearised for one step: `n·(x − q) ≥ gap`, with
/// `q` the closest surface point and `n` the outward normal there.
pub struct GripperContact {
    vertex: u32,
    q: DVec3,
    n: DVec3,
}

/// The step's gripper contacts: every free vertex in `near` whose distance to a collision
/// shape is below `reach`. A vertex found inside a shape leaves through the nearest face.
pub fn linearise_gripper(
    x: &[DVec3],
    near: &[u32],
    colliders: &[(Pose, SharedShape)],
    reach: f64,
    out: &mut Vec<GripperContact>,
) {
    out.clear();
    for &vi in near {
        let xv = x[vi as usize];
        let pt = Vector::new(xv.x as f32, xv.y as f32, xv.z as f32);
        for (pose, shape) in colliders {
            let proj = shape.project_point(pose, pt, false);
            let q = DVec3::new(
                proj.point.x as f64,
                proj.point.y as f64,
                proj.point.z as f64,
            );
            let d = xv - q;
            let dl = d.length();
            if dl < 1e-9 || (!proj.is_inside && dl > reach) {
                continue;
            }
            let n = if proj.is_inside { -d / dl } else { d / dl };
            out.push(GripperContact { vertex: vi, q, n });
        }
    }
}

pub struct StepParams<'a> {
    pub h: f64,
    pub substeps: usize,
    pub gravity: DVec3,
    pub damping: f64,
    pub max_speed: f64,
    /// Coulomb friction coefficient of cloth on cloth.
    pub friction: f64,
    pub thickness: &'a [f64],
    /// The gripper's surfaces near the cloth, linearised for this step.
    pub gripper: &'a [GripperContact],
    pub gripper_gap: f64,
    pub tethers: &'a [Tether],
}

/// Advances the state by one step of `substeps` substeps. Returns the first vertex whose
/// velocity stopped being finite (the step is abandoned then), `None` otherwise.
pub fn step(
    cons: &Constraints,
    s: &mut State,
    p: &StepParams,
    contacts: &[Contact],
    edge_pairs: &mut [EdgePair],
) -> Option<usize> {
    let h = p.h;
    let decay = (-p.damping * h).exp();
    let n = s.x.len();
    let x = &mut s.x;
    let mut limit = LimitScratch::default();
    for _ in 0..p.substeps {
        for i in 0..n {
            s.prev[i] = x[i];
            if s.w[i] == 0.0 {
                continue;
            }
            let mut v = (s.v[i] + p.gravity * h) * decay;
            let sp2 = v.length_squared();
            if !sp2.is_finite() {
                return Some(i);
            }
            if sp2 > p.max_speed * p.max_speed {
                v *= p.max_speed / sp2.sqrt();
            }
            s.v[i] = v;
            x[i] += v * h;
        }
        project_tethers(p.tethers, x);
        project_stretch(&cons.stretch, x);
        project_bending(cons, &s.w, x);
        // The gripper before the layers: where both cannot be met (cloth bunched against a
        // finger), the layers have the last word, so cloth may be pressed a little into a
        // finger but is not pushed through the next layer (projected last, the gripper left
        // more than twice as many crossing pairs near the hold).
        project_gripper(p.gripper, p.gripper_gap, p.friction, &s.prev, x);
        project_contacts(contacts, p.friction, &s.prev, x);
        project_edge_pairs(edge_pairs, p.thickness, &s.w, x);
        limit_stretch(cons, &mut limit, x);
        let inv_h = 1.0 / h;
        for i in 0..n {
            if s.w[i] != 0.0 {
                s.v[i] = (x[i] - s.prev[i]) * inv_h;
            }
        }
    }
    None
}

/// One symmetric Gauss–Seidel sweep over the edges: from the hold outwards, then back.
///
/// Why both directions: a forward-only sweep is a non-symmetric iteration whose error modes
/// can rotate (complex eigenvalues τ of the sweep's iteration matrix). Through the substep's
/// velocity update `v = (x − x_prev)/h` an error e evolves as `e' = T(2e − e_prev)`, whose
/// modes grow when τ is complex with a large enough phase: at 1.5 cm the denim legs of the
/// jeans kept flapping at the speed cap (0.5 m/s) for the whole step budget, fed by nothing
/// but the sweep. The symmetric sweep's iteration matrix has real τ in [0, 1), for which
/// `μ² − 2τμ + τ = 0` has |μ|² = τ < 1: those modes decay. Alternating the direction from
/// one substep to the next instead leaves a slow creep that never reaches rest.
#[inline(never)]
fn project_stretch(cons: &[Stretch], x: &mut [DVec3]) {
    #[inline(always)]
    fn project(c: &Stretch, x: &mut [DVec3]) {
        let (i, j) = (c.i as usize, c.j as usize);
        let d = x[j] - x[i];
        let l2 = d.length_squared();
        if l2 < 1e-24 {
            return;
        }
        let l = l2.sqrt();
        let g = d * (c.k * (l - c.rest) / l);
        x[i] += g * c.ri;
        x[j] -= g * (1.0 - c.ri);
    }
    for c in cons {
        project(c, x);
    }
    for c in cons.iter().rev() {
        project(c, x);
    }
}

/// The locking length. Where the weight of the garment concentrates (the armpit seam that
/// carries the sweater's body when it hangs from a cuff) a chain of edges is locked at once,
/// and sweeping only the edges found locked pushes their neighbours past the limit in turn:
/// the default 1.5 cm sweater ended its drape with edges at 18 % against the knit's 8 %. So
/// the full pass is repeated, each followed by sweeps over the edges it found locked, until a
/// pass finds none past the limit by more than [`LIMIT_TOL`] or [`LIMIT_PASSES`] are done.
/// (Checking again only the edges around the locked ones instead of every edge cost less per
/// step but took the default sweater 979 steps to rest instead of 527, and left four layer
/// crossings on the 3 cm sweater of the tests; BENCHMARKS.md.)
///
/// Every pass after the first visits only the edges a projection has disturbed since they were
/// last checked within the limit, in the same order: an edge within its limit whose endpoints
/// have not moved since is within it still, so skipping it changes no bit of the result, and a
/// repeated pass costs the few hundred edges around the locked chain instead of all of them.
#[inline(never)]
fn limit_stretch(cons: &Constraints, sc: &mut LimitScratch, x: &mut [DVec3]) {
    /// Projects the edge onto its locking length if it is past it: (moved, past the limit by
    /// more than the tolerance).
    #[inline]
    fn project(c: &Stretch, x: &mut [DVec3]) -> (bool, bool) {
        let (i, j) = (c.i as usize, c.j as usize);
        let d = x[j] - x[i];
        let l2 = d.length_squared();
        if l2 <= c.limit * c.limit {
            return (false, false);
        }
        let l = l2.sqrt();
        let g = d * ((l - c.limit) / l);
        x[i] += g * c.ri;
        x[j] -= g * (1.0 - c.ri);
        (true, l > c.limit * (1.0 + LIMIT_TOL))
    }
    /// Marks the edges at the endpoints of edge `k`, which just moved: those after `split` for
    /// the rest of this pass (`cur`), the others (`k` itself included) for the next one.
    #[inline]
    fn disturb(cons: &Constraints, k: usize, split: usize, cur: &mut [u64], next: &mut [u64]) {
        let c = &cons.stretch[k];
        for v in [c.i as usize, c.j as usize] {
            for &f in &cons.edges_at[cons.at[v] as usize..cons.at[v + 1] as usize] {
                let f = f as usize;
                let set = if f > split { &mut *cur } else { &mut *next };
                set[f / 64] |= 1 << (f % 64);
            }
        }
    }
    let m = cons.stretch.len();
    let words = m.div_ceil(64);
    let LimitScratch { locked, cur, next } = sc;
    // The first pass visits every edge: the substep's other constraints have moved everything.
    cur.clear();
    cur.resize(words, !0);
    if !m.is_multiple_of(64) {
        cur[words - 1] = (1 << (m % 64)) - 1;
    }
    next.clear();
    next.resize(words, 0);
    for _ in 0..LIMIT_PASSES {
        locked.clear();
        for wi in 0..words {
            loop {
                let word = cur[wi];
                if word == 0 {
                    break;
                }
                cur[wi] = word & (word - 1);
                let k = wi * 64 + word.trailing_zeros() as usize;
                let (moved, past) = project(&cons.stretch[k], x);
                if moved {
                    disturb(cons, k, k, cur, next);
                }
                if past {
                    locked.push(k as u32);
                }
            }
        }
        if locked.is_empty() {
            break;
        }
        for _ in 0..LIMIT_SWEEPS {
            for &k in locked.iter() {
                if project(&cons.stretch[k as usize], x).0 {
                    // Outside a pass: every disturbed edge waits for the next one.
                    disturb(cons, k as usize, usize::MAX, cur, next);
                }
            }
        }
        std::mem::swap(cur, next);
    }
}

/// Scratch of [`limit_stretch`]: the edges a pass found locked, and the disturbed edges still
/// to visit in this pass and in the next, as bit sets over the stretch constraints.
#[derive(Default)]
struct LimitScratch {
    locked: Vec<u32>,
    cur: Vec<u64>,
    next: Vec<u64>,
}

/// Largest number of full passes of [`limit_stretch`] per substep.
const LIMIT_PASSES: usize = 10;
/// Sweeps over the edges a pass found locked.
const LIMIT_SWEEPS: usize = 4;
/// Relative excess over the locking length that still counts as at the limit.
const LIMIT_TOL: f64 = 1e-4;

#[inline(never)]
fn project_bending(cons: &Constraints, w: &[f64], x: &mut [DVec3]) {
    for c in &cons.flat {
        let [a, b, cc, d] = c.v.map(|v| v as usize);
        let cv = x[a] * c.k[0] + x[b] * c.k[1] + x[cc] * c.k[2] + x[d] * c.k[3];
        x[a] -= cv * c.coef[0];
        x[b] -= cv * c.coef[1];
        x[cc] -= cv * c.coef[2];
        x[d] -= cv * c.coef[3];
    }
    for c in &cons.fold {
        let idx = c.v.map(|v| v as usize);
        let ws = idx.map(|v| w[v]);
        let Some((theta, g)) = dihedral(idx.map(|v| x[v])) else {
            continue;
        };
        let cval = wrap_angle(theta - c.rest);
        let mut denom = c.alpha * cons.inv_h2;
        for m in 0..4 {
            denom += ws[m] * g[m].length_squared();
        }
        if denom < 1e-30 {
            continue;
        }
        let dl = -cval / denom;
        for m in 0..4 {
            x[idx[m]] += g[m] * (ws[m] * dl);
        }
    }
}

#[inline(never)]
fn project_tethers(tethers: &[Tether], x: &mut [DVec3]) {
    for t in tethers {
        let (i, a) = (t.vertex as usize, t.anchor as usize);
        let d = x[i] - x[a];
        let l2 = d.length_squared();
        if l2 > t.length * t.length {
            let l = l2.sqrt();
            x[i] -= d * ((l - t.length) / l);
        }
    }
}

#[inline(never)]
fn project_contacts(contacts: &[Contact], friction: f64, prev: &[DVec3], x: &mut [DVec3]) {
    // Friction acts on the slip of this substep.
    for c in contacts {
        let pi = c.p as usize;
        let [a, b, cc] = c.t.map(|v| v as usize);
        let q = x[a] * c.b[0] + x[b] * c.b[1] + x[cc] * c.b[2];
        let dist = c.n.dot(x[pi] - q);
        if dist >= c.thick {
            continue;
        }
        let depth = c.thick - dist;
        let mut corr = c.n * depth;
        if friction > 0.0 {
            let qp = prev[a] * c.b[0] + prev[b] * c.b[1] + prev[cc] * c.b[2];
            let rel = (x[pi] - prev[pi]) - (q - qp);
            let slip = rel - c.n * c.n.dot(rel);
            let sl = slip.length();
            let cap = friction * depth;
            corr -= if sl <= cap { slip } else { slip * (cap / sl) };
        }
        x[pi] += corr * c.cp;
        x[a] -= corr * c.ct[0];
        x[b] -= corr * c.ct[1];
        x[cc] -= corr * c.ct[2];
    }
}

/// The edge–edge pairs that this step can bring within the thickness (`travel`: each vertex's
/// bound on its travel over the step, as for [`linearise_contacts`]): their indices into
/// `edge_pairs`, in order. The others' sides are tracked here once for the step
/// ([`track_side`]), as [`project_edge_pairs`] does every substep for the pairs it projects. (With every edge in
/// pairs, most lie a few millimetres apart wherever two layers do, beyond what one step can
/// close: projecting them all every substep cost 5× the vertex–triangle contacts;
/// `BENCHMARKS.md`.)
pub fn active_edge_pairs(
    edge_pairs: &mut [EdgePair],
    x: &[DVec3],
    thickness: &[f64],
    travel: &[f64],
    active: &mut Vec<u32>,
) {
    active.clear();
    for (k, ep) in edge_pairs.iter_mut().enumerate() {
        let (idx, [p0, p1, q0, q1], sa, tb, sep) = closest_approach(ep, x);
        let reach = thickness[idx[0]].min(thickness[idx[2]])
            + travel[idx[0]].max(travel[idx[1]])
            + travel[idx[2]].max(travel[idx[3]]);
        if sep.length() < reach {
            active.push(k as u32);
            continue;
        }
        let nv = (p1 - p0).cross(q1 - q0);
        if near_parallel(nv.length(), p1 - p0, q1 - q0) {
            continue;
        }
        track_side(ep, sa, tb, sep, nv);
    }
}

/// An edge pair's vertex indices and positions at `x`, the parameters of its closest points
/// on edge a and edge b, and their separation (on a minus on b).
#[inline(always)]
fn closest_approach(ep: &EdgePair, x: &[DVec3]) -> ([usize; 4], [DVec3; 4], f64, f64, DVec3) {
    let idx = [ep.a[0], ep.a[1], ep.b[0], ep.b[1]].map(|v| v as usize);
    let [p0, p1, q0, q1] = idx.map(|v| x[v]);
    let (sa, tb) = closest_segments(p0, p1, q0, q1);
    let sep = p0 + (p1 - p0) * sa - q0 - (q1 - q0) * tb;
    (idx, [p0, p1, q0, q1], sa, tb, sep)
}

/// As for vertex–triangle pairs: the side is tracked while the edges pass beside each other
/// (closest points at an end of either) and frozen while they overlap. Returns whether they
/// pass beside each other (then there is nothing to project).
#[inline(always)]
fn track_side(ep: &mut EdgePair, sa: f64, tb: f64, sep: DVec3, nv: DVec3) -> bool {
    if sa <= 0.0 || sa >= 1.0 || tb <= 0.0 || tb >= 1.0 {
        let sd = sep.dot(nv);
        if sd != 0.0 {
            ep.side = sd.signum();
        }
        return true;
    }
    false
}

#[inline(never)]
fn project_edge_pairs(edge_pairs: &mut [EdgePair], thickness: &[f64], w: &[f64], x: &mut [DVec3]) {
    for ep in edge_pairs.iter_mut() {
        let (idx, [p0, p1, q0, q1], sa, tb, sep) = closest_approach(ep, x);
        let nv = (p1 - p0).cross(q1 - q0);
        let nl = nv.length();
        if near_parallel(nl, p1 - p0, q1 - q0) {
            continue;
        }
        if track_side(ep, sa, tb, sep, nv) {
            continue;
        }
        let nv = nv * (ep.side / nl);
        let thick = thickness[idx[0]].min(thickness[idx[2]]);
        let d = sep.dot(nv);
        if d >= thick || sep.length() >= thick {
            continue;
        }
        let wts = [1.0 - sa, sa, -(1.0 - tb), -tb];
        let mut denom = 0.0;
        for m in 0..4 {
            denom += w[idx[m]] * wts[m] * wts[m];
        }
        if denom < 1e-30 {
            continue;
        }
        let dl = -(d - thick) / denom;
        for m in 0..4 {
            x[idx[m]] += nv * (w[idx[m]] * wts[m] * dl);
        }
    }
}

#[inline(never)]
fn project_gripper(
    gripper: &[GripperContact],
    gap: f64,
    friction: f64,
    prev: &[DVec3],
    x: &mut [DVec3],
) {
    // Keep the gap off the tangent plane; friction acts on the slip of this substep.
    for c in gripper {
        let vi = c.vertex as usize;
        let dist = c.n.dot(x[vi] - c.q);
        if dist >= gap {
            continue;
        }
        let depth = gap - dist;
        let mut corr = c.n * depth;
        if friction > 0.0 {
            let rel = x[vi] - prev[vi];
            let slip = rel - c.n * c.n.dot(rel);
            let sl = slip.length();
            let cap = friction * depth;
            corr -= if sl <= cap { slip } else { slip * (cap / sl) };
        }
        x[vi] += corr;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn isometric_weights_measure_the_fold_angle() {
        let x = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(0.015, 0.002, 0.0),
            DVec3::new(0.006, 0.013, 0.0),
            DVec3::new(0.009, -0.011, 0.0),
        ];
        let k = isometric_weights(x).unwrap();
        let c = |p: [DVec3; 4]| (0..4).map(|m| p[m] * k[m]).sum::<DVec3>();
        assert!(c(x).length() < 1e-15);
        // Rigid motions do not bend.
        let r = glam::DQuat::from_axis_angle(DVec3::new(0.3, -0.5, 0.8).normalize(), 0.7);
        let moved = x.map(|p| r * p + DVec3::new(0.1, -0.2, 0.3));
        assert!(c(moved).length() < 1e-12);
        // Fold triangle B about the shared edge by θ: |C| = l·θ to first order.
        let e = (x[1] - x[0]).normalize();
        for theta in [1e-3, 1e-2, 0.1] {
            let rot = glam::DQuat::from_axis_angle(e, theta);
            let mut f = x;
            f[3] = rot * (x[3] - x[0]) + x[0];
            let l = (x[1] - x[0]).length();
            let ratio = c(f).length() / (l * theta);
            assert!((ratio - 1.0).abs() < theta, "θ {theta}: ratio {ratio}");
            let (dih, _) = dihedral(f).unwrap();
            assert!((dih.abs() - theta).abs() < 1e-9);
        }
    }
}
