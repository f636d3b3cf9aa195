//! Gaussian pre-smoothing with `vl_imsmooth_f` semantics (VLFeat 0.9.21 `imopv.c`): a sampled
//! Gaussian of half-width `ceil(3σ)`, normalised to unit sum in float32, applied separably
//! (columns, then rows) with replicate ("continuity") padding.

use crate::error::{Error, Result};

/// `_vl_new_gaussian_fitler_f`: taps `g_i = exp(−½ (i/σ)²)` (double, stored as float), divided
/// by their float32 sum accumulated from the centre outwards.
fn gaussian_filter(sigma: f64) -> Vec<f32> {
    let half = (sigma * 3.0).ceil() as usize;
    let mut filter = vec![0.0f32; 2 * half + 1];
    filter[half] = 1.0;
    let mut mass = 1.0f32;
    for i in 1..=half {
        let x = i as f64 / sigma;
        let g = (-0.5 * x * x).exp();
        // `mass += g + g` with float `mass` and double `g`: the sum is done in double.
        mass = (mass as f64 + (g + g)) as f32;
        filter[half - i] = g as f32;
        filter[half + i] = g as f32;
    }
    for f in filter.iter_mut() {
        *f /= mass;
    }
    filter
}

/// Smooths `image` (row-major `width × height`) by an isotropic Gaussian of `sigma` pixels.
pub fn smooth(image: &[f32], width: usize, height: usize, sigma: f32) -> Result<Vec<f32>> {
    if width == 0 || height == 0 {
        return Err(Error::EmptyImage { width, height });
    }
    if image.len() != width * height {
        return Err(Error::SizeMismatch {
            what: "image",
            len: image.len(),
            width,
            height,
            expected: width * height,
        });
    }
    if !(sigma.is_finite() && sigma > 0.0) {
        return Err(Error::invalid("sigma", sigma, "finite and > 0"));
    }
    Ok(smooth_unchecked(image, width, height, sigma))
}

/// [`smooth`] for validated inputs.
pub(crate) fn smooth_unchecked(image: &[f32], width: usize, height: usize, sigma: f32) -> Vec<f32> {
    let filter = gaussian_filter(sigma as f64);
    let half = (filter.len() - 1) / 2;
    let taps = filter.len();
    // Column pass, whole rows at a time; each output accumulates taps in `vl_imconvcol_vf` order.
    let mut columns = vec![0.0f32; width * height];
    for y in 0..height {
        let acc = &mut columns[y * width..(y + 1) * width];
        for j in 0..taps {
            let r =
                (y as isize - half as isize + j as isize).clamp(0, height as isize - 1) as usize;
            let c = filter[taps - 1 - j];
            for (a, &v) in acc.iter_mut().zip(&image[r * width..(r + 1) * width]) {
                *a += v * c;
            }
        }
    }
    let mut out = vec![0.0f32; width * height];
    for y in 0..height {
        let src = &columns[y * width..(y + 1) * width];
        let dst = &mut out[y * width..(y + 1) * width];
        for (x, d) in dst.iter_mut().enumerate() {
            let mut acc = 0.0f32;
            for j in 0..taps {
                let col =
                    (x as isize - half as isize + j as isize).clamp(0, width as isize - 1) as usize;
                acc += src[col] * filter[taps - 1 - j];
            }
            *d = acc;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn filter_has_unit_mass_and_3_sigma_support() {
        let f = gaussian_filter(1.5);
        assert_eq!(f.len(), 2 * 5 + 1);
        let s: f32 = f.iter().sum();
        assert!((s - 1.0).abs() < 1e-6);
    }

    #[test]
    fn smoothing_preserves_constants_and_mean_of_linear_ramp() {
        let (w, h) = (17, 13);
        let img: Vec<f32> = (0..w * h).map(|i| 0.25 + 0.0 * i as f32).collect();
        let s = smooth(&img, w, h, 2.0).unwrap();
        assert!(s.iter().all(|&v| (v - 0.25).abs() < 1e-6));
        // A linear ramp is reproduced away from the border (symmetric kernel).
        let ramp: Vec<f32> = (0..w * h).map(|i| (i % w) as f32).collect();
        let s = smooth(&ramp, w, h, 1.0).unwrap();
        assert!(smooth(&ramp, w, h, 0.0).is_err());
        assert!(smooth(&ramp[1..], w, h, 1.0).is_err());
        assert!((s[6 * w + 8] - 8.0).abs() < 1e-4);
    }
}
