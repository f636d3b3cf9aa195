//! Pure couples: impulses `fₖ` on points `xₖ` with no resultant (`Σ fₖ = 0`) and a given moment
//! `τ = Σ xₖ × fₖ` (then the same about every point). The least-squares such impulses are an
//! infinitesimal rotation about the centroid, `fₖ = θ × rₖ`, `rₖ = xₖ − x̄`, with
//! `I θ = τ`, `I = Σ (|rₖ|² 𝟙 − rₖ rₖᵀ)`. A contact's impulse pair `±j` at two points `a`, `b`
//! has the moment `(a − b) × j`, zero only if the points lie on the impulse's line; the contact
//! adds the couple with the opposite moment on the triangle (or the two edges) it pushes.

use glam::{DMat3, DVec3};

/// The couple on `pts` with moment `tau`; `None` when the points are (nearly) collinear.
pub(super) fn couple<const N: usize>(pts: [DVec3; N], tau: DVec3) -> Option<[DVec3; N]> {
    let c = pts.iter().copied().sum::<DVec3>() / N as f64;
    let r = pts.map(|p| p - c);
    let mut inertia = DMat3::ZERO;
    for rk in r {
        inertia += DMat3::from_diagonal(DVec3::splat(rk.length_squared()))
            - DMat3::from_cols(rk * rk.x, rk * rk.y, rk * rk.z);
    }
    let scale = inertia.x_axis.x + inertia.y_axis.y + inertia.z_axis.z;
    if !(inertia.determinant().abs() > 1e-12 * scale * scale * scale) {
        return None;
    }
    let theta = inertia.inverse() * tau;
    Some(r.map(|rk| theta.cross(rk)))
}
