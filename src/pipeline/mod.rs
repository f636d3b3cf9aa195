//! # pipeline — training, the paper's evaluation protocols, and recognition (paper §IV–V)
//!
//! Every depth view becomes one image feature vector ([`view`]): the frame is cropped to the
//! garment and resized to a fixed size, dense SIFT runs on the on-object frames (§IV-A), each
//! descriptor is coded by the Lasso over a codebook learned online from a sample of training
//! descriptors (eq. 3, §IV-B-1), and the codes are max-pooled over a 1×1, 2×2, 4×4 spatial
//! pyramid (eq. 4). Layer 1, an RBF SVM, votes each view's garment category; layer 2, a linear
//! SVM per category, predicts each view's grasp point label and Algorithm 1 reduces the labels of
//! one grasp to one (§IV-D, Fig. 5).
//!
//! * [`train()`](train::train): dataset → [`Model`] (one versioned file, [`model`]).
//! * [`eval`]: Table I (leave-one-grasp-point-out rank), Table II (category accuracy with the
//!   voting threshold, discard rate), Table III (per-trial distance), Fig. 7 (cumulative
//!   fraction within a tolerance), confusion matrices — as pure functions and a driver that
//!   writes a Markdown report ([`report`], [`plot`]).
//! * [`recognize`]: depth images (`.npy`, PNG16, a directory, an MCAP topic — [`input`]) → the
//!   category, grasp label, its flat-garment coordinates and the vote share.
//! * [`point`]: the grasp point estimator — a point of the whole garment from grasp sites
//!   over every quarter, beside the paper's label classifier (beyond the paper).
//! * [`range`]: what training saw of the garments' size and shape; outside it, recognition
//!   answers "no garment" instead of a category.
//! * [`external`]: test sets from outside drape (`truth.json` + depth frames), scored like a
//!   drape test set.
//! * [`synthetic`]: small stand-in datasets in the real format for tests, benches and
//!   `drape demo --synthetic` (not draped garments).

pub mod camera;
pub mod demo;
pub mod distributed;
pub mod eval;
pub mod external;
pub mod input;
pub mod locate;
pub mod model;
pub mod plot;
pub mod point;
pub mod range;
pub mod recognize;
pub mod report;
pub mod results;
pub mod segment;
pub mod select;
pub mod synthetic;
pub mod tf;
pub mod train;
pub mod view;

pub use crate::error::{Error, Result};
pub use model::{GarmentInfo, Model};

use ::features::{DepthMapping, DsiftConfig};
use classifier::{Layer1Features, LinearSvmConfig, PyramidConfig, RbfSvmConfig, TwoLayerConfig};
use serde::{Deserialize, Serialize};
use sparse_code::DictConfig;

/// Everything that determines a model, besides the data. `Default`: λ, the metric-extent weight
/// and the vote threshold are the values `drape select` chose on the validation sets of
/// `scripts/paper-scale.sh` (`docs/paper-scale/chosen.md`); the others are the paper's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PipelineConfig {
    /// Pixels added around the garment's bounding box before resizing.
    pub crop_margin_px: usize,
    /// Longer side of the resized crop, pixels.
    pub crop_size_px: usize,
    /// Dense SIFT (step, bin size, depth → intensity mapping, on-object coverage).
    pub sift: DsiftConfig,
    /// Online dictionary learning; its `lambda` is also the Lasso λ of every code.
    pub dict: DictConfig,
    /// Descriptors drawn per training view for the codebook sample.
    pub descriptors_per_view: usize,
    /// Upper bound on the codebook sample.
    pub max_codebook_samples: usize,
    pub pyramid: PyramidConfig,
    /// Both SVM layers, the voting threshold and Algorithm 1's ξ (metres: the geometry tables
    /// hold flat-garment coordinates in metres).
    pub classifier: TwoLayerConfig,
    /// Weight of the garment's metric extent (height, width, √area in metres; module
    /// [`view`]) placed before the pooled codes, in both layers; 0 leaves it out.
    #[serde(default)]
    pub metric_weight: f32,
    /// The grasp point a recognition leads with: the label Algorithm 1 returns (the paper) or
    /// its continuous mean of the labels it kept. Chosen on validation like the rest; files
    /// without the field are the paper's.
    #[serde(default)]
    pub grasp_estimate: Estimate,
    /// The grasp point estimator over the whole garment ([`point`]).
    #[serde(default)]
    pub point: point::PointConfig,
    /// Height groups of the training views used (`None` = all).
    pub train_groups: Option<Vec<u8>>,
    /// Seed of descriptor sampling, dictionary learning and the SVMs.
    pub seed: u64,
}

