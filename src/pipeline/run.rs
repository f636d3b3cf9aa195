//! The commands as library calls: `drape generate`, `drape train` and `drape eval` with what
//! each prints reported as a [`Progress`] note, so that the CLI, the demo and the bindings
//! run the same code and say the same thing.

use super::eval::{self, Evaluation};
use super::report::write_report;
use super::{Model, PipelineConfig, external, train};
use crate::dataset::generate::{GenerateConfig, generate};
use crate::error::Result;
use crate::progress::Progress;
use depth_render::RenderConfig;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// [`generate`], then what it did as a note (the lines `drape generate` prints).
pub fn generate_noted(
    progress: Progress<'_>,
    out: &Path,
    cfg: &GenerateConfig,
    force: bool,
    jobs: usize,
    render: &RenderConfig,
) -> Result<()> {
    let t = Instant::now();
    let report = generate(out, cfg, force, jobs, render, progress)?;
    progress.note(&report.describe(out, t.elapsed().as_secs_f64()));
    Ok(())
}

/// [`train::train_to_file`], then what training saw as a note (the line `drape train` prints).
pub fn train_noted(
    progress: Progress<'_>,
    data: &Path,
    out: &Path,
    cfg: &PipelineConfig,
) -> Result<Model> {
    let model = train::train_to_file(data, out, cfg, progress)?;
    progress.note(&model.training.describe(out));
    Ok(model)
}

/// [`evaluate_dirs`], then its headline figures and the report's path as a note (what
/// `drape eval` prints).
pub fn eval_noted(
    progress: Progress<'_>,
    model_path: &Path,
    data: &Path,
    test: &[PathBuf],
    model_only: bool,
    out: &Path,
) -> Result<PathBuf> {
    let t = Instant::now();
    let (model, ev, report) = evaluate_dirs(model_path, data, test, model_only, out, progress)?;
    progress.note(&format!(
        "evaluation in {:.1} s\n{}report: {}",
        t.elapsed().as_secs_f64(),
        eval::summary(&model, &ev),
        report.display()
    ));
    Ok(report)
}

/// `drape eval` as a library call: scores the model file `model_path` on its test sets (drape
/// datasets or external directories, [`super::external`]; none = `data` itself, flagged in the
/// report), Table I on `data` unless `model_only` (then `data` may be empty), and writes the
/// report into `out`. Returns
/// the model, the evaluation and the report's path.
pub fn evaluate_dirs(
    model_path: &std::path::Path,
    data: &std::path::Path,
    test: &[std::path::PathBuf],
    model_only: bool,
    out: &std::path::Path,
    progress: Progress<'_>,
) -> Result<(Model, Evaluation, std::path::PathBuf)> {
    let model = Model::load(model_path)?;
    let mut sets = Vec::new();
    for p in test {
        sets.push(if external::is_external(p) {
            external::external_features(p, &model)?
        } else {
            train::dataset_features(p, &model, progress)?.1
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
    let mut ev = if model_only {
        if sets.is_empty() {
            return Err(crate::Error::invalid(
                "model-only",
                "set",
                "needs at least one --test set",
            ));
        }
        eval::evaluate_model(&model, &eval::concat(sets))?
    } else {
        let (_, train) = train::dataset_features(data, &model, progress)?;
        let unseen = !sets.is_empty();
        let testf = if unseen {
            eval::concat(sets)
        } else {
            train.clone()
        };
        eval::evaluate(&model, &train, &testf, unseen, progress)?
    };
    if !test.is_empty() {
        ev.test_fingerprint = Some(eval::content_fingerprint(test)?);
    }
    // An empty `data` (only with `model_only`): the dataset the model was trained on.
    let data = if data.as_os_str().is_empty() {
        std::path::PathBuf::from(&model.training.dataset)
    } else {
        data.to_path_buf()
    };
    let report = write_report(
        out,
        &model,
        &ev,
        model_path,
        &data,
        std::path::Path::new(&test_names),
    )?;
    Ok((model, ev, report))
}
