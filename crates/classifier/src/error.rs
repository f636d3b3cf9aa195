//! Typed errors: every variant names the offending field and value.

use std::path::PathBuf;

/// Errors of the classifier stage.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A configuration value is outside its domain.
    #[error("{field} = {value} must be {requirement}")]
    InvalidParameter {
        field: String,
        value: String,
        requirement: String,
    },
    /// Two inputs disagree in size.
    #[error("{what}: expected {expected}, got {got}")]
    DimensionMismatch {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    /// A slice that is not whole rows of the stated length (raised where the view is made).
    #[error(transparent)]
    Shape(#[from] matrix::ShapeError),
    /// A feature, code or coordinate is NaN or infinite.
    #[error("{what}: value {value} at row {row}, column {col} is not finite")]
    NonFinite {
        what: &'static str,
        row: usize,
        col: usize,
        value: f64,
    },
    /// The input is empty where at least one sample is needed.
    #[error("{what} is empty")]
    Empty { what: &'static str },
    /// Training labels contain a single class.
    #[error("training labels contain only one class ({class}); at least two are needed")]
    OneClass { class: u32 },
    /// A descriptor position lies outside the crop's unit square.
    #[error("position {index} = ({x}, {y}) lies outside the crop [0, 1]²")]
    PositionOutOfCrop { index: usize, x: f32, y: f32 },
    /// A sparse matrix has inconsistent structure.
    #[error("malformed CSR matrix: {0}")]
    MalformedCsr(String),
    /// A grasp point label id is not in the geometry table.
    #[error("grasp point label {label} is not in the geometry table (labels 1..={n_labels})")]
    UnknownLabel { label: u32, n_labels: usize },
    /// A category has no layer-2 model or geometry.
    #[error("category {category}: {reason}")]
    Category { category: u32, reason: String },
    /// `predict` before `fit`.
    #[error("model is not fitted; call fit first")]
    NotFitted,
    /// The exact QP solver (clarabel) failed.
    #[error("clarabel QP solver: {0}")]
    Solver(String),
    /// File I/O.
    #[error("I/O error on {}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The file is a classifier file of another format version.
    #[error(
        "{}: classifier file version {found} is not supported (this build reads version {expected})",
        path.display()
    )]
    VersionMismatch {
        path: PathBuf,
        found: u32,
        expected: u32,
    },
    /// A model read back contradicts itself (an index past its table, mismatched sizes).
    #[error("inconsistent model: {0}")]
    Inconsistent(String),
    /// The file is not a classifier file, truncated or damaged.
    #[error("{}: corrupt classifier file: {reason}", path.display())]
    Corrupt { path: PathBuf, reason: String },
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// [`Error::InvalidParameter`] of `field` at `value`; `requirement` reads like "≥ 1" (the
    /// message puts "must be" before it); the project's one bad-input constructor, with
    /// `cloth_sim::Error::invalid`'s name and argument order.
    pub(crate) fn invalid(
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
