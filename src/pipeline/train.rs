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
use super::error::{PipelineError, Result};
use super::model::{CODE_VERSION, GarmentInfo, MODEL_FORMAT, Model, TrainingSummary};
use super::range::{ObjectStats, TrainingRange};
use super::view::{self, ViewCrop};
use crate::dataset::Dataset;
use crate::generate::{GenerateConfig, is_garment_file, load_garment};
use crate::variation::GraspTruth;
use ::features::DenseSift;
use classifier::TwoLayerClassifier;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rand::SeedableRng;
use rand::seq::index::sample;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use sparse_code::{DictionaryLearner, Encoder};
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

/// Where a view came from.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewMeta {
    /// Index of the shard in the manifest.
    pub shard: usize,
    /// Layer-1 category id (index into the model's garments).
    pub category: u32,
    pub label: u32,
    pub height_group: u8,
}

/// The cropped views of a dataset.
#[derive(Clone, Debug, Default)]
pub struct ViewSet {
    pub crops: Vec<ViewCrop>,
    /// Focal length of each crop's camera, pixels (for the metric extent).
    pub focal_px: Vec<f64>,
    pub meta: Vec<ViewMeta>,
    /// Per shard (manifest order): where its grasp really was, when the shard records it.
    pub truth: Vec<Option<GraspTruth>>,
    /// Views without any garment pixel.
    pub skipped: usize,
}

impl ViewSet {
    /// The size and shape statistics of every crop ([`super::range`]).
    pub fn stats(&self) -> Vec<ObjectStats> {
        self.crops
            .iter()
            .zip(&self.focal_px)
            .map(|(c, &f)| ObjectStats::of(c, f))
            .collect()
    }
}

/// Pooled feature vectors of a view set (views without descriptors are dropped).
#[derive(Clone, Debug, Default)]
pub struct FeatureSet {
    /// n × d row-major.
    pub x: Vec<f32>,
    pub d: usize,
    pub meta: Vec<ViewMeta>,
    /// Per shard, as [`ViewSet::truth`].
    pub truth: Vec<Option<GraspTruth>>,
    /// Per row, the object's size and shape ([`super::range`]); empty where not computed.
    pub stats: Vec<ObjectStats>,
    pub skipped: usize,
    pub mean_descriptors: f64,
    pub mean_nonzeros: f64,
}

impl FeatureSet {
    pub fn len(&self) -> usize {
        self.meta.len()
    }
    pub fn is_empty(&self) -> bool {
        self.meta.is_empty()
    }
    pub fn row(&self, i: usize) -> &[f32] {
        &self.x[i * self.d..(i + 1) * self.d]
    }
    /// Number of shards the rows index (one past the largest shard index).
    pub fn meta_shards(&self) -> usize {
        self.meta.iter().map(|m| m.shard + 1).max().unwrap_or(0)
    }
    /// Rows where `keep` holds, as a new set.
    pub fn filter(&self, keep: impl Fn(&ViewMeta) -> bool) -> FeatureSet {
        let idx: Vec<usize> = (0..self.len()).filter(|&i| keep(&self.meta[i])).collect();
        FeatureSet {
            x: idx
                .iter()
                .flat_map(|&i| self.row(i).iter().copied())
                .collect(),
            d: self.d,
            meta: idx.iter().map(|&i| self.meta[i].clone()).collect(),
            truth: self.truth.clone(),
            stats: if self.stats.len() == self.len() {
                idx.iter().map(|&i| self.stats[i]).collect()
            } else {
                Vec::new()
            },
            ..Default::default()
        }
    }
}

pub(crate) fn bar(len: u64, prefix: &str, show: bool) -> ProgressBar {
    let pb = ProgressBar::with_draw_target(
        Some(len),
        if show {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        },
    );
    pb.set_style(
        ProgressStyle::with_template(
            "{prefix:>10} [{bar:40}] {pos}/{len} {msg} ({elapsed}, eta {eta})",
        )
        .unwrap()
        .progress_chars("=> "),
    );
    pb.set_prefix(prefix.to_string());
    pb
}

