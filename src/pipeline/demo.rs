//! `drape demo` as a library call: the README's main job at a small scale. Three disjoint
//! sets made by drape's own generator with the paper-scale protocol (`scripts/paper-scale.sh`)
//! — training drapes varied as `--vary train`, a validation set and a test set varied wider
//! (`--vary test`, Kinect noise, rotating and random-pose captures, label and random-point
//! grasps) — a model trained on the first, scored on the second, and the test report (Tables
//! I–III, Fig. 7). With `synthetic`, stand-in shapes replace the drapes (seconds, not a minute).
//! What each step did is reported as [`Progress`] notes.

use super::PipelineConfig;
use super::run::{eval_noted, generate_noted, train_noted};
use crate::dataset::generate::{GenerateConfig, ViewSpec};
use crate::dataset::{self, preview};
use crate::error::Result;
use crate::progress::Progress;
use depth_render::RenderConfig;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The demo's grasp-site spacing, millimetres: coarser than the paper-scale experiment's 8 cm,
/// so that the demo stays a few minutes long.
pub const DEMO_SITE_SPACING_MM: u32 = 250;

/// The demo's mesh edge length, metres: 3 cm drapes about 2.4 times faster than the
/// protocol's 2 cm (the resolution `scripts/mesh-resolution.sh` chose), which keeps the demo
/// within its three minutes.
pub const DEMO_EDGE_LENGTH: f32 = 0.03;

/// The demo's grasp point labels per garment, spread over labels 1–25.
pub const DEMO_LABELS: u32 = 6;

/// The demo's views per turn of the rotating test capture.
pub const DEMO_TEST_VIEWS: usize = 30;

/// What the demo makes, and where.
#[derive(Clone, Debug, PartialEq)]
pub struct DemoConfig {
    /// Output directory (datasets, model, reports).
    pub out: PathBuf,
    /// Grasp point labels per garment, spread evenly over labels 1–25.
    pub labels: u32,
    /// Mesh edge length of the drapes, metres.
    pub edge_length: f32,
    /// Views of the rotating validation capture and of the random-pose test capture.
    pub test_views: usize,
    /// Also write PNG contact sheets of the training shards.
    pub previews: bool,
    /// Synthetic stand-in shapes instead of drapes.
    pub synthetic: bool,
}

impl Default for DemoConfig {
    fn default() -> Self {
        Self {
            out: PathBuf::from("out/demo"),
            labels: DEMO_LABELS,
            edge_length: DEMO_EDGE_LENGTH,
            test_views: DEMO_TEST_VIEWS,
            previews: false,
            synthetic: false,
        }
    }
}

/// The width of the synthetic demo's frames, pixels.
const SYNTHETIC_WIDTH: u32 = 320;

/// The labels the demo spreads its grasps over, 1 ..= this: every paper garment has them.
pub const DEMO_LABEL_RANGE: u32 = 25;

impl DemoConfig {
    /// Checks the counts before any work: no clamp turns a request into another one.
    pub fn validate(&self) -> Result<()> {
        if !(1..=DEMO_LABEL_RANGE).contains(&self.labels) {
            return Err(crate::Error::invalid(
                "labels",
                self.labels,
                format!(
                    "labels per garment must be 1..={DEMO_LABEL_RANGE} (they are spread over labels 1–{DEMO_LABEL_RANGE})"
                ),
            ));
        }
        // The frames the demo renders (synthetic ones are ¾ as high as wide).
        let (w, h) = if self.synthetic {
            (SYNTHETIC_WIDTH as usize, SYNTHETIC_WIDTH as usize * 3 / 4)
        } else {
            let i = depth_render::Intrinsics::default();
            (i.width as usize, i.height as usize)
        };
        crate::config_check::check_views(self.test_views, w, h).map_err(|e| match e {
            crate::Error::InvalidParameter {
                value, requirement, ..
            } => crate::Error::InvalidParameter {
                field: "test_views".into(),
                value,
                requirement,
            },
            e => e,
        })
    }
}

/// Where the demo's test report is, and how long the whole took.
#[derive(Clone, Debug, PartialEq)]
pub struct DemoReport {
    pub report: PathBuf,
    pub seconds: f64,
}

/// Runs the demo (module docs).
pub fn run(cfg: &DemoConfig, progress: Progress<'_>) -> Result<DemoReport> {
    cfg.validate()?;
    if cfg.synthetic {
        run_synthetic(cfg, progress)
    } else {
        run_drapes(cfg, progress)
    }
}

