//! The errors of the composed pipeline — datasets, generation, training, evaluation and
//! recognition — and of the stages it runs: each names the file, field or value at fault.
//!
//! Every crate of the workspace follows one convention: its error type is `Error`, its bad
//! input variant is `InvalidParameter { field, value, requirement }`, and paths are `PathBuf`.
//! This type wraps the stages' errors (`Cloth`, `Render`, `Features`, `SparseCode`,
//! `Classifier`) and adds what only the pipeline can get wrong: files, datasets and models.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: not a readable MCAP file: {source}", path.display())]
    Mcap {
        path: PathBuf,
        #[source]
        source: mcap::McapError,
    },
    #[error("{}: topic {topic}: message {index}: {source}", path.display())]
    Cdr {
        path: PathBuf,
        topic: String,
        index: usize,
        #[source]
        source: crate::dataset::ros2::CdrError,
    },
    /// A dataset file (manifest or shard) that is damaged or contradicts its manifest.
    #[error("{}: {message}", path.display())]
    Dataset { path: PathBuf, message: String },
    #[error(
        "{}: the dataset was generated with another configuration ({field}: {old} ≠ {new}); rerun with --force to regenerate it",
        path.display()
    )]
    ConfigChanged {
        path: PathBuf,
        field: String,
        old: String,
        new: String,
    },
    #[error(
        "{}: another `drape generate` ({holder}) is writing this dataset; wait for it to finish (two writers would corrupt its shards)",
        path.display()
    )]
    Locked { path: PathBuf, holder: String },
    /// A value outside its domain: an option, a configuration field, a file's kind or size.
    #[error("invalid {field} = {value}: {requirement}")]
    InvalidParameter {
        field: String,
        value: String,
        requirement: String,
    },
    /// A well-formed dataset that cannot be trained on (no garment pixel, shards out of order).
    #[error("{}: cannot train on this dataset: {reason}", path.display())]
    Training { path: PathBuf, reason: String },
    /// A file that is not a usable model (header, checksum, payload or consistency).
    #[error("{}: not a usable drape model: {reason}", path.display())]
    ModelFile { path: PathBuf, reason: String },
    #[error(
        "{}: model written by drape {found_code} (model format {found_format}); this is drape {expected_code} (format {expected_format}): retrain it with `drape train`",
        path.display()
    )]
    ModelVersion {
        path: PathBuf,
        found_format: u32,
        expected_format: u32,
        found_code: String,
        expected_code: String,
    },
    /// A depth frame, recording or test set's `truth.json` that cannot be read as one.
    #[error("{}: {reason}", path.display())]
    Input { path: PathBuf, reason: String },
    /// Worker threads the system would not start (a typed error, never a panic).
    #[error("could not start {threads} worker threads: {reason}")]
    Threads { threads: usize, reason: String },
    #[error("{}: plot: {reason}", path.display())]
    Plot { path: PathBuf, reason: String },
    #[error(transparent)]
    Cloth(#[from] cloth_sim::Error),
    #[error(transparent)]
    Render(#[from] depth_render::Error),
    #[error("dense SIFT: {0}")]
    Features(#[from] features::Error),
    #[error("sparse coding: {0}")]
    SparseCode(#[from] sparse_code::Error),
    #[error("classifier: {0}")]
    Classifier(#[from] classifier::Error),
    /// Feature rows that are not a matrix of the model's width.
    #[error(transparent)]
    Shape(#[from] matrix::ShapeError),
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// The bad-input error of every crate of the workspace: `field` = `value` breaks
    /// `requirement` (which says the bound).
    pub fn invalid(
        field: impl Into<String>,
        value: impl ToString,
        requirement: impl Into<String>,
    ) -> Self {
        Error::InvalidParameter {
            field: field.into(),
            value: value.to_string(),
            requirement: requirement.into(),
        }
    }
}

/// An unreadable input file, with the reason.
pub(crate) fn input_err(path: impl Into<PathBuf>, reason: impl Into<String>) -> Error {
    Error::Input {
        path: path.into(),
        reason: reason.into(),
    }
}

/// Attaches a path to an I/O error.
pub(crate) trait IoContext<T> {
    fn at(self, path: impl Into<PathBuf>) -> Result<T>;
}

impl<T> IoContext<T> for std::io::Result<T> {
    fn at(self, path: impl Into<PathBuf>) -> Result<T> {
        self.map_err(|source| Error::Io {
            path: path.into(),
            source,
        })
    }
}
