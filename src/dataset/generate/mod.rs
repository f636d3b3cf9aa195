//! The batch job behind `drape generate`: for every (garment, grasp point label) shard, drape
//! the garment to rest ([`cloth_sim`]), photograph it from every view with the gripper in the
//! scene ([`depth_render`]), apply the sensor model, and write the shard ([`crate::dataset`]).
//!
//! Shards run in parallel; each is written under a temporary name and renamed when complete,
//! so a killed run leaves only finished shards, and a rerun skips them and redoes the rest. The
//! manifest records the generation config and the drape's solver revision: a rerun with
//! another config, or by a build that drapes differently, is refused unless forced, so a
//! dataset never mixes two configurations or two solvers' drapes. Every random choice (material
//! perturbation, sensor noise) is seeded from the dataset seed and the shard's identity, so the
//! same seed gives identical files whatever the number of jobs.
//!
//! A run is three phases, [`prepare`] (under the dataset's lock), [`make_planned_shard`] for each
//! shard (in any process) and [`finish`], so that a coordinator that runs the shards elsewhere
//! (the Python `drape.distributed`, on Ray) writes what [`generate`] writes.

use crate::dataset::variation::{self, GraspSpec, GraspTruth, Variation};
use crate::dataset::{self, Manifest, ManifestShard, ShardMeta, ViewRecord};
use crate::error::{Error, IoContext, Result};
use crate::limits::MAX_VIEWS;
use crate::progress::Phase;
pub use crate::progress::Progress;
use cloth_sim::{Garment, Size, gripper::Gripper, sim};
use depth_render::{DepthFrame, Intrinsics, Mesh, RenderConfig, Renderer, SensorModel, View};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion};
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use std::fs;
use std::path::Path;
use std::sync::Mutex;

mod finish;
mod plan;
mod shard;

use finish::write_planned;
pub use finish::*;
use plan::prepare_loaded;
pub use plan::*;
use shard::fnv;
pub use shard::*;

/// Which views each shard holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ViewSpec {
    /// The 90-camera dome (height groups 1–5).
    Dome,
    /// A camera at fixed height while the garment turns about the vertical axis: N views a turn.
    Rotate(usize),
    /// N cameras at random poses around the garment ([`variation::random_views`]).
    Random(usize),
}

impl std::str::FromStr for ViewSpec {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        let bad = |m: &str| Error::invalid("views", s, m);
        let count = |n: &str| match n.parse::<usize>() {
            Ok(n) if (1..=MAX_VIEWS).contains(&n) => Ok(n),
            _ => Err(bad(&format!("N must lie in 1..={MAX_VIEWS}"))),
        };
        match s {
            "dome" => Ok(ViewSpec::Dome),
            _ => {
                if let Some(n) = s.strip_prefix("rotate:") {
                    Ok(ViewSpec::Rotate(count(n)?))
                } else if let Some(n) = s.strip_prefix("random:") {
                    Ok(ViewSpec::Random(count(n)?))
                } else {
                    Err(bad("expected `dome`, `rotate:N` or `random:N`"))
                }
            }
        }
    }
}

/// Everything that determines a dataset's content.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GenerateConfig {
    pub garments: Vec<String>,
    /// Grasp point labels to drape; `None` = every label of each garment.
    pub labels: Option<Vec<u32>>,
    pub size: Size,
    /// Target mesh edge length, metres.
    pub edge_length: f32,
    pub views: ViewSpec,
    /// `ideal` or `kinect`.
    pub sensor: String,
    pub seed: u64,
    /// Relative perturbation of stiffness and density, uniform in ±this (0 = the presets).
    pub perturb_material: f64,
    pub drape: sim::DrapeConfig,
    pub intrinsics: Intrinsics,
    pub dome: depth_render::DomeConfig,
    pub rotation: depth_render::RotationConfig,
    /// Where the gripper closes: the labels, or random points of the garment.
    #[serde(default)]
    pub grasps: GraspSpec,
    /// What varies from drape to drape ([`variation`]).
    #[serde(default)]
    pub variation: Variation,
    /// Cameras to draw from, one per shard (uniformly, seeded by the shard), so that a model
    /// is trained for more than one camera; empty: every shard through `intrinsics`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub cameras: Vec<Intrinsics>,
}

/// Most cameras a dataset draws from.
pub const MAX_CAMERAS: usize = 16;

