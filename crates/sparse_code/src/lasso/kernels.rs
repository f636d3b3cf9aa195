//! The O(k) inner loop of the active-set solver — the update of the residual correlations
//! fused with the optimality scan — compiled for AVX-512/AVX2 when the CPU has them
//! (the one runtime dispatch of [`matrix::simd`]; the portable build targets baseline
//! x86-64, which has only SSE2).
//! Lanes are independent, so every variant computes bit-identical results.

const LANES: usize = 8;

#[inline(always)]
fn axpy_generic(c: &mut [f64], a: f64, g: &[f32]) {
    let n = c.len().min(g.len());
    let (c, g) = (&mut c[..n], &g[..n]);
    for (ci, &gi) in c.iter_mut().zip(g) {
        *ci -= a * gi as f64;
    }
}

/// `c_j ← c_j − Σ_t δ_t·G_{t,j}` for `j` in `range`, rows four at a time: the same
/// per-element operation order for any blocking of `range`, so results do not depend on it.
#[inline(always)]
fn update_range(c: &mut [f64], rows: &[&[f32]], deltas: &[f64], base: usize, len: usize) {
    let c = &mut c[base..base + len];
    let mut t = 0;
    while t + 4 <= rows.len() {
        let (r0, r1, r2, r3) = (
            &rows[t][base..base + len],
            &rows[t + 1][base..base + len],
            &rows[t + 2][base..base + len],
            &rows[t + 3][base..base + len],
        );
        let (a0, a1, a2, a3) = (deltas[t], deltas[t + 1], deltas[t + 2], deltas[t + 3]);
        for j in 0..len {
            c[j] -=
                (a0 * r0[j] as f64 + a1 * r1[j] as f64) + (a2 * r2[j] as f64 + a3 * r3[j] as f64);
        }
        t += 4;
    }
    while t < rows.len() {
        let (r0, a0) = (&rows[t][base..base + len], deltas[t]);
        for j in 0..len {
            c[j] -= a0 * r0[j] as f64;
        }
        t += 1;
    }
}

/// Applies `c ← c − Σ_t δ_t·G_{row t}` and scans the result, fused in one pass over `c`
/// (blocks of [`FUSE_BLOCK`] entries are updated while in L1, then scanned); returns
/// `(‖c‖_∞, best violation outside the working set, its index)`: `|c_j|` (`c_j` when
/// `signed`, i.e. `w ≥ 0`) maximised over `free_j = 1`.
#[inline(always)]
fn update_scan_generic(
    c: &mut [f64],
    free: &[f64],
    rows: &[&[f32]],
    deltas: &[f64],
    signed: bool,
) -> (f64, f64, usize) {
    let n = c.len().min(free.len());
    let (c, free) = (&mut c[..n], &free[..n]);
    let mut m_all = [0.0f64; LANES];
    let mut m_free = [0.0f64; LANES];
    let mut i_free = [usize::MAX; LANES];
    let full = n / FUSE_BLOCK * FUSE_BLOCK;
    for base in (0..full).step_by(FUSE_BLOCK) {
        update_range(c, rows, deltas, base, FUSE_BLOCK);
        let (cb, fb) = (&c[base..base + FUSE_BLOCK], &free[base..base + FUSE_BLOCK]);
        for (q, (cq, fq)) in cb
            .chunks_exact(LANES)
            .zip(fb.chunks_exact(LANES))
            .enumerate()
        {
            for l in 0..LANES {
                let v = if signed { cq[l] } else { cq[l].abs() };
                m_all[l] = if v > m_all[l] { v } else { m_all[l] };
                let vf = v * fq[l];
                if vf > m_free[l] {
                    m_free[l] = vf;
                    i_free[l] = base + q * LANES + l;
                }
            }
        }
    }
    update_range(c, rows, deltas, full, n - full);
    for j in full..n {
        let v = if signed { c[j] } else { c[j].abs() };
        m_all[0] = m_all[0].max(v);
        if v * free[j] > m_free[0] {
            m_free[0] = v * free[j];
            i_free[0] = j;
        }
    }
    let cmax = m_all.iter().copied().fold(0.0, f64::max);
    // Lowest index among the lanes' maxima, so the choice does not depend on the lane width.
    let (mut best, mut arg) = (0.0f64, usize::MAX);
    for l in 0..LANES {
        if m_free[l] > best || (m_free[l] == best && i_free[l] < arg) {
            best = m_free[l];
            arg = i_free[l];
        }
    }
    (cmax, best, arg)
}

