//! Edge–edge self-collision pairs: the closest points of two edges kept `thickness` apart.

use crate::sim::collision::{EdgePair, closest_segments, near_parallel};
use glam::DVec3;

/// The edge–edge pairs that this step can bring within the thickness (`travel`: each vertex's
/// bound on its travel over the step, as for [`linearise_contacts`](super::linearise_contacts)): their indices into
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
pub(super) fn project_edge_pairs(
    edge_pairs: &mut [EdgePair],
    thickness: &[f64],
    w: &[f64],
    x: &mut [DVec3],
) {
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
