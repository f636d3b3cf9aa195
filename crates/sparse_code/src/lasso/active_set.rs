//! Exact Lasso solver exploiting sparsity: an active (working) set grown LARS-style, solved
//! by feature-sign steps on the Gram matrix, with coordinate descent as the fallback.
//!
//! Only the residual correlations `c = Dx − Gw` (length k) are kept for the whole problem.
//! Each outer iteration scans `c` for the atom violating the optimality condition
//! `|c_j| ≤ λ` (`c_j ≤ λ` when `w ≥ 0`) the most — LARS' choice — and adds it to the working
//! set A with the sign of `c_j`. The Lasso restricted to A is then solved by feature-sign
//! search (Lee et al. 2007): the quadratic of the current sign pattern is solved exactly by
//! Cholesky on `G_SS`, and while that changes a sign the iterate moves to the first zero
//! crossing and drops the atom there. If no progress is possible (singular support, or the new
//! atom's own sign flips at once), cyclic coordinate descent on `G_AA` followed by a
//! sign-consistent Cholesky polish takes over. `c` is updated by one rank-|A| pass fused with
//! the next scan, so an outer iteration costs `O(k·|A|)` and a code with s non-zeros about
//! `O(k·s²)`, against `O(k²)` for one sweep of full coordinate descent. The loop ends when the
//! duality gap certifies the requested relative accuracy; the support system is finally
//! re-solved with `G_SS` and `(Dx)_S` recomputed in f64 (the batch GEMMs run in f32) and the
//! gap of the f32 code actually returned is certified.

use super::kernels::{self, axpy_sub};

/// Per-thread scratch space, reused across descriptors.
#[derive(Default)]
pub(crate) struct Workspace {
    c: Vec<f64>,
    mask: Vec<bool>,
    /// 1.0 outside the working set, 0.0 inside (multiplier for the vectorised scan).
    free: Vec<f64>,
    active: Vec<usize>,
    w: Vec<f64>,
    w_old: Vec<f64>,
    gaa: Vec<f64>,
    b: Vec<f64>,
    cr: Vec<f64>,
    chol: Vec<f64>,
    z: Vec<f64>,
    theta: Vec<f64>,
    w_fs: Vec<f64>,
    support: Vec<usize>,
    order: Vec<usize>,
}

/// One descriptor's problem data shared by all descriptors of a batch.
pub(crate) struct Problem<'a> {
    /// `k × k` Gram matrix `G = DDᵀ` (symmetric, so row j is column j).
    pub g: &'a [f32],
    pub k: usize,
    /// The `k × d` row-major atoms, for the final f64 refinement.
    pub atoms: &'a [f32],
    pub d: usize,
    pub lambda: f64,
    pub non_negative: bool,
    pub tol: f64,
    pub max_iter: usize,
}

impl Problem<'_> {
    #[inline]
    fn soft(&self, z: f64) -> f64 {
        if self.non_negative {
            (z - self.lambda).max(0.0)
        } else if z > self.lambda {
            z - self.lambda
        } else if z < -self.lambda {
            z + self.lambda
        } else {
            0.0
        }
    }
}

