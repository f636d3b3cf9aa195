//! The O(k) inner loop of the active-set solver — the update of the residual correlations
//! fused with the optimality scan — compiled for AVX-512/AVX2 when the CPU has them
//! (runtime detection; the portable build targets baseline x86-64, which has only SSE2).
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

/// Applies `c ← c − Σ_t δ_t·G_{row t}` and scans the result in one pass over `c`; returns
/// `(‖c‖_∞, best violation outside the working set, its index)` as `scan_generic` does.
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
    // Rows four at a time: one pass over c per four rank-one updates, bounds checks hoisted.
    let mut t = 0;
    while t + 4 <= rows.len() {
        let (r0, r1, r2, r3) = (
            &rows[t][..n],
            &rows[t + 1][..n],
            &rows[t + 2][..n],
            &rows[t + 3][..n],
        );
        let (a0, a1, a2, a3) = (deltas[t], deltas[t + 1], deltas[t + 2], deltas[t + 3]);
        for j in 0..n {
            c[j] -=
                (a0 * r0[j] as f64 + a1 * r1[j] as f64) + (a2 * r2[j] as f64 + a3 * r3[j] as f64);
        }
        t += 4;
    }
    while t < rows.len() {
        let (r0, a0) = (&rows[t][..n], deltas[t]);
        for j in 0..n {
            c[j] -= a0 * r0[j] as f64;
        }
        t += 1;
    }
    let mut m_all = [0.0f64; LANES];
    let mut m_free = [0.0f64; LANES];
    let mut i_free = [usize::MAX; LANES];
    let blocks = n / LANES;
    for (b, (cb, fb)) in c
        .chunks_exact(LANES)
        .zip(free.chunks_exact(LANES))
        .enumerate()
    {
        for l in 0..LANES {
            let v = if signed { cb[l] } else { cb[l].abs() };
            m_all[l] = if v > m_all[l] { v } else { m_all[l] };
            let vf = v * fb[l];
            if vf > m_free[l] {
                m_free[l] = vf;
                i_free[l] = b * LANES + l;
            }
        }
    }
    for j in blocks * LANES..n {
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

#[cfg(target_arch = "x86_64")]
mod x86 {
    #[target_feature(enable = "avx512f")]
    pub unsafe fn axpy_512(c: &mut [f64], a: f64, g: &[f32]) {
        super::axpy_generic(c, a, g)
    }
    #[target_feature(enable = "avx2")]
    pub unsafe fn axpy_avx2(c: &mut [f64], a: f64, g: &[f32]) {
        super::axpy_generic(c, a, g)
    }
    #[target_feature(enable = "avx512f")]
    pub unsafe fn update_scan_512(
        c: &mut [f64],
        free: &[f64],
        rows: &[&[f32]],
        deltas: &[f64],
        signed: bool,
    ) -> (f64, f64, usize) {
        super::update_scan_generic(c, free, rows, deltas, signed)
    }
    #[target_feature(enable = "avx2")]
    pub unsafe fn update_scan_avx2(
        c: &mut [f64],
        free: &[f64],
        rows: &[&[f32]],
        deltas: &[f64],
        signed: bool,
    ) -> (f64, f64, usize) {
        super::update_scan_generic(c, free, rows, deltas, signed)
    }
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Level {
    Avx512,
    Avx2,
    Base,
}

fn level() -> Level {
    static LEVEL: std::sync::OnceLock<Level> = std::sync::OnceLock::new();
    *LEVEL.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                return Level::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                return Level::Avx2;
            }
        }
        Level::Base
    })
}

/// `c ← c − a·g` (g in f32, accumulated in f64). FMA contraction is not enabled, so all
/// dispatch levels round identically.
#[inline]
pub(crate) fn axpy_sub(c: &mut [f64], a: f64, g: &[f32]) {
    match level() {
        // SAFETY: the features were detected at runtime.
        #[cfg(target_arch = "x86_64")]
        Level::Avx512 => unsafe { x86::axpy_512(c, a, g) },
        #[cfg(target_arch = "x86_64")]
        Level::Avx2 => unsafe { x86::axpy_avx2(c, a, g) },
        _ => axpy_generic(c, a, g),
    }
}

/// See `update_scan_generic`; with no rows it is a plain scan.
#[inline]
pub(crate) fn update_scan(
    c: &mut [f64],
    free: &[f64],
    rows: &[&[f32]],
    deltas: &[f64],
    signed: bool,
) -> (f64, f64, usize) {
    match level() {
        // SAFETY: the features were detected at runtime.
        #[cfg(target_arch = "x86_64")]
        Level::Avx512 => unsafe { x86::update_scan_512(c, free, rows, deltas, signed) },
        #[cfg(target_arch = "x86_64")]
        Level::Avx2 => unsafe { x86::update_scan_avx2(c, free, rows, deltas, signed) },
        _ => update_scan_generic(c, free, rows, deltas, signed),
    }
}
