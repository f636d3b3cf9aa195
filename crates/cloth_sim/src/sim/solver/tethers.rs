//! Long-range attachments (Kim et al. 2012): `|xᵢ − a| ≤ d`, with `a` the nearest held vertex
//! and `d` the rest geodesic (edge-path) distance to it. They carry the weight of the whole
//! garment to the hold in one projection instead of one edge per substep. The pull is along
//! the tether's direction at the substep's start, through the hold (module docs of `solver`,
//! "Momentum").

use glam::DVec3;

pub struct Tether {
    pub vertex: u32,
    pub anchor: u32,
    pub length: f64,
}

#[inline(never)]
pub(super) fn project_tethers(tethers: &[Tether], prev: &[DVec3], x: &mut [DVec3]) {
    for t in tethers {
        let (i, a) = (t.vertex as usize, t.anchor as usize);
        let d = x[i] - x[a];
        let l2 = d.length_squared();
        if l2 > t.length * t.length {
            let l = l2.sqrt();
            let dn = prev[i] - prev[a];
            let cos = d.dot(dn);
            // Along the substep-start direction, far enough to land on the length to first
            // order; along the current one if the tether turned by more than 60° within the
            // substep (then the first-order step would overshoot).
            if cos > 0.0 && 4.0 * cos * cos >= l2 * dn.length_squared() {
                x[i] -= dn * ((l - t.length) * l / cos);
            } else {
                x[i] -= d * ((l - t.length) / l);
            }
        }
    }
}
