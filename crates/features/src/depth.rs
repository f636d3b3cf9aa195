//! Depth crop → intensity image for dense SIFT.
//!
//! The paper runs dense SIFT "over our depth images" cropped around the garment; SIFT needs an
//! intensity image, so metric depth within the object mask is mapped to [0, 1] with *near =
//! bright*. Which mapping is used changes every descriptor downstream, so several are offered
//! (to be compared once the classifier exists):
//!
//! * [`DepthMapping::MinMax`]: `I = (d_max − d) / (d_max − d_min)` over the valid on-object
//!   pixels. Uses the full intensity range for every view (scale-free, but the gradient
//!   magnitudes change with the garment's depth extent).
//! * [`DepthMapping::MedianCentred`]: `I = clamp(½ + (d_med − d) / range, 0, 1)`. A fixed metric
//!   slope (1/range per metre), centred on the median on-object depth, so fold depths map to
//!   the same contrasts in every view.
//! * [`DepthMapping::FixedRange`]: `I = clamp((far − d) / (far − near), 0, 1)`, absolute depth.
//!
//! Pixels: `NaN` or `d ≤ 0` is "no return". Background (mask = 0) becomes 0, i.e. as far as
//! the far end of the mapping, so the silhouette is an edge like the garment's outline against
//! a distant background. Holes *inside* the mask are filled by breadth-first diffusion: each
//! hole pixel, layer by layer from the valid region, takes the mean of its already-filled
//! on-object 4-neighbours (no spurious edges at missing returns). Mask components without any
//! valid depth become background.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// How on-object metric depth becomes intensity (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub enum DepthMapping {
    /// Nearest valid on-object point → 1, farthest → 0, linear in between.
    #[default]
    MinMax,
    /// `½ + (median − d) / range_m`, clamped to [0, 1]; `range_m` in metres.
    MedianCentred { range_m: f32 },
    /// `(far_m − d) / (far_m − near_m)`, clamped to [0, 1]; metres.
    FixedRange { near_m: f32, far_m: f32 },
}

/// Maps a depth crop (metres, row-major, `NaN` = no return) and its object mask (nonzero =
/// object) to an intensity image in [0, 1] of the same size.
pub fn depth_to_intensity(
    depth: &[f32],
    mask: &[u8],
    width: usize,
    height: usize,
    mapping: DepthMapping,
) -> Result<Vec<f32>> {
    if width == 0 || height == 0 {
        return Err(Error::EmptyImage { width, height });
    }
    let n = width * height;
    for (what, len) in [("depth", depth.len()), ("mask", mask.len())] {
        if len != n {
            return Err(Error::SizeMismatch {
                what,
                len,
                width,
                height,
                expected: n,
            });
        }
    }
    if let Some(i) = depth.iter().position(|d| d.is_infinite()) {
        return Err(Error::NonFinite {
            what: "depth",
            x: i % width,
            y: i / width,
            value: depth[i],
        });
    }
    match mapping {
        DepthMapping::MinMax => {}
        DepthMapping::MedianCentred { range_m } => {
            if !(range_m.is_finite() && range_m > 0.0) {
                return Err(Error::invalid(
                    "MedianCentred.range_m",
                    range_m,
                    "finite and > 0",
                ));
            }
        }
        DepthMapping::FixedRange { near_m, far_m } => {
            if !(near_m.is_finite() && far_m.is_finite() && near_m < far_m) {
                return Err(Error::invalid(
                    "FixedRange (near_m, far_m)",
                    format!("({near_m}, {far_m})"),
                    "finite with near_m < far_m",
                ));
            }
        }
    }
    let valid = |i: usize| mask[i] != 0 && depth[i] > 0.0; // false for NaN
    let on_object: Vec<f32> = (0..n).filter(|&i| valid(i)).map(|i| depth[i]).collect();
    if on_object.is_empty() {
        return Err(Error::EmptyObject {
            masked: mask.iter().filter(|&&m| m != 0).count(),
        });
    }
    let map: Box<dyn Fn(f32) -> f32> = match mapping {
        DepthMapping::MinMax => {
            let (lo, hi) = on_object
                .iter()
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &d| {
                    (lo.min(d), hi.max(d))
                });
            if hi > lo {
                Box::new(move |d| (hi - d) / (hi - lo))
            } else {
                Box::new(|_| 1.0)
            }
        }
        DepthMapping::MedianCentred { range_m } => {
            let mut v = on_object.clone();
            let mid = v.len() / 2;
            let (_, &mut m, _) = v.select_nth_unstable_by(mid, f32::total_cmp);
            Box::new(move |d| (0.5 + (m - d) / range_m).clamp(0.0, 1.0))
        }
        DepthMapping::FixedRange { near_m, far_m } => {
            Box::new(move |d| ((far_m - d) / (far_m - near_m)).clamp(0.0, 1.0))
        }
    };

    let mut out = vec![0.0f32; n];
    let mut filled = vec![false; n];
    for i in 0..n {
        if valid(i) {
            out[i] = map(depth[i]);
            filled[i] = true;
        }
    }
    diffuse_into_holes(&mut out, &mut filled, mask, width, height);
    Ok(out)
}