/// Solves one Lasso problem given `dx = Dx` and `xx = ‖x‖²`, optionally warm-started from a
/// previous code; appends the code (increasing atom order) to `idx`/`val` and returns its
/// certified relative duality gap.
#[allow(clippy::too_many_arguments)]
pub(crate) fn solve(
    p: &Problem,
    x: &[f32],
    dx: &[f32],
    xx: f64,
    warm: Option<(&[u32], &[f32])>,
    ws: &mut Workspace,
    idx: &mut Vec<u32>,
    val: &mut Vec<f32>,
) -> f64 {
    let k = p.k;
    ws.c.clear();
    ws.c.extend(dx.iter().map(|&v| v as f64));
    ws.mask.clear();
    ws.mask.resize(k, false);
    ws.free.clear();
    ws.free.resize(k, 1.0);
    ws.active.clear();
    ws.w.clear();
    if let Some((wi, wv)) = warm {
        for (&j, &v) in wi.iter().zip(wv) {
            let j = j as usize;
            let v = if p.non_negative { v.max(0.0) } else { v } as f64;
            if v != 0.0 && j < k && !ws.mask[j] {
                ws.mask[j] = true;
                ws.free[j] = 0.0;
                ws.active.push(j);
                ws.w.push(v);
                axpy_sub(&mut ws.c, v, &p.g[j * k..(j + 1) * k]);
            }
        }
    }
    let mut tight = false;
    let mut rel_gap;
    let mut iter = 0;
    let mut pend_j: Vec<usize> = Vec::new();
    let mut pend_d: Vec<f64> = Vec::new();
    loop {
        let (cmax, best) = update_scan(p, &mut ws.c, &ws.free, &pend_j, &pend_d);
        pend_j.clear();
        pend_d.clear();
        rel_gap = current_gap(p, dx, xx, ws, cmax);
        if rel_gap <= p.tol || iter >= p.max_iter {
            break;
        }
        iter += 1;
        let mut new_sign = 0.0;
        match best {
            Some(j) => {
                ws.mask[j] = true;
                ws.free[j] = 0.0;
                ws.active.push(j);
                ws.w.push(0.0);
                new_sign = ws.c[j].signum();
            }
            // Optimality holds off the working set, so the gap is the restricted solve's
            // inexactness: solve it more tightly.
            None => tight = true,
        }
        ws.w_old.clear();
        ws.w_old.extend_from_slice(&ws.w);
        if tight || !feature_sign(p, dx, ws, new_sign) {
            solve_restricted(p, dx, ws, tight);
        }
        for t in 0..ws.active.len() {
            let delta = ws.w[t] - ws.w_old[t];
            if delta != 0.0 {
                pend_j.push(ws.active[t]);
                pend_d.push(delta);
            }
        }
        // Atoms that left the support leave the working set (LARS' drop step).
        let mut keep = 0;
        for t in 0..ws.active.len() {
            if ws.w[t] != 0.0 {
                ws.active[keep] = ws.active[t];
                ws.w[keep] = ws.w[t];
                keep += 1;
            } else {
                ws.mask[ws.active[t]] = false;
                ws.free[ws.active[t]] = 1.0;
            }
        }
        ws.active.truncate(keep);
        ws.w.truncate(keep);
    }
    rel_gap = refine_and_certify(p, x, xx, ws, &mut pend_j, &mut pend_d);
    ws.order.clear();
    ws.order.extend(0..ws.active.len());
    let active = &ws.active;
    ws.order.sort_unstable_by_key(|&t| active[t]);
    for &t in &ws.order {
        idx.push(ws.active[t] as u32);
        val.push(ws.w[t] as f32);
    }

    rel_gap
}

/// Final step on the support S found: `G_SS` and `(Dx)_S` are recomputed in f64 from the atoms
/// and the descriptor (the GEMMs ran in f32), the support system is re-solved exactly, the
/// code is rounded to the f32 that is returned, and the duality gap of that code is computed
/// with exact correlations on S (off S, the maintained correlations are far from λ's
/// boundary unless the atom is nearly active, where rounding cannot change the gap's order).
fn refine_and_certify(
    p: &Problem,
    x: &[f32],
    xx: f64,
    ws: &mut Workspace,
    pend_j: &mut Vec<usize>,
    pend_d: &mut Vec<f64>,
) -> f64 {
    let s = ws.active.len();
    let d = p.d;
    let dot = kernels::dot;
    let row = |j: usize| &p.atoms[j * d..(j + 1) * d];
    ws.gaa.clear();
    ws.gaa.resize(s * s, 0.0);
    for a in 0..s {
        for b in 0..=a {
            let g = dot(row(ws.active[a]), row(ws.active[b]));
            ws.gaa[a * s + b] = g;
            ws.gaa[b * s + a] = g;
        }
    }
    ws.b.clear();
    ws.b.extend(ws.active.iter().map(|&j| dot(row(j), x)));
    ws.support.clear();
    ws.support.extend(0..s);
    ws.theta.clear();
    ws.theta.extend(ws.w.iter().map(|&w| w.signum()));
    let refined = s > 0
        && solve_support(p, ws)
        && ws
            .z
            .iter()
            .zip(&ws.w)
            .all(|(&z, &w)| z != 0.0 && z.signum() == w.signum());
    // One correlation update per atom for the refinement and the rounding to f32 together.
    for t in 0..s {
        let r = if refined { ws.z[t] } else { ws.w[t] } as f32 as f64;
        let delta = r - ws.w[t];
        if delta != 0.0 {
            pend_j.push(ws.active[t]);
            pend_d.push(delta);
            ws.w[t] = r;
        }
    }
    let k = p.k;
    let rows: Vec<&[f32]> = pend_j.iter().map(|&j| &p.g[j * k..(j + 1) * k]).collect();
    let (_, mut cmax, _) = kernels::update_scan(&mut ws.c, &ws.free, &rows, pend_d, p.non_negative);
    let (mut w_b, mut w_gw, mut l1) = (0.0, 0.0, 0.0);
    for a in 0..s {
        let gw: f64 = (0..s).map(|b| ws.gaa[a * s + b] * ws.w[b]).sum();
        let c = ws.b[a] - gw;
        cmax = cmax.max(if p.non_negative { c } else { c.abs() });
        w_b += ws.w[a] * ws.b[a];
        w_gw += ws.w[a] * gw;
        l1 += ws.w[a].abs();
    }
    let (primal, gap) = super::gap::primal_and_gap(xx, w_b, w_gw, l1, cmax, p.lambda);
    super::gap::relative(primal, gap)
}

