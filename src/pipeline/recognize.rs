//! `drape recognize`: depth frames of one grasp → category, grasp point label, its flat-garment
//! coordinates and the vote share.
//!
//! Each frame is segmented ([`super::input::segment`], unless it carries a mask), then follows
//! the training path exactly ([`super::view`]); the frames' feature vectors go to the
//! two-layer classifier as one group (layer-1 vote with the model's threshold, layer 2 and
//! Algorithm 1).

use super::error::{PipelineError, Result, input_err};
use super::input::{DepthImage, SegmentConfig, segment};
use super::model::Model;
use super::view::{self, ViewCrop};
use ::features::DenseSift;
use classifier::Decision;
use serde::Serialize;
use sparse_code::Encoder;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// A model prepared for recognition (SIFT extractor and the codebook's Gram matrix). It owns
/// its model (shared through an [`Arc`]), so it can be kept, moved and sent between threads
/// on its own.
pub struct Recognizer {
    pub model: Arc<Model>,
    pub dsift: DenseSift,
    pub encoder: Encoder<'static>,
    pub segment: SegmentConfig,
}

/// Wall time of each stage of one frame.
#[derive(Clone, Debug, Default, Serialize)]
pub struct StageTimes {
    pub segment: Duration,
    pub crop: Duration,
    pub sift: Duration,
    pub encode: Duration,
    pub pool: Duration,
}

/// The answer for one grasp.
#[derive(Clone, Debug, Serialize)]
pub struct Recognition {
    /// Garment category (`None` = the vote is below the threshold: regrasp).
    pub category: Option<String>,
    pub garment: Option<String>,
    pub vote_share: f64,
    pub label: Option<u32>,
    /// Flat-garment coordinates of the label, metres.
    pub flat_xyz: Option<[f64; 3]>,
    pub frames: usize,
    /// Frames with a garment and descriptors (the others are skipped).
    pub frames_used: usize,
    pub frame_categories: Vec<String>,
    pub frame_labels: Vec<u32>,
    /// Frames skipped, each with its source and why (no valid depth, no garment in range).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub skipped: Vec<String>,
}

impl Recognizer {
    /// Prepares a copy of `model` (see [`Recognizer::shared`] to share one without a copy).
    pub fn new(model: &Model) -> Result<Self> {
        Self::shared(Arc::new(model.clone()))
    }

    /// Prepares `model` for recognition, sharing it.
    pub fn shared(model: Arc<Model>) -> Result<Self> {
        Ok(Self {
            dsift: DenseSift::new(model.config.sift.clone())?,
            encoder: Encoder::owned(model.codebook.clone(), &model.config.dict.lasso_config())?,
            segment: SegmentConfig::default(),
            model,
        })
    }

    /// The garment crop of a frame (its mask, else the segmentation).
    pub fn crop(&self, f: &DepthImage, t: &mut StageTimes) -> Option<ViewCrop> {
        let s = Instant::now();
        let seg;
        let mask = match &f.mask {
            Some(m) => m,
            None => {
                seg = segment(f.width, f.height, &f.depth, &self.segment)?;
                &seg
            }
        };
        t.segment += s.elapsed();
        let s = Instant::now();
        let c = view::crop_and_resize(
            f.width,
            f.height,
            &f.depth,
            mask,
            self.model.config.crop_margin_px,
            self.model.config.crop_size_px,
        );
        t.crop += s.elapsed();
        c
    }

    /// The feature vector of one frame; `None` when no garment or no descriptor is found. The
    /// focal length, needed for the metric extent, is a Kinect's scaled to the frame's width
    /// ([`view::default_focal_px`]).
    pub fn frame_feature(&self, f: &DepthImage, t: &mut StageTimes) -> Result<Option<Vec<f32>>> {
        self.frame_feature_at(f, view::default_focal_px(f.width), t)
    }

