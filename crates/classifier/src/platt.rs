//! Platt scaling and pairwise coupling (LIBSVM's `-b 1`).
//!
//! The sigmoid `P(y = +1 | f) = 1 / (1 + exp(A f + B))` is fitted by Newton's method
//! with backtracking on the regularised targets of Platt (Lin, Lin, Weng 2007), to
//! decision values of held-out folds. Pairwise probabilities `r_ij` are coupled into
//! class probabilities by `min_p ½ Σ_i Σ_{j≠i} (r_ji p_i − r_ij p_j)²`, `Σ p = 1`
//! (Wu, Lin, Weng 2004, method 2), solved by LIBSVM's fixed-point iteration.

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use crate::error::Result;

const N_FOLDS: usize = 5;

/// Fits `(A, B)` for one pair: cross-validated decision values, then the sigmoid.
pub(crate) fn fit_pair<F, Tr, De>(
    idx: &[usize],
    y: &[f64],
    seed: u64,
    train: Tr,
    decide: De,
) -> Result<(f64, f64)>
where
    Tr: Fn(&[usize], &[f64]) -> Result<F>,
    De: Fn(&F, &[usize], &[f64], usize) -> f64,
{
    let l = idx.len();
    let fold = folds(l, N_FOLDS, seed);
    let mut dec = vec![0.0; l];
    for f in 0..N_FOLDS {
        let tr: Vec<usize> = (0..l).filter(|&t| fold[t] != f).collect();
        let tr_idx: Vec<usize> = tr.iter().map(|&t| idx[t]).collect();
        let tr_y: Vec<f64> = tr.iter().map(|&t| y[t]).collect();
        let n_pos = tr_y.iter().filter(|&&v| v > 0.0).count();
        let held: Vec<usize> = (0..l).filter(|&t| fold[t] == f).collect();
        if n_pos == 0 || n_pos == tr_y.len() {
            // One class in the training folds: LIBSVM's convention, a constant ±1.
            let v = if n_pos == 0 { -1.0 } else { 1.0 };
            for &t in &held {
                dec[t] = v;
            }
            continue;
        }
        let model = train(&tr_idx, &tr_y)?;
        for &t in &held {
            dec[t] = decide(&model, &tr_idx, &tr_y, idx[t]);
        }
    }
    Ok(sigmoid_train(&dec, y))
}

fn sigmoid_nll(dec: &[f64], t: &[f64], a: f64, b: f64) -> f64 {
    dec.iter()
        .zip(t)
        .map(|(&f, &ti)| {
            let z = f * a + b;
            if z >= 0.0 {
                ti * z + (-z).exp().ln_1p()
            } else {
                (ti - 1.0) * z + z.exp().ln_1p()
            }
        })
        .sum()
}

/// Newton fit of `(A, B)` to decision values `dec` and labels `y ∈ {±1}`.
pub(crate) fn sigmoid_train(dec: &[f64], y: &[f64]) -> (f64, f64) {
    let prior1 = y.iter().filter(|&&v| v > 0.0).count() as f64;
    let prior0 = y.len() as f64 - prior1;
    let (max_iter, min_step, sigma, eps) = (100, 1e-10, 1e-12, 1e-5);
    let hi = (prior1 + 1.0) / (prior1 + 2.0);
    let lo = 1.0 / (prior0 + 2.0);
    let t: Vec<f64> = y.iter().map(|&v| if v > 0.0 { hi } else { lo }).collect();
    let mut a = 0.0;
    let mut b = ((prior0 + 1.0) / (prior1 + 1.0)).ln();
    let mut fval = sigmoid_nll(dec, &t, a, b);
    for _ in 0..max_iter {
        let (mut h11, mut h22, mut h21, mut g1, mut g2) = (sigma, sigma, 0.0, 0.0, 0.0);
        for (&f, &ti) in dec.iter().zip(&t) {
            let z = f * a + b;
            let (p, q) = if z >= 0.0 {
                let e = (-z).exp();
                (e / (1.0 + e), 1.0 / (1.0 + e))
            } else {
                let e = z.exp();
                (1.0 / (1.0 + e), e / (1.0 + e))
            };
            let d2 = p * q;
            h11 += f * f * d2;
            h22 += d2;
            h21 += f * d2;
            let d1 = ti - p;
            g1 += f * d1;
            g2 += d1;
        }
        if g1.abs() < eps && g2.abs() < eps {
            break;
        }
        let det = h11 * h22 - h21 * h21;
        let da = -(h22 * g1 - h21 * g2) / det;
        let db = -(-h21 * g1 + h11 * g2) / det;
        let gd = g1 * da + g2 * db;
        let mut step = 1.0;
        while step >= min_step {
            let (na, nb) = (a + step * da, b + step * db);
            let nf = sigmoid_nll(dec, &t, na, nb);
            if nf < fval + 1e-4 * step * gd {
                a = na;
                b = nb;
                fval = nf;
                break;
            }
            step /= 2.0;
        }
        if step < min_step {
            break;
        }
    }
    (a, b)
}

