//! ISTA and FISTA (Beck & Teboulle 2009) with gradient-based adaptive restart
//! (O'Donoghue & Candès 2015), batched so every iteration is one matrix–matrix product.
//!
//! For a block of descriptors with codes `W` (rows) the smooth part's gradient is
//! `WG − C` with `C = XDᵀ` the correlations, so an iteration is the GEMM `Y·G` followed by the
//! proximal step `W⁺ = soft(Y − (YG − C)/L, λ/L)` with `L = λ_max(G)`. FISTA extrapolates
//! `Y = W⁺ + ((t−1)/t⁺)(W⁺ − W)` and resets the momentum of a row whenever
//! `(Y − W⁺)·(W⁺ − W) > 0`, i.e. when the step stops being a descent direction. Every
//! [`CHECK_EVERY`] iterations the duality gap of each row is evaluated (one more GEMM); rows
//! that reach the tolerance are frozen and leave the block.

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};

use super::gap::{primal_and_gap, relative};

/// Iterations between duality-gap evaluations.
pub(crate) const CHECK_EVERY: usize = 10;

pub(crate) struct BlockProblem<'a> {
    /// `k × k` Gram matrix in f64.
    pub g: &'a [f64],
    pub k: usize,
    /// Lipschitz constant of the gradient, `λ_max(G)`.
    pub lipschitz: f64,
    pub lambda: f64,
    pub non_negative: bool,
    pub tol: f64,
    pub max_iter: usize,
    pub accelerated: bool,
}

/// Largest eigenvalue of the symmetric PSD `G` by power iteration, inflated slightly so that
/// `1/L` is a safe step even with the iteration's residual error.
pub(crate) fn lipschitz(g: &[f64], k: usize) -> f64 {
    let mut v = vec![1.0 / (k as f64).sqrt(); k];
    let mut u = vec![0.0; k];
    let mut est = 0.0;
    for _ in 0..200 {
        for i in 0..k {
            u[i] = g[i * k..(i + 1) * k]
                .iter()
                .zip(&v)
                .map(|(a, b)| a * b)
                .sum();
        }
        let norm = u.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm == 0.0 {
            return 1.0;
        }
        let prev = est;
        est = norm;
        for (vi, ui) in v.iter_mut().zip(&u) {
            *vi = ui / norm;
        }
        if (est - prev).abs() <= 1e-10 * est {
            break;
        }
    }
    est * 1.01
}

/// Solves the rows of one block; `c0` is `nb × k` (correlations `XDᵀ`), `xx` the squared norms,
/// `w` the `nb × k` initial codes (zeros or a warm start), overwritten with the solution.
/// Returns the relative gap of each row.
pub(crate) fn solve_block(p: &BlockProblem, c0: &[f64], xx: &[f64], w: &mut [f64]) -> Vec<f64> {
    let k = p.k;
    let nb = xx.len();
    let mut y = w.to_vec();
    let mut t = vec![1.0f64; nb];
    let mut gaps = vec![f64::INFINITY; nb];
    let mut rows: Vec<usize> = (0..nb).collect();
    let mut buf_in = vec![0.0f64; nb * k];
    let mut buf_out = vec![0.0f64; nb * k];
    let step = 1.0 / p.lipschitz;
    let thr = p.lambda * step;
    let mut it = 0;
    // Evaluate at the start so that a warm start that is already optimal costs nothing.
    check(
        p,
        c0,
        xx,
        w,
        &mut rows,
        &mut gaps,
        &mut buf_in,
        &mut buf_out,
    );
    while !rows.is_empty() && it < p.max_iter {
        let m = rows.len();
        for (r, &i) in rows.iter().enumerate() {
            buf_in[r * k..(r + 1) * k].copy_from_slice(&y[i * k..(i + 1) * k]);
        }
        gemm(&buf_in[..m * k], p.g, &mut buf_out[..m * k], m, k);
        for (r, &i) in rows.iter().enumerate() {
            let yr = &mut y[i * k..(i + 1) * k];
            let wr = &mut w[i * k..(i + 1) * k];
            let gy = &buf_out[r * k..(r + 1) * k];
            let cr = &c0[i * k..(i + 1) * k];
            if !p.accelerated {
                for j in 0..k {
                    let v = yr[j] - step * (gy[j] - cr[j]);
                    let nw = prox(v, thr, p.non_negative);
                    wr[j] = nw;
                    yr[j] = nw;
                }
                continue;
            }
            let t_new = 0.5 * (1.0 + (1.0 + 4.0 * t[i] * t[i]).sqrt());
            let beta = (t[i] - 1.0) / t_new;
            // First pass: the proximal point and the restart test.
            let mut restart_dot = 0.0;
            for j in 0..k {
                let v = yr[j] - step * (gy[j] - cr[j]);
                let nw = prox(v, thr, p.non_negative);
                restart_dot += (yr[j] - nw) * (nw - wr[j]);
                // Stash W⁺ in Y; the extrapolation below needs the old W.
                yr[j] = nw;
            }
            if restart_dot > 0.0 {
                t[i] = 1.0;
                wr.copy_from_slice(yr);
            } else {
                t[i] = t_new;
                for j in 0..k {
                    let nw = yr[j];
                    yr[j] = nw + beta * (nw - wr[j]);
                    wr[j] = nw;
                }
            }
        }
        it += 1;
        if it % CHECK_EVERY == 0 || it == p.max_iter {
            check(
                p,
                c0,
                xx,
                w,
                &mut rows,
                &mut gaps,
                &mut buf_in,
                &mut buf_out,
            );
        }
    }
    gaps
}

