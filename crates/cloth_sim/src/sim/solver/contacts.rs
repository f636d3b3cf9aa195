//! Vertex–triangle self-collision contacts, linearised once per step, with Coulomb friction.

use crate::sim::collision::{Pair, closest_on_triangle};
use glam::DVec3;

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
// The hot loop of contact handling takes the solver's arrays as they are (no bundling struct
// to build every substep).
#[allow(clippy::too_many_arguments)]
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

#[inline(never)]
pub(super) fn project_contacts(
    contacts: &[Contact],
    friction: f64,
    prev: &[DVec3],
    x: &mut [DVec3],
) {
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
