//! One-vs-rest dual coordinate descent for all classes jointly.
//!
//! The one-vs-rest machines share the samples and differ only in the labels
//! `y_ic = ±1` (`+1` iff sample `i` is of class `c`), so each binary dual
//! `min_α ½ αᵀQ̄α − eᵀα, 0 ≤ α ≤ U` (see `linear.rs`) can be advanced by the same
//! row visit. A group of up to `G` classes keeps its weights as one
//! `(d + 1) × G` class-minor matrix `W` (f32; the last row is the bias weight), so a
//! visit of row `x_i` costs one pass over its non-zeros to form all margins
//! `W_cᵀx_i` (a contiguous `G`-wide update per non-zero), each active class's own
//! coordinate step `α_ic ← clip(α_ic − G_ic / Q̄_ii)` with
//! `G_ic = y_ic W_cᵀx_i − 1 + D_ii α_ic`, and one pass applying all classes'
//! `Δα_ic y_ic x_i`.
//!
//! Each class keeps its own `α`, shrinking state and LIBLINEAR stopping rule
//! (projected-gradient gap ≤ `tol`, then a check on the unshrunk problem), so each
//! class's sequence of steps is exactly dual coordinate descent on its own problem,
//! visiting its active samples in a random order (the restriction of the group's
//! per-epoch permutation); a converged class leaves the joint pass. Rows active in no
//! class of the group are skipped. Classes are split into groups of nearly equal size
//! fixed by the class count alone, and the groups train in parallel, so results do
//! not depend on the thread count.
//!
//! The f32 weights only steer the descent; the returned `w_c = Σ_i α_ic y_ic x_i`
//! and dual objectives are recomputed in f64 from the final `α`.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::data::FeatureMatrix;
use crate::linear_config::{BinaryMachine, LinearSvmConfig, dual_objective_from_w, loss_terms};

/// Classes per joint group. Per visited non-zero the fixed cost (its index and value,
/// the row of `W` it addresses) outweighs the `G`-wide arithmetic, so wider groups
/// win: on the ScSPM-shaped benchmark (50 classes, 21,504 dims) the epochs took
/// 1.02 / 0.95 / 0.73 / 0.68 s of CPU with groups of 8 / 16 / 25 / 50 classes. 32 keeps
/// most of that while 50 classes still split into two groups for two threads.
pub(crate) const GROUP_CLASSES: usize = 32;

/// Contiguous class ranges of nearly equal size, at most [`GROUP_CLASSES`] each.
pub(crate) fn class_groups(n_machines: usize) -> Vec<std::ops::Range<usize>> {
    let n_groups = n_machines.div_ceil(GROUP_CLASSES).max(1);
    let (base, extra) = (n_machines / n_groups, n_machines % n_groups);
    let mut out = Vec::with_capacity(n_groups);
    let mut start = 0;
    for g in 0..n_groups {
        let len = base + usize::from(g < extra);
        out.push(start..start + len);
        start += len;
    }
    out
}

/// Trains machine `m` (positive class `m`) for every `m < n_machines` jointly.
/// `yi` holds each sample's class index; `group_seed(g)` seeds group `g`.
pub(crate) fn one_vs_rest(
    x: FeatureMatrix<'_>,
    yi: &[usize],
    n_machines: usize,
    bias: Option<f64>,
    sq_norms: &[f64],
    cfg: &LinearSvmConfig,
    group_seed: impl Fn(usize) -> u64 + Sync,
) -> Vec<BinaryMachine> {
    let groups = class_groups(n_machines);
    let per_group: Vec<Vec<BinaryMachine>> = groups
        .par_iter()
        .enumerate()
        .map(|(g, r)| {
            let p = GroupProblem {
                x,
                yi,
                first_class: r.start,
                n_classes: r.len(),
                bias,
                sq_norms,
            };
            let seed = group_seed(g);
            match r.len() {
                0..=8 => solve_group::<8>(&p, cfg, seed),
                9..=16 => solve_group::<16>(&p, cfg, seed),
                _ => solve_group::<32>(&p, cfg, seed),
            }
        })
        .collect();
    per_group.into_iter().flatten().collect()
}

struct GroupProblem<'a> {
    x: FeatureMatrix<'a>,
    yi: &'a [usize],
    first_class: usize,
    n_classes: usize,
    bias: Option<f64>,
    sq_norms: &'a [f64],
}

/// Reusable buffer for the non-zeros of a dense row.
#[derive(Default)]
struct RowBuf {
    idx: Vec<u32>,
    val: Vec<f32>,
}

