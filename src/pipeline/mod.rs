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
//! * [`camera`]: a frame's intrinsics (CameraInfo, calibration files, or assumed);
//!   [`segment`]: the garment hanging below the gripper, in a lab's clutter; [`tf`]: the TF
//!   tree of a recording; [`locate`]: the answer back-projected into the camera's frame;
//!   [`results`]: the answers as ROS 2 / Foxglove messages in an MCAP file.
//! * [`select`]: hyperparameters chosen on a validation set; [`run`]: the commands as library
//!   calls; [`demo`]: `drape demo`.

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
pub mod regrasp;
pub mod report;
pub mod results;
pub mod run;
pub mod segment;
pub mod select;
pub mod shape;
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
        check_sizes(self)?;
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

/// The sizes of a training configuration, against [`crate::limits`], before any data is read.
fn check_sizes(cfg: &PipelineConfig) -> Result<()> {
    use crate::limits::{
        MAX_CODEBOOK, MAX_CODEBOOK_SAMPLES, MAX_CROP_PX, MAX_ITERATIONS, MAX_POOLED_DIM, MAX_SCALES,
    };
    let bad = |field: &'static str, value: String, message: String| {
        Err(Error::invalid(field, value, message))
    };
    let within = |field: &'static str, v: usize, lo: usize, hi: usize| {
        if (lo..=hi).contains(&v) {
            Ok(())
        } else {
            bad(field, v.to_string(), format!("must lie in {lo}..={hi}"))
        }
    };
    within("crop_size_px", cfg.crop_size_px, 1, MAX_CROP_PX)?;
    within("crop_margin_px", cfg.crop_margin_px, 0, MAX_CROP_PX)?;
    within("sift.step", cfg.sift.step, 1, MAX_CROP_PX)?;
    within("sift.bin_size", cfg.sift.bin_size, 1, MAX_CROP_PX)?;
    within("dict.n_atoms", cfg.dict.n_atoms, 1, MAX_CODEBOOK)?;
    within(
        "dict.batch_size",
        cfg.dict.batch_size,
        1,
        MAX_CODEBOOK_SAMPLES,
    )?;
    // Iteration counts bound time, not memory, but a loaded model's coding step runs on every
    // recognition: an absurd cap must not turn one frame into hours.
    within("dict.max_iter", cfg.dict.max_iter, 1, MAX_ITERATIONS)?;
    within("dict.n_passes", cfg.dict.n_passes, 1, MAX_ITERATIONS)?;
    within("dict.sweeps", cfg.dict.sweeps, 1, MAX_ITERATIONS)?;
    within(
        "max_codebook_samples",
        cfg.max_codebook_samples,
        1,
        MAX_CODEBOOK_SAMPLES,
    )?;
    within(
        "descriptors_per_view",
        cfg.descriptors_per_view,
        1,
        MAX_CODEBOOK_SAMPLES,
    )?;
    // The Gaussian pre-smoothing allocates 6σ + 1 taps: a σ wider than any crop is absurd.
    let sigma_ok = |s: f32| s.is_finite() && (0.0..=MAX_CROP_PX as f32).contains(&s);
    if !sigma_ok(cfg.sift.smoothing_sigma) {
        return bad(
            "sift.smoothing_sigma",
            cfg.sift.smoothing_sigma.to_string(),
            format!("must lie in [0, {MAX_CROP_PX}] pixels"),
        );
    }
    if let Some(ms) = &cfg.sift.multiscale {
        if ms.sizes.is_empty() || ms.sizes.len() > MAX_SCALES {
            return bad(
                "sift.multiscale.sizes",
                format!("{:?}", ms.sizes),
                format!("1..={MAX_SCALES} bin sizes"),
            );
        }
        for &b in &ms.sizes {
            within("sift.multiscale.sizes[i]", b, 1, MAX_CROP_PX)?;
            if !sigma_ok(b as f32 / ms.magnif) {
                return bad(
                    "sift.multiscale.magnif",
                    ms.magnif.to_string(),
                    format!(
                        "bin size {b} / magnif must lie in [0, {MAX_CROP_PX}] pixels (the smoothing σ)"
                    ),
                );
            }
        }
    }
    let levels = &cfg.pyramid.levels;
    if levels.is_empty() || levels.iter().any(|&l| l == 0 || l as usize > MAX_CROP_PX) {
        return bad(
            "pyramid.levels",
            format!("{levels:?}"),
            format!("each level has 1..={MAX_CROP_PX} cells a side"),
        );
    }
    let cells = levels
        .iter()
        .try_fold(0usize, |a, &l| a.checked_add((l as usize).pow(2)));
    let dim = cells.and_then(|c| c.checked_mul(cfg.dict.n_atoms));
    if dim.is_none_or(|d| d > MAX_POOLED_DIM) {
        return bad(
            "pyramid.levels",
            format!("{levels:?}"),
            format!(
                "pooled vector of {} × {} values exceeds the limit of {MAX_POOLED_DIM}",
                cells.map_or("too many".into(), |c| c.to_string()),
                cfg.dict.n_atoms
            ),
        );
    }
    if let Some(g) = &cfg.train_groups {
        // Height groups: 1–5 on the dome, 0 the rotating capture.
        if g.is_empty() || g.iter().any(|&x| x > 5) {
            return bad(
                "train_groups",
                format!("{g:?}"),
                "height groups are 1–5 (dome) and 0 (rotating capture)".into(),
            );
        }
        crate::config_check::distinct("train_groups", g)?;
    }
    Ok(())
}
