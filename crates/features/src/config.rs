//! The stage's single configuration struct.

use serde::{Deserialize, Serialize};

use crate::depth::DepthMapping;
use crate::error::{Error, Result};

/// Multi-scale extraction as `vl_phow` does it (VLFeat `toolbox/sift/vl_phow.m`).
///
/// For every bin size `s` in `sizes` the image is pre-smoothed by a Gaussian of
/// σ = `s / magnif`, dense SIFT runs with `bin_size = s`, and the lower bounds are shifted by
/// `floor(1.5 · (max(sizes) − s))` so that all scales share the same frame centres. Descriptors
/// whose mass ("norm") is below `contrast_threshold` are set to zero (their frames are kept, as in
/// `vl_phow`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MultiScale {
    /// Bin sizes in pixels (`vl_phow` default `[4, 6, 8, 10]`).
    pub sizes: Vec<usize>,
    /// Ratio bin size / smoothing σ (`vl_phow` default 6).
    pub magnif: f32,
    /// Descriptors with norm below this are zeroed (`vl_phow` default 0.005; 0 disables).
    pub contrast_threshold: f32,
}

impl Default for MultiScale {
    fn default() -> Self {
        Self {
            sizes: vec![4, 6, 8, 10],
            magnif: 6.0,
            contrast_threshold: 0.005,
        }
    }
}

/// Configuration of dense SIFT (`vl_dsift` semantics, VLFeat 0.9.21).
///
/// Defaults follow `vl_dsift` called the way the paper's pipeline does: 4 × 4 spatial bins of
/// `bin_size = 4` pixels, `step = 4`, the flat-window fast mode, Gaussian window size 2 (in bins).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DsiftConfig {
    /// Spatial bin size in pixels (`'size'` of `vl_dsift`). Ignored when `multiscale` is set.
    pub bin_size: usize,
    /// Sampling step between frames in pixels, along x and y (`'step'`).
    pub step: usize,
    /// Flat window + per-bin Gaussian mean (`'fast'`); `false` is the exact Gaussian-windowed mode.
    pub fast: bool,
    /// Gaussian window σ in units of bins (`'windowsize'`, VLFeat default 2; `vl_phow` uses 1.5).
    pub window_size: f32,
    /// Inclusive frame bounding box `[min_x, min_y, max_x, max_y]` in 0-based pixels; the maxima
    /// are clipped to the image. `None` = the whole image.
    pub bounds: Option<[usize; 4]>,
    /// σ in pixels of a Gaussian pre-smoothing (`vl_imsmooth_f` semantics); 0 = none. Ignored
    /// when `multiscale` is set (each scale then uses `size / magnif`).
    pub smoothing_sigma: f32,
    /// `vl_phow`-style multi-scale extraction; `None` = a single scale of `bin_size`.
    pub multiscale: Option<MultiScale>,
    /// Depth → intensity mapping used by [`DenseSift::extract_depth`](crate::DenseSift::extract_depth).
    pub depth_mapping: DepthMapping,
    /// Minimum fraction of a frame's support on the object mask for
    /// [`DenseSift::extract_depth`](crate::DenseSift::extract_depth) to keep it (the paper drops
    /// descriptors "not on the object area"; 0.5 = centred on the object, at least half on it).
    pub min_coverage: f32,
}

impl Default for DsiftConfig {
    fn default() -> Self {
        Self {
            bin_size: 4,
            step: 4,
            fast: true,
            window_size: 2.0,
            bounds: None,
            smoothing_sigma: 0.0,
            multiscale: None,
            depth_mapping: DepthMapping::MinMax,
            min_coverage: 0.5,
        }
    }
}

impl DsiftConfig {
    /// Checks every field's domain.
    pub fn validate(&self) -> Result<()> {
        if self.bin_size == 0 {
            return Err(Error::invalid("bin_size", self.bin_size, "≥ 1"));
        }
        if self.step == 0 {
            return Err(Error::invalid("step", self.step, "≥ 1"));
        }
        if !(self.window_size.is_finite() && self.window_size > 0.0) {
            return Err(Error::invalid(
                "window_size",
                self.window_size,
                "finite and > 0",
            ));
        }
        if !(self.smoothing_sigma.is_finite() && self.smoothing_sigma >= 0.0) {
            return Err(Error::invalid(
                "smoothing_sigma",
                self.smoothing_sigma,
                "finite and ≥ 0",
            ));
        }
        if let Some(b) = self.bounds
            && (b[0] > b[2] || b[1] > b[3])
        {
            return Err(Error::invalid(
                "bounds",
                format!("{b:?}"),
                "[min_x, min_y, max_x, max_y] with min ≤ max",
            ));
        }
        if !(0.0..=1.0).contains(&self.min_coverage) {
            return Err(Error::invalid(
                "min_coverage",
                self.min_coverage,
                "in [0, 1]",
            ));
        }
        if let Some(ms) = &self.multiscale {
            if ms.sizes.is_empty() {
                return Err(Error::invalid("multiscale.sizes", "[]", "non-empty"));
            }
            if let Some(&s) = ms.sizes.iter().find(|&&s| s == 0) {
                return Err(Error::invalid("multiscale.sizes[i]", s, "≥ 1"));
            }
            if !(ms.magnif.is_finite() && ms.magnif > 0.0) {
                return Err(Error::invalid(
                    "multiscale.magnif",
                    ms.magnif,
                    "finite and > 0",
                ));
            }
            if !(ms.contrast_threshold.is_finite() && ms.contrast_threshold >= 0.0) {
                return Err(Error::invalid(
                    "multiscale.contrast_threshold",
                    ms.contrast_threshold,
                    "finite and ≥ 0",
                ));
            }
        }
        Ok(())
    }
}
