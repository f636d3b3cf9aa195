//! `drape select`: hyperparameters chosen on validation sets ([`drape::pipeline::select`]).

use super::{CliResult, with_bars};
use drape::dataset;
use drape::pipeline::{self, train::TrainOptions};
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
pub struct Args {
    /// Training dataset.
    #[arg(long)]
    data: PathBuf,
    /// Validation set(s), disjoint from the training and test sets (repeatable): a drape
    /// dataset, or an external set — a directory with a `truth.json` and depth frames, as
    /// `drape eval --test` takes (another simulator's renders, a robot's recordings).
    #[arg(long, required = true)]
    validation: Vec<PathBuf>,
    /// Configuration file to write (the Markdown table goes beside it, `.md`).
    #[arg(long, default_value = "chosen.json")]
    out: PathBuf,
    /// Base configuration (JSON, as for `drape train --config`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Start from the small test configuration.
    #[arg(long)]
    small: bool,
    /// Lasso λ values to try.
    #[arg(long, value_parser = super::parse_f32, value_delimiter = ',', default_values_t = pipeline::select::Grid::default().lambda)]
    lambda: Vec<f32>,
    /// Metric-extent weights to try (0 = without the garment's metric size).
    #[arg(long, value_parser = super::parse_f32, value_delimiter = ',', default_values_t = pipeline::select::Grid::default().metric_weight)]
    metric_weight: Vec<f32>,
    /// Vote thresholds to try.
    #[arg(long, value_parser = super::parse_f64, value_delimiter = ',', default_values_t = pipeline::select::Grid::default().vote_threshold)]
    vote_threshold: Vec<f64>,
    /// Grasp estimates to try: `label` (the paper: the label Algorithm 1 returns),
    /// `continuous` (its mean of the labels it kept) and `point` (the grasp point estimator's
    /// point of the whole garment, trained on every grasp of the training set — give it a
    /// training set with `--grasps dense` shards).
    #[arg(long, value_delimiter = ',', default_value = "label,continuous,point", value_parser = parse_estimate)]
    estimate: Vec<pipeline::Estimate>,
    /// Site spacings (metres along the cloth) of the grasp point estimator's classes to try
    /// with the `point` estimate.
    #[arg(long, value_delimiter = ',', default_values_t = pipeline::select::Grid::default().site_spacing)]
    site_spacing: Vec<f64>,
}

fn parse_estimate(s: &str) -> Result<pipeline::Estimate, String> {
    match s {
        "label" => Ok(pipeline::Estimate::Label),
        "continuous" => Ok(pipeline::Estimate::Continuous),
        "point" => Ok(pipeline::Estimate::Point),
        _ => Err(format!("`{s}`: expected `label`, `continuous` or `point`")),
    }
}

pub fn run(a: Args) -> CliResult<()> {
    let base = TrainOptions {
        config: a.config,
        small: a.small,
        ..Default::default()
    }
    .config()?;
    let grid = pipeline::select::Grid {
        lambda: a.lambda,
        metric_weight: a.metric_weight,
        vote_threshold: a.vote_threshold,
        estimate: a.estimate,
        site_spacing: a.site_spacing,
    };
    let t = Instant::now();
    let sel = with_bars(|p| pipeline::select::select(&a.data, &a.validation, &base, &grid, p))?;
    let out = a.out;
    dataset::write_atomic(
        &out,
        serde_json::to_string_pretty(&sel.config)
            .unwrap()
            .as_bytes(),
    )?;
    let md = out.with_extension("md");
    dataset::write_atomic(
        &md,
        pipeline::select::markdown(&sel, &a.data, &a.validation).as_bytes(),
    )?;
    let b = &sel.candidates[sel.best];
    println!(
        "chosen in {:.1} s: λ = {}, metric weight {}, vote threshold {}, {} estimate (within 15 cm {:.1} %, accuracy {:.1} %, discarded {:.1} % on validation)",
        t.elapsed().as_secs_f64(),
        b.lambda,
        b.metric_weight,
        b.vote_threshold,
        b.estimate.name(),
        100.0 * b.score,
        100.0 * b.accuracy,
        100.0 * b.discarded
    );
    println!("config: {} (table: {})", out.display(), md.display());
    Ok(())
}
