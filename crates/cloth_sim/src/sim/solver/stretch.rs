//! Stretch: `C = |xᵢ − xⱼ| − L` on every edge, compliance α_e, swept from the hold outwards
//! and back.

use crate::sim::rest_shape::RestShape;
use glam::DVec3;

/// A stretch constraint: the XPBD factor `k = (wᵢ + wⱼ)/(wᵢ + wⱼ + α/h²)` of the length
/// error it removes, the mass split `rᵢ = wᵢ/(wᵢ + wⱼ)`, and the locking length.
pub(super) struct Stretch {
    pub(super) i: u32,
    pub(super) j: u32,
    rest: f64,
    pub(super) limit: f64,
    k: f64,
    pub(super) ri: f64,
}

/// The stretch constraints of every edge with a free endpoint, in the rest shape's edge order.
pub(super) fn build(topo: &RestShape, w: &[f64], inv_h2: f64, strain_limit: f64) -> Vec<Stretch> {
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
    stretch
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
pub(super) fn project_stretch(cons: &[Stretch], x: &mut [DVec3]) {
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
