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
    /// Descriptors coded over all rows (for the mean per view).
    pub descriptors: usize,
    /// Nonzero code entries over all rows (for the mean per descriptor).
    pub nonzeros: usize,
}

impl FeatureSet {
    /// The rows, `len() × d`.
    pub fn matrix(&self) -> Result<MatrixView<'_>> {
        Ok(MatrixView::new(&self.x, self.d)?)
    }
    /// Mean descriptors per row.
    pub fn mean_descriptors(&self) -> f64 {
        if self.meta.is_empty() {
            0.0
        } else {
            self.descriptors as f64 / self.meta.len() as f64
        }
    }
    /// Mean nonzero code entries per descriptor.
    pub fn mean_nonzeros(&self) -> f64 {
        if self.meta.is_empty() {
            0.0
        } else {
            self.nonzeros as f64 / self.descriptors.max(1) as f64
        }
    }
    /// Appends the rows of the next shard's part (parts are appended in manifest order, each
    /// holding one shard's truth).
    pub fn append(&mut self, part: FeatureSet) {
        if self.meta.is_empty() {
            self.d = part.d;
        }
        self.x.extend(part.x);
        self.meta.extend(part.meta);
        self.truth.extend(part.truth);
        self.stats.extend(part.stats);
        self.skipped += part.skipped;
        self.descriptors += part.descriptors;
        self.nonzeros += part.nonzeros;
    }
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

/// The configuration a dataset was generated with (the defaults of its time where the manifest
/// predates one).
pub fn dataset_config(ds: &Dataset) -> GenerateConfig {
    serde_json::from_value(ds.manifest.config.clone()).unwrap_or_else(|_| GenerateConfig {
        size: cloth_sim::Size::M,
        edge_length: cloth_sim::garment::DEFAULT_EDGE_LENGTH,
        ..Default::default()
    })
}

/// The garments of a dataset, in category-id order (sorted by name), rebuilt from the templates
/// (or garment files) the dataset was generated with, at their own proportions.
pub fn dataset_templates(ds: &Dataset) -> Result<Vec<cloth_sim::Garment>> {
    let gen_cfg = dataset_config(ds);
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
    let mut out: Vec<cloth_sim::Garment> = Vec::new();
    for name in names {
        let g = garment(name)?;
        if let Some(other) = out.iter().find(|o| o.category == g.category) {
            return Err(Error::Training {
                path: ds.dir.clone(),
                reason: format!(
                    "garments {} and {name} are both of category {}; layer 2 needs one garment per category",
                    other.name,
                    g.category.name()
                ),
            });
        }
        out.push(g);
    }
    Ok(out)
}

/// The garments of a dataset, in category-id order (sorted by name), with their geometry
/// tables rebuilt from the templates the dataset was generated with.
pub fn dataset_garments(ds: &Dataset) -> Result<Vec<GarmentInfo>> {
    Ok(dataset_templates(ds)?
        .into_iter()
        .map(|g| GarmentInfo {
            name: g.name.clone(),
            category: g.category.name().to_string(),
            labels: g.labels.len(),
            flat: g.geometry.flat.clone(),
            euclidean_cm: g.geometry.euclidean_cm.clone(),
        })
        .collect())
}

impl ViewSet {
    /// Appends the views of the next shard (parts are appended in manifest order, each holding
    /// one shard's truth).
    pub fn append(&mut self, part: ViewSet) {
        self.crops.extend(part.crops);
        self.focal_px.extend(part.focal_px);
        self.meta.extend(part.meta);
        self.truth.extend(part.truth);
        self.skipped += part.skipped;
    }
}

/// Category ids by garment name, as the model numbers them.
fn category_ids(garments: &[GarmentInfo]) -> BTreeMap<&str, u32> {
    garments
        .iter()
        .enumerate()
        .map(|(i, g)| (g.name.as_str(), i as u32))
        .collect()
}

