//! Crammer–Singer multi-class linear SVM (LIBLINEAR `-s 4`), by the sequential dual
//! method of Keerthi, Sundararajan, Chang, Hsieh, Lin (KDD 2008).
//!
//! Primal: `min_W ½ Σ_m ‖w_m‖² + C Σ_i max_m (e_i^m + w_mᵀx_i − w_{y_i}ᵀx_i)`, `e_i^m = [m ≠ y_i]`.
//! Dual: `min_α ½ Σ_m ‖w_m‖² + Σ_i Σ_m e_i^m α_i^m`, `w_m = Σ_i α_i^m x_i`,
//! `Σ_m α_i^m = 0`, `α_i^m ≤ C [m = y_i]`. Each step solves the k-variable sub-problem
//! of one sample exactly (a sort and a threshold); samples and, within a sample,
//! classes that sit at their bound with a gradient pointing outward are shrunk.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::data::FeatureMatrix;

/// Result: per-class weights (each `d` + bias long), the dual objective, epochs.
pub(crate) struct CsSolution {
    pub w: Vec<Vec<f64>>,
    pub dual_objective: f64,
    pub iterations: usize,
    pub n_support: usize,
}

/// `y[i]` is the class index of sample i in `0..k`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn solve(
    x: FeatureMatrix<'_>,
    bias: Option<f64>,
    y: &[usize],
    k: usize,
    c: f64,
    eps: f64,
    max_iter: usize,
    seed: u64,
) -> CsSolution {
    let l = x.n_samples();
    let d = x.n_features();
    let dw = d + usize::from(bias.is_some());
    // w feature-major: the k weights of one feature are contiguous.
    let mut w = vec![0.0f64; dw * k];
    let mut alpha = vec![0.0f64; l * k];
    let mut alpha_index: Vec<usize> = (0..l * k).map(|t| t % k).collect();
    let mut active_k = vec![k; l];
    let mut y_index: Vec<usize> = y.to_vec();
    let qd: Vec<f64> = (0..l)
        .map(|i| x.sq_norm(i) + bias.map_or(0.0, |b| b * b))
        .collect();
    let mut index: Vec<usize> = (0..l).collect();
    let mut active = l;
    let mut eps_shrink = (10.0 * eps).max(1.0);
    let mut start_from_all = true;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut g, mut b, mut alpha_new) = (vec![0.0; k], vec![0.0; k], vec![0.0; k]);
    let mut d_ind = vec![0usize; k];
    let mut d_val = vec![0.0; k];
    let c_of = |i: usize, m: usize| if m == y[i] { c } else { 0.0 };
    let mut iter = 0;
    while iter < max_iter {
        let mut stopping = f64::NEG_INFINITY;
        for s in 0..active {
            let j = rng.random_range(s..active);
            index.swap(s, j);
        }
        let mut s = 0;
        while s < active {
            let i = index[s];
            let ai = qd[i];
            let ak = active_k[i];
            let (al, ai_idx) = (i * k, i * k);
            if ai > 0.0 {
                let idx = &alpha_index[ai_idx..ai_idx + k];
                gradient(x, &w, bias, i, idx, y_index[i], &mut g[..ak]);
                let (min_g, max_g) =
                    gradient_range(&g[..ak], &alpha[al..al + k], idx, y_index[i], y[i], c);
                shrink_classes(
                    &mut alpha_index[ai_idx..ai_idx + k],
                    &mut active_k[i],
                    &mut y_index[i],
                    &mut g,
                    &alpha[al..al + k],
                    c,
                    min_g,
                );
                let ak = active_k[i];
                if ak <= 1 {
                    active -= 1;
                    index.swap(s, active);
                    continue;
                }
                if max_g - min_g <= 1e-12 {
                    s += 1;
                    continue;
                }
                stopping = stopping.max(max_g - min_g);
                for m in 0..ak {
                    b[m] = g[m] - ai * alpha[al + alpha_index[ai_idx + m]];
                }
                sub_problem(
                    ai,
                    y_index[i],
                    c_of(i, y[i]),
                    &b[..ak],
                    &mut alpha_new[..ak],
                );
                let mut nz = 0;
                for m in 0..ak {
                    let cls = alpha_index[ai_idx + m];
                    let delta = alpha_new[m] - alpha[al + cls];
                    alpha[al + cls] = alpha_new[m];
                    if delta.abs() >= 1e-12 {
                        d_ind[nz] = cls;
                        d_val[nz] = delta;
                        nz += 1;
                    }
                }
                update_w(x, &mut w, bias, i, &d_ind[..nz], &d_val[..nz]);
            }
            s += 1;
        }
        iter += 1;
        if stopping < eps_shrink {
            if stopping < eps && start_from_all {
                break;
            }
            active = l;
            active_k.iter_mut().for_each(|a| *a = k);
            eps_shrink = (eps_shrink / 2.0).max(eps);
            start_from_all = true;
        } else {
            start_from_all = false;
        }
    }
    solution(&w, &alpha, y, k, dw, iter)
}

/// The k-class weights of feature `j` (`w` is feature-major; row `d` is the bias feature).
#[inline(always)]
fn w_of(w: &[f64], j: usize, k: usize) -> &[f64] {
    &w[j * k..(j + 1) * k]
}