#[inline]
fn prox(v: f64, thr: f64, non_negative: bool) -> f64 {
    if non_negative {
        (v - thr).max(0.0)
    } else if v > thr {
        v - thr
    } else if v < -thr {
        v + thr
    } else {
        0.0
    }
}

/// Gap of every live row at its current `W`; converged rows leave `rows`.
#[allow(clippy::too_many_arguments)]
fn check(
    p: &BlockProblem,
    c0: &[f64],
    xx: &[f64],
    w: &[f64],
    rows: &mut Vec<usize>,
    gaps: &mut [f64],
    buf_in: &mut [f64],
    buf_out: &mut [f64],
) {
    let k = p.k;
    let m = rows.len();
    for (r, &i) in rows.iter().enumerate() {
        buf_in[r * k..(r + 1) * k].copy_from_slice(&w[i * k..(i + 1) * k]);
    }
    gemm(&buf_in[..m * k], p.g, &mut buf_out[..m * k], m, k);
    for (r, &i) in rows.iter().enumerate() {
        let wr = &w[i * k..(i + 1) * k];
        let gw = &buf_out[r * k..(r + 1) * k];
        let cr = &c0[i * k..(i + 1) * k];
        gaps[i] = row_gap(wr, gw, cr, xx[i], p.lambda, p.non_negative);
    }
    rows.retain(|&i| gaps[i] > p.tol);
}

/// Relative gap of one dense code `w` with `gw = Gw`, `dx = Dx`.
pub(crate) fn row_gap(
    w: &[f64],
    gw: &[f64],
    dx: &[f64],
    xx: f64,
    lambda: f64,
    non_negative: bool,
) -> f64 {
    let (mut w_dx, mut w_gw, mut l1, mut cmax) = (0.0, 0.0, 0.0, 0.0f64);
    for j in 0..w.len() {
        w_dx += w[j] * dx[j];
        w_gw += w[j] * gw[j];
        l1 += w[j].abs();
        let c = dx[j] - gw[j];
        cmax = cmax.max(if non_negative { c } else { c.abs() });
    }
    let (primal, gap) = primal_and_gap(xx, w_dx, w_gw, l1, cmax, lambda);
    relative(primal, gap)
}

/// `out (m × k) = a (m × k) · g (k × k)`, all row-major, single-threaded (the caller
/// parallelises over blocks).
pub(crate) fn gemm(a: &[f64], g: &[f64], out: &mut [f64], m: usize, k: usize) {
    matmul(
        MatMut::from_row_major_slice_mut(out, m, k),
        Accum::Replace,
        MatRef::from_row_major_slice(a, m, k),
        MatRef::from_row_major_slice(g, k, k),
        1.0,
        Par::Seq,
    );
}
