//! One XPBD step with substeps ("small steps", Macklin et al. 2019), one file per constraint
//! family.
//!
//! Each step of length Δt is split into n substeps of h = Δt/n. A substep predicts
//! `x* = x + h·v + h²·g`, then projects every constraint once (Gauss–Seidel, in a fixed order)
//! with the XPBD update `Δλ = −C / (Σ wᵢ|∇ᵢC|² + α/h²)`, `Δxᵢ = wᵢ ∇ᵢC Δλ` (Macklin et al.
//! 2016, eq. 18 with one iteration, so λ starts at 0 every substep), and finally sets
//! `v = (x − x_prev)/h`. Constraints, in projection order:
//! 1. long-range attachments ([`tethers`], Kim et al. 2012): `|xᵢ − a| ≤ d` where `a` is the
//!    nearest held vertex and `d` the rest geodesic (edge-path) distance — they carry the
//!    weight of the whole garment to the hold in one projection instead of one edge per
//!    substep;
//! 2. stretch ([`stretch`]): `C = |xᵢ − xⱼ| − L` on every edge, compliance α_e, swept from the
//!    hold outwards and back (a symmetric Gauss–Seidel sweep: see `project_stretch` for why);
//! 3. bending ([`bending`]). Hinges that are flat at rest (every hinge inside a panel) use the
//!    isometric bending model (Bergou et al. 2006): `C = Σₖ Kₖ xₖ`, a vector that is linear in
//!    the four positions, with constant weights `K` spanning the affine dependency of the flat
//!    rest hinge (`Σ K = 0`, `Σ K x̄ = 0`) scaled so that `|C| = l·θ` to first order — the
//!    same energy `½·3l²B/(A₁+A₂)·θ²` as the dihedral model, without trigonometry. Hinges
//!    folded at rest (the seams where the two layers meet) keep `C = θ − θ₀` on the signed
//!    dihedral angle, compliance α_h;
//! 4. the gripper's surfaces ([`gripper`]): tangent planes, with friction. Before the layers,
//!    so that where both cannot be met (cloth bunched against a finger) the layers have the
//!    last word;
//! 5. self-collision pairs (see [`super::collision`]), linearised once per step: vertex–triangle
//!    ([`contacts`]) — a vertex stays `thickness` off its triangle along the normal fixed for
//!    the step (oriented to the side the vertex started on), measured from the point of the
//!    triangle under the vertex at the substep's start, with Coulomb friction on the relative tangential motion (Macklin et
//!    al. 2014, §6: static when the slip is below μ times the correction, else reduced by it);
//!    then edge–edge pairs ([`edge_pairs`]);
//! 6. strain limiting ([`strain_limit`]): `|xᵢ − xⱼ| ≤ (1 + s)L` with the material's locking
//!    strain s (hard, last, so that no contact ends a substep with an edge pulled past it).
//!
//! Every constraint's denominator depends only on inverse masses, rest data and h, so it is
//! computed once per drape ([`Constraints`]) or once per substep (contacts).
//!
//! # Momentum
//! With `v = (x − x₀)/h` (x₀: the substep's start), the angular momentum about a point p is
//! `L_p = Σ m (x − p) × v = Σ m (x₀ − p) × (x − p)/h`: a projection that moves the positions by
//! `Δx` changes it by `Σ m (x₀ − p) × Δx / h`, whatever the positions it was computed at. So a
//! correction conserves `L` only if it is free of moment about the *start* positions — the
//! gradient of a rotation-invariant `C` taken at the current (Gauss–Seidel) positions is free
//! of moment about those, and the difference, `Σ m (x − x₀) × Δx / h`, had the same sign every
//! substep on a garment at rest: a held garment without any contact turned steadily at
//! 0.03 rad/s (0.14 rad/s at its worst while it fell). Every family therefore corrects along
//! its gradient at x₀ and measures its violation at x (SHAKE's linearisation, Ryckaert et al.
//! 1977): stretch, strain limit and tethers along the edge (or tether) direction at x₀, flat
//! hinges along `C(x₀)` (the part of `C(x)` along it), folded hinges along the dihedral
//! gradient at x₀. A contact's two impulses act at points that lie apart off the impulse's
//! line (a thickness along the normal, and however far the layers slid since the step's
//! linearisation), so each contact adds a couple on its triangle (or its two edges) that
//! cancels their moment ([`moment`]). The held vertices (infinite mass) take a reaction through
//! their own positions, so about a single hold nothing can start a turn; the gripper is a body
//! outside the cloth and acts on it by impulses in its friction cones. `tests/torque_free.rs`
//! checks every family to round-off.
//!
//! Velocities decay as `e^{−c·h}` per substep (air drag / material damping `c`, 1/s) and are
//! capped so that no vertex moves more than the collision margin in one step; what the cap
//! takes from the turn about the hold's vertical is given back as a rigid turn (`predict`).

mod bending;
mod contacts;
mod edge_pairs;
mod gripper;
mod moment;
#[cfg(any(test, feature = "testing"))]
pub mod probe;
mod strain_limit;
mod stretch;
mod tethers;

pub use contacts::{Contact, linearise_contacts};
pub use edge_pairs::active_edge_pairs;
pub use gripper::{GripperContact, linearise_gripper};
pub use tethers::Tether;

use super::collision::EdgePair;
use super::rest_shape::RestShape;
use bending::{FlatHinge, FoldHinge, project_bending};
use contacts::project_contacts;
use edge_pairs::project_edge_pairs;
use glam::DVec3;
use gripper::project_gripper;
use strain_limit::{LimitScratch, limit_stretch};
use stretch::{Stretch, project_stretch};
use tethers::project_tethers;