/// `P(+1 | f)` of a fitted sigmoid.
pub(crate) fn sigmoid_predict(f: f64, a: f64, b: f64) -> f64 {
    let z = f * a + b;
    if z >= 0.0 {
        let e = (-z).exp();
        e / (1.0 + e)
    } else {
        1.0 / (1.0 + z.exp())
    }
}

/// Class probabilities from pairwise `r` (k × k, `r[i*k+j] = P(i | i or j)`).
pub(crate) fn couple(r: &[f64], k: usize) -> Vec<f64> {
    let mut q = vec![0.0; k * k];
    for t in 0..k {
        for j in 0..k {
            if j != t {
                q[t * k + t] += r[j * k + t] * r[j * k + t];
                q[t * k + j] = -r[j * k + t] * r[t * k + j];
            }
        }
    }
    let mut p = vec![1.0 / k as f64; k];
    let mut qp = vec![0.0; k];
    let max_iter = 100.max(k);
    let eps = 0.005 / k as f64;
    for _ in 0..max_iter {
        let mut pqp = 0.0;
        for t in 0..k {
            qp[t] = (0..k).map(|j| q[t * k + j] * p[j]).sum();
            pqp += p[t] * qp[t];
        }
        let max_err = qp.iter().map(|v| (v - pqp).abs()).fold(0.0, f64::max);
        if max_err < eps {
            break;
        }
        for t in 0..k {
            let diff = (-qp[t] + pqp) / q[t * k + t];
            p[t] += diff;
            pqp = (pqp + diff * (diff * q[t * k + t] + 2.0 * qp[t])) / (1.0 + diff) / (1.0 + diff);
            for j in 0..k {
                qp[j] = (qp[j] + diff * q[t * k + j]) / (1.0 + diff);
                p[j] /= 1.0 + diff;
            }
        }
    }
    p
}

/// Deterministic fold assignment: a seeded shuffle of positions, dealt round-robin.
pub(crate) fn folds(l: usize, n_folds: usize, seed: u64) -> Vec<usize> {
    let mut perm: Vec<usize> = (0..l).collect();
    perm.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
    let mut fold = vec![0; l];
    for (r, &p) in perm.iter().enumerate() {
        fold[p] = r % n_folds;
    }
    fold
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sigmoid_recovers_generating_parameters() {
        // Labels drawn deterministically from a known sigmoid: the fit approaches it.
        let (a0, b0) = (-2.0, 0.5);
        let mut dec = Vec::new();
        let mut y = Vec::new();
        for i in 0..4000 {
            let f = -3.0 + 6.0 * (i as f64 + 0.5) / 4000.0;
            let p = sigmoid_predict(f, a0, b0);
            // Low-discrepancy thresholding instead of random draws.
            let u = ((i as f64) * 0.618_033_988_75).fract();
            dec.push(f);
            y.push(if u < p { 1.0 } else { -1.0 });
        }
        let (a, b) = sigmoid_train(&dec, &y);
        assert!(
            (a - a0).abs() < 0.15 && (b - b0).abs() < 0.15,
            "A = {a}, B = {b}"
        );
    }

    #[test]
    fn coupling_of_consistent_pairs_is_exact() {
        let p_true = [0.5, 0.3, 0.2];
        let k = 3;
        let mut r = vec![0.0; 9];
        for i in 0..k {
            for j in 0..k {
                if i != j {
                    r[i * k + j] = p_true[i] / (p_true[i] + p_true[j]);
                }
            }
        }
        let p = couple(&r, k);
        for (a, b) in p.iter().zip(p_true) {
            assert!((a - b).abs() < 1e-3, "{p:?}");
        }
    }
}