impl Default for PipelineConfig {
    fn default() -> Self {
        let k = 256;
        Self {
            crop_margin_px: 4,
            crop_size_px: 96,
            sift: DsiftConfig {
                bin_size: 4,
                step: 3,
                depth_mapping: DepthMapping::MedianCentred { range_m: 0.4 },
                min_coverage: 0.5,
                ..DsiftConfig::default()
            },
            dict: DictConfig {
                n_atoms: k,
                // Chosen on validation (docs/paper-scale/chosen.md), the paper's value.
                lambda: 0.15,
                batch_size: 256,
                n_passes: 2,
                ..DictConfig::default()
            },
            descriptors_per_view: 24,
            max_codebook_samples: 40_000,
            pyramid: PyramidConfig::default(),
            classifier: TwoLayerConfig {
                layer1: RbfSvmConfig {
                    c: 10.0,
                    gamma: 2.0,
                    ..RbfSvmConfig::default()
                },
                layer2: LinearSvmConfig {
                    c: 1.0,
                    ..LinearSvmConfig::default()
                },
                // Chosen on validation (docs/paper-scale/chosen.md); the paper's is 0.6.
                vote_threshold: 0.5,
                xi: 0.01,
                // The 1×1 pyramid level: the paper uses the pyramid in layer 2 only (§IV-B-2).
                layer1_features: Layer1Features::Columns { start: 0, len: k },
            },
            // Chosen on validation (docs/paper-scale/chosen.md): the garment's size in metres
            // beside the pooled codes, weight 1; not in the paper.
            metric_weight: 1.0,
            // Chosen on validation (docs/paper-scale/chosen.md): Algorithm 1's continuous mean;
            // the paper's is the label nearest it.
            grasp_estimate: Estimate::Continuous,
            point: point::PointConfig::default(),
            train_groups: None,
            seed: 0,
        }
    }
}

/// Which grasp point a recognition leads with, and a trial is scored by.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Estimate {
    /// The predicted label's point (the paper: the label nearest Algorithm 1's final mean).
    #[default]
    Label,
    /// Algorithm 1's final mean of the labels it kept, between the labels (beyond the paper).
    Continuous,
    /// The grasp point estimator's point of the whole garment ([`point`]; beyond the paper).
    Point,
}

impl Estimate {
    pub fn name(self) -> &'static str {
        match self {
            Estimate::Label => "label",
            Estimate::Continuous => "continuous",
            Estimate::Point => "point",
        }
    }
}

/// Columns the metric extent takes before the pooled codes when `metric_weight` > 0.
pub const METRIC_DIMS: usize = 3;

impl PipelineConfig {
    /// Length of the feature vector of a view: the metric extent (if weighted) and the
    /// pooled codes of a codebook of `k` atoms.
    pub fn feature_dim(&self, k: usize) -> usize {
        self.pyramid.output_dim(k) + self.metric_dims()
    }

    /// 3 with the metric extent, else 0.
    pub fn metric_dims(&self) -> usize {
        if self.metric_weight > 0.0 {
            METRIC_DIMS
        } else {
            0
        }
    }

    /// The view's feature: the weighted metric extent, then the pooled codes.
    pub fn feature(&self, crop: &view::ViewCrop, focal_px: f64, pooled: Vec<f32>) -> Vec<f32> {
        if self.metric_dims() == 0 {
            return pooled;
        }
        let mut v: Vec<f32> = crop
            .metric_extent(focal_px)
            .iter()
            .map(|e| e * self.metric_weight)
            .collect();
        v.extend(pooled);
        v
    }

    /// This configuration reading views of every height group: how views are featurised for
    /// scoring, whichever groups the model was trained on.
    pub fn every_group(&self) -> Self {
        Self {
            train_groups: None,
            ..self.clone()
        }
    }

    /// A small, fast configuration for tests and the demo's smoke runs.
    pub fn small() -> Self {
        let k = 64;
        let d = Self::default();
        Self {
            crop_size_px: 64,
            sift: DsiftConfig { step: 4, ..d.sift },
            dict: DictConfig {
                n_atoms: k,
                n_passes: 1,
                ..d.dict
            },
            max_codebook_samples: 6_000,
            classifier: TwoLayerConfig {
                layer1_features: Layer1Features::Columns { start: 0, len: k },
                ..d.classifier
            },
            // Pinned, whatever validation chooses for the default: the weight the small
            // configuration's tests were written for.
            metric_weight: 1.0,
            ..d
        }
    }

    /// Checks the fields this module owns (the stages check theirs).
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, value: String, message: &str| {
            Err(Error::InvalidParameter {
                field: field.into(),
                value,
                requirement: message.into(),
            })
        };
        crate::limits::check_pipeline(self)?;
        if self.crop_size_px < 3 * self.sift.bin_size + 1 {
            return bad(
                "crop_size_px",
                self.crop_size_px.to_string(),
                "must hold one SIFT descriptor (≥ 3·bin_size + 1)",
            );
        }
        if !(self.metric_weight.is_finite() && (0.0..=1000.0).contains(&self.metric_weight)) {
            return bad(
                "metric_weight",
                self.metric_weight.to_string(),
                "must lie in [0, 1000] (0 = no metric extent)",
            );
        }
        if self.descriptors_per_view == 0 {
            return bad("descriptors_per_view", "0".into(), "must be ≥ 1");
        }
        if self.max_codebook_samples < self.dict.n_atoms {
            return bad(
                "max_codebook_samples",
                self.max_codebook_samples.to_string(),
                "must be ≥ the codebook size",
            );
        }
        if let Layer1Features::Columns { start, len } = self.classifier.layer1_features {
            let d = self.pyramid.output_dim(self.dict.n_atoms);
            if len == 0 || start + len > d {
                return bad(
                    "classifier.layer1_features",
                    format!("{start}..{}", start + len),
                    "must lie inside the pooled vector",
                );
            }
        }
        self.sift.validate()?;
        self.dict.validate()?;
        self.classifier.validate()?;
        self.point.validate()
    }
}
