//! `drape recognize`: one grasp's frames → category and grasp point.

use super::CliResult;
use drape::dataset;
use drape::pipeline::{self, Model};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    #[arg(long)]
    model: PathBuf,
    input: PathBuf,
    /// Depth topic of an MCAP input.
    #[arg(long, default_value = dataset::TOPIC_DEPTH)]
    topic: String,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

pub fn run(a: Args) -> CliResult<()> {
    let m = Model::load(&a.model)?;
    let frames = pipeline::input::read_input(&a.input, &a.topic)?;
    let r = pipeline::recognize::Recognizer::new(&m)?;
    let (rec, _) = r.recognize(&frames)?;
    for s in &rec.skipped {
        eprintln!("warning: skipped {s}");
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&rec).unwrap());
    } else {
        println!("{}: {}", a.input.display(), rec.text());
    }
    Ok(())
}
