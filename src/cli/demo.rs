//! `drape demo`: the README's main job at a small scale — training, validation and test sets
//! made by drape's own generator with the paper-scale protocol, a model, its report.

use super::eval::run_eval;
use super::generate::{Backend, all_cores, run_generate};
use super::train::run_train;
use super::{CliResult, pipeline_err};
use drape::generate::{GenerateConfig, ViewSpec};
use drape::pipeline::{self, PipelineConfig};
use drape::{dataset, preview};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args)]
pub struct Args {
    #[arg(long, default_value = "out/demo")]
    out: PathBuf,
    /// Grasp point labels per garment, spread evenly over labels 1–25 (every paper garment
    /// has at least 25).
    #[arg(long, default_value_t = 6)]
    labels: u32,
    /// Mesh edge length of the drapes, metres (the garments' default is 0.015; 0.03 drapes
    /// 4× fewer vertices and keeps the demo within minutes on two cores).
    #[arg(long, default_value_t = 0.03)]
    edge_length: f32,
    /// Views per turn of the rotating test capture (Kinect model, perturbed material, another seed).
    #[arg(long, default_value_t = 30)]
    test_views: usize,
    /// Also write PNG contact sheets of the training shards.
    #[arg(long)]
    previews: bool,
    /// Use synthetic stand-in shapes instead of draped garments (seconds instead of about a
    /// minute on 2 cores; see `drape::pipeline::synthetic`): a 12-camera dome at 320 × 240.
    #[arg(long)]
    synthetic: bool,
}

pub fn run(a: Args) -> CliResult<()> {
    let Args {
        out,
        labels,
        edge_length,
        test_views,
        previews,
        synthetic,
    } = a;
    let t0 = Instant::now();
    let jobs = all_cores();
    let data = out.join("dataset");
    let test = out.join("test");
    if synthetic {
        use pipeline::synthetic::{SyntheticConfig, write_dataset};
        let labels: Vec<u32> = (1..=labels).collect();
        println!(
            "1/4 synthetic training set: 3 garments × {} labels × 12 dome views",
            labels.len()
        );
        let base = SyntheticConfig {
            labels,
            width: 320,
            ..Default::default()
        };
        write_dataset(
            &data,
            &SyntheticConfig {
                seed: 1,
                ..base.clone()
            },
        )
        .map_err(pipeline_err)?;
        println!(
            "2/4 synthetic unseen test set: seed 2, shape ± 10 %, Kinect noise, rotating capture of {test_views} views"
        );
        write_dataset(
            &test,
            &SyntheticConfig {
                seed: 2,
                perturb: 0.1,
                kinect: true,
                views: ViewSpec::Rotate(test_views),
                ..base
            },
        )
        .map_err(pipeline_err)?;
        println!("3/4 training");
        let model_path = out.join("model.drape");
        run_train(&data, &model_path, &PipelineConfig::default())?;
        println!("4/4 evaluation");
        let report = run_eval(
            &model_path,
            &data,
            std::slice::from_ref(&test),
            false,
            &out.join("report"),
        )?;
        println!(
            "demo complete in {:.1} s: report {}",
            t0.elapsed().as_secs_f64(),
            report.display()
        );
        return Ok(());
    }
    let picked = spread_labels(labels, 25);
    // Three disjoint sets, as the paper-scale experiment makes them: training drapes
    // varied as `--vary train` (seed 1), a validation set and a test set varied wider
    // (`--vary test`, seeds 2 and 3, Kinect noise, rotating and random-pose captures),
    // the test set with grasps at random points besides the labels.
    let cfg = GenerateConfig {
        labels: Some(picked.clone()),
        edge_length,
        seed: 1,
        sensor: "kinect".into(),
        variation: drape::variation::Variation::train(),
        ..Default::default()
    };
    println!(
        "1/5 training set: {} garments × labels {picked:?} × 90 dome views (Kinect sensor, {:.1} cm mesh, varied drapes)",
        cfg.garments.len(),
        edge_length * 100.0
    );
    // The demo's own datasets are regenerated when an older build made them (resuming
    // would be refused: their drapes differ).
    let stale = |dir: &Path| {
        let stale = drape::generate::made_by_another_build(dir);
        if stale {
            println!(
                "   ({} was made by another build: regenerating it)",
                dir.display()
            );
        }
        stale
    };
    run_generate(&data, &cfg, stale(&data), jobs, &Backend::Auto.config())?;
    let held_out = |seed: u64, views: ViewSpec, grasps| GenerateConfig {
        labels: Some(picked.clone()),
        edge_length,
        seed,
        sensor: "kinect".into(),
        views,
        grasps,
        variation: drape::variation::Variation::test(),
        ..Default::default()
    };
    let val = out.join("validation");
    println!(
        "2/5 validation set: seed 2, wider variation, Kinect noise (varied), rotating capture of {test_views} views"
    );
    run_generate(
        &val,
        &held_out(2, ViewSpec::Rotate(test_views), Default::default()),
        stale(&val),
        jobs,
        &Backend::Auto.config(),
    )?;
    let test_random = out.join("test-random");
    println!(
        "3/5 test set: seed 3, {test_views} random camera poses; label grasps and 2 random-point grasps per garment"
    );
    run_generate(
        &test,
        &held_out(3, ViewSpec::Random(test_views), Default::default()),
        stale(&test),
        jobs,
        &Backend::Auto.config(),
    )?;
    run_generate(
        &test_random,
        &held_out(
            4,
            ViewSpec::Random(test_views),
            drape::variation::GraspSpec::Random(2),
        ),
        stale(&test_random),
        jobs,
        &Backend::Auto.config(),
    )?;
    if previews {
        let ds = dataset::Dataset::open(&data)?;
        for (entry, shard) in ds.manifest.shards.iter().zip(ds.shards()) {
            let png = out.join(entry.file.replace(".mcap", ".png"));
            preview::write_preview(&shard?, &png, 128)?;
        }
    }
    println!("4/5 training, and scoring on the validation set");
    let model_path = out.join("model.drape");
    let pcfg = PipelineConfig::default();
    run_train(&data, &model_path, &pcfg)?;
    run_eval(
        &model_path,
        &data,
        std::slice::from_ref(&val),
        true,
        &out.join("validation-report"),
    )?;
    println!("5/5 evaluation on the test set");
    let report = run_eval(
        &model_path,
        &data,
        &[test.clone(), test_random.clone()],
        false,
        &out.join("report"),
    )?;
    println!(
        "demo complete in {:.1} s: report {}",
        t0.elapsed().as_secs_f64(),
        report.display()
    );
    Ok(())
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