/// Applies the pending rank-one updates to `c`, then returns `‖c‖_∞` and the most violating
/// atom outside the working set.
fn update_scan(
    p: &Problem,
    c: &mut [f64],
    free: &[f64],
    pend_j: &[usize],
    pend_d: &[f64],
) -> (f64, Option<usize>) {
    let k = p.k;
    let rows: Vec<&[f32]> = pend_j.iter().map(|&j| &p.g[j * k..(j + 1) * k]).collect();
    let (cmax, best_v, arg) = kernels::update_scan(c, free, &rows, pend_d, p.non_negative);
    // A violation at rounding level cannot lower the objective measurably.
    if best_v <= p.lambda * (1.0 + 1e-12) || arg == usize::MAX {
        return (cmax, None);
    }
    (cmax, Some(arg))
}

fn current_gap(p: &Problem, dx: &[f32], xx: f64, ws: &Workspace, cmax: f64) -> f64 {
    let (mut w_dx, mut w_gw, mut l1) = (0.0, 0.0, 0.0);
    for (&j, &w) in ws.active.iter().zip(&ws.w) {
        let dxj = dx[j] as f64;
        w_dx += w * dxj;
        w_gw += w * (dxj - ws.c[j]);
        l1 += w.abs();
    }
    let (primal, gap) = super::gap::primal_and_gap(xx, w_dx, w_gw, l1, cmax, p.lambda);
    super::gap::relative(primal, gap)
}

/// Fills `ws.gaa` (`G_AA`) and `ws.b` (`(Dx)_A`) for the current working set.
fn gather(p: &Problem, dx: &[f32], ws: &mut Workspace) {
    let k = p.k;
    ws.gaa.clear();
    for &a in &ws.active {
        let row = &p.g[a * k..(a + 1) * k];
        ws.gaa.extend(ws.active.iter().map(|&b| row[b] as f64));
    }
    ws.b.clear();
    ws.b.extend(ws.active.iter().map(|&a| dx[a] as f64));
}

/// Feature-sign search (Lee, Battle, Raina & Ng 2007) on the working set, the last atom of
/// which was just added with sign `new_sign`: solve the quadratic of the current sign pattern
/// exactly, and while the solution changes a sign, move to the first zero crossing (the
/// objective decreases along the segment) and drop that atom. Returns false when it cannot
/// make progress (singular support, or the new atom's own sign flips at once), leaving
/// `ws.w` unchanged, so that coordinate descent takes over.
fn feature_sign(p: &Problem, dx: &[f32], ws: &mut Workspace, new_sign: f64) -> bool {
    gather(p, dx, ws);
    let m = ws.active.len();
    ws.theta.clear();
    ws.theta.extend(
        ws.w.iter()
            .map(|&w| if w != 0.0 { w.signum() } else { 0.0 }),
    );
    if new_sign != 0.0 {
        ws.theta[m - 1] = new_sign;
    }
    let mut w = std::mem::take(&mut ws.w_fs);
    w.clear();
    w.extend_from_slice(&ws.w);
    let mut ok = false;
    for _ in 0..=2 * m {
        ws.support.clear();
        ws.support.extend((0..m).filter(|&i| ws.theta[i] != 0.0));
        if ws.support.is_empty() {
            ok = true;
            break;
        }
        if !solve_support(p, ws) {
            break;
        }
        // First sign change along w → z.
        let mut t_min = f64::INFINITY;
        let mut arg = usize::MAX;
        for (a, &i) in ws.support.iter().enumerate() {
            let z = ws.z[a];
            if z * ws.theta[i] <= 0.0 {
                let t = w[i] / (w[i] - z);
                if t < t_min {
                    t_min = t;
                    arg = i;
                }
            }
        }
        if arg == usize::MAX {
            for (a, &i) in ws.support.iter().enumerate() {
                w[i] = ws.z[a];
            }
            ok = true;
            break;
        }
        if !(t_min > 0.0) {
            break;
        }
        for (a, &i) in ws.support.iter().enumerate() {
            w[i] += t_min * (ws.z[a] - w[i]);
        }
        w[arg] = 0.0;
        ws.theta[arg] = 0.0;
    }
    if ok {
        ws.w.copy_from_slice(&w);
    }
    ws.w_fs = w;
    ok
}

