//! `drape select`: hyperparameters chosen on a validation set, never on the test set.
//!
//! A validation set is a drape dataset or an external set (a directory with a `truth.json`,
//! [`super::external`]: another simulator's drapes and renders, a robot's recordings), whose
//! frames take recognition's path — segmentation included — with each λ's codebook: a choice
//! can be made on data drape did not make.
//!
//! For each Lasso λ of the grid the codebook is learned and every training and validation view
//! is coded and pooled once (as [`train`](super::train::train) does); for each metric-extent
//! weight the two layers are fitted on the training features, and each vote threshold is
//! applied to the validation grasps. A candidate scores
//!
//!   s = mean over garments of the fraction of validation grasps within 15 cm
//!
//! (distances from the true grasp point where the set records it; a discarded or
//! mis-categorised grasp counts as a failure, so s rewards accuracy and penalises discards at
//! once), ties broken by the category accuracy of the decided grasps, then by fewer discards,
//! then by the grid's order. The grasp estimate is part of the grid: s is scored by the
//! predicted label's point, by Algorithm 1's continuous mean of the labels it kept and by the
//! grasp point estimator's point of the whole garment ([`super::Estimate`]), the label first
//! (it wins a tie); distances are geodesic on the validation garment where the set says which
//! it was. Each candidate's configuration carries the estimator's uncertainty radius: the
//! split-conformal 90 % quantile of its validation errors ([`coverage_radius`]). The winner's
//! configuration is written as JSON for `drape train --config`, with a Markdown table of every
//! candidate.

use super::Estimate;
use super::PipelineConfig;
use super::eval::{Trial, category_accuracy, concat, cumulative_within, test_trials};
use super::train::{
    FeatureSet, check_trainable, dataset_config, dataset_garments, dataset_templates,
    fit_classifier, fit_point_estimator, garment_sites, load_views, pooled_features,
    sample_descriptors,
};
use crate::dataset::Dataset;
use crate::error::{Error, Result};
use crate::progress::Progress;
use ::features::DenseSift;
use matrix::MatrixView;
use serde::Serialize;
use sparse_code::{DictionaryLearner, Encoder};
use std::path::{Path, PathBuf};

/// The values tried for each hyperparameter.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Grid {
    pub lambda: Vec<f32>,
    pub metric_weight: Vec<f32>,
    pub vote_threshold: Vec<f64>,
    pub estimate: Vec<Estimate>,
    /// Grasp-site spacings (m) of the grasp point estimator's classes, for the point estimate.
    pub site_spacing: Vec<f64>,
}

impl Default for Grid {
    fn default() -> Self {
        Grid {
            lambda: vec![0.15, 0.3],
            metric_weight: vec![0.0, 1.0, 3.0],
            vote_threshold: vec![0.5, 0.6, 0.7],
            estimate: vec![Estimate::Label, Estimate::Continuous, Estimate::Point],
            site_spacing: vec![0.08, 0.12],
        }
    }
}

