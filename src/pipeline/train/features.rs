//! Training's two passes over the views: every shard's views cropped (pass 1) and a seeded
//! draw of their dense SIFT descriptors for the codebook; then every crop coded and pooled
//! (pass 2). Also what a dataset says of its garments: the configuration it was generated
//! with and the garment instance of each grasp.

use super::*;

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
    /// The size and shape statistics of every crop ([`crate::pipeline::range`]).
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
    /// Per row, the object's size and shape ([`crate::pipeline::range`]); empty where not computed.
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
pub(crate) fn category_ids(garments: &[GarmentInfo]) -> BTreeMap<&str, u32> {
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

/// Draws `per_view` descriptors from every crop, each view seeded by `view_seed` (the whole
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
