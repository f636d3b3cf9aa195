//! The public estimator: validation, bounds, multi-scale orchestration (`vl_phow`), on-object
//! filtering and the rayon batch API.

use std::borrow::Cow;

use rayon::prelude::*;

use crate::config::DsiftConfig;
use crate::depth::depth_to_intensity;
use crate::descriptors::{Descriptors, DescriptorsU8};
use crate::dsift::{DESCRIPTOR_SIZE, Geometry, NUM_BIN_XY, dsift_into};
use crate::error::{Error, Result};
use crate::smooth::smooth_unchecked;

/// A borrowed row-major image (`pixels[y · width + x]`).
#[derive(Debug, Clone, Copy)]
pub struct ImageView<'a> {
    pub pixels: &'a [f32],
    pub width: usize,
    pub height: usize,
}

/// A borrowed image with its object mask (nonzero = on the object), same layout.
#[derive(Debug, Clone, Copy)]
pub struct MaskedImageView<'a> {
    pub pixels: &'a [f32],
    pub mask: &'a [u8],
    pub width: usize,
    pub height: usize,
}

/// One scale of an extraction: bin size, lower-bound offset, pre-smoothing σ, contrast threshold.
struct Scale {
    bin_size: usize,
    offset: usize,
    sigma: f32,
    contrast_threshold: f32,
}

/// Dense SIFT extractor (stateless apart from its validated configuration; `Sync`).
#[derive(Debug, Clone)]
pub struct DenseSift {
    config: DsiftConfig,
}

impl DenseSift {
    /// Validates `config`.
    pub fn new(config: DsiftConfig) -> Result<Self> {
        config.validate()?;
        Ok(Self { config })
    }

    /// The configuration.
    pub fn config(&self) -> &DsiftConfig {
        &self.config
    }

    fn scales(&self) -> Vec<Scale> {
        match &self.config.multiscale {
            None => vec![Scale {
                bin_size: self.config.bin_size,
                offset: 0,
                sigma: self.config.smoothing_sigma,
                contrast_threshold: 0.0,
            }],
            Some(ms) => {
                let largest = *ms.sizes.iter().max().expect("validated non-empty");
                ms.sizes
                    .iter()
                    .map(|&s| Scale {
                        bin_size: s,
                        // vl_phow: XMIN + 3/2·s = 1 + 3/2·max (1-based) ⇒ 0-based offset.
                        offset: (1.5 * (largest - s) as f64).floor() as usize,
                        sigma: s as f32 / ms.magnif,
                        contrast_threshold: ms.contrast_threshold,
                    })
                    .collect()
            }
        }
    }

    /// Dense SIFT of a row-major `width × height` float image (any range; VLFeat expects
    /// intensities in [0, 1] for its contrast threshold to be meaningful).
    pub fn extract(&self, image: &[f32], width: usize, height: usize) -> Result<Descriptors> {
        check_image(image, width, height)?;
        let bounds = self.resolve_bounds(width, height)?;
        let scales = self.scales();
        for s in &scales {
            let fs = s.bin_size * (NUM_BIN_XY - 1) + 1;
            let (rw, rh) = (
                (bounds[2] + 1).saturating_sub(bounds[0] + s.offset),
                (bounds[3] + 1).saturating_sub(bounds[1] + s.offset),
            );
            if rw < fs || rh < fs {
                return Err(Error::TooSmall {
                    width: rw,
                    height: rh,
                    bin_size: s.bin_size,
                    needed: fs,
                });
            }
        }
        let mut out = Descriptors::default();
        for s in &scales {
            let img: Cow<[f32]> = if s.sigma > 0.0 {
                Cow::Owned(smooth_unchecked(image, width, height, s.sigma))
            } else {
                Cow::Borrowed(image)
            };
            let geom = Geometry {
                width,
                height,
                bin_size: s.bin_size,
                step: self.config.step,
                bounds: [
                    bounds[0] + s.offset,
                    bounds[1] + s.offset,
                    bounds[2],
                    bounds[3],
                ],
                fast: self.config.fast,
                window_size: self.config.window_size,
            };
            let first = out.frames.len();
            let n = dsift_into(&img, &geom, &mut out.frames, &mut out.descriptors);
            out.sizes.extend(std::iter::repeat_n(s.bin_size as f32, n));
            if s.contrast_threshold > 0.0 {
                for i in first..first + n {
                    if out.frames[i][2] < s.contrast_threshold {
                        out.descriptors[i * DESCRIPTOR_SIZE..(i + 1) * DESCRIPTOR_SIZE].fill(0.0);
                    }
                }
            }
        }
        Ok(out)
    }

    /// As [`extract`](Self::extract), quantised to uint8 (`min(512·d, 255)`, truncated).
    pub fn extract_u8(&self, image: &[f32], width: usize, height: usize) -> Result<DescriptorsU8> {
        Ok(self.extract(image, width, height)?.to_u8())
    }