    /// [`Self::frame_feature`] for a sensor of focal length `focal_px` (pixels).
    pub fn frame_feature_at(
        &self,
        f: &DepthImage,
        focal_px: f64,
        t: &mut StageTimes,
    ) -> Result<Option<Vec<f32>>> {
        let Some(crop) = self.crop(f, t) else {
            return Ok(None);
        };
        let s = Instant::now();
        let d = match view::sift(&self.dsift, &crop) {
            Ok(d) if !d.is_empty() => d,
            Ok(_)
            | Err(PipelineError::Features(
                ::features::FeaturesError::TooSmall { .. }
                | ::features::FeaturesError::EmptyObject { .. },
            )) => return Ok(None),
            Err(e) => return Err(e),
        };
        t.sift += s.elapsed();
        let s = Instant::now();
        let codes = self.encoder.encode(&d.descriptors)?;
        t.encode += s.elapsed();
        let s = Instant::now();
        let v = view::pool(
            &codes,
            &view::positions(&d, &crop),
            &self.model.config.pyramid,
        )?;
        t.pool += s.elapsed();
        Ok(Some(self.model.config.feature(&crop, focal_px, v)))
    }

    /// Classifies the pooled features of one grasp (`m × d`).
    pub fn classify(&self, x: &[f32]) -> Result<Decision> {
        Ok(self
            .model
            .classifier
            .predict_group(x, self.model.classifier_dim())?)
    }

    /// Recognises one grasp from its frames.
    pub fn recognize(&self, frames: &[DepthImage]) -> Result<(Recognition, StageTimes)> {
        let mut t = StageTimes::default();
        let mut x = Vec::new();
        let mut used = 0;
        let mut skipped = Vec::new();
        for f in frames {
            f.validate_shape()?;
            if !f.has_valid_depth() {
                skipped.push(format!("{}: no pixel has a valid depth", f.source));
                continue;
            }
            match self.frame_feature(f, &mut t)? {
                Some(v) => {
                    x.extend(v);
                    used += 1;
                }
                None => skipped.push(format!("{}: no garment in range", f.source)),
            }
        }
        if used == 0 && frames.iter().all(|f| !f.has_valid_depth()) {
            let src = frames.first().map(|f| f.source.clone()).unwrap_or_default();
            return Err(input_err(
                src,
                format!(
                    "no pixel has a valid depth (all NaN, zero or negative) in any of {} frame(s)",
                    frames.len()
                ),
            ));
        }
        if used == 0 {
            let src = frames.first().map(|f| f.source.clone()).unwrap_or_default();
            return Err(input_err(
                src,
                format!(
                    "no garment found in {} frame(s): no connected object with dense SIFT descriptors",
                    frames.len()
                ),
            ));
        }
        let d = self.classify(&x)?;
        let name = |c: u32| {
            self.model
                .garment(c)
                .map(|g| g.category.clone())
                .unwrap_or_else(|| format!("category {c}"))
        };
        let g = d.category.and_then(|c| self.model.garment(c));
        Ok((
            Recognition {
                category: d.category.map(name),
                garment: g.map(|g| g.name.clone()),
                vote_share: d.vote_share,
                label: d.label,
                flat_xyz: g
                    .zip(d.label)
                    .and_then(|(g, l)| g.flat.get(l as usize - 1).copied()),
                frames: frames.len(),
                frames_used: used,
                frame_categories: d.image_categories.iter().map(|&c| name(c)).collect(),
                frame_labels: d.image_labels.clone(),
                skipped,
            },
            t,
        ))
    }
}

impl Model {
    /// Length of the pooled feature vector the classifier expects.
    pub fn classifier_dim(&self) -> usize {
        self.config.feature_dim(self.codebook.k)
    }
}

impl Recognition {
    /// The human-readable answer.
    pub fn text(&self) -> String {
        match (&self.category, self.label) {
            (Some(c), Some(l)) => {
                let xyz = self
                    .flat_xyz
                    .map(|p| {
                        format!(
                            " at ({:.3}, {:.3}, {:.3}) m on the flat garment",
                            p[0], p[1], p[2]
                        )
                    })
                    .unwrap_or_default();
                format!(
                    "category {c} ({}, vote share {:.0} %), grasp point label {l}{xyz}; {} of {} frames used",
                    self.garment.as_deref().unwrap_or("?"),
                    100.0 * self.vote_share,
                    self.frames_used,
                    self.frames
                )
            }
            _ => format!(
                "undecided: the leading category has {:.0} % of the votes, below the threshold — regrasp; {} of {} frames used",
                100.0 * self.vote_share,
                self.frames_used,
                self.frames
            ),
        }
    }
}