/// The demo on synthetic stand-in shapes (`--synthetic`): seconds, no drapes.
fn run_synthetic(cfg: &DemoConfig, progress: Progress<'_>) -> Result<DemoReport> {
    let (out, labels, test_views) = (&cfg.out, cfg.labels, cfg.test_views);
    let t0 = Instant::now();
    let data = out.join("dataset");
    let test = out.join("test");
    use super::synthetic::{SyntheticConfig, write_dataset};
    let labels: Vec<u32> = (1..=labels).collect();
    progress.note(&format!(
        "1/4 synthetic training set: 3 garments × {} labels × 12 dome views",
        labels.len()
    ));
    let base = SyntheticConfig {
        labels,
        width: SYNTHETIC_WIDTH,
        ..Default::default()
    };
    write_dataset(
        &data,
        &SyntheticConfig {
            seed: 1,
            ..base.clone()
        },
    )?;
    progress.note(&format!(
        "2/4 synthetic unseen test set: seed 2, shape ± 10 %, Kinect noise, rotating capture of {test_views} views"
    ));
    write_dataset(
        &test,
        &SyntheticConfig {
            seed: 2,
            perturb: 0.1,
            kinect: true,
            views: ViewSpec::Rotate(test_views),
            ..base
        },
    )?;
    progress.note("3/4 training");
    let model_path = out.join("model.drape");
    train_noted(progress, &data, &model_path, &PipelineConfig::default())?;
    progress.note("4/4 evaluation");
    let report = eval_noted(
        progress,
        &model_path,
        &data,
        std::slice::from_ref(&test),
        false,
        &out.join("report"),
    )?;
    Ok(DemoReport {
        report,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// The demo on real drapes: the paper-scale protocol's three sets at a small scale.
fn run_drapes(cfg: &DemoConfig, progress: Progress<'_>) -> Result<DemoReport> {
    let DemoConfig {
        out,
        labels,
        edge_length,
        test_views,
        previews,
        ..
    } = cfg.clone();
    let t0 = Instant::now();
    let jobs = crate::config_check::all_cores();
    let data = out.join("dataset");
    let test = out.join("test");
    let picked = spread_labels(labels, DEMO_LABEL_RANGE);
    // Three disjoint sets, as the paper-scale experiment makes them: training drapes
    // varied as `--vary train` (seed 1), a validation set and a test set varied wider
    // (`--vary test`, seeds 2 and 3, Kinect noise, rotating and random-pose captures),
    // the test set with grasps at random points besides the labels.
    let cfg = GenerateConfig {
        labels: Some(picked.clone()),
        grasps: crate::dataset::variation::GraspSpec::LabelsAndDense(DEMO_SITE_SPACING_MM),
        edge_length,
        seed: 1,
        sensor: "kinect".into(),
        variation: crate::dataset::variation::Variation::train(),
        ..Default::default()
    };
    progress.note(&format!(
        "1/5 training set: {} garments × (labels {picked:?} and grasp sites {} cm apart over the whole garment) × 90 dome views (Kinect sensor, {:.1} cm mesh, varied drapes)",
        cfg.garments.len(),
        DEMO_SITE_SPACING_MM / 10,
        edge_length * 100.0
    ));
    // The demo's own datasets are regenerated when an older build made them (resuming
    // would be refused: their drapes differ).
    let make = |dir: &Path, c: &GenerateConfig| {
        let stale = crate::dataset::generate::made_by_another_build(dir);
        if stale {
            progress.note(&format!(
                "   ({} was made by another build: regenerating it)",
                dir.display()
            ));
        }
        generate_noted(progress, dir, c, stale, jobs, &RenderConfig::default())
    };
    make(&data, &cfg)?;
    let held_out = |seed: u64, views: ViewSpec, grasps| GenerateConfig {
        labels: Some(picked.clone()),
        edge_length,
        seed,
        sensor: "kinect".into(),
        views,
        grasps,
        variation: crate::dataset::variation::Variation::test(),
        ..Default::default()
    };
    let val = out.join("validation");
    progress.note(&format!(
        "2/5 validation set: seed 2, wider variation, Kinect noise (varied), rotating capture of {test_views} views"
    ));
    make(
        &val,
        &held_out(2, ViewSpec::Rotate(test_views), Default::default()),
    )?;
    let test_random = out.join("test-random");
    progress.note(&format!(
        "3/5 test set: seed 3, {test_views} random camera poses; label grasps and 2 random-point grasps per garment"
    ));
    make(
        &test,
        &held_out(3, ViewSpec::Random(test_views), Default::default()),
    )?;
    make(
        &test_random,
        &held_out(
            4,
            ViewSpec::Random(test_views),
            crate::dataset::variation::GraspSpec::Random(2),
        ),
    )?;
    if previews {
        let ds = dataset::Dataset::open(&data)?;
        for (entry, shard) in ds.manifest.shards.iter().zip(ds.shards()) {
            let png = out.join(entry.file.replace(".mcap", ".png"));
            preview::write_preview(&shard?, &png, 128)?;
        }
    }
    progress.note("4/5 training, and scoring on the validation set");
    let model_path = out.join("model.drape");
    let pcfg = PipelineConfig::default();
    train_noted(progress, &data, &model_path, &pcfg)?;
    eval_noted(
        progress,
        &model_path,
        &data,
        std::slice::from_ref(&val),
        true,
        &out.join("validation-report"),
    )?;
    progress.note("5/5 evaluation on the test set");
    let report = eval_noted(
        progress,
        &model_path,
        &data,
        &[test.clone(), test_random.clone()],
        false,
        &out.join("report"),
    )?;
    Ok(DemoReport {
        report,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// `n` labels spread evenly over 1..=max (all of them when n ≥ max).
fn spread_labels(n: u32, max: u32) -> Vec<u32> {
    let n = n.clamp(1, max);
    if n == 1 {
        return vec![1];
    }
    (0..n)
        .map(|i| 1 + (i * (max - 1) + (n - 1) / 2) / (n - 1))
        .collect()
}