impl<'a> GroupProblem<'a> {
    /// Row `i`'s non-zeros (column ids increasing). A dense row is compacted into
    /// `buf` first, so dense and CSR inputs run the same kernels and give the same
    /// margins bit for bit (a per-entry loop over a dense row with scattered zeros
    /// either branches unpredictably or, vectorised across rows, turns into gathers).
    #[inline(always)]
    fn nonzeros<'b>(&self, i: usize, buf: &'b mut RowBuf) -> (&'b [u32], &'b [f32])
    where
        'a: 'b,
    {
        match self.x {
            FeatureMatrix::Dense(m) => {
                buf.idx.clear();
                buf.val.clear();
                crate::data::push_nonzeros(m.row(i), &mut buf.idx, &mut buf.val);
                (&buf.idx, &buf.val)
            }
            FeatureMatrix::Csr {
                indptr,
                indices,
                values,
                ..
            } => {
                let (s, e) = (indptr[i], indptr[i + 1]);
                (&indices[s..e], &values[s..e])
            }
        }
    }
}

/// Per-class solver state (LIBLINEAR's `PGmax_old`, `PGmin_old`, active count, epochs).
#[derive(Clone, Copy)]
struct ClassState {
    pg_max_old: f64,
    pg_min_old: f64,
    pg_max_new: f64,
    pg_min_new: f64,
    active: usize,
    iterations: usize,
}

matrix::simd_dispatch! {
    /// The per-epoch row kernel, compiled for the best vector ISA of this machine
    /// ([`matrix::simd`]). All paths run the same per-lane f32 multiplies and adds in the
    /// same order (no fused multiply-add: it measured no faster; the per-non-zero loads,
    /// not the arithmetic, bound the kernel), so they give bit-identical results.
    fn epoch<const G: usize>(
        p: &GroupProblem<'_>,
        order: &[u32],
        w: &mut [f32],
        alpha: &mut [f64],
        masks: &mut [u64],
        state: &mut [ClassState; G],
        qd: &[f64],
        diag: f64,
        upper: f64,
        shrinking: bool,
        buf: &mut RowBuf,
    ) = epoch_generic;
}

/// `out[c] = Σ_j x_ij W[j][c]` over the row's non-zeros (f32 lanes, four partial
/// sums so that consecutive non-zeros do not wait on one another's adds).
#[inline(always)]
fn margins<const G: usize>(idx: &[u32], val: &[f32], w: &[f32], out: &mut [f32; G]) {
    let mut acc = [[0.0f32; G]; 4];
    check_row::<G>(idx, val, w.len());
    let mut t = 0;
    while t + 4 <= idx.len() {
        for (k, a) in acc.iter_mut().enumerate() {
            // SAFETY: `t + k < idx.len() == val.len()`; `check_row` bounds the row.
            let (j, v) = unsafe {
                (
                    *idx.get_unchecked(t + k) as usize,
                    *val.get_unchecked(t + k),
                )
            };
            // SAFETY: as above.
            let wr = unsafe { w_row::<G>(w, j) };
            for c in 0..G {
                a[c] += v * wr[c];
            }
        }
        t += 4;
    }
    while t < idx.len() {
        let j = idx[t] as usize;
        let v = val[t];
        let wr: &[f32; G] = w[j * G..j * G + G].try_into().unwrap();
        let a = &mut acc[t & 3];
        for c in 0..G {
            a[c] += v * wr[c];
        }
        t += 1;
    }
    for c in 0..G {
        out[c] = (acc[0][c] + acc[1][c]) + (acc[2][c] + acc[3][c]);
    }
}

/// Panics unless every column id of the row addresses a row of `W` (`w_len / G` rows).
/// CSR column ids are validated strictly increasing (`FeatureMatrix::validate`), so
/// the last one is the largest and one comparison per row suffices.
#[inline(always)]
fn check_row<const G: usize>(idx: &[u32], val: &[f32], w_len: usize) {
    assert!(idx.len() == val.len() && idx.last().is_none_or(|&j| (j as usize) < w_len / G));
}

/// Row `j` of the class-minor `W`.
///
/// # Safety
/// `(j + 1) * G ≤ w.len()`.
#[inline(always)]
unsafe fn w_row<const G: usize>(w: &[f32], j: usize) -> &[f32; G] {
    debug_assert!((j + 1) * G <= w.len());
    // SAFETY: in bounds by the caller's contract; `[f32; G]` has `f32`'s alignment.
    unsafe { &*(w.as_ptr().add(j * G) as *const [f32; G]) }
}

/// Mutable row `j` of the class-minor `W`.
///
/// # Safety
/// `(j + 1) * G ≤ w.len()`.
#[inline(always)]
unsafe fn w_row_mut<const G: usize>(w: &mut [f32], j: usize) -> &mut [f32; G] {
    debug_assert!((j + 1) * G <= w.len());
    // SAFETY: as `w_row`.
    unsafe { &mut *(w.as_mut_ptr().add(j * G) as *mut [f32; G]) }
}

