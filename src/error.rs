//! Errors of the composed pipeline: each names the file, field and value at fault.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: not a readable MCAP file: {source}")]
    Mcap {
        path: PathBuf,
        #[source]
        source: mcap::McapError,
    },
    #[error("{path}: topic {topic}: message {index}: {source}")]
    Cdr {
        path: PathBuf,
        topic: String,
        index: usize,
        #[source]
        source: crate::ros2::CdrError,
    },
    #[error("{path}: {message}")]
    Dataset { path: PathBuf, message: String },
    #[error(
        "{path}: the dataset was generated with another configuration ({field}: {old} ≠ {new}); rerun with --force to regenerate it"
    )]
    ConfigChanged {
        path: PathBuf,
        field: String,
        old: String,
        new: String,
    },
    #[error(
        "{path}: another `drape generate` ({holder}) is writing this dataset; wait for it to finish (two writers would corrupt its shards)"
    )]
    Locked { path: PathBuf, holder: String },
    #[error("invalid {field} = {value:?}: {message}")]
    Invalid {
        field: &'static str,
        value: String,
        message: String,
    },
    #[error(transparent)]
    Cloth(#[from] cloth_sim::Error),
    #[error(transparent)]
    Render(#[from] depth_render::Error),
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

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
