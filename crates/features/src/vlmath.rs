//! VLFeat's single-precision math helpers (`vl/mathop.h`, 0.9.21), reproduced operation by
//! operation. Dense SIFT's output depends on these approximations (the fast `atan2` has an error
//! of up to 6e-3 rad), so matching VLFeat's numbers requires the same approximations, not the
//! exact functions.

/// `VL_EPSILON_F`: added to norms before dividing, as VLFeat does.
pub(crate) const EPSILON_F: f32 = 1.192_092_9e-7;

/// `vl_fast_resqrt_f`: the bit-level initial guess followed by two Newton steps.
#[inline(always)]
pub(crate) fn fast_resqrt(x: f32) -> f32 {
    let xhalf = 0.5f32 * x;
    let i = x.to_bits() as i32;
    let i = 0x5f37_59df_i32.wrapping_sub(i >> 1);
    let mut y = f32::from_bits(i as u32);
    // C evaluates `xhalf*u.x*u.x` left to right.
    y *= 1.5f32 - xhalf * y * y;
    y *= 1.5f32 - xhalf * y * y;
    y
}

/// The smallest f32 not below the double 1e-8: for f32 `x`, `(x as f64) < 1e-8` ⇔
/// `x < SQRT_CUTOFF` (the f32 nearest to 1e-8 lies below it). Comparing in f32 keeps the
/// gradient loop in single-precision SIMD.
const SQRT_CUTOFF: f32 = f32::from_bits(0x322b_cc78);

/// `vl_fast_sqrt_f`: `x · resqrt(x)`, exactly zero below 1e-8 (C compares in double).
#[inline(always)]
pub(crate) fn fast_sqrt(x: f32) -> f32 {
    if x < SQRT_CUTOFF {
        0.0
    } else {
        x * fast_resqrt(x)
    }
}

/// `vl_fast_atan2_f`: a cubic approximation of `atan2(y, x)` in (-π, π].
#[inline(always)]
pub(crate) fn fast_atan2(y: f32, x: f32) -> f32 {
    const C3: f32 = 0.1821;
    const C1: f32 = 0.9675;
    let abs_y = y.abs() + EPSILON_F;
    let (r, mut angle) = if x >= 0.0 {
        (
            (x - abs_y) / (x + abs_y),
            (std::f64::consts::PI / 4.0) as f32,
        )
    } else {
        (
            (x + abs_y) / (abs_y - x),
            (3.0 * std::f64::consts::PI / 4.0) as f32,
        )
    };
    angle += (C3 * r * r - C1) * r;
    if y < 0.0 { -angle } else { angle }
}

/// `vl_mod_2pi_f`: brings an angle into [0, 2π]. VLFeat loops (`while (x > 2π) x -= 2π;
/// while (x < 0) x += 2π`); for the inputs that occur here, `fast_atan2`'s range
/// [−π − 1e-6, π + 1e-6], each loop runs at most once, so the branch-free form below performs
/// the same float operations (and lets the gradient loop vectorise). Exact for x ∈ (−2π, 4π].
#[inline(always)]
pub(crate) fn mod_2pi(x: f32) -> f32 {
    let two_pi = (2.0 * std::f64::consts::PI) as f32;
    // NaN (gradients of near-f32::MAX intensities overflow) passes through, as in VLFeat.
    debug_assert!(
        x.is_nan() || (x > -two_pi && x <= 2.0 * two_pi),
        "mod_2pi({x}) outside its exact range"
    );
    if x > two_pi {
        x - two_pi
    } else if x < 0.0 {
        x + two_pi
    } else {
        x
    }
}

/// `vl_floor_f`: truncation towards zero, corrected for negative non-integers.
#[inline(always)]
pub(crate) fn floor_i(x: f32) -> i64 {
    let xi = x as i64;
    if x >= 0.0 || xi as f32 == x {
        xi
    } else {
        xi - 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sqrt_cutoff_equals_the_double_comparison() {
        assert!((SQRT_CUTOFF as f64) >= 1e-8);
        assert!((f32::from_bits(SQRT_CUTOFF.to_bits() - 1) as f64) < 1e-8);
        for bits in SQRT_CUTOFF.to_bits() - 1000..SQRT_CUTOFF.to_bits() + 1000 {
            let x = f32::from_bits(bits);
            assert_eq!((x as f64) < 1e-8, x < SQRT_CUTOFF, "{x:e}");
        }
    }

    #[test]
    fn fast_sqrt_is_close_to_sqrt() {
        for &x in &[1e-6f32, 0.01, 0.5, 1.0, 2.0, 123.456, 1e6] {
            let rel = (fast_sqrt(x) - x.sqrt()).abs() / x.sqrt();
            assert!(rel < 5e-6, "x = {x}: rel err {rel}");
        }
        assert_eq!(fast_sqrt(5e-9), 0.0);
    }

    #[test]
    fn fast_atan2_within_documented_error() {
        // VLFeat documents a maximum error of 0.0061 rad.
        for i in 0..360 {
            let t = (i as f32).to_radians() - std::f32::consts::PI + 1e-3;
            let (y, x) = (t.sin(), t.cos());
            let e = (fast_atan2(y, x) - y.atan2(x)).abs();
            assert!(e < 0.0062, "angle {t}: err {e}");
        }
    }

    #[test]
    fn floor_and_mod() {
        assert_eq!(floor_i(-0.5), -1);
        assert_eq!(floor_i(-2.0), -2);
        assert_eq!(floor_i(2.7), 2);
        let m = mod_2pi(-0.1);
        assert!((m - (2.0 * std::f32::consts::PI - 0.1)).abs() < 1e-6);
    }
}
