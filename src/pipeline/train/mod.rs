//! `drape train`: dataset → model, streaming.
//!
//! 1. Shards are read one at a time; every view is cropped to the garment and resized (only the
//!    small crops stay in memory, about 20 kB a view).
//! 2. Dense SIFT on every crop; `descriptors_per_view` descriptors of each view are drawn
//!    (seeded per view) into the codebook sample, capped at `max_codebook_samples` by a seeded
//!    uniform subsample.
//! 3. The codebook is learned online from the sample (Mairal et al.'s algorithm, [`sparse_code`]).
//! 4. Every view is coded (Lasso) and max-pooled over the spatial pyramid.
//! 5. Layer 1 (RBF SVM over categories) and layer 2 (a linear SVM per category over its grasp
//!    point labels) are trained ([`classifier::TwoLayerClassifier`]).
//!
//! Deterministic for a given seed and thread count.

use super::PipelineConfig;
use super::model::{CODE_VERSION, GarmentInfo, MODEL_FORMAT, Model, TrainingSummary};
use super::range::{ObjectStats, TrainingRange};
use super::view::{self, ViewCrop};
use crate::dataset::Dataset;
use crate::dataset::generate::{GenerateConfig, is_garment_file, load_garment};
use crate::dataset::variation::GraspTruth;
use crate::error::{Error, Result};
use crate::progress::Progress;
use ::features::DenseSift;
use classifier::TwoLayerClassifier;
use matrix::MatrixView;
use rand::SeedableRng;
use rand::seq::index::sample;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use sparse_code::{DictionaryLearner, Encoder};
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

mod coordinator;
mod features;
mod options;
mod shapes;

pub use coordinator::*;
pub use features::*;
pub use options::*;
pub use shapes::fit_shapes;

/// Whether view `m`'s grasp was at (or near) a grasp point label — not at a random point or a
/// grasp site, whose `label` is only the label nearest it.
fn at_label(fs: &FeatureSet, m: &ViewMeta) -> bool {
    fs.truth
        .get(m.shard)
        .and_then(Option::as_ref)
        .is_none_or(|t| !t.random && t.site.is_none())
}

/// Fits the two-layer classifier on a feature set. Layer 2, the paper's label classifier,
/// learns from the grasps at labels alone; layer 1 from every view.
pub fn fit_classifier(
    fs: &FeatureSet,
    garments: &[GarmentInfo],
    cfg: &PipelineConfig,
) -> Result<TwoLayerClassifier> {
    let category: Vec<u32> = fs.meta.iter().map(|m| m.category).collect();
    // A category without a single grasp at a label (a dense-only dataset) trains layer 2 on
    // its grasps' nearest labels instead.
    let labelled: std::collections::BTreeSet<u32> = fs
        .meta
        .iter()
        .filter(|m| at_label(fs, m))
        .map(|m| m.category)
        .collect();
    let label: Vec<u32> = fs
        .meta
        .iter()
        .map(|m| {
            if at_label(fs, m) || !labelled.contains(&m.category) {
                m.label
            } else {
                0
            }
        })
        .collect();
    let geometry = garments.iter().map(|g| g.flat.clone()).collect();
    let mut c = cfg.classifier.clone();
    // The metric extent sits before the pooled codes: layer 1 sees it together with its
    // configured pooled columns when those start at the first (the 1×1 level).
    let m = cfg.metric_dims();
    if let classifier::Layer1Features::Columns { start, len } = c.layer1_features
        && m > 0
    {
        c.layer1_features = if start == 0 {
            classifier::Layer1Features::Columns {
                start: 0,
                len: len + m,
            }
        } else {
            classifier::Layer1Features::Columns {
                start: start + m,
                len,
            }
        };
    }
    c.layer1.seed = cfg.seed;
    c.layer2.seed = cfg.seed;
    let mut clf = TwoLayerClassifier::new(c);
    clf.fit(fs.matrix()?, &category, &label, geometry)?;
    Ok(clf)
}

/// The estimator's site class of every view of `fs` (1-based; [`super::point`]): the site of
/// the model's garment nearest the view's true grasp point, carried over by the garments'
/// extents — from the shard's recorded place on its own garment, else its point taken on the
/// model's garment, else (no truth: a synthetic stand-in) its label's point.
pub fn site_classes(
    fs: &FeatureSet,
    garments: &[GarmentInfo],
    sites: &[super::point::CategorySites],
) -> Vec<u32> {
    fs.meta
        .iter()
        .map(|m| {
            let Some(c) = sites.get(m.category as usize) else {
                return 0;
            };
            let truth = fs.truth.get(m.shard).and_then(Option::as_ref);
            let unit = match truth {
                Some(t) => t.unit.unwrap_or_else(|| c.extent.to_unit(t.point)),
                None => match garments
                    .get(m.category as usize)
                    .and_then(|g| g.flat.get((m.label as usize).wrapping_sub(1)))
                {
                    Some(p) => c.extent.to_unit(*p),
                    None => return 0,
                },
            };
            c.site_of_unit(unit)
        })
        .collect()
}

