//! Small dense kernels. Several independent accumulators let the compiler vectorise
//! the reductions; sums are carried in f64 so long (21·k-dimensional) rows keep
//! the precision the dual solvers' stopping rules need. The AVX2 + FMA variants are
//! chosen by the one runtime dispatch of [`matrix::simd`] (on AVX2 and AVX-512 CPUs).

matrix::simd_dispatch! {
    /// `Σ x_i w_i` of an f32 row against f64 weights (AVX2 + FMA when the CPU has them;
    /// the choice is fixed per machine, so results stay deterministic on it).
    pub(crate) fn dot_f32_f64(x: &[f32], w: &[f64]) -> f64 = dot_f32_f64_generic;
    avx2 = dot_f32_f64_avx2;
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn dot_f32_f64_avx2(x: &[f32], w: &[f64]) -> f64 {
    use std::arch::x86_64::*;
    let n = x.len().min(w.len());
    let (xp, wp) = (x.as_ptr(), w.as_ptr());
    let mut i = 0;
    // SAFETY (all loads): i + 8 ≤ n for both slices.
    let (mut a0, mut a1) = (_mm256_setzero_pd(), _mm256_setzero_pd());
    while i + 8 <= n {
        unsafe {
            let x0 = _mm256_cvtps_pd(_mm_loadu_ps(xp.add(i)));
            let x1 = _mm256_cvtps_pd(_mm_loadu_ps(xp.add(i + 4)));
            a0 = _mm256_fmadd_pd(x0, _mm256_loadu_pd(wp.add(i)), a0);
            a1 = _mm256_fmadd_pd(x1, _mm256_loadu_pd(wp.add(i + 4)), a1);
        }
        i += 8;
    }
    let v = _mm256_add_pd(a0, a1);
    let v2 = _mm_add_pd(_mm256_castpd256_pd128(v), _mm256_extractf128_pd(v, 1));
    let mut s = _mm_cvtsd_f64(_mm_add_sd(v2, _mm_unpackhi_pd(v2, v2)));
    while i < n {
        s += x[i] as f64 * w[i];
        i += 1;
    }
    s
}

#[inline(always)]
fn dot_f32_f64_generic(x: &[f32], w: &[f64]) -> f64 {
    debug_assert_eq!(x.len(), w.len());
    let mut acc = [0.0f64; 8];
    let xc = x.chunks_exact(8);
    let wc = w.chunks_exact(8);
    let (xr, wr) = (xc.remainder(), wc.remainder());
    for (a, b) in xc.zip(wc) {
        for k in 0..8 {
            acc[k] += a[k] as f64 * b[k];
        }
    }
    let mut s = ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
    for (a, b) in xr.iter().zip(wr) {
        s += *a as f64 * *b;
    }
    s
}

matrix::simd_dispatch! {
    /// `w += a x`.
    pub(crate) fn axpy_f32_f64(a: f64, x: &[f32], w: &mut [f64]) = axpy_generic;
    avx2 = axpy_avx2;
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn axpy_avx2(a: f64, x: &[f32], w: &mut [f64]) {
    axpy_generic(a, x, w)
}

#[inline(always)]
fn axpy_generic(a: f64, x: &[f32], w: &mut [f64]) {
    debug_assert_eq!(x.len(), w.len());
    for (wi, xi) in w.iter_mut().zip(x) {
        *wi += a * *xi as f64;
    }
}

matrix::simd_dispatch! {
    /// `Σ x_i y_i` of two f32 rows, products in f32 lanes, partial sums flushed to f64
    /// every block so rounding error stays ~1e-7 relative regardless of length.
    pub(crate) fn dot_f32(x: &[f32], y: &[f32]) -> f64 = dot_f32_generic;
    avx2 = dot_f32_avx2;
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn dot_f32_avx2(x: &[f32], y: &[f32]) -> f64 {
    use std::arch::x86_64::*;
    let n = x.len().min(y.len());
    let (xp, yp) = (x.as_ptr(), y.as_ptr());
    let mut total = 0.0f64;
    let mut i = 0;
    while i < n {
        // f32 partial sums over blocks of 256, flushed to f64 (as the generic path).
        let end = (i + 256).min(n);
        let (mut a0, mut a1) = (_mm256_setzero_ps(), _mm256_setzero_ps());
        while i + 16 <= end {
            // SAFETY: i + 16 ≤ end ≤ n for both slices.
            unsafe {
                a0 = _mm256_fmadd_ps(_mm256_loadu_ps(xp.add(i)), _mm256_loadu_ps(yp.add(i)), a0);
                a1 = _mm256_fmadd_ps(
                    _mm256_loadu_ps(xp.add(i + 8)),
                    _mm256_loadu_ps(yp.add(i + 8)),
                    a1,
                );
            }
            i += 16;
        }
        let acc = _mm256_add_ps(a0, a1);
        let lo = _mm256_cvtps_pd(_mm256_castps256_ps128(acc));
        let hi = _mm256_cvtps_pd(_mm256_extractf128_ps(acc, 1));
        let v = _mm256_add_pd(lo, hi);
        let v2 = _mm_add_pd(_mm256_castpd256_pd128(v), _mm256_extractf128_pd(v, 1));
        let mut s = _mm_cvtsd_f64(_mm_add_sd(v2, _mm_unpackhi_pd(v2, v2)));
        while i < end {
            s += (x[i] * y[i]) as f64;
            i += 1;
        }
        total += s;
    }
    total
}

#[inline(always)]
fn dot_f32_generic(x: &[f32], y: &[f32]) -> f64 {
    debug_assert_eq!(x.len(), y.len());
    let mut total = 0.0f64;
    for (xb, yb) in x.chunks(256).zip(y.chunks(256)) {
        let mut acc = [0.0f32; 16];
        let xc = xb.chunks_exact(16);
        let yc = yb.chunks_exact(16);
        let (xr, yr) = (xc.remainder(), yc.remainder());
        for (a, b) in xc.zip(yc) {
            for k in 0..16 {
                acc[k] += a[k] * b[k];
            }
        }
        // Fold the two f32 vectors lane-wise, then a shallow f64 tree: a sequential
        // 16-term reduction would cost more than the products on short (64-d) rows.
        let mut h = [0.0f64; 8];
        for k in 0..8 {
            h[k] = acc[k] as f64 + acc[k + 8] as f64;
        }
        let mut s = ((h[0] + h[4]) + (h[1] + h[5])) + ((h[2] + h[6]) + (h[3] + h[7]));
        for (a, b) in xr.iter().zip(yr) {
            s += (*a * *b) as f64;
        }
        total += s;
    }
    total
}

/// `Σ x_i²`.
#[inline]
pub(crate) fn sq_norm_f32(x: &[f32]) -> f64 {
    dot_f32(x, x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simd_dots_match_f64_reference() {
        for n in [0usize, 1, 7, 16, 63, 64, 255, 256, 257, 1000, 21504] {
            let x: Vec<f32> = (0..n)
                .map(|i| ((i * 37 % 101) as f32 - 50.0) / 17.0)
                .collect();
            let y: Vec<f32> = (0..n)
                .map(|i| ((i * 53 % 97) as f32 - 48.0) / 13.0)
                .collect();
            let w: Vec<f64> = y.iter().map(|&v| v as f64 * 1.25).collect();
            let r: f64 = x.iter().zip(&y).map(|(a, b)| *a as f64 * *b as f64).sum();
            let rw: f64 = x.iter().zip(&w).map(|(a, b)| *a as f64 * b).sum();
            let scale = x
                .iter()
                .zip(&y)
                .map(|(a, b)| (*a as f64 * *b as f64).abs())
                .sum::<f64>()
                + 1e-30;
            assert!((dot_f32(&x, &y) - r).abs() <= 1e-6 * scale, "n = {n}");
            assert!(
                (dot_f32_f64(&x, &w) - rw).abs() <= 1e-12 * 1.25 * scale,
                "n = {n}"
            );
            let mut a = w.clone();
            axpy_f32_f64(0.5, &x, &mut a);
            for k in 0..n {
                assert_eq!(a[k], w[k] + 0.5 * x[k] as f64);
            }
        }
    }
}
