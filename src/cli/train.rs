//! `drape train`: dataset → model file.

use super::{CliResult, with_bars};
use drape::pipeline::run::train_noted;
use drape::pipeline::train::TrainOptions;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Dataset directory (from `drape generate`).
    #[arg(long)]
    data: PathBuf,
    /// Model file to write.
    #[arg(long, default_value = "model.drape")]
    out: PathBuf,
    /// A JSON file with the pipeline configuration (fields not given keep their defaults).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Seed of descriptor sampling, dictionary learning and the SVMs.
    #[arg(long)]
    seed: Option<u64>,
    /// Codebook size k.
    #[arg(long)]
    codebook_size: Option<usize>,
    /// Lasso λ (½‖x − Dᵀw‖² + λ‖w‖₁).
    #[arg(long, value_parser = super::parse_f32)]
    lambda: Option<f32>,
    /// Dense SIFT step, pixels of the resized crop.
    #[arg(long)]
    step: Option<usize>,
    /// Dense SIFT bin size, pixels.
    #[arg(long)]
    bin: Option<usize>,
    /// Longer side of the resized crop, pixels.
    #[arg(long)]
    crop_size: Option<usize>,
    /// Train on these height groups only, e.g. `2,3,4` (default: all).
    #[arg(long, value_delimiter = ',')]
    groups: Option<Vec<u8>>,
    /// Use the small, fast configuration (k = 64, 64-pixel crops).
    #[arg(long)]
    small: bool,
}

pub fn run(a: Args) -> CliResult<()> {
    let cfg = TrainOptions {
        config: a.config,
        small: a.small,
        seed: a.seed,
        codebook_size: a.codebook_size,
        lambda: a.lambda,
        step: a.step,
        bin: a.bin,
        crop_size: a.crop_size,
        groups: a.groups,
    }
    .config()?;
    with_bars(|p| train_noted(p, &a.data, &a.out, &cfg))?;
    Ok(())
}
