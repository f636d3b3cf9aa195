//! Small dense kernels. Several independent accumulators let the compiler vectorise
//! the reductions; sums are carried in f64 so long (21·k-dimensional) rows keep
//! the precision the dual solvers' stopping rules need.

/// `Σ x_i y_i` of two f32 rows, products in f32 lanes, partial sums flushed to f64
/// every block so rounding error stays ~1e-7 relative regardless of length.
#[inline]
pub(crate) fn dot_f32(x: &[f32], y: &[f32]) -> f64 {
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