/// Fills the masked pixels without a reading (`filled` false) from their filled 4-neighbours,
/// layer by layer inwards: each pixel of a layer takes the mean of its neighbours filled in
/// earlier layers.
fn diffuse_into_holes(
    out: &mut [f32],
    filled: &mut [bool],
    mask: &[u8],
    width: usize,
    height: usize,
) {
    let n = out.len();
    let mut frontier = Vec::new();
    for i in 0..n {
        if mask[i] != 0 && !filled[i] && neighbours4(i, width, height).any(|j| filled[j]) {
            frontier.push(i);
        }
    }
    // Layer-synchronous diffusion: values of a layer depend only on earlier layers, so the
    // result does not depend on scan order.
    while !frontier.is_empty() {
        let values: Vec<f32> = frontier
            .iter()
            .map(|&i| {
                let (s, c) = neighbours4(i, width, height)
                    .filter(|&j| filled[j])
                    .fold((0.0f32, 0u32), |(s, c), j| (s + out[j], c + 1));
                s / c as f32
            })
            .collect();
        for (&i, v) in frontier.iter().zip(values) {
            out[i] = v;
            filled[i] = true;
        }
        let mut next: Vec<usize> = frontier
            .iter()
            .flat_map(|&i| neighbours4(i, width, height))
            .filter(|&j| mask[j] != 0 && !filled[j])
            .collect();
        next.sort_unstable();
        next.dedup();
        frontier = next;
    }
}

/// The 4-connected neighbours of pixel `i` in a `width × height` image (row-major), the
/// pixel grid's connectivity wherever a mask is grown or eroded.
pub fn neighbours4(i: usize, width: usize, height: usize) -> impl Iterator<Item = usize> {
    let (x, y) = (i % width, i / width);
    [
        (x > 0).then(|| i - 1),
        (x + 1 < width).then(|| i + 1),
        (y > 0).then(|| i - width),
        (y + 1 < height).then(|| i + width),
    ]
    .into_iter()
    .flatten()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_max_maps_near_to_one_and_background_to_zero() {
        // 3 × 2: depths 1.0, 1.5, 2.0 on the object, one background pixel, one hole.
        let depth = [1.0, 1.5, 2.0, 9.0, f32::NAN, 1.25];
        let mask = [1, 1, 1, 0, 1, 1];
        let i = depth_to_intensity(&depth, &mask, 3, 2, DepthMapping::MinMax).unwrap();
        assert_eq!(i[0], 1.0);
        assert_eq!(i[1], 0.5);
        assert_eq!(i[2], 0.0);
        assert_eq!(i[3], 0.0);
        assert_eq!(i[5], 0.75);
        // The hole at (1, 1) takes the mean of its filled on-object neighbours (1, 0) and (2, 1).
        assert!((i[4] - (0.5 + 0.75) / 2.0).abs() < 1e-6);
    }

    #[test]
    fn median_centred_has_fixed_metric_slope() {
        let depth = [1.0, 1.1, 1.2, 1.3, 1.4];
        let mask = [1; 5];
        let i = depth_to_intensity(
            &depth,
            &mask,
            5,
            1,
            DepthMapping::MedianCentred { range_m: 0.4 },
        )
        .unwrap();
        assert!((i[2] - 0.5).abs() < 1e-6);
        assert!((i[0] - 1.0).abs() < 1e-5);
        assert!((i[1] - 0.75).abs() < 1e-5);
        assert!((i[4] - 0.0).abs() < 1e-5);
    }

    #[test]
    fn bad_inputs() {
        let m = DepthMapping::MinMax;
        assert!(matches!(
            depth_to_intensity(&[1.0; 4], &[1; 3], 2, 2, m),
            Err(Error::SizeMismatch { what: "mask", .. })
        ));
        assert!(matches!(
            depth_to_intensity(&[1.0, f32::INFINITY, 1.0, 1.0], &[1; 4], 2, 2, m),
            Err(Error::NonFinite { x: 1, y: 0, .. })
        ));
        assert!(matches!(
            depth_to_intensity(&[f32::NAN; 4], &[1; 4], 2, 2, m),
            Err(Error::EmptyObject { masked: 4 })
        ));
        let e = depth_to_intensity(
            &[1.0; 4],
            &[1; 4],
            2,
            2,
            DepthMapping::MedianCentred { range_m: 0.0 },
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "MedianCentred.range_m = 0 must be finite and > 0"
        );
    }
}