/// The sites of each garment at the configured spacing, their panels from the templates'
/// patterns (none for garment files).
pub fn garment_sites(
    templates: &[cloth_sim::Garment],
    gen_cfg: &GenerateConfig,
    cfg: &PipelineConfig,
) -> Result<Vec<super::point::CategorySites>> {
    templates
        .par_iter()
        .map(|g| {
            // A garment file's mesh need not follow any pattern.
            let builtin = cloth_sim::Category::from_name(&g.name) == Some(g.category)
                && !gen_cfg.garments.iter().any(|spec| is_garment_file(spec));
            let tc = cloth_sim::garment::TemplateConfig {
                size: gen_cfg.size,
                edge_length: gen_cfg.edge_length,
                ..Default::default()
            };
            let tol = gen_cfg.edge_length as f64;
            super::point::CategorySites::of(g, cfg.point.site_spacing_m, |p| {
                builtin
                    .then(|| cloth_sim::garment::panel_at(g.category, &tc, p, tol))
                    .flatten()
            })
        })
        .collect()
}

/// Fits the grasp point estimator on a feature set (`None` when the configuration leaves it
/// out).
pub fn fit_point_estimator(
    fs: &FeatureSet,
    garments: &[GarmentInfo],
    sites: Vec<super::point::CategorySites>,
    gen_cfg: &GenerateConfig,
    cfg: &PipelineConfig,
) -> Result<Option<super::point::PointEstimator>> {
    if !cfg.point.enabled {
        return Ok(None);
    }
    let classes = site_classes(fs, garments, &sites);
    let category: Vec<u32> = fs.meta.iter().map(|m| m.category).collect();
    let mut pc = cfg.point.clone();
    pc.svm.seed = cfg.seed;
    let mut est = super::point::PointEstimator::fit(pc, sites, fs.matrix()?, &category, &classes)?;
    est.size = gen_cfg.size;
    est.edge_length = gen_cfg.edge_length;
    Ok(Some(est))
}

/// Checks that a dataset can train the two layers: at least two categories for layer 1 and at
/// least two grasp point labels of every garment for layer 2.
pub fn check_trainable(ds: &Dataset) -> Result<()> {
    let bad = |reason: String| {
        Err(Error::Training {
            path: ds.dir.clone(),
            reason,
        })
    };
    // Incomplete first: an interrupted generation's manifest lists no shards yet.
    if !ds.manifest.complete {
        return bad(
            "the dataset is incomplete (its generation was interrupted); rerun `drape generate`"
                .into(),
        );
    }
    if ds.manifest.shards.is_empty() {
        return bad("the manifest lists no shards".into());
    }
    let mut labels: BTreeMap<&str, Vec<u32>> = BTreeMap::new();
    for s in &ds.manifest.shards {
        labels.entry(&s.garment).or_default().push(s.label);
    }
    for (g, l) in &mut labels {
        l.sort_unstable();
        l.dedup();
        if l.len() < 2 {
            return bad(format!(
                "garment {g} has only grasp point label {:?}; layer 2 needs at least two labels per garment",
                l
            ));
        }
    }
    if labels.len() < 2 {
        return bad(format!(
            "only one garment category ({}); layer 1 needs at least two",
            labels.keys().next().copied().unwrap_or("")
        ));
    }
    Ok(())
}

/// Trains a model on the dataset in `data`.
pub fn train(data: &Path, cfg: &PipelineConfig, progress: Progress<'_>) -> Result<Model> {
    let mut run = Training::new(data, cfg)?;
    let views = load_views(&run.ds, &run.garments, cfg, progress)?;
    if views.crops.is_empty() {
        return Err(no_garment_pixel(data));
    }
    run.stats = views.stats();
    run.sample = sample_views(
        &views,
        &run.dsift,
        cfg.descriptors_per_view,
        cfg.seed,
        progress,
    )?;
    run.sampled = run.shards();
    run.learn_codebook(progress)?;
    let encoder = Encoder::new(run.codebook()?, &cfg.dict.lasso_config())?;
    run.features = pooled_features(
        &views,
        &run.dsift,
        &encoder,
        cfg,
        run.codebook()?.k,
        progress,
    )?;
    run.featured = run.shards();
    run.finish(progress)
}

/// [`train`], then the model written to `out` (atomically); `out` is checked first, so that an
/// unwritable path is refused before the work, not after it.
pub fn train_to_file(
    data: &Path,
    out: &Path,
    cfg: &PipelineConfig,
    progress: Progress<'_>,
) -> Result<Model> {
    crate::config_check::output_file(out)?;
    let model = train(data, cfg, progress)?;
    model.save(out)?;
    Ok(model)
}

fn no_garment_pixel(data: &Path) -> Error {
    Error::Training {
        path: data.into(),
        reason: "no view shows any garment pixel".into(),
    }
}