/// `g_m = e_i^m + w_{idx[m]}ᵀx_i` for the active classes `m < g.len()` of sample `i`
/// (`idx` maps active positions to classes; the true class, at `y_pos`, has `e = 0`).
fn gradient(
    x: FeatureMatrix<'_>,
    w: &[f64],
    bias: Option<f64>,
    i: usize,
    idx: &[usize],
    y_pos: usize,
    g: &mut [f64],
) {
    let (ak, k, d) = (g.len(), idx.len(), x.n_features());
    for v in g.iter_mut() {
        *v = 1.0;
    }
    if y_pos < ak {
        g[y_pos] = 0.0;
    }
    x.for_each_nz(i, |j, v| {
        let wj = w_of(w, j, k);
        for m in 0..ak {
            g[m] += wj[idx[m]] * v;
        }
    });
    if let Some(bv) = bias {
        let wj = w_of(w, d, k);
        for m in 0..ak {
            g[m] += wj[idx[m]] * bv;
        }
    }
}

/// `(min, max)` of the gradient over the classes that may still move down (`α < 0`, or
/// the true class below `C`) and over all active classes: the sub-problem's violation.
fn gradient_range(
    g: &[f64],
    alpha_i: &[f64],
    idx: &[usize],
    y_pos: usize,
    y: usize,
    c: f64,
) -> (f64, f64) {
    let ak = g.len();
    let (mut min_g, mut max_g) = (f64::INFINITY, f64::NEG_INFINITY);
    for m in 0..ak {
        if alpha_i[idx[m]] < 0.0 && g[m] < min_g {
            min_g = g[m];
        }
        if g[m] > max_g {
            max_g = g[m];
        }
    }
    if y_pos < ak && alpha_i[y] < c && g[y_pos] < min_g {
        min_g = g[y_pos];
    }
    (min_g, max_g)
}

/// Shrinks one sample's classes (its active ones are `index[..active]`, its true class
/// at position `y_pos`) that sit at their bound with a gradient that keeps them there
/// (below `min_g`), swapping each with the last class that stays (LIBLINEAR's order, so the same steps).
#[allow(clippy::too_many_arguments)]
fn shrink_classes(
    index: &mut [usize],
    active: &mut usize,
    y_pos: &mut usize,
    g: &mut [f64],
    alpha_i: &[f64],
    c: f64,
    min_g: f64,
) {
    let be_shrunk = |m: usize, a: f64, gm: f64, yi: usize| {
        let bound = if m == yi { c } else { 0.0 };
        a == bound && gm < min_g
    };
    let mut m = 0;
    while m < *active {
        if be_shrunk(m, alpha_i[index[m]], g[m], *y_pos) {
            *active -= 1;
            while *active > m {
                let t = *active;
                if !be_shrunk(t, alpha_i[index[t]], g[t], *y_pos) {
                    index.swap(m, t);
                    g.swap(m, t);
                    if *y_pos == t {
                        *y_pos = m;
                    } else if *y_pos == m {
                        *y_pos = t;
                    }
                    break;
                }
                *active -= 1;
            }
        }
        m += 1;
    }
}

/// `w_{cls} += δ x_i` for the changed classes of sample `i`.
fn update_w(
    x: FeatureMatrix<'_>,
    w: &mut [f64],
    bias: Option<f64>,
    i: usize,
    cls: &[usize],
    delta: &[f64],
) {
    let k = w.len() / (x.n_features() + usize::from(bias.is_some()));
    let d = x.n_features();
    x.for_each_nz(i, |j, v| {
        let wj = &mut w[j * k..(j + 1) * k];
        for t in 0..cls.len() {
            wj[cls[t]] += delta[t] * v;
        }
    });
    if let Some(bv) = bias {
        let wj = &mut w[d * k..(d + 1) * k];
        for t in 0..cls.len() {
            wj[cls[t]] += delta[t] * bv;
        }
    }
}

/// Class-major weights, dual objective `½ Σ‖w_m‖² + Σ_i Σ_{m≠y_i} α_i^m` and support.
fn solution(w: &[f64], alpha: &[f64], y: &[usize], k: usize, dw: usize, iter: usize) -> CsSolution {
    let l = y.len();
    let ww: f64 = w.iter().map(|v| v * v).sum();
    let lin: f64 = (0..l)
        .map(|i| {
            (0..k)
                .filter(|&m| m != y[i])
                .map(|m| alpha[i * k + m])
                .sum::<f64>()
        })
        .sum();
    let n_support = (0..l).filter(|&i| alpha[i * k + y[i]] > 0.0).count();
    CsSolution {
        w: (0..k)
            .map(|m| (0..dw).map(|j| w[j * k + m]).collect())
            .collect(),
        dual_objective: 0.5 * ww + lin,
        iterations: iter,
        n_support,
    }
}

/// Exact minimiser of `½ A Σ α_m² + Σ B_m α_m`, `Σ α_m = 0`, `α_m ≤ C [m = yi]`.
fn sub_problem(a: f64, yi: usize, c_yi: f64, b: &[f64], out: &mut [f64]) {
    let n = b.len();
    let mut dd: Vec<f64> = b.to_vec();
    if yi < n {
        dd[yi] += a * c_yi;
    }
    dd.sort_by(|p, q| q.total_cmp(p));
    let mut beta = dd[0] - a * c_yi;
    let mut r = 1;
    while r < n && beta < r as f64 * dd[r] {
        beta += dd[r];
        r += 1;
    }
    beta /= r as f64;
    for (m, o) in out.iter_mut().enumerate() {
        let v = (beta - b[m]) / a;
        *o = if m == yi { v.min(c_yi) } else { v.min(0.0) };
    }
}