/// The garments of a dataset, in category-id order (sorted by name), with their geometry
/// tables rebuilt from the templates the dataset was generated with.
pub fn dataset_garments(ds: &Dataset) -> Result<Vec<GarmentInfo>> {
    let gen_cfg: GenerateConfig = serde_json::from_value(ds.manifest.config.clone())
        .unwrap_or_else(|_| GenerateConfig {
            size: cloth_sim::Size::M,
            edge_length: 0.015,
            ..Default::default()
        });
    // A user's garment file is found through the dataset's `garments` entries.
    let garment = |name: &str| -> Result<cloth_sim::Garment> {
        for spec in gen_cfg.garments.iter().filter(|s| is_garment_file(s)) {
            let g = load_garment(spec, &gen_cfg, &Default::default())?;
            if g.name == name {
                return Ok(g);
            }
        }
        Ok(cloth_sim::garment::template(
            name,
            gen_cfg.size,
            gen_cfg.edge_length,
        )?)
    };
    let mut names: Vec<&str> = ds
        .manifest
        .shards
        .iter()
        .map(|s| s.garment.as_str())
        .collect();
    names.sort_unstable();
    names.dedup();
    let mut out: Vec<GarmentInfo> = Vec::new();
    for name in names {
        let g = garment(name)?;
        let category = serde_json::to_value(g.category)
            .ok()
            .and_then(|v| v.as_str().map(str::to_owned))
            .unwrap_or_default();
        if let Some(other) = out.iter().find(|o| o.category == category) {
            return Err(PipelineError::Dataset {
                path: ds.dir.clone(),
                reason: format!(
                    "garments {} and {name} are both of category {category}; layer 2 needs one garment per category",
                    other.name
                ),
            });
        }
        out.push(GarmentInfo {
            name: g.name.clone(),
            category,
            labels: g.labels.len(),
            flat: g.geometry.flat.clone(),
            euclidean_cm: g.geometry.euclidean_cm.clone(),
        });
    }
    Ok(out)
}

/// Reads every shard and crops every view (pass 1). `garments` maps garment names to category
/// ids; a shard of an unknown garment is an error.
pub fn load_views(
    ds: &Dataset,
    garments: &[GarmentInfo],
    cfg: &PipelineConfig,
    show: bool,
) -> Result<ViewSet> {
    let ids: BTreeMap<&str, u32> = garments
        .iter()
        .enumerate()
        .map(|(i, g)| (g.name.as_str(), i as u32))
        .collect();
    let pb = bar(ds.manifest.shards.len() as u64, "read+crop", show);
    let mut set = ViewSet::default();
    for (si, (entry, shard)) in ds.manifest.shards.iter().zip(ds.shards()).enumerate() {
        pb.set_message(entry.file.clone());
        let shard = shard?;
        set.truth.push(
            shard
                .meta
                .grasp
                .as_deref()
                .and_then(|j| serde_json::from_str(j).ok()),
        );
        let category =
            *ids.get(shard.meta.garment.as_str())
                .ok_or_else(|| PipelineError::Dataset {
                    path: ds.dir.join(&entry.file),
                    reason: format!(
                        "garment {:?} is not one the model knows ({:?})",
                        shard.meta.garment,
                        ids.keys().collect::<Vec<_>>()
                    ),
                })?;
        let crops: Vec<(Option<ViewCrop>, u8, f64)> = shard
            .views
            .par_iter()
            .map(|v| {
                let (w, h) = (v.intrinsics.width as usize, v.intrinsics.height as usize);
                let c = view::crop_and_resize(
                    w,
                    h,
                    &v.depth,
                    &v.mask,
                    cfg.crop_margin_px,
                    cfg.crop_size_px,
                );
                (c, v.height_group, v.intrinsics.fx)
            })
            .collect();
        for (c, group, fx) in crops {
            if let Some(g) = &cfg.train_groups
                && !g.contains(&group)
                && group != 0
            {
                continue;
            }
            match c {
                Some(c) => {
                    set.crops.push(c);
                    set.focal_px.push(fx);
                    set.meta.push(ViewMeta {
                        shard: si,
                        category,
                        label: shard.meta.label,
                        height_group: group,
                    });
                }
                None => set.skipped += 1,
            }
        }
        pb.inc(1);
    }
    pb.finish_and_clear();
    Ok(set)
}