impl Default for GenerateConfig {
    fn default() -> Self {
        Self {
            garments: vec!["sweater".into(), "jeans".into(), "shorts".into()],
            labels: None,
            size: Size::M,
            edge_length: cloth_sim::garment::DEFAULT_EDGE_LENGTH,
            views: ViewSpec::Dome,
            sensor: "ideal".into(),
            seed: 0,
            perturb_material: 0.0,
            drape: sim::DrapeConfig::default(),
            intrinsics: Intrinsics::default(),
            dome: depth_render::DomeConfig::default(),
            rotation: depth_render::RotationConfig::default(),
            grasps: GraspSpec::Labels,
            variation: Variation::none(),
            cameras: Vec::new(),
        }
    }
}

impl GenerateConfig {
    /// Checks the options that reach an allocation or a draw before any work.
    pub fn validate(&self) -> Result<()> {
        self.sensor_model()?;
        self.variation.validate()?;
        check_sizes(self)
    }

    /// The camera shard `key` is rendered through: drawn from `cameras` by its own seed
    /// (the variation's draws stay as they are), else `intrinsics`.
    fn shard_camera(&self, key: &[u8]) -> Intrinsics {
        if self.cameras.is_empty() {
            return self.intrinsics;
        }
        let k = fnv(&[b"camera", &self.seed.to_le_bytes(), key]) % self.cameras.len() as u64;
        self.cameras[k as usize]
    }

    pub fn sensor_model(&self) -> Result<SensorModel> {
        match self.sensor.as_str() {
            "ideal" => Ok(SensorModel::Ideal),
            "kinect" => Ok(SensorModel::Kinect(Default::default())),
            s => Err(Error::invalid("sensor", s, "expected `ideal` or `kinect`")),
        }
    }
}

/// The sizes, duplicates and numeric ranges of a request, against [`crate::limits`].
fn check_sizes(cfg: &GenerateConfig) -> Result<()> {
    use crate::config_check::{check_views, distinct};
    use crate::limits::MAX_LABEL;
    if cfg.garments.is_empty() {
        return Err(Error::invalid("garments", "", "no garment given"));
    }
    if cfg.garments.iter().any(|g| g.trim().is_empty()) {
        return Err(Error::invalid(
            "garments",
            format!("{:?}", cfg.garments.join(",")),
            "an empty item in the list: name each garment once, separated by commas",
        ));
    }
    // Two entries would make two workers write the same shard files at once.
    distinct("garments", &cfg.garments)?;
    if let Some(labels) = &cfg.labels {
        if labels.is_empty() {
            return Err(Error::invalid(
                "labels",
                "",
                "no label given (omit --labels for every label of each garment)",
            ));
        }
        for &l in labels {
            if l == 0 || l > MAX_LABEL {
                return Err(Error::invalid(
                    "labels",
                    l,
                    format!("grasp point labels are 1..={MAX_LABEL}"),
                ));
            }
        }
        distinct("labels", labels)?;
    }
    // A configuration file reaches here without the `random:N` parser's check.
    if let crate::dataset::variation::GraspSpec::Random(n) = cfg.grasps {
        let max = crate::dataset::variation::MAX_RANDOM_GRASPS;
        if !(1..=max).contains(&n) {
            return Err(Error::invalid(
                "grasps",
                format!("random:{n}"),
                format!("random:N needs N in 1..={max}"),
            ));
        }
    }
    let p = cfg.perturb_material;
    if !(p.is_finite() && (0.0..1.0).contains(&p)) {
        return Err(Error::invalid(
            "perturb_material",
            p,
            "must be a fraction in [0, 1): stiffness and density are scaled by 1 ± it",
        ));
    }
    // The templates' own range, checked by their owner before any garment is built.
    cloth_sim::garment::TemplateConfig {
        edge_length: cfg.edge_length,
        ..Default::default()
    }
    .validate()?;
    let views = match cfg.views {
        ViewSpec::Dome => cfg.dome.ring_cameras.iter().map(|&n| n as usize).sum(),
        ViewSpec::Rotate(n) => n.saturating_mul(cfg.rotation.turns as usize),
        ViewSpec::Random(n) => n,
    };
    if cfg.cameras.len() > MAX_CAMERAS {
        return Err(Error::invalid(
            "cameras",
            cfg.cameras.len(),
            format!("at most {} cameras", MAX_CAMERAS),
        ));
    }
    for c in std::iter::once(&cfg.intrinsics).chain(&cfg.cameras) {
        check_views(views, c.width as usize, c.height as usize)?;
    }
    Ok(())
}

/// What happened to each shard.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct GenerateReport {
    pub written: usize,
    pub skipped: usize,
    pub not_at_rest: Vec<String>,
    /// Finished shards found damaged on resuming, and rewritten: file and what was wrong.
    pub rewritten: Vec<(String, String)>,
}