/// `Σ a_t b_t` of f32 vectors in f64, in `LANES` interleaved partial sums (a fixed order, so
/// every dispatch level gives the same result).
#[inline(always)]
fn dot_generic(a: &[f32], b: &[f32]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; LANES];
    for (ca, cb) in a.chunks_exact(LANES).zip(b.chunks_exact(LANES)) {
        for l in 0..LANES {
            acc[l] += ca[l] as f64 * cb[l] as f64;
        }
    }
    let tail = n / LANES * LANES;
    for t in tail..n {
        acc[0] += a[t] as f64 * b[t] as f64;
    }
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]))
}

/// Entries of `c` updated and scanned per fused block (a multiple of `LANES`).
const FUSE_BLOCK: usize = 64;

matrix::simd_dispatch! {
    /// `c ← c − a·g` (g in f32, accumulated in f64), for the CPU's best vector ISA
    /// ([`matrix::simd`]; every level rounds identically).
    pub(crate) fn axpy_sub(c: &mut [f64], a: f64, g: &[f32]) = axpy_generic;
}

matrix::simd_dispatch! {
    /// f64 dot product of two f32 vectors (see `dot_generic`).
    pub(crate) fn dot(a: &[f32], b: &[f32]) -> f64 = dot_generic;
}

matrix::simd_dispatch! {
    /// See `update_scan_generic`; with no rows it is a plain scan.
    pub(crate) fn update_scan(
        c: &mut [f64],
        free: &[f64],
        rows: &[&[f32]],
        deltas: &[f64],
        signed: bool,
    ) -> (f64, f64, usize) = update_scan_generic;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic pseudo-random values in [-1, 1).
    fn values(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
            })
            .collect()
    }

    #[test]
    fn fused_update_scan_matches_row_by_row_reference() {
        for (n, nrows) in [(1024, 9), (1000 + 3, 4), (70, 1), (5, 6), (64, 0)] {
            let g: Vec<Vec<f32>> = (0..nrows)
                .map(|r| values(n, r as u64).iter().map(|&v| v as f32).collect())
                .collect();
            let rows: Vec<&[f32]> = g.iter().map(|r| r.as_slice()).collect();
            let deltas = values(nrows, 99);
            let c0 = values(n, 7);
            let mut free = vec![1.0; n];
            free[n / 2] = 0.0;
            for signed in [false, true] {
                let mut c = c0.clone();
                let (cmax, best, arg) = update_scan(&mut c, &free, &rows, &deltas, signed);
                let mut r = c0.clone();
                for (row, &dl) in rows.iter().zip(&deltas) {
                    for (rj, &gj) in r.iter_mut().zip(row.iter()) {
                        *rj -= dl * gj as f64;
                    }
                }
                let key = |v: f64| if signed { v } else { v.abs() };
                let (mut rbest, mut rarg) = (0.0, usize::MAX);
                for j in 0..n {
                    assert!(
                        (c[j] - r[j]).abs() <= 1e-12,
                        "n {n} j {j}: {} vs {}",
                        c[j],
                        r[j]
                    );
                    if free[j] == 1.0 && key(r[j]) > rbest {
                        (rbest, rarg) = (key(r[j]), j);
                    }
                }
                let rmax = r.iter().map(|&v| key(v)).fold(0.0, f64::max);
                assert!((cmax - rmax).abs() <= 1e-12 && (best - rbest).abs() <= 1e-12);
                assert_eq!(arg, rarg, "n {n} signed {signed}");
            }
        }
    }

    #[test]
    fn dot_matches_sequential_sum() {
        for n in [0, 1, 7, 8, 128, 131] {
            let a: Vec<f32> = values(n, 1).iter().map(|&v| v as f32).collect();
            let b: Vec<f32> = values(n, 2).iter().map(|&v| v as f32).collect();
            let r: f64 = a.iter().zip(&b).map(|(&x, &y)| x as f64 * y as f64).sum();
            assert!((dot(&a, &b) - r).abs() <= 1e-13, "n {n}");
            assert_eq!(dot(&a, &b), dot_generic(&a, &b));
        }
    }
}