/// `W[j][c] += x_ij Δ[c]` over the row's non-zeros.
#[inline(always)]
fn update<const G: usize>(idx: &[u32], val: &[f32], delta: &[f32; G], w: &mut [f32]) {
    check_row::<G>(idx, val, w.len());
    for (&j, &v) in idx.iter().zip(val) {
        // SAFETY: `check_row` bounds the row's column ids.
        let wr = unsafe { w_row_mut::<G>(w, j as usize) };
        for c in 0..G {
            wr[c] += v * delta[c];
        }
    }
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn epoch_generic<const G: usize>(
    p: &GroupProblem<'_>,
    order: &[u32],
    w: &mut [f32],
    alpha: &mut [f64],
    masks: &mut [u64],
    state: &mut [ClassState; G],
    qd: &[f64],
    diag: f64,
    upper: f64,
    shrinking: bool,
    buf: &mut RowBuf,
) {
    let d = p.x.n_features();
    assert_eq!(w.len(), (d + 1) * G);
    let bias = p.bias.unwrap_or(0.0) as f32;
    let mut m = [0.0f32; G];
    let mut delta = [0.0f32; G];
    for &i in order {
        let i = i as usize;
        let (idx, val) = p.nonzeros(i, buf);
        margins::<G>(idx, val, w, &mut m);
        if p.bias.is_some() {
            let wb: &[f32; G] = w[d * G..d * G + G].try_into().unwrap();
            for c in 0..G {
                m[c] += bias * wb[c];
            }
        }
        let own = p.yi[i].wrapping_sub(p.first_class);
        let mut mask = masks[i];
        let mut bits = mask;
        let mut any = false;
        while bits != 0 {
            let c = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            let yc = if own == c { 1.0 } else { -1.0 };
            let a = &mut alpha[i * G + c];
            let st = &mut state[c];
            let g = yc * m[c] as f64 - 1.0 + *a * diag;
            let mut pg = 0.0;
            if *a == 0.0 {
                if g > st.pg_max_old && shrinking {
                    mask &= !(1u64 << c);
                    st.active -= 1;
                    continue;
                } else if g < 0.0 {
                    pg = g;
                }
            } else if *a == upper {
                if g < st.pg_min_old && shrinking {
                    mask &= !(1u64 << c);
                    st.active -= 1;
                    continue;
                } else if g > 0.0 {
                    pg = g;
                }
            } else {
                pg = g;
            }
            st.pg_max_new = st.pg_max_new.max(pg);
            st.pg_min_new = st.pg_min_new.min(pg);
            if pg.abs() > 1e-12 {
                let old = *a;
                *a = (old - g / qd[i]).max(0.0).min(upper);
                delta[c] = ((*a - old) * yc) as f32;
                any = true;
            }
        }
        masks[i] = mask;
        if any {
            update::<G>(idx, val, &delta, w);
            if p.bias.is_some() {
                let wb: &mut [f32; G] = (&mut w[d * G..d * G + G]).try_into().unwrap();
                for c in 0..G {
                    wb[c] += bias * delta[c];
                }
            }
            delta = [0.0; G];
        }
    }
}

fn solve_group<const G: usize>(
    p: &GroupProblem<'_>,
    cfg: &LinearSvmConfig,
    seed: u64,
) -> Vec<BinaryMachine> {
    let l = p.x.n_samples();
    let d = p.x.n_features();
    let k = p.n_classes;
    debug_assert!(k >= 1 && k <= G && G <= 64);
    let (diag, upper) = loss_terms(cfg.loss, cfg.c);
    let bias_sq = p.bias.map_or(0.0, |b| b * b);
    let qd: Vec<f64> = p.sq_norms.iter().map(|s| diag + s + bias_sq).collect();
    let all: u64 = if k == 64 { u64::MAX } else { (1u64 << k) - 1 };
    let mut w = vec![0.0f32; (d + 1) * G];
    let mut alpha = vec![0.0f64; l * G];
    let mut masks = vec![all; l];
    let fresh = ClassState {
        pg_max_old: f64::INFINITY,
        pg_min_old: f64::NEG_INFINITY,
        pg_max_new: f64::NEG_INFINITY,
        pg_min_new: f64::INFINITY,
        active: l,
        iterations: 0,
    };
    let mut state = [fresh; G];
    let mut running = all;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut order: Vec<u32> = Vec::with_capacity(l);
    let mut buf = RowBuf::default();
    while running != 0 {
        order.clear();
        order.extend((0..l as u32).filter(|&i| masks[i as usize] != 0));
        for s in 0..order.len() {
            let j = rng.random_range(s..order.len());
            order.swap(s, j);
        }
        for st in state.iter_mut() {
            st.pg_max_new = f64::NEG_INFINITY;
            st.pg_min_new = f64::INFINITY;
        }
        epoch::<G>(
            p,
            &order,
            &mut w,
            &mut alpha,
            &mut masks,
            &mut state,
            &qd,
            diag,
            upper,
            cfg.shrinking,
            &mut buf,
        );
        let mut bits = running;
        while bits != 0 {
            let c = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            let st = &mut state[c];
            st.iterations += 1;
            let mut finished = false;
            if st.pg_max_new - st.pg_min_new <= cfg.tol {
                if st.active == l {
                    finished = true;
                } else {
                    // Converged on the shrunk problem: verify on the full one.
                    st.active = l;
                    st.pg_max_old = f64::INFINITY;
                    st.pg_min_old = f64::NEG_INFINITY;
                    for mk in masks.iter_mut() {
                        *mk |= 1u64 << c;
                    }
                }
            } else {
                st.pg_max_old = if st.pg_max_new <= 0.0 {
                    f64::INFINITY
                } else {
                    st.pg_max_new
                };
                st.pg_min_old = if st.pg_min_new >= 0.0 {
                    f64::NEG_INFINITY
                } else {
                    st.pg_min_new
                };
            }
            if finished || st.iterations >= cfg.max_iter {
                running &= !(1u64 << c);
                for mk in masks.iter_mut() {
                    *mk &= !(1u64 << c);
                }
            }
        }
    }
    finish::<G>(p, &alpha, &state[..k], diag)
}

/// Exact f64 `w_c = Σ_i α_ic y_ic x_i` (bias weight last), dual objectives, supports.
fn finish<const G: usize>(
    p: &GroupProblem<'_>,
    alpha: &[f64],
    state: &[ClassState],
    diag: f64,
) -> Vec<BinaryMachine> {
    let l = p.x.n_samples();
    let d = p.x.n_features();
    let k = state.len();
    let w_len = d + usize::from(p.bias.is_some());
    let mut wt = vec![0.0f64; (d + 1) * G];
    primal::<G>(p, alpha, &mut wt);
    (0..k)
        .map(|c| {
            let w: Vec<f64> = (0..w_len).map(|j| wt[j * G + c]).collect();
            let a: Vec<f64> = (0..l).map(|i| alpha[i * G + c]).collect();
            BinaryMachine {
                dual_objective: dual_objective_from_w(&w, &a, diag),
                iterations: state[c].iterations,
                n_support: a.iter().filter(|&&v| v > 0.0).count(),
                w,
            }
        })
        .collect()
}

matrix::simd_dispatch! {
    fn primal<const G: usize>(p: &GroupProblem<'_>, alpha: &[f64], wt: &mut [f64]) = primal_generic;
}

/// `wt[j][c] = Σ_i α_ic y_ic x_ij` (row `d`: the bias feature), in f64, for the
/// classes `8b..8b+8` of each block `b` in turn, so that one block's
/// `(d + 1) × 8` accumulator (1.4 MB at d = 21,504) stays in L2.
#[inline(always)]
fn primal_generic<const G: usize>(p: &GroupProblem<'_>, alpha: &[f64], wt: &mut [f64]) {
    const B: usize = 8;
    let d = p.x.n_features();
    let mut block = vec![0.0f64; (d + 1) * B];
    let mut buf = RowBuf::default();
    for b in 0..G / B {
        block.fill(0.0);
        let mut coef = [0.0f64; B];
        for i in 0..p.x.n_samples() {
            let a: &[f64; B] = alpha[i * G + b * B..i * G + b * B + B].try_into().unwrap();
            if a.iter().all(|&v| v == 0.0) {
                continue;
            }
            let own = p.yi[i].wrapping_sub(p.first_class + b * B);
            for c in 0..B {
                coef[c] = if own == c { a[c] } else { -a[c] };
            }
            let mut add = |j: usize, v: f64| {
                let wr: &mut [f64; B] = (&mut block[j * B..j * B + B]).try_into().unwrap();
                for c in 0..B {
                    wr[c] += v * coef[c];
                }
            };
            let (idx, val) = p.nonzeros(i, &mut buf);
            for (&j, &v) in idx.iter().zip(val) {
                add(j as usize, v as f64);
            }
            if let Some(bv) = p.bias {
                add(d, bv);
            }
        }
        for j in 0..=d {
            wt[j * G + b * B..j * G + b * B + B].copy_from_slice(&block[j * B..j * B + B]);
        }
    }
}