impl Grid {
    /// Checks the grid before any work, by the checks `drape train --config` makes: every
    /// candidate configuration is valid (so the one written is one `train` accepts), and no
    /// list is empty or names a value twice.
    pub fn validate(&self, base: &PipelineConfig) -> Result<()> {
        let lists: [(&'static str, Vec<String>); 5] = [
            (
                "lambda",
                self.lambda.iter().map(|v| v.to_string()).collect(),
            ),
            (
                "metric_weight",
                self.metric_weight.iter().map(|v| v.to_string()).collect(),
            ),
            (
                "vote_threshold",
                self.vote_threshold.iter().map(|v| v.to_string()).collect(),
            ),
            (
                "estimate",
                self.estimate.iter().map(|e| e.name().to_string()).collect(),
            ),
            (
                "site_spacing",
                self.site_spacing.iter().map(|v| v.to_string()).collect(),
            ),
        ];
        for (field, values) in &lists {
            // Site spacings matter only to the point estimate.
            if *field == "site_spacing" && !self.estimate.contains(&Estimate::Point) {
                continue;
            }
            if values.is_empty() {
                return Err(Error::invalid(
                    *field,
                    String::new(),
                    "the grid needs at least one value",
                ));
            }
            crate::config_check::distinct(field, values)?;
        }
        for &lambda in &self.lambda {
            for &w in &self.metric_weight {
                for &t in &self.vote_threshold {
                    let mut c = base.clone();
                    c.dict.lambda = lambda;
                    c.metric_weight = w;
                    c.classifier.vote_threshold = t;
                    c.validate()?;
                }
            }
        }
        for &h in &self.site_spacing {
            let mut c = base.clone();
            c.point.site_spacing_m = h;
            c.validate()?;
        }
        Ok(())
    }
}

/// One candidate's validation figures.
#[derive(Clone, Debug, Serialize)]
pub struct Candidate {
    pub lambda: f32,
    pub metric_weight: f32,
    pub vote_threshold: f64,
    pub estimate: Estimate,
    /// The grasp point estimator's site spacing (m), for the point estimate.
    pub site_spacing_m: Option<f64>,
    /// Mean over garments of the fraction of grasps within 15 cm.
    pub score: f64,
    /// Category accuracy of the decided grasps, and the fraction discarded.
    pub accuracy: f64,
    pub discarded: f64,
}

/// The outcome: every candidate, and the winner's configuration.
#[derive(Clone, Debug, Serialize)]
pub struct Selection {
    pub candidates: Vec<Candidate>,
    pub best: usize,
    pub config: PipelineConfig,
}

/// Mean over garments of the fraction of `trials` within 15 cm by the estimate `e`.
fn within(trials: &[Trial], garments: usize, e: Estimate) -> f64 {
    let per: Vec<f64> = (0..garments as u32)
        .filter_map(|c| {
            let d: Vec<Option<f64>> = trials
                .iter()
                .filter(|t| t.true_category == c)
                .map(|t| t.score_of(e))
                .collect();
            (!d.is_empty()).then(|| cumulative_within(&d, &[15.0])[0])
        })
        .collect();
    per.iter().sum::<f64>() / per.len().max(1) as f64
}

/// The share of validation errors the estimator's uncertainty radius is to hold.
pub const RADIUS_COVERAGE: f64 = 0.9;

/// The radius (cm) that holds [`RADIUS_COVERAGE`] of the grasp point estimator's errors on
/// the right-category trials; `None` without any. It is the split-conformal quantile: the
/// ⌈(n + 1)·c⌉-th smallest of the n errors (the largest where that rank passes n), so that a
/// new grasp drawn like the validation grasps falls within it with probability at least c
/// (Vovk et al., *Algorithmic Learning in a Random World*, 2005; Lei et al. 2018, §2.2) —
/// the plain empirical quantile holds less than c on new data, the more so on a small set.
pub fn coverage_radius(trials: &[Trial]) -> Option<f64> {
    let d: Vec<f64> = trials
        .iter()
        .filter_map(|t| t.score_of(Estimate::Point))
        .collect();
    conformal_quantile(d, RADIUS_COVERAGE)
}

/// The ⌈(n + 1)·c⌉-th smallest of `d` (clamped to its rank range; `None` if empty), with a
/// floor of one millimetre: a radius of zero would claim an exact answer.
fn conformal_quantile(mut d: Vec<f64>, c: f64) -> Option<f64> {
    if d.is_empty() {
        return None;
    }
    d.sort_by(f64::total_cmp);
    let k = (((d.len() + 1) as f64 * c).ceil() as usize).clamp(1, d.len());
    Some(d[k - 1].max(0.1))
}

fn score(trials: &[Trial], garments: usize, e: Estimate) -> (f64, f64, f64) {
    let s = within(trials, garments, e);
    let pairs: Vec<_> = trials
        .iter()
        .map(|t| (t.true_category, t.category))
        .collect();
    let (acc, disc, _, _) = category_accuracy(&pairs);
    (s, if acc.is_nan() { 0.0 } else { acc }, disc)
}

/// The metric extent's columns scaled from weight 1 (how the features are computed here) to
/// `w`, or dropped for `w` = 0.
fn reweighted(fs: &FeatureSet, w: f32, m: usize) -> FeatureSet {
    let d = if w > 0.0 { fs.d } else { fs.d - m };
    let mut x = Vec::with_capacity(fs.len() * d);
    for i in 0..fs.len() {
        let row = fs.row(i);
        if w > 0.0 {
            x.extend(row[..m].iter().map(|v| v * w));
        }
        x.extend_from_slice(&row[m..]);
    }
    FeatureSet {
        x,
        d,
        meta: fs.meta.clone(),
        truth: fs.truth.clone(),
        stats: fs.stats.clone(),
        ..Default::default()
    }
}

/// Runs the selection (module docs) from `base` over `grid`.
pub fn select(
    train_dir: &Path,
    validation: &[PathBuf],
    base: &PipelineConfig,
    grid: &Grid,
    progress: Progress<'_>,
) -> Result<Selection> {
    if validation.is_empty() {
        return Err(Error::invalid(
            "validation",
            String::new(),
            "the selection needs a validation set",
        ));
    }
    grid.validate(base)?;
    let ds = Dataset::open(train_dir)?;
    check_trainable(&ds)?;
    let garments = dataset_garments(&ds)?;
    let templates = dataset_templates(&ds)?;
    let gen_cfg = dataset_config(&ds);
    // The grasp sites depend on the spacing alone: built once per spacing, not per candidate.
    let mut site_sets = Vec::new();
    let with_point = grid.estimate.contains(&Estimate::Point) && base.point.enabled;
    for &h in grid.site_spacing.iter().filter(|_| with_point) {
        let mut ch = base.clone();
        ch.point.site_spacing_m = h;
        site_sets.push(garment_sites(&templates, &gen_cfg, &ch)?);
    }
    let m = super::METRIC_DIMS;
    let mut candidates = Vec::new();
    let mut configs = Vec::new();
    for &lambda in &grid.lambda {
        // Features with the metric extent at weight 1: each weight rescales those columns.
        let mut cfg = base.clone();
        cfg.dict.lambda = lambda;
        cfg.metric_weight = 1.0;
        cfg.validate()?;
        let (train, val) = lambda_features(&ds, validation, &garments, &cfg, progress)?;
        for &w in &grid.metric_weight {
            let mut cw = cfg.clone();
            cw.metric_weight = w;
            let tr = reweighted(&train, w, m);
            let va = reweighted(&val, w, m);
            let mut clf = fit_classifier(&tr, &garments, &cw)?;
            // One estimator per site spacing (`None`: the labels' estimates alone).
            let mut points = vec![(None, None)];
            if grid.estimate.contains(&Estimate::Point) && cw.point.enabled {
                points.clear();
                for (&h, sites) in grid.site_spacing.iter().zip(&site_sets) {
                    let mut ch = cw.clone();
                    ch.point.site_spacing_m = h;
                    ch.validate()?;
                    let sites = sites.clone();
                    points.push((
                        Some(h),
                        fit_point_estimator(&tr, &garments, sites, &gen_cfg, &ch)?,
                    ));
                }
            }
            for &t in &grid.vote_threshold {
                clf.config.vote_threshold = t;
                for (j, (h, point)) in points.iter().enumerate() {
                    let trials = test_trials(&clf, point.as_ref(), &va, &garments)?;
                    for &e in &grid.estimate {
                        // The labels' estimates once (the first estimator's run); the point
                        // estimate once per spacing.
                        let point_run = e == Estimate::Point;
                        if (point_run && point.is_none()) || (!point_run && j > 0) {
                            continue;
                        }
                        let (score, accuracy, discarded) = score(&trials, garments.len(), e);
                        let spacing = if point_run { *h } else { None };
                        progress.note(&format!(
                            "λ = {lambda}, metric weight {w}, vote threshold {t}, {} estimate{}: within 15 cm {:.1} %, accuracy {:.1} %, discarded {:.1} %",
                            e.name(),
                            spacing.map(|h| format!(" (sites {h} m apart)")).unwrap_or_default(),
                            100.0 * score,
                            100.0 * accuracy,
                            100.0 * discarded
                        ));
                        candidates.push(Candidate {
                            lambda,
                            metric_weight: w,
                            vote_threshold: t,
                            estimate: e,
                            site_spacing_m: spacing,
                            score,
                            accuracy,
                            discarded,
                        });
                        let mut c = cw.clone();
                        c.classifier.vote_threshold = t;
                        c.grasp_estimate = e;
                        if let Some(h) = h {
                            c.point.site_spacing_m = *h;
                        }
                        c.point.radius_cm = coverage_radius(&trials);
                        configs.push(c);
                    }
                }
            }
        }
    }
    let best = best_candidate(&candidates);
    Ok(Selection {
        config: configs[best].clone(),
        candidates,
        best,
    })
}

/// The training and validation features of one λ: a codebook learned at that λ from the
/// training views, both sets coded with it and pooled (metric extent at weight 1).
fn lambda_features(
    ds: &Dataset,
    validation: &[PathBuf],
    garments: &[super::GarmentInfo],
    cfg: &PipelineConfig,
    progress: Progress<'_>,
) -> Result<(FeatureSet, FeatureSet)> {
    let dsift = DenseSift::new(cfg.sift.clone())?;
    let views = load_views(ds, garments, cfg, progress)?;
    let sample = sample_descriptors(
        &views,
        &dsift,
        cfg.descriptors_per_view,
        cfg.max_codebook_samples,
        cfg.seed,
        progress,
    )?;
    let mut learner = DictionaryLearner::new(sparse_code::DictConfig {
        seed: cfg.seed,
        ..cfg.dict.clone()
    })?;
    let codebook = learner.fit(MatrixView::new(&sample, 128)?)?.clone();
    let encoder = Encoder::new(&codebook, &cfg.dict.lasso_config())?;
    let train = pooled_features(&views, &dsift, &encoder, cfg, codebook.k, progress)?;
    drop(views);
    let mut vals = Vec::new();
    for v in validation {
        if super::external::is_external(v) {
            vals.push(super::external::external_features(
                v,
                &provisional(cfg, &codebook, garments),
            )?);
            continue;
        }
        let vds = Dataset::open(v)?;
        let vv = load_views(&vds, garments, &cfg.every_group(), progress)?;
        vals.push(pooled_features(
            &vv, &dsift, &encoder, cfg, codebook.k, progress,
        )?);
    }
    Ok((train, concat(vals)))
}

/// A model of one λ's codebook and configuration before its classifiers are fitted: what
/// recognition's path needs to code and pool an external set's frames exactly as the trained
/// model will.
fn provisional(
    cfg: &PipelineConfig,
    codebook: &sparse_code::Codebook,
    garments: &[super::GarmentInfo],
) -> super::Model {
    super::Model {
        format: super::model::MODEL_FORMAT,
        code_version: super::model::CODE_VERSION.into(),
        config: cfg.clone(),
        codebook: codebook.clone(),
        classifier: classifier::TwoLayerClassifier::new(cfg.classifier.clone()),
        garments: garments.to_vec(),
        training: Default::default(),
        range: Default::default(),
        point: None,
        shapes: Default::default(),
    }
}

/// The best candidate: the highest score, then the higher accuracy, then the fewer discarded;
/// the earlier candidate wins a full tie.
fn best_candidate(candidates: &[Candidate]) -> usize {
    (0..candidates.len())
        .max_by(|&a, &b| {
            let (x, y) = (&candidates[a], &candidates[b]);
            x.score
                .total_cmp(&y.score)
                .then(x.accuracy.total_cmp(&y.accuracy))
                .then(y.discarded.total_cmp(&x.discarded))
                // The earlier candidate wins a full tie.
                .then(b.cmp(&a))
        })
        .expect("the grid is not empty")
}

/// The selection as a Markdown table.
pub fn markdown(sel: &Selection, train: &Path, validation: &[PathBuf]) -> String {
    let mut s = format!(
        "# Hyperparameters chosen on the validation set\n\n- training set: `{}`\n- validation: `{}`\n- score: mean over garments of the fraction of validation grasps within 15 cm, along the cloth where the set says on which garment each grasp was (discarded and mis-categorised grasps fail); ties: accuracy, then fewer discards, then the grid's order; the grasp estimate is the predicted label's point, (continuous) Algorithm 1's mean of the labels it kept, or (point) the grasp point estimator's point at its site spacing\n\n| λ | metric weight | vote threshold | grasp estimate | within 15 cm | accuracy (decided) | discarded |\n|---|---|---|---|---|---|---|\n",
        train.display(),
        validation
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join("`, `")
    );
    for (i, c) in sel.candidates.iter().enumerate() {
        let mark = if i == sel.best { "**" } else { "" };
        s += &format!(
            "| {mark}{}{mark} | {mark}{}{mark} | {mark}{}{mark} | {mark}{}{mark} | {mark}{:.1} %{mark} | {:.1} % | {:.1} % |\n",
            c.lambda,
            c.metric_weight,
            c.vote_threshold,
            match c.site_spacing_m {
                Some(h) => format!("{} ({h} m sites)", c.estimate.name()),
                None => c.estimate.name().to_string(),
            },
            100.0 * c.score,
            100.0 * c.accuracy,
            100.0 * c.discarded
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::conformal_quantile;

    #[test]
    fn the_conformal_radius_takes_the_rank_above_the_plain_quantile() {
        let d: Vec<f64> = (1..=19).map(f64::from).collect();
        // n = 19, c = 0.9: rank ⌈20·0.9⌉ = 18 (the plain quantile's rank is ⌈17.1⌉ = 18 too).
        assert_eq!(conformal_quantile(d.clone(), 0.9), Some(18.0));
        let d: Vec<f64> = (1..=10).map(f64::from).collect();
        // n = 10: rank ⌈9.9⌉ = 10 where the plain quantile takes 9.
        assert_eq!(conformal_quantile(d, 0.9), Some(10.0));
        assert_eq!(conformal_quantile(vec![0.0], 0.9), Some(0.1));
        assert_eq!(conformal_quantile(vec![], 0.9), None);
        // Exchangeable draws: over many splits, a new draw falls within the radius at least
        // 90 % of the time (a fixed pseudo-random sequence; the bound is c, the mean here
        // ≈ 0.91 for n = 10).
        let mut x: u64 = 1;
        let mut next = || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut hit, trials) = (0, 20_000);
        for _ in 0..trials {
            let cal: Vec<f64> = (0..10).map(|_| next()).collect();
            let r = conformal_quantile(cal, 0.9).unwrap();
            if next() <= r {
                hit += 1;
            }
        }
        let share = hit as f64 / trials as f64;
        assert!(share >= 0.895, "{share}");
    }
}
