//! Long-range attachments (Kim et al. 2012): `|xᵢ − a| ≤ d`, with `a` the nearest held vertex
//! and `d` the rest geodesic (edge-path) distance to it. They carry the weight of the whole
//! garment to the hold in one projection instead of one edge per substep.

use glam::DVec3;

pub struct Tether {
    pub vertex: u32,
    pub anchor: u32,
    pub length: f64,
}

#[inline(never)]
pub(super) fn project_tethers(tethers: &[Tether], x: &mut [DVec3]) {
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