/// Draws the codebook sample: `per_view` descriptors from every crop (seeded per view), then a
/// seeded uniform subsample down to `max`.
pub fn sample_descriptors(
    views: &ViewSet,
    dsift: &DenseSift,
    per_view: usize,
    max: usize,
    seed: u64,
    show: bool,
) -> Result<Vec<f32>> {
    let pb = bar(views.crops.len() as u64, "sample", show);
    let parts: Vec<Result<Vec<f32>>> = views
        .crops
        .par_iter()
        .enumerate()
        .map(|(i, c)| {
            let d = match view::sift(dsift, c) {
                Ok(d) => d,
                Err(PipelineError::Features(
                    ::features::FeaturesError::TooSmall { .. }
                    | ::features::FeaturesError::EmptyObject { .. },
                )) => {
                    pb.inc(1);
                    return Ok(Vec::new());
                }
                Err(e) => return Err(e),
            };
            let mut rng =
                ChaCha8Rng::seed_from_u64(seed ^ (i as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15));
            let n = d.len();
            let picks = sample(&mut rng, n, per_view.min(n));
            let mut idx = picks.into_vec();
            idx.sort_unstable();
            pb.inc(1);
            Ok(idx
                .iter()
                .flat_map(|&j| d.descriptor(j).iter().copied())
                .collect())
        })
        .collect();
    pb.finish_and_clear();
    let mut all = Vec::new();
    for p in parts {
        all.extend(p?);
    }
    let n = all.len() / 128;
    if n > max {
        let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_add(1));
        let mut idx = sample(&mut rng, n, max).into_vec();
        idx.sort_unstable();
        all = idx
            .iter()
            .flat_map(|&j| all[j * 128..(j + 1) * 128].to_vec())
            .collect();
    }
    Ok(all)
}

/// Codes and pools every crop (pass 2).
pub fn pooled_features(
    views: &ViewSet,
    dsift: &DenseSift,
    encoder: &Encoder<'_>,
    cfg: &PipelineConfig,
    k: usize,
    show: bool,
) -> Result<FeatureSet> {
    let d = cfg.feature_dim(k);
    let pb = bar(views.crops.len() as u64, "features", show);
    let rows: Vec<Result<Option<(Vec<f32>, usize, usize)>>> = views
        .crops
        .par_iter()
        .zip(&views.focal_px)
        .map(|(c, &focal)| {
            let r = (|| {
                let desc = match view::sift(dsift, c) {
                    Ok(d) => d,
                    Err(PipelineError::Features(
                        ::features::FeaturesError::TooSmall { .. }
                        | ::features::FeaturesError::EmptyObject { .. },
                    )) => {
                        return Ok(None);
                    }
                    Err(e) => return Err(e),
                };
                if desc.is_empty() {
                    return Ok(None);
                }
                let codes = encoder.encode(&desc.descriptors)?;
                let pooled = view::pool(&codes, &view::positions(&desc, c), &cfg.pyramid)?;
                Ok(Some((
                    cfg.feature(c, focal, pooled),
                    desc.len(),
                    codes.nnz(),
                )))
            })();
            pb.inc(1);
            r
        })
        .collect();
    pb.finish_and_clear();
    let mut out = FeatureSet {
        d,
        truth: views.truth.clone(),
        skipped: views.skipped,
        ..Default::default()
    };
    let (mut nd, mut nnz) = (0usize, 0usize);
    for ((r, m), (c, &f)) in rows
        .into_iter()
        .zip(&views.meta)
        .zip(views.crops.iter().zip(&views.focal_px))
    {
        match r? {
            Some((v, n, z)) => {
                out.x.extend(v);
                out.meta.push(m.clone());
                out.stats.push(ObjectStats::of(c, f));
                nd += n;
                nnz += z;
            }
            None => out.skipped += 1,
        }
    }
    if !out.meta.is_empty() {
        out.mean_descriptors = nd as f64 / out.meta.len() as f64;
        out.mean_nonzeros = nnz as f64 / nd.max(1) as f64;
    }
    Ok(out)
}

/// Fits the two-layer classifier on a feature set.
pub fn fit_classifier(
    fs: &FeatureSet,
    garments: &[GarmentInfo],
    cfg: &PipelineConfig,
) -> Result<TwoLayerClassifier> {
    let category: Vec<u32> = fs.meta.iter().map(|m| m.category).collect();
    let label: Vec<u32> = fs.meta.iter().map(|m| m.label).collect();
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
    clf.fit(&fs.x, fs.d, &category, &label, geometry)?;
    Ok(clf)
}