/// Cholesky solve of `G_SS z = b_S − λθ_S` on `ws.support` into `ws.z`; false if singular.
fn solve_support(p: &Problem, ws: &mut Workspace) -> bool {
    let m = ws.active.len();
    let s = ws.support.len();
    ws.chol.clear();
    ws.chol.resize(s * s, 0.0);
    for (a, &i) in ws.support.iter().enumerate() {
        for (b, &j) in ws.support.iter().enumerate().take(a + 1) {
            ws.chol[a * s + b] = ws.gaa[i * m + j];
        }
    }
    for a in 0..s {
        for b in 0..=a {
            let mut sum = ws.chol[a * s + b];
            for t in 0..b {
                sum -= ws.chol[a * s + t] * ws.chol[b * s + t];
            }
            if a == b {
                if !(sum > 1e-10) {
                    return false;
                }
                ws.chol[a * s + a] = sum.sqrt();
            } else {
                ws.chol[a * s + b] = sum / ws.chol[b * s + b];
            }
        }
    }
    ws.z.clear();
    ws.z.extend(ws.support.iter().map(|&i| ws.b[i] - p.lambda * ws.theta[i]));
    for a in 0..s {
        let mut v = ws.z[a];
        for t in 0..a {
            v -= ws.chol[a * s + t] * ws.z[t];
        }
        ws.z[a] = v / ws.chol[a * s + a];
    }
    for a in (0..s).rev() {
        let mut v = ws.z[a];
        for t in a + 1..s {
            v -= ws.chol[t * s + a] * ws.z[t];
        }
        ws.z[a] = v / ws.chol[a * s + a];
    }
    ws.z.iter().all(|z| z.is_finite())
}

/// Lasso restricted to the working set: coordinate descent on `G_AA`, then the exact
/// sign-consistent solve on the non-zero support.
fn solve_restricted(p: &Problem, dx: &[f32], ws: &mut Workspace, tight: bool) {
    let m = ws.active.len();
    gather(p, dx, ws);
    // cr = b − G_AA w
    ws.cr.clear();
    for i in 0..m {
        let gi = &ws.gaa[i * m..(i + 1) * m];
        ws.cr
            .push(ws.b[i] - gi.iter().zip(&ws.w).map(|(g, w)| g * w).sum::<f64>());
    }
    let (eps, max_sweeps) = if tight {
        (1e-15, 100_000)
    } else {
        (1e-7, 1_000)
    };
    for _ in 0..max_sweeps {
        let mut max_delta = 0.0f64;
        let mut max_w = 0.0f64;
        for i in 0..m {
            let gii = ws.gaa[i * m + i];
            if gii <= 0.0 {
                continue;
            }
            let wi = ws.w[i];
            let new = p.soft(ws.cr[i] + gii * wi) / gii;
            let delta = new - wi;
            if delta != 0.0 {
                let gi = &ws.gaa[i * m..(i + 1) * m];
                for (cr, &g) in ws.cr.iter_mut().zip(gi) {
                    *cr -= delta * g;
                }
                ws.w[i] = new;
                max_delta = max_delta.max(delta.abs());
            }
            max_w = max_w.max(new.abs());
        }
        if max_delta <= eps * max_w.max(1e-300) {
            break;
        }
    }
    polish(p, ws);
}

/// Exact solve on the support with the current signs; kept only if the signs are reproduced
/// (then it is the optimum of the restricted problem on that orthant, hence no worse).
fn polish(p: &Problem, ws: &mut Workspace) {
    let m = ws.active.len();
    ws.support.clear();
    ws.support.extend((0..m).filter(|&i| ws.w[i] != 0.0));
    if ws.support.is_empty() {
        return;
    }
    ws.theta.clear();
    ws.theta.extend(ws.w.iter().map(|&w| w.signum()));
    if !solve_support(p, ws) {
        return; // (near-)singular support: keep the coordinate-descent point
    }
    let consistent = ws
        .support
        .iter()
        .zip(&ws.z)
        .all(|(&i, &z)| z != 0.0 && z.signum() == ws.w[i].signum());
    if consistent {
        for (&i, &z) in ws.support.iter().zip(&ws.z) {
            ws.w[i] = z;
        }
    }
}
