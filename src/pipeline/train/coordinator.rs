//! Training shard by shard, for a coordinator that runs the shard tasks in other processes or
//! on other machines (`drape.distributed`, on Ray): the tasks see one shard each, the
//! [`Training`] state machine takes their parts in shard order and gives the model [`train`]
//! gives.

use super::*;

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
/// that sees the dataset. Each view's draw is seeded by its shard and rank (`view_seed`) and
/// every view is coded alone, so the model equals [`train`]'s (compare
/// [`Model::fingerprint`]; only the timings differ).
pub struct Training {
    pub(super) data: std::path::PathBuf,
    pub(super) ds: Dataset,
    pub(super) garments: Vec<GarmentInfo>,
    pub(super) cfg: PipelineConfig,
    pub(super) dsift: DenseSift,
    pub(super) sample: Vec<f32>,
    pub(super) stats: Vec<ObjectStats>,
    pub(super) sampled: usize,
    pub(super) codebook: Option<sparse_code::Codebook>,
    pub(super) n_sample: usize,
    pub(super) features: FeatureSet,
    pub(super) featured: usize,
    pub(super) t0: Instant,
    pub(super) seconds_sift_sample: f64,
    pub(super) seconds_codebook: f64,
    pub(super) t_features: Option<Instant>,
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
        let shapes = match &point {
            Some(p) => super::fit_shapes(&self.ds, &fs, &self.garments, p, progress)?,
            None => Default::default(),
        };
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
            shapes,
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