    /// Dense SIFT keeping only frames on the object: the fraction of nonzero `mask` pixels in
    /// the frame's square `[x − 1.5·s, x + 1.5·s]²` (the `(3s+1)²` pixels spanned by its bin
    /// centres, s = bin size) must be at least `min_coverage` ∈ [0, 1].
    pub fn extract_on_object(
        &self,
        image: &[f32],
        mask: &[u8],
        width: usize,
        height: usize,
        min_coverage: f32,
    ) -> Result<Descriptors> {
        if !(0.0..=1.0).contains(&min_coverage) {
            return Err(Error::invalid("min_coverage", min_coverage, "in [0, 1]"));
        }
        check_len("mask", mask.len(), width, height)?;
        let mut d = self.extract(image, width, height)?;
        let integral = mask_integral(mask, width, height);
        let count = |x0: usize, y0: usize, x1: usize, y1: usize| {
            // Inclusive rectangle; integral has a zero first row and column.
            let w1 = width + 1;
            integral[(y1 + 1) * w1 + x1 + 1] + integral[y0 * w1 + x0]
                - integral[y0 * w1 + x1 + 1]
                - integral[(y1 + 1) * w1 + x0]
        };
        let frames = d.frames.clone();
        let sizes = d.sizes.clone();
        d.retain(|i| {
            let s = sizes[i] as usize;
            let half = 1.5 * sizes[i];
            let x0 = (frames[i][0] - half).round() as usize;
            let y0 = (frames[i][1] - half).round() as usize;
            let span = 3 * s;
            let c = count(x0, y0, x0 + span, y0 + span) as f64;
            c / ((span + 1) * (span + 1)) as f64 >= min_coverage as f64
        });
        Ok(d)
    }

    /// The paper's path from a depth crop (metres, `NaN` = no return) and its object mask:
    /// [`depth_to_intensity`] with the configured `depth_mapping`, then
    /// [`extract_on_object`](Self::extract_on_object) with the configured `min_coverage`.
    pub fn extract_depth(
        &self,
        depth: &[f32],
        mask: &[u8],
        width: usize,
        height: usize,
    ) -> Result<Descriptors> {
        let intensity = depth_to_intensity(depth, mask, width, height, self.config.depth_mapping)?;
        self.extract_on_object(&intensity, mask, width, height, self.config.min_coverage)
    }

    /// [`extract_depth`](Self::extract_depth) over many depth crops in parallel (rayon); the
    /// `pixels` of each view are depths in metres.
    pub fn extract_depth_batch(&self, crops: &[MaskedImageView<'_>]) -> Result<Vec<Descriptors>> {
        crops
            .par_iter()
            .map(|c| self.extract_depth(c.pixels, c.mask, c.width, c.height))
            .collect()
    }

    /// [`extract`](Self::extract) over many images in parallel (rayon); results in input order.
    pub fn extract_batch(&self, images: &[ImageView<'_>]) -> Result<Vec<Descriptors>> {
        images
            .par_iter()
            .map(|im| self.extract(im.pixels, im.width, im.height))
            .collect()
    }

    /// [`extract_on_object`](Self::extract_on_object) over many images in parallel.
    pub fn extract_on_object_batch(
        &self,
        images: &[MaskedImageView<'_>],
        min_coverage: f32,
    ) -> Result<Vec<Descriptors>> {
        images
            .par_iter()
            .map(|im| self.extract_on_object(im.pixels, im.mask, im.width, im.height, min_coverage))
            .collect()
    }

    fn resolve_bounds(&self, width: usize, height: usize) -> Result<[usize; 4]> {
        match self.config.bounds {
            None => Ok([0, 0, width - 1, height - 1]),
            Some(b) => {
                if b[0] >= width || b[1] >= height || b[0] > b[2] || b[1] > b[3] {
                    return Err(Error::InvalidBounds {
                        bounds: b,
                        width,
                        height,
                    });
                }
                Ok([b[0], b[1], b[2].min(width - 1), b[3].min(height - 1)])
            }
        }
    }
}

fn check_len(what: &'static str, len: usize, width: usize, height: usize) -> Result<()> {
    let expected = width.checked_mul(height).ok_or_else(|| {
        Error::invalid(
            "width · height",
            format!("{width} · {height}"),
            "representable",
        )
    })?;
    if len != expected {
        return Err(Error::SizeMismatch {
            what,
            len,
            width,
            height,
            expected,
        });
    }
    Ok(())
}

fn check_image(image: &[f32], width: usize, height: usize) -> Result<()> {
    if width == 0 || height == 0 {
        return Err(Error::EmptyImage { width, height });
    }
    check_len("image", image.len(), width, height)?;
    if let Some(i) = image.iter().position(|v| !v.is_finite()) {
        return Err(Error::NonFinite {
            what: "image",
            x: i % width,
            y: i / width,
            value: image[i],
        });
    }
    Ok(())
}

fn mask_integral(mask: &[u8], width: usize, height: usize) -> Vec<u32> {
    let w1 = width + 1;
    let mut integral = vec![0u32; w1 * (height + 1)];
    for y in 0..height {
        let mut run = 0u32;
        for x in 0..width {
            run += (mask[y * width + x] != 0) as u32;
            integral[(y + 1) * w1 + x + 1] = integral[y * w1 + x + 1] + run;
        }
    }
    integral
}