pub struct State {
    pub x: Vec<DVec3>,
    pub v: Vec<DVec3>,
    pub prev: Vec<DVec3>,
    /// Inverse masses; 0 for held vertices.
    pub w: Vec<f64>,
}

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

impl Constraints {
    pub fn new(topo: &RestShape, rest: &[DVec3], w: &[f64], h: f64, strain_limit: f64) -> Self {
        let inv_h2 = 1.0 / (h * h);
        let stretch = stretch::build(topo, w, inv_h2, strain_limit);
        let (flat, fold) = bending::build(topo, rest, w, inv_h2);
        let (at, edges_at) = strain_limit::edges_at(&stretch, rest.len());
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
    let mut limit = LimitScratch::default();
    for _ in 0..p.substeps {
        if let Some(i) = predict(s, p, decay) {
            return Some(i);
        }
        let x = &mut s.x;
        project_tethers(p.tethers, &s.prev, x);
        project_stretch(&cons.stretch, &s.prev, x);
        project_bending(cons, &s.w, &s.prev, x);
        // The gripper before the layers: where both cannot be met (cloth bunched against a
        // finger), the layers have the last word, so cloth may be pressed a little into a
        // finger but is not pushed through the next layer (projected last, the gripper left
        // more than twice as many crossing pairs near the hold).
        project_gripper(p.gripper, p.gripper_gap, p.friction, &s.prev, x);
        project_contacts(contacts, p.friction, &s.prev, x);
        project_edge_pairs(edge_pairs, p.thickness, &s.w, &s.prev, x);
        limit_stretch(cons, &mut limit, &s.prev, x);
        let inv_h = 1.0 / h;
        for i in 0..n {
            if s.w[i] != 0.0 {
                s.v[i] = (x[i] - s.prev[i]) * inv_h;
            }
        }
    }
    None
}

/// The substep's prediction `x* = x + h·v` with `v = c·(v + h·g)`, `c = e^{−damping·h}`, and the
/// travel cap: a free vertex faster than `max_speed` is slowed to it, a brake from outside the
/// cloth like the drag. What it takes from the angular momentum about the vertical through the
/// hold (the one axis about which neither gravity nor the hold can exert a torque), or from
/// the linear and angular momentum of a cloth held nowhere, is given back as a rigid motion
/// (`give_back`), so that the cap starts no turn: braking single vertices alone turned a held
/// garment at up to 0.19 rad/s while it fell. (Of six slow sweaters at 3 cm, giving back the
/// whole angular momentum about the hold, swing included, left three short of rest within 1200
/// steps, and a common factor on every velocity instead of the cap two; this leaves one, as
/// braking alone does.) Returns the first vertex whose velocity is not finite.
fn predict(s: &mut State, p: &StepParams, decay: f64) -> Option<usize> {
    let cap2 = p.max_speed * p.max_speed;
    let (mut taken_p, mut taken_l) = (DVec3::ZERO, DVec3::ZERO);
    for i in 0..s.x.len() {
        s.prev[i] = s.x[i];
        if s.w[i] == 0.0 {
            continue;
        }
        let mut v = (s.v[i] + p.gravity * p.h) * decay;
        let sp2 = v.length_squared();
        if !sp2.is_finite() {
            return Some(i);
        }
        if sp2 > cap2 {
            let capped = v * (p.max_speed / sp2.sqrt());
            let dp = (v - capped) / s.w[i];
            taken_p += dp;
            taken_l += s.x[i].cross(dp);
            v = capped;
        }
        s.v[i] = v;
    }
    if taken_p != DVec3::ZERO {
        give_back(s, taken_p, taken_l);
    }
    for i in 0..s.x.len() {
        if s.w[i] != 0.0 {
            s.x[i] += s.v[i] * p.h;
        }
    }
    None
}

/// Adds to the free vertices the rigid velocity `V + ω × (x − c)` that carries the momentum
/// `dp` and the angular momentum `dl` (about the origin): with `c` the centre of mass of the
/// free vertices (nothing held), `V = dp/M` and `I_c ω = dl − c × dp`; with `c` the centre of the
/// held vertices, `V = 0` and `ω = ẑ (dl − c × dp)_z / I_zz` (`I_zz = Σ m (r_x² + r_y²)`): the
/// turn about the vertical through the hold.
fn give_back(s: &mut State, dp: DVec3, dl: DVec3) {
    let (mut mass, mut mx, mut held, mut nh) = (0.0, DVec3::ZERO, DVec3::ZERO, 0.0);
    for (x, &w) in s.x.iter().zip(&s.w) {
        if w == 0.0 {
            held += *x;
            nh += 1.0;
        } else {
            mass += 1.0 / w;
            mx += *x / w;
        }
    }
    let (c, vel) = if nh > 0.0 {
        (held / nh, DVec3::ZERO)
    } else {
        (mx / mass, dp / mass)
    };
    let mut inertia = glam::DMat3::ZERO;
    for (x, &w) in s.x.iter().zip(&s.w) {
        if w != 0.0 {
            let r = *x - c;
            inertia += (glam::DMat3::from_diagonal(DVec3::splat(r.length_squared()))
                - glam::DMat3::from_cols(r * r.x, r * r.y, r * r.z))
                / w;
        }
    }
    if !(inertia.determinant().abs() > 1e-300 && inertia.z_axis.z > 1e-300) {
        return;
    }
    let moment = dl - c.cross(dp);
    let omega = if nh > 0.0 {
        DVec3::new(0.0, 0.0, moment.z / inertia.z_axis.z)
    } else {
        inertia.inverse() * moment
    };
    for i in 0..s.x.len() {
        if s.w[i] != 0.0 {
            s.v[i] += vel + omega.cross(s.x[i] - c);
        }
    }
}
