//! Errors of training, evaluation and recognition: each names the file, field or value at fault.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error(transparent)]
    Drape(#[from] crate::Error),
    #[error("dense SIFT: {0}")]
    Features(#[from] features::FeaturesError),
    #[error("sparse coding: {0}")]
    SparseCode(#[from] sparse_code::SparseCodeError),
    #[error("classifier: {0}")]
    Classifier(#[from] classifier::ClassifierError),
    #[error(transparent)]
    Cloth(#[from] cloth_sim::Error),
    #[error(transparent)]
    Render(#[from] depth_render::Error),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: not a usable drape model: {reason}")]
    ModelFile { path: PathBuf, reason: String },
    #[error(
        "{path}: model written by drape {found_code} (model format {found_format}); this is drape {expected_code} (format {expected_format}): retrain it with `drape train`"
    )]
    ModelVersion {
        path: PathBuf,
        found_format: u32,
        expected_format: u32,
        found_code: String,
        expected_code: String,
    },
    #[error("{path}: {reason}")]
    Input { path: PathBuf, reason: String },
    #[error("{path}: cannot train on this dataset: {reason}")]
    Dataset { path: PathBuf, reason: String },
    #[error("invalid {field} = {value}: {message}")]
    Invalid {
        field: &'static str,
        value: String,
        message: String,
    },
    #[error("{path}: plot: {reason}")]
    Plot { path: PathBuf, reason: String },
}

pub type Result<T, E = PipelineError> = std::result::Result<T, E>;

pub(crate) trait IoAt<T> {
    fn at(self, path: impl Into<PathBuf>) -> Result<T>;
}

impl<T> IoAt<T> for std::io::Result<T> {
    fn at(self, path: impl Into<PathBuf>) -> Result<T> {
        self.map_err(|source| PipelineError::Io {
            path: path.into(),
            source,
        })
    }
}

pub(crate) fn input_err(path: impl Into<PathBuf>, reason: impl Into<String>) -> PipelineError {
    PipelineError::Input {
        path: path.into(),
        reason: reason.into(),
    }
}
