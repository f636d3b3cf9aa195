//! Small dense kernels. Several independent accumulators let the compiler vectorise
//! the reductions; sums are carried in f64 so long (21·k-dimensional) rows keep
//! the precision the dual solvers' stopping rules need.

/// `Σ x_i w_i` of an f32 row against f64 weights (AVX2 + FMA when the CPU has them;
/// the choice is fixed per machine, so results stay deterministic on it).
#[inline]
pub(crate) fn dot_f32_f64(x: &[f32], w: &[f64]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU supports the enabled features (checked just above).
            return unsafe { dot_f32_f64_avx2(x, w) };
        }
    }
    dot_f32_f64_generic(x, w)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn dot_f32_f64_avx2(x: &[f32], w: &[f64]) -> f64 {
    dot_f32_f64_generic(x, w)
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

/// `w += a x`.
#[inline]
pub(crate) fn axpy_f32_f64(a: f64, x: &[f32], w: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU supports the enabled features (checked just above).
            return unsafe { axpy_avx2(a, x, w) };
        }
    }
    axpy_generic(a, x, w)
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

/// `Σ x_i y_i` of two f32 rows, products in f32 lanes, partial sums flushed to f64
/// every block so rounding error stays ~1e-7 relative regardless of length.
#[inline]
pub(crate) fn dot_f32(x: &[f32], y: &[f32]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU supports the enabled features (checked just above).
            return unsafe { dot_f32_avx2(x, y) };
        }
    }
    dot_f32_generic(x, y)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn dot_f32_avx2(x: &[f32], y: &[f32]) -> f64 {
    dot_f32_generic(x, y)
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
        let mut s = 0.0f64;
        for v in acc {
            s += v as f64;
        }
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