/// Checks that a dataset can train the two layers: at least two categories for layer 1 and at
/// least two grasp point labels of every garment for layer 2.
pub fn check_trainable(ds: &Dataset) -> Result<()> {
    let bad = |reason: String| {
        Err(PipelineError::Dataset {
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
pub fn train(data: &Path, cfg: &PipelineConfig, show: bool) -> Result<Model> {
    let t0 = Instant::now();
    cfg.validate()?;
    let ds = Dataset::open(data)?;
    check_trainable(&ds)?;
    let garments = dataset_garments(&ds)?;
    let dsift = DenseSift::new(cfg.sift.clone())?;

    let views = load_views(&ds, &garments, cfg, show)?;
    if views.crops.is_empty() {
        return Err(PipelineError::Dataset {
            path: data.into(),
            reason: "no view shows any garment pixel".into(),
        });
    }
    let range = TrainingRange::from_stats(&views.stats());
    let sample = sample_descriptors(
        &views,
        &dsift,
        cfg.descriptors_per_view,
        cfg.max_codebook_samples,
        cfg.seed,
        show,
    )?;
    let n_sample = sample.len() / 128;
    if n_sample < cfg.dict.n_atoms {
        return Err(PipelineError::Dataset {
            path: data.into(),
            reason: format!(
                "only {n_sample} descriptors for a codebook of {} atoms; lower dict.n_atoms",
                cfg.dict.n_atoms
            ),
        });
    }
    let t_sample = t0.elapsed().as_secs_f64();

    let t1 = Instant::now();
    let pb = bar(0, "codebook", show);
    pb.set_message(format!("{n_sample} descriptors, k = {}", cfg.dict.n_atoms));
    pb.enable_steady_tick(std::time::Duration::from_millis(200));
    let mut learner = DictionaryLearner::new(sparse_code::DictConfig {
        seed: cfg.seed,
        ..cfg.dict.clone()
    })?;
    let codebook = learner.fit(&sample, n_sample, 128)?.clone();
    pb.finish_and_clear();
    let t_codebook = t1.elapsed().as_secs_f64();

    let t2 = Instant::now();
    let encoder = Encoder::new(&codebook, &cfg.dict.lasso_config())?;
    let fs = pooled_features(&views, &dsift, &encoder, cfg, codebook.k, show)?;
    let t_features = t2.elapsed().as_secs_f64();

    let t3 = Instant::now();
    let pb = bar(0, "svm", show);
    pb.set_message(format!("{} views × {} features", fs.len(), fs.d));
    pb.enable_steady_tick(std::time::Duration::from_millis(200));
    let clf = fit_classifier(&fs, &garments, cfg)?;
    pb.finish_and_clear();
    let t_svm = t3.elapsed().as_secs_f64();

    let training = TrainingSummary {
        dataset: data.display().to_string(),
        shards: ds.manifest.shards.len(),
        views: fs.len(),
        views_skipped: fs.skipped,
        codebook_samples: n_sample,
        mean_descriptors_per_view: fs.mean_descriptors,
        mean_nonzeros_per_code: fs.mean_nonzeros,
        seconds_sift_sample: t_sample,
        seconds_codebook: t_codebook,
        seconds_features: t_features,
        seconds_svm: t_svm,
        seconds_total: t0.elapsed().as_secs_f64(),
    };
    Ok(Model {
        format: MODEL_FORMAT,
        code_version: CODE_VERSION.into(),
        config: cfg.clone(),
        codebook,
        classifier: clf,
        garments,
        training,
        range,
    })
}

/// Features of a dataset with a trained model's codebook (for evaluation).
pub fn dataset_features(data: &Path, model: &Model, show: bool) -> Result<(Dataset, FeatureSet)> {
    let ds = Dataset::open(data)?;
    if !ds.manifest.complete {
        return Err(PipelineError::Dataset {
            path: data.into(),
            reason:
                "the dataset is incomplete (its generation was interrupted); rerun `drape generate`"
                    .into(),
        });
    }
    if ds.manifest.shards.is_empty() {
        return Err(PipelineError::Dataset {
            path: data.into(),
            reason: "the manifest lists no shards".into(),
        });
    }
    let cfg = PipelineConfig {
        train_groups: None,
        ..model.config.clone()
    };
    let dsift = DenseSift::new(cfg.sift.clone())?;
    let views = load_views(&ds, &model.garments, &cfg, show)?;
    let encoder = Encoder::new(&model.codebook, &cfg.dict.lasso_config())?;
    let fs = pooled_features(&views, &dsift, &encoder, &cfg, model.codebook.k, show)?;
    Ok((ds, fs))
}
