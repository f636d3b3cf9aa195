//! One runtime SIMD dispatch for the dense kernels of the coding and SVM stages and the
//! reference rasterizer.
//!
//! The portable build targets baseline x86-64 (SSE2 only), so a kernel that should use
//! AVX2 or AVX-512 is compiled a second and third time with those target features enabled
//! and chosen at run time. The CPU is asked once ([`level`], cached); [`simd_dispatch!`](crate::simd_dispatch)
//! writes the per-level copies and the choice, so a kernel crate holds only the portable
//! body (and, where it has one, a hand-written AVX2 variant).
//!
//! Determinism: Rust never contracts `a·b + c` into a fused multiply-add on its own, so the
//! per-level copies of one portable body execute the same IEEE operations in the same order
//! and give bit-identical results; only a hand-written variant that calls FMA intrinsics
//! rounds differently, and it is chosen on the same machines as before this module existed
//! (AVX2 and FMA both present), so a machine's results do not change.

/// The vector ISA a kernel may use on this CPU, in increasing order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    /// Baseline x86-64 (SSE2), or another architecture.
    Base,
    /// AVX2 and FMA.
    Avx2,
    /// AVX-512F and AVX-512VL (the 256-bit forms the renderer uses), with AVX2 and FMA
    /// (every AVX-512 CPU has both).
    Avx512,
}

/// The best [`Level`] of this CPU, detected on the first call and cached.
pub fn level() -> Level {
    static LEVEL: std::sync::OnceLock<Level> = std::sync::OnceLock::new();
    *LEVEL.get_or_init(detect)
}

fn detect() -> Level {
    #[cfg(target_arch = "x86_64")]
    {
        let avx2 = std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma");
        if avx2
            && std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512vl")
        {
            return Level::Avx512;
        }
        if avx2 {
            return Level::Avx2;
        }
    }
    Level::Base
}

/// Defines `fn name(args) -> ret` that runs the portable `body` compiled for the best
/// [`Level`] of the CPU (AVX-512F, AVX2, or baseline).
///
/// ```
/// #[inline(always)]
/// fn sum_generic(x: &[f64]) -> f64 {
///     x.iter().sum()
/// }
/// matrix::simd_dispatch! {
///     /// `Σ x_i`, sequential.
///     pub fn sum(x: &[f64]) -> f64 = sum_generic;
/// }
/// assert_eq!(sum(&[1.0, 2.0, 3.5]), 6.5);
/// ```
///
/// Const generic parameters are passed through (`fn epoch<const G: usize>(…) = epoch_generic;`).
/// With `avx2 = variant;` after the body, a hand-written `unsafe fn variant(args) -> ret`
/// marked `#[target_feature(enable = "avx2,fma")]` replaces the compiled copies on AVX2 and
/// AVX-512 CPUs. The body should be `#[inline(always)]` so that each copy is compiled with
/// its level's features.
#[macro_export]
macro_rules! simd_dispatch {
    (
        $(#[$meta:meta])*
        $vis:vis fn $name:ident $(<$(const $g:ident: usize),*>)?
            ($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? = $body:ident;
    ) => {
        $(#[$meta])*
        #[inline]
        #[allow(clippy::too_many_arguments)]
        $vis fn $name $(<$(const $g: usize),*>)? ($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,avx2,fma")]
                #[allow(clippy::too_many_arguments)]
                unsafe fn level_avx512 $(<$(const $g: usize),*>)? ($($arg: $ty),*) $(-> $ret)? {
                    $body $(::<$($g),*>)? ($($arg),*)
                }
                #[target_feature(enable = "avx2,fma")]
                #[allow(clippy::too_many_arguments)]
                unsafe fn level_avx2 $(<$(const $g: usize),*>)? ($($arg: $ty),*) $(-> $ret)? {
                    $body $(::<$($g),*>)? ($($arg),*)
                }
                match $crate::simd::level() {
                    // SAFETY: the CPU has the enabled features (detected at run time).
                    $crate::simd::Level::Avx512 => {
                        return unsafe { level_avx512 $(::<$($g),*>)? ($($arg),*) };
                    }
                    // SAFETY: as above.
                    $crate::simd::Level::Avx2 => {
                        return unsafe { level_avx2 $(::<$($g),*>)? ($($arg),*) };
                    }
                    $crate::simd::Level::Base => {}
                }
            }
            $body $(::<$($g),*>)? ($($arg),*)
        }
    };
    (
        $(#[$meta:meta])*
        $vis:vis fn $name:ident ($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? = $body:ident;
        avx2 = $avx2:ident;
    ) => {
        $(#[$meta])*
        #[inline]
        $vis fn $name ($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            {
                if $crate::simd::level() >= $crate::simd::Level::Avx2 {
                    // SAFETY: the CPU has AVX2 and FMA (detected at run time).
                    return unsafe { $avx2($($arg),*) };
                }
            }
            $body($($arg),*)
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[inline(always)]
    fn dot_generic<const L: usize>(a: &[f32], b: &[f32]) -> f64 {
        let mut acc = [0.0f64; L];
        for (ca, cb) in a.chunks_exact(L).zip(b.chunks_exact(L)) {
            for l in 0..L {
                acc[l] += ca[l] as f64 * cb[l] as f64;
            }
        }
        acc.iter().sum()
    }

    crate::simd_dispatch! {
        fn dot<const L: usize>(a: &[f32], b: &[f32]) -> f64 = dot_generic;
    }

    #[test]
    fn every_level_gives_the_portable_bits() {
        let a: Vec<f32> = (0..64).map(|i| (i as f32 * 0.37).sin()).collect();
        let b: Vec<f32> = (0..64).map(|i| (i as f32 * 0.11).cos()).collect();
        assert_eq!(
            dot::<8>(&a, &b).to_bits(),
            dot_generic::<8>(&a, &b).to_bits()
        );
        // The detection is cached: the same answer every time.
        assert_eq!(level(), level());
        assert!(Level::Base < Level::Avx2 && Level::Avx2 < Level::Avx512);
    }
}
