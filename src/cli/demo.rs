//! `drape demo`: the README's main job at a small scale — training, validation and test sets
//! made by drape's own generator with the paper-scale protocol, a model, its report.

use super::{CliResult, with_bars};
use drape::pipeline::demo::{self, DemoConfig};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    #[arg(long, default_value = "out/demo")]
    out: PathBuf,
    /// Grasp point labels per garment, 1–25, spread evenly over labels 1–25 (every paper
    /// garment has at least 25).
    #[arg(long, default_value_t = drape::pipeline::demo::DEMO_LABELS)]
    labels: u32,
    /// Mesh edge length of the drapes, metres: 0.03, for the demo's time (the protocol
    /// trains at 0.02, the resolution `scripts/mesh-resolution.sh` chose; the garments'
    /// default is `cloth_sim::garment::DEFAULT_EDGE_LENGTH`).
    #[arg(long, value_parser = super::parse_f32, default_value_t = drape::pipeline::demo::DEMO_EDGE_LENGTH)]
    edge_length: f32,
    /// Views per turn of the rotating test capture (Kinect model, perturbed material, another
    /// seed), 1–3600 and within a shard's pixel budget.
    #[arg(long, default_value_t = drape::pipeline::demo::DEMO_TEST_VIEWS)]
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
    let cfg = DemoConfig {
        out: a.out,
        labels: a.labels,
        edge_length: a.edge_length,
        test_views: a.test_views,
        previews: a.previews,
        synthetic: a.synthetic,
    };
    let r = with_bars(|p| demo::run(&cfg, p))?;
    println!(
        "demo complete in {:.1} s: report {}",
        r.seconds,
        r.report.display()
    );
    Ok(())
}
