//! `drape eval`: Tables I–III, Fig. 7 and the confusion matrices of a model, one Markdown report.

use super::{CliResult, pipeline_err};
use drape::Error;
use drape::pipeline::{self, Model};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args)]
pub struct Args {
    #[arg(long)]
    model: PathBuf,
    /// Simulated dataset for Table I (normally the training set).
    #[arg(long)]
    data: PathBuf,
    /// Separate test set for Tables II, III and Fig. 7 (default: --data, flagged in the
    /// report): a dataset from `drape generate`, or a directory with a `truth.json` and
    /// depth frames (see the README). Repeat to score several as one test set (e.g. the
    /// label grasps and the random-point grasps).
    #[arg(long)]
    test: Vec<PathBuf>,
    /// Score the model as trained only (Tables II, III, Fig. 7): no Table I and no
    /// classifiers retrained on subsets of the training views — the quick scoring of a
    /// validation set. --data is then not read.
    #[arg(long)]
    model_only: bool,
    /// Report directory.
    #[arg(long, default_value = "out/report")]
    out: PathBuf,
}

pub fn run(a: Args) -> CliResult<()> {
    run_eval(&a.model, &a.data, &a.test, a.model_only, &a.out)?;
    Ok(())
}

/// Evaluates, writes the report and prints the headline figures; returns the report's path.
pub(super) fn run_eval(
    model_path: &Path,
    data: &Path,
    test: &[PathBuf],
    model_only: bool,
    out: &Path,
) -> CliResult<PathBuf> {
    let model = Model::load(model_path).map_err(pipeline_err)?;
    let t = Instant::now();
    let mut sets = Vec::new();
    for p in test {
        sets.push(if pipeline::external::is_external(p) {
            pipeline::external::external_features(p, &model).map_err(pipeline_err)?
        } else {
            pipeline::train::dataset_features(p, &model, true)
                .map_err(pipeline_err)?
                .1
        });
    }
    let test_names = if test.is_empty() {
        data.display().to_string()
    } else {
        test.iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join("`, `")
    };
    let ev = if model_only {
        if sets.is_empty() {
            return Err(Error::Invalid {
                field: "model-only",
                value: "set".into(),
                message: "needs at least one --test set".into(),
            }
            .into());
        }
        pipeline::eval::evaluate_model(&model, &pipeline::eval::concat(sets))
            .map_err(pipeline_err)?
    } else {
        let (_, train) =
            pipeline::train::dataset_features(data, &model, true).map_err(pipeline_err)?;
        let unseen = !sets.is_empty();
        let testf = if unseen {
            pipeline::eval::concat(sets)
        } else {
            train.clone()
        };
        pipeline::eval::evaluate(&model, &train, &testf, unseen, true).map_err(pipeline_err)?
    };
    let report =
        pipeline::report::write_report(out, &model, &ev, model_path, data, Path::new(&test_names))
            .map_err(pipeline_err)?;
    println!("evaluation in {:.1} s", t.elapsed().as_secs_f64());
    print!("{}", summary(&model, &ev));
    println!("report: {}", report.display());
    Ok(report)
}

fn summary(model: &Model, ev: &pipeline::eval::Evaluation) -> String {
    let mut s = String::new();
    for g in &model.garments {
        let best = ev
            .table1
            .iter()
            .filter(|c| c.garment == g.name)
            .min_by(|a, b| a.mean_rank.total_cmp(&b.mean_rank));
        if let Some(b) = best {
            s += &format!(
                "Table I  {:<8} best rank {:.2} ({})\n",
                g.name, b.mean_rank, b.group
            );
        }
    }
    for r in &ev.test {
        let pairs: Vec<_> = r
            .trials
            .iter()
            .map(|t| (t.true_category, t.category))
            .collect();
        let (a, d, _, _) = pipeline::eval::category_accuracy(&pairs);
        let dist: Vec<Option<f64>> = r.trials.iter().map(|t| t.score_cm()).collect();
        let w = pipeline::eval::cumulative_within(&dist, &[15.0])[0];
        s += &format!(
            "Table II {:<14} category accuracy {:.1} %, discarded {:.1} %, within 15 cm {:.1} %\n",
            r.group,
            100.0 * a,
            100.0 * d,
            100.0 * w
        );
    }
    s
}