impl GenerateReport {
    /// What a run did, for a person: the shards written and kept, then a warning line for each
    /// shard rewritten because it was damaged and one for the drapes not at rest.
    pub fn describe(&self, out: &Path, seconds: f64) -> String {
        let mut s = format!(
            "{}: {} shards written, {} already complete, in {seconds:.1} s",
            out.display(),
            self.written,
            self.skipped
        );
        for (file, why) in &self.rewritten {
            s += &format!("\nwarning: rewrote {file}, which was damaged: {why}");
        }
        if !self.not_at_rest.is_empty() {
            s += &format!(
                "\nwarning: {} drapes hit the step budget before rest: {}",
                self.not_at_rest.len(),
                self.not_at_rest.join(", ")
            );
        }
        s
    }
}

/// What a dataset records as the code that made it: the crate version and the drape's
/// [`sim::SOLVER_REVISION`], which changes with the drapes (the crate version need not).
pub fn code_version() -> String {
    format!(
        "{} (drape solver revision {}, generator revision {GENERATOR_REVISION})",
        env!("CARGO_PKG_VERSION"),
        sim::SOLVER_REVISION
    )
}

/// The revision of what the generator draws and records around the drape (grasp, seeds,
/// capture, metadata): bumped with every change that alters a shard's bytes for the same
/// configuration. 2: the dataset seed reaches the drape, the variation, the grasp truth.
/// 3: the start's curl. 4: the drape's layer crossings in its statistics and the manifest.
/// 5: the gripper's tilt (the presets tilt it). 6: each shard records the file it was made as
/// and its configuration's digest (what a resumed run checks it against), and its grasp truth
/// the grasp point's layer, panel and place on its garment (and, for `--grasps dense`, its
/// site). 7: the garment's family point, its cloth and its size in the grasp truth.
pub const GENERATOR_REVISION: u32 = 7;

/// Whether `out` holds a dataset begun by a build whose drapes differ (another
/// [`code_version`]), which [`generate`] refuses to resume unless forced.
pub fn made_by_another_build(out: &Path) -> bool {
    dataset::read_manifest(&out.join(dataset::MANIFEST))
        .is_ok_and(|m| m.code_version != code_version())
}

/// Generates (or resumes) the dataset in `out`: [`prepare`], [`make_planned_shard`] for every
/// shard of the plan's `todo` on `jobs` threads, [`finish`]. A distributed run calls the same
/// three phases (the shards in other processes), so it writes the same bytes.
pub fn generate(
    out: &Path,
    cfg: &GenerateConfig,
    force: bool,
    jobs: usize,
    render: &RenderConfig,
    progress: Progress<'_>,
) -> Result<GenerateReport> {
    cfg.validate()?;
    let jobs = crate::config_check::check_jobs(jobs)?;
    fs::create_dir_all(out).at(out)?;
    // Held until this function returns: one writer per dataset.
    let lock = crate::dataset::lock::DatasetLock::acquire(out)?;
    let (plan, garments) = prepare_loaded(&lock, cfg, force)?;
    // Phase "shards": one unit a shard, those kept from an earlier run done at once; the
    // message names the shard and its stage (drape, render, write).
    let phase = progress.phase("shards", plan.shards.len() as u64);
    phase.set_done(plan.skipped as u64);
    if plan.skipped > 0 {
        phase.note(&format!(
            "resuming: {} of {} shards already complete",
            plan.skipped,
            plan.shards.len()
        ));
    }
    let gripper = Gripper::default_two_finger();
    let renderer = Renderer::new(render)?;
    let todo = &plan.todo;
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<Mutex<Option<Result<ShardOutcome>>>> =
        todo.iter().map(|_| Mutex::new(None)).collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| Error::Threads {
            threads: jobs,
            reason: e.to_string(),
        })?;
    pool.scope(|s| {
        for _ in 0..jobs {
            s.spawn(|_| {
                loop {
                    let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(shard) = todo.get(k) else { break };
                    let r = write_planned(
                        out,
                        cfg,
                        shard,
                        &garments[shard.id.garment],
                        &gripper,
                        &renderer,
                        Some(&phase),
                    );
                    // A slot is written once, by its one worker: never poisoned in use.
                    *results[k].lock().unwrap_or_else(|e| e.into_inner()) = Some(r);
                }
            });
        }
    });
    let mut outcomes = Vec::with_capacity(todo.len());
    let mut first_error = None;
    for r in results {
        match r.into_inner().unwrap_or_else(|e| e.into_inner()) {
            Some(Ok(o)) => outcomes.push(o),
            Some(Err(e)) => {
                first_error.get_or_insert(e);
            }
            // A worker that ended without its result: `finish` names the shard as not written.
            None => {}
        }
    }
    if let Some(e) = first_error {
        return Err(e);
    }
    finish(&lock, cfg, &plan, &outcomes)
}