/// The garment instance a shard's grasp was on: its `--garments` entry at the dataset's size
/// and mesh resolution and the shard's proportions (`None` where the entry is not found).
fn shard_instance(
    ds: &Dataset,
    garment: &str,
    t: &GraspTruth,
) -> Option<crate::dataset::surface::Instance> {
    let cfg = dataset_config(ds);
    let spec = cfg.garments.iter().find(|s| {
        if is_garment_file(s) {
            Path::new(s.as_str()).file_stem().and_then(|f| f.to_str()) == Some(garment)
        } else {
            s.as_str() == garment
        }
    })?;
    Some(crate::dataset::surface::Instance {
        spec: spec.clone(),
        size: cfg.size,
        edge_length: cfg.edge_length,
        // A garment file is used as it is: its proportions cannot be varied.
        proportions: if is_garment_file(spec) {
            Default::default()
        } else {
            t.proportions
        },
    })
}

/// Reads shard `si` of the manifest and crops its views: a part of [`load_views`] (its `truth`
/// holds this shard's alone).
pub fn load_shard_views(
    ds: &Dataset,
    si: usize,
    garments: &[GarmentInfo],
    cfg: &PipelineConfig,
) -> Result<ViewSet> {
    let entry = ds.manifest.shards.get(si).ok_or_else(|| Error::Training {
        path: ds.dir.clone(),
        reason: format!(
            "shard {si} asked for; the manifest lists {}",
            ds.manifest.shards.len()
        ),
    })?;
    let shard = ds.read_shard(entry)?;
    let mut set = ViewSet::default();
    let mut truth: Option<GraspTruth> = shard
        .meta
        .grasp
        .as_deref()
        .and_then(|j| serde_json::from_str(j).ok());
    if let Some(t) = &mut truth {
        t.instance = shard_instance(ds, &shard.meta.garment, t);
    }
    set.truth.push(truth);
    let ids = category_ids(garments);
    let category = *ids
        .get(shard.meta.garment.as_str())
        .ok_or_else(|| Error::Training {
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
    Ok(set)
}

/// Reads every shard and crops every view (pass 1). A shard of a garment not in `garments` is
/// an error.
pub fn load_views(
    ds: &Dataset,
    garments: &[GarmentInfo],
    cfg: &PipelineConfig,
    progress: Progress<'_>,
) -> Result<ViewSet> {
    let pb = progress.phase("read+crop", ds.manifest.shards.len() as u64);
    let mut set = ViewSet::default();
    for (si, entry) in ds.manifest.shards.iter().enumerate() {
        pb.message(&entry.file);
        set.append(load_shard_views(ds, si, garments, cfg)?);
        pb.inc();
    }
    Ok(set)
}

/// The seed of one view's codebook draw: the run's seed, the view's shard and its rank among
/// the shard's views, so that a shard's draw does not depend on the shards before it (a
/// cluster draws them apart, [`Training`]).
fn view_seed(seed: u64, shard: usize, rank: usize) -> u64 {
    let key = ((shard as u64) << 32) ^ rank as u64;
    seed ^ key.wrapping_add(1).wrapping_mul(0x9e37_79b9_7f4a_7c15)
}

/// Draws `per_view` descriptors from every crop, each view seeded by [`view_seed`] (the whole
/// draw, before the cap of [`cap_sample`]).
pub fn sample_views(
    views: &ViewSet,
    dsift: &DenseSift,
    per_view: usize,
    seed: u64,
    progress: Progress<'_>,
) -> Result<Vec<f32>> {
    let pb = progress.phase("sample", views.crops.len() as u64);
    // Views come grouped by shard: a view's rank is its distance from its shard's first.
    let mut rank = Vec::with_capacity(views.meta.len());
    for (i, m) in views.meta.iter().enumerate() {
        let r = if i > 0 && views.meta[i - 1].shard == m.shard {
            rank[i - 1] + 1
        } else {
            0
        };
        rank.push(r);
    }
    let parts: Vec<Result<Vec<f32>>> = views
        .crops
        .par_iter()
        .enumerate()
        .map(|(i, c)| {
            let d = match view::sift(dsift, c) {
                Ok(d) => d,
                Err(Error::Features(
                    ::features::Error::TooSmall { .. } | ::features::Error::EmptyObject { .. },
                )) => {
                    pb.inc();
                    return Ok(Vec::new());
                }
                Err(e) => return Err(e),
            };
            let mut rng = ChaCha8Rng::seed_from_u64(view_seed(seed, views.meta[i].shard, rank[i]));
            let n = d.len();
            let picks = sample(&mut rng, n, per_view.min(n));
            let mut idx = picks.into_vec();
            idx.sort_unstable();
            pb.inc();
            Ok(idx
                .iter()
                .flat_map(|&j| d.descriptor(j).iter().copied())
                .collect())
        })
        .collect();
    drop(pb);
    let mut all = Vec::new();
    for p in parts {
        all.extend(p?);
    }
    Ok(all)
}

/// A seeded uniform subsample of the codebook draw down to `max` descriptors (in draw order).
pub fn cap_sample(all: Vec<f32>, max: usize, seed: u64) -> Vec<f32> {
    let n = all.len() / 128;
    if n <= max {
        return all;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_add(1));
    let mut idx = sample(&mut rng, n, max).into_vec();
    idx.sort_unstable();
    idx.iter()
        .flat_map(|&j| all[j * 128..(j + 1) * 128].iter().copied())
        .collect()
}

/// Draws the codebook sample: `per_view` descriptors from every crop ([`sample_views`]), then
/// a seeded uniform subsample down to `max` ([`cap_sample`]).
pub fn sample_descriptors(
    views: &ViewSet,
    dsift: &DenseSift,
    per_view: usize,
    max: usize,
    seed: u64,
    progress: Progress<'_>,
) -> Result<Vec<f32>> {
    Ok(cap_sample(
        sample_views(views, dsift, per_view, seed, progress)?,
        max,
        seed,
    ))
}

/// Codes and pools every crop (pass 2).
pub fn pooled_features(
    views: &ViewSet,
    dsift: &DenseSift,
    encoder: &Encoder<'_>,
    cfg: &PipelineConfig,
    k: usize,
    progress: Progress<'_>,
) -> Result<FeatureSet> {
    let d = cfg.feature_dim(k);
    let pb = progress.phase("features", views.crops.len() as u64);
    // Per view: its feature vector, descriptor count and non-zeros, or no garment.
    type Row = Result<Option<(Vec<f32>, usize, usize)>>;
    let rows: Vec<Row> = views
        .crops
        .par_iter()
        .zip(&views.focal_px)
        .map(|(c, &focal)| {
            let r = (|| {
                let desc = match view::sift(dsift, c) {
                    Ok(d) => d,
                    Err(Error::Features(
                        ::features::Error::TooSmall { .. } | ::features::Error::EmptyObject { .. },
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
            pb.inc();
            r
        })
        .collect();
    drop(pb);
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
    out.descriptors = nd;
    out.nonzeros = nnz;
    Ok(out)
}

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

/// `drape train`'s options over the paper defaults: the one place where the CLI, `drape select`
/// and `python -m drape.distributed train` turn them into a [`PipelineConfig`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrainOptions {
    /// A JSON file of configuration fields (the rest keep their defaults).
    pub config: Option<std::path::PathBuf>,
    /// Start from [`PipelineConfig::small`] rather than the paper's configuration.
    pub small: bool,
    pub seed: Option<u64>,
    /// Codebook size k (layer 1's columns, when they are the 1×1 level, follow it).
    pub codebook_size: Option<usize>,
    pub lambda: Option<f32>,
    /// Dense SIFT step and bin size, pixels.
    pub step: Option<usize>,
    pub bin: Option<usize>,
    /// Longer side of the resized crop, pixels.
    pub crop_size: Option<usize>,
    /// Height groups to train on.
    pub groups: Option<Vec<u8>>,
}

impl TrainOptions {
    /// The configuration, validated; a key of the file that no field takes is refused.
    pub fn config(&self) -> Result<PipelineConfig> {
        let mut cfg = if self.small {
            PipelineConfig::small()
        } else {
            PipelineConfig::default()
        };
        if let Some(p) = &self.config {
            let bad = |message: String| Error::invalid("config", p.display().to_string(), message);
            let bytes =
                crate::dataset::integrity::read_regular(p, crate::limits::MAX_CONFIG_BYTES)?;
            let text = String::from_utf8_lossy(&bytes);
            let over: serde_json::Value =
                serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
            let mut base = serde_json::to_value(&cfg).map_err(|e| bad(e.to_string()))?;
            merge_json(&mut base, over.clone());
            cfg = serde_json::from_value(base).map_err(|e| bad(e.to_string()))?;
            let parsed = serde_json::to_value(&cfg).map_err(|e| bad(e.to_string()))?;
            crate::config_check::no_unknown_keys(&over, &parsed).map_err(|key| {
                bad(format!(
                    "unknown key {key} (a misspelt field would be ignored)"
                ))
            })?;
        }
        if let Some(s) = self.seed {
            cfg.seed = s;
        }
        if let Some(k) = self.codebook_size {
            cfg.dict.n_atoms = k;
            if let classifier::Layer1Features::Columns { start: 0, .. } =
                cfg.classifier.layer1_features
            {
                cfg.classifier.layer1_features =
                    classifier::Layer1Features::Columns { start: 0, len: k };
            }
        }
        if let Some(l) = self.lambda {
            cfg.dict.lambda = l;
        }
        if let Some(s) = self.step {
            cfg.sift.step = s;
        }
        if let Some(b) = self.bin {
            cfg.sift.bin_size = b;
        }
        if let Some(c) = self.crop_size {
            cfg.crop_size_px = c;
        }
        if self.groups.is_some() {
            cfg.train_groups = self.groups.clone();
        }
        cfg.validate()?;
        Ok(cfg)
    }
}

/// `over` merged into `base`, object by object.
pub fn merge_json(base: &mut serde_json::Value, over: serde_json::Value) {
    match (base, over) {
        (serde_json::Value::Object(b), serde_json::Value::Object(o)) => {
            for (k, v) in o {
                merge_json(b.entry(k).or_insert(serde_json::Value::Null), v);
            }
        }
        (b, o) => *b = o,
    }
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

/// What one shard gives training's first pass: its part of the codebook draw and the size and
/// shape statistics of its views ([`Training::add_sample`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ShardSample {
    /// n × 128 row-major descriptors, `descriptors_per_view` of each view (fewer where a view
    /// has fewer).
    pub descriptors: Vec<f32>,
    /// One per view with a garment pixel.
    pub stats: Vec<ObjectStats>,
}

/// Training shard by shard: the two passes of [`train`] split into one task per shard, for a
/// coordinator that runs them in other processes or on other machines (`drape.distributed`).
///
/// ```text
/// new ─► add_sample(s) for every shard, in order ─► learn_codebook ─►
///        add_features(s) for every shard, in order ─► finish
/// ```
///
/// The shard tasks are [`shard_sample`] and [`shard_features`]; they take the dataset, the
/// shard and (the second) the codebook, and nothing of the others, so they can run anywhere
/// that sees the dataset. Each view's draw is seeded by its shard and rank ([`view_seed`]) and
/// every view is coded alone, so the model equals [`train`]'s (compare
/// [`Model::fingerprint`]; only the timings differ).
pub struct Training {
    data: std::path::PathBuf,
    ds: Dataset,
    garments: Vec<GarmentInfo>,
    cfg: PipelineConfig,
    dsift: DenseSift,
    sample: Vec<f32>,
    stats: Vec<ObjectStats>,
    sampled: usize,
    codebook: Option<sparse_code::Codebook>,
    n_sample: usize,
    features: FeatureSet,
    featured: usize,
    t0: Instant,
    seconds_sift_sample: f64,
    seconds_codebook: f64,
    t_features: Option<Instant>,
}

impl Training {
    /// Checks the configuration and the dataset (complete, trainable) and reads its garments.
    pub fn new(data: &Path, cfg: &PipelineConfig) -> Result<Self> {
        let t0 = Instant::now();
        cfg.validate()?;
        let ds = Dataset::open(data)?;
        check_trainable(&ds)?;
        let garments = dataset_garments(&ds)?;
        Ok(Self {
            data: data.into(),
            dsift: DenseSift::new(cfg.sift.clone())?,
            ds,
            garments,
            cfg: cfg.clone(),
            sample: Vec::new(),
            stats: Vec::new(),
            sampled: 0,
            codebook: None,
            n_sample: 0,
            features: FeatureSet::default(),
            featured: 0,
            t0,
            seconds_sift_sample: 0.0,
            seconds_codebook: 0.0,
            t_features: None,
        })
    }

    /// Shards in the manifest.
    pub fn shards(&self) -> usize {
        self.ds.manifest.shards.len()
    }

    /// The garments, in category-id order.
    pub fn garments(&self) -> &[GarmentInfo] {
        &self.garments
    }

    fn out_of_order(&self, what: &str, si: usize, next: usize) -> Error {
        Error::Training {
            path: self.data.clone(),
            reason: format!(
                "{what} of shard {si} given; training takes the shards in manifest order, and \
                 the next is {next} of {}",
                self.shards()
            ),
        }
    }

    /// Adds shard `si`'s part of the first pass; shards come in manifest order.
    pub fn add_sample(&mut self, si: usize, part: ShardSample) -> Result<()> {
        if si != self.sampled || self.codebook.is_some() {
            return Err(self.out_of_order("the sample", si, self.sampled));
        }
        self.sample.extend(part.descriptors);
        self.stats.extend(part.stats);
        self.sampled += 1;
        Ok(())
    }

    /// Caps the draw and learns the codebook, once every shard's sample is in.
    pub fn learn_codebook(&mut self, progress: Progress<'_>) -> Result<&sparse_code::Codebook> {
        if self.sampled != self.shards() {
            return Err(self.out_of_order("the codebook", self.sampled, self.sampled));
        }
        if self.codebook.is_none() {
            if self.stats.is_empty() {
                return Err(no_garment_pixel(&self.data));
            }
            let cfg = &self.cfg;
            let sample = cap_sample(
                std::mem::take(&mut self.sample),
                cfg.max_codebook_samples,
                cfg.seed,
            );
            let n_sample = sample.len() / 128;
            if n_sample < cfg.dict.n_atoms {
                return Err(Error::Training {
                    path: self.data.clone(),
                    reason: format!(
                        "only {n_sample} descriptors for a codebook of {} atoms; lower dict.n_atoms",
                        cfg.dict.n_atoms
                    ),
                });
            }
            self.seconds_sift_sample = self.t0.elapsed().as_secs_f64();
            let t1 = Instant::now();
            let pb = progress.phase("codebook", 0);
            pb.message(&format!("{n_sample} descriptors, k = {}", cfg.dict.n_atoms));
            let mut learner = DictionaryLearner::new(sparse_code::DictConfig {
                seed: cfg.seed,
                ..cfg.dict.clone()
            })?;
            let codebook = learner
                .fit(MatrixView::with_shape(&sample, n_sample, 128)?)?
                .clone();
            drop(pb);
            self.seconds_codebook = t1.elapsed().as_secs_f64();
            self.n_sample = n_sample;
            self.codebook = Some(codebook);
            self.t_features = Some(Instant::now());
        }
        self.codebook()
    }

    /// The codebook, once learned.
    pub fn codebook(&self) -> Result<&sparse_code::Codebook> {
        self.codebook.as_ref().ok_or_else(|| Error::Training {
            path: self.data.clone(),
            reason: "the codebook is not learned yet (every shard's sample first)".into(),
        })
    }

    /// Adds shard `si`'s pooled features; shards come in manifest order, after the codebook.
    pub fn add_features(&mut self, si: usize, part: FeatureSet) -> Result<()> {
        if si != self.featured || self.codebook.is_none() {
            return Err(self.out_of_order("the features", si, self.featured));
        }
        self.features.append(part);
        self.featured += 1;
        Ok(())
    }

    /// Fits the two layers on the features of every shard and returns the model.
    pub fn finish(self, progress: Progress<'_>) -> Result<Model> {
        if self.featured != self.shards() {
            return Err(self.out_of_order("the model", self.featured, self.featured));
        }
        let codebook = self.codebook()?.clone();
        let seconds_features = self
            .t_features
            .map(|t| t.elapsed().as_secs_f64())
            .unwrap_or(0.0);
        let fs = self.features;
        let t3 = Instant::now();
        let pb = progress.phase("svm", 0);
        pb.message(&format!("{} views × {} features", fs.len(), fs.d));
        let clf = fit_classifier(&fs, &self.garments, &self.cfg)?;
        let point = if self.cfg.point.enabled {
            pb.message("grasp point estimator");
            let gen_cfg = dataset_config(&self.ds);
            let sites = garment_sites(&dataset_templates(&self.ds)?, &gen_cfg, &self.cfg)?;
            fit_point_estimator(&fs, &self.garments, sites, &gen_cfg, &self.cfg)?
        } else {
            None
        };
        drop(pb);
        let training = TrainingSummary {
            dataset: self.data.display().to_string(),
            shards: self.ds.manifest.shards.len(),
            views: fs.len(),
            views_skipped: fs.skipped,
            codebook_samples: self.n_sample,
            mean_descriptors_per_view: fs.mean_descriptors(),
            mean_nonzeros_per_code: fs.mean_nonzeros(),
            seconds_sift_sample: self.seconds_sift_sample,
            seconds_codebook: self.seconds_codebook,
            seconds_features,
            seconds_svm: t3.elapsed().as_secs_f64(),
            seconds_total: self.t0.elapsed().as_secs_f64(),
        };
        Ok(Model {
            format: MODEL_FORMAT,
            code_version: CODE_VERSION.into(),
            config: self.cfg,
            codebook,
            classifier: clf,
            garments: self.garments,
            training,
            range: TrainingRange::from_stats(&self.stats),
            point,
        })
    }
}

/// Training's first pass over shard `si` alone ([`Training::add_sample`]).
pub fn shard_sample(
    ds: &Dataset,
    si: usize,
    garments: &[GarmentInfo],
    cfg: &PipelineConfig,
) -> Result<ShardSample> {
    let views = load_shard_views(ds, si, garments, cfg)?;
    let dsift = DenseSift::new(cfg.sift.clone())?;
    Ok(ShardSample {
        descriptors: sample_views(
            &views,
            &dsift,
            cfg.descriptors_per_view,
            cfg.seed,
            Progress::NONE,
        )?,
        stats: views.stats(),
    })
}

/// The pooled features of shard `si` alone with `codebook` ([`Training::add_features`]; for a
/// trained model's codebook, what [`dataset_features`] gives of this shard).
pub fn shard_features(
    ds: &Dataset,
    si: usize,
    garments: &[GarmentInfo],
    cfg: &PipelineConfig,
    codebook: &sparse_code::Codebook,
) -> Result<FeatureSet> {
    let views = load_shard_views(ds, si, garments, cfg)?;
    let dsift = DenseSift::new(cfg.sift.clone())?;
    let encoder = Encoder::new(codebook, &cfg.dict.lasso_config())?;
    pooled_features(&views, &dsift, &encoder, cfg, codebook.k, Progress::NONE)
}

/// Features of a dataset with a trained model's codebook (for evaluation).
pub fn dataset_features(
    data: &Path,
    model: &Model,
    progress: Progress<'_>,
) -> Result<(Dataset, FeatureSet)> {
    let ds = Dataset::open(data)?;
    if !ds.manifest.complete {
        return Err(Error::Training {
            path: data.into(),
            reason:
                "the dataset is incomplete (its generation was interrupted); rerun `drape generate`"
                    .into(),
        });
    }
    if ds.manifest.shards.is_empty() {
        return Err(Error::Training {
            path: data.into(),
            reason: "the manifest lists no shards".into(),
        });
    }
    let cfg = model.config.every_group();
    let dsift = DenseSift::new(cfg.sift.clone())?;
    let views = load_views(&ds, &model.garments, &cfg, progress)?;
    let encoder = Encoder::new(&model.codebook, &cfg.dict.lasso_config())?;
    let fs = pooled_features(&views, &dsift, &encoder, &cfg, model.codebook.k, progress)?;
    Ok((ds, fs))
}
