//! Bending. Hinges flat at rest use the isometric model (Bergou et al. 2006), `C = Σₖ Kₖ xₖ`;
//! hinges folded at rest (the seams where two layers meet) `C = θ − θ₀` on the signed dihedral
//! angle.

use super::Constraints;
use crate::sim::rest_shape::{RestShape, dihedral, wrap_angle};
use glam::DVec3;

/// An isometric bending constraint: `C = Σ K x`, `Δxₖ = −coefₖ C`.
pub(super) struct FlatHinge {
    v: [u32; 4],
    k: [f64; 4],
    coef: [f64; 4],
}

/// A hinge folded at rest, on the dihedral angle.
pub(super) struct FoldHinge {
    v: [u32; 4],
    rest: f64,
    alpha: f64,
}

/// Hinges whose rest dihedral angle is below this are treated as flat.
const FLAT_HINGE: f64 = 0.05;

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

/// The bending constraints of every hinge with a free vertex: flat at rest (isometric) and
/// folded at rest (dihedral).
pub(super) fn build(
    topo: &RestShape,
    rest: &[DVec3],
    w: &[f64],
    inv_h2: f64,
) -> (Vec<FlatHinge>, Vec<FoldHinge>) {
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
    (flat, fold)
}

#[inline(never)]
pub(super) fn project_bending(cons: &Constraints, w: &[f64], x: &mut [DVec3]) {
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
