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
//!    ([`contacts`]) — a vertex stays `thickness` off the plane through the closest point of
//!    its triangle (barycentric weights and normal fixed for the step, oriented to the side the
//!    vertex started on), with Coulomb friction on the relative tangential motion (Macklin et
//!    al. 2014, §6: static when the slip is below μ times the correction, else reduced by it);
//!    then edge–edge pairs ([`edge_pairs`]);
//! 6. strain limiting ([`strain_limit`]): `|xᵢ − xⱼ| ≤ (1 + s)L` with the material's locking
//!    strain s (hard, last, so that no contact ends a substep with an edge pulled past it).
//!
//! Every constraint's denominator depends only on inverse masses, rest data and h, so it is
//! computed once per drape ([`Constraints`]) or once per step (contacts).
//!
//! Velocities decay as `e^{−c·h}` per substep (air drag / material damping `c`, 1/s) and are
//! capped so that no vertex moves more than the collision margin in one step.

mod bending;
mod contacts;
mod edge_pairs;
mod gripper;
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
