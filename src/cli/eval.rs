//! `drape eval`: Tables I–III, Fig. 7 and the confusion matrices of a model, one Markdown report.

use super::{CliResult, with_bars};
use drape::pipeline::run::eval_noted;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    #[arg(long)]
    model: PathBuf,
    /// Simulated dataset for Table I (normally the training set); not needed with
    /// --model-only.
    #[arg(long, required_unless_present = "model_only")]
    data: Option<PathBuf>,
    /// Separate test set for Tables II, III and Fig. 7 (default: --data, flagged in the
    /// report): a dataset from `drape generate`, or a directory with a `truth.json` and
    /// depth frames (see the README). Repeat to score several as one test set (e.g. the
    /// label grasps and the random-point grasps).
    #[arg(long)]
    test: Vec<PathBuf>,
    /// Score the model as trained only (Tables II, III, Fig. 7): no Table I and no
    /// classifiers retrained on subsets of the training views — the quick scoring of a
    /// validation set. --data is then not needed.
    #[arg(long)]
    model_only: bool,
    /// Report directory.
    #[arg(long, default_value = "out/report")]
    out: PathBuf,
}

pub fn run(a: Args) -> CliResult<()> {
    // Without --data (--model-only) the report names the dataset the model was trained on.
    let data = a.data.unwrap_or_default();
    with_bars(|p| eval_noted(p, &a.model, &data, &a.test, a.model_only, &a.out))?;
    Ok(())
}
