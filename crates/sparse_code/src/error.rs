//! Typed errors: every variant names the offending field or input and its value.

use std::path::PathBuf;

/// Errors returned by coding, dictionary learning and codebook I/O.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A configuration field is out of range, e.g. `lambda = 0 must be > 0`.
    #[error("{field} = {value} must be {requirement}")]
    InvalidParameter {
        field: String,
        value: String,
        requirement: String,
    },
    /// Slice lengths or dimensions disagree, e.g. descriptors of length 64 against a 128-d codebook.
    #[error("dimension mismatch: {what}: got {got}, expected {expected}")]
    DimensionMismatch {
        what: &'static str,
        got: usize,
        expected: usize,
    },
    /// A slice that is not whole rows of the stated length (raised where the view is made).
    #[error(transparent)]
    Shape(#[from] matrix::ShapeError),
    /// A NaN or infinity in an input array.
    #[error("non-finite value {value} in {what} at flat index {index}")]
    NonFinite {
        what: &'static str,
        index: usize,
        value: f32,
    },
    /// An input with no rows (no descriptors, no atoms).
    #[error("empty input: {what}")]
    Empty { what: &'static str },
    /// An atom of (numerically) zero norm, which cannot be normalised.
    #[error("atom {index} has norm {norm}, cannot be normalised to unit length")]
    ZeroAtom { index: usize, norm: f32 },
    /// A codebook file that is not one, is of another version, or is damaged.
    #[error("codebook file {path}: {reason}")]
    CodebookFile { path: PathBuf, reason: String },
    /// The dictionary learner was asked for its codebook or codes before any data was seen.
    #[error("dictionary learner is not initialised: call fit or partial_fit first")]
    NotFitted,
    /// Underlying I/O failure.
    #[error("I/O error on {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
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

/// Checks that `x` holds whole rows of length `d` (and at least one) and only finite values.
pub(crate) fn check_rows(what: &'static str, x: &[f32], d: usize) -> Result<usize> {
    if x.is_empty() {
        return Err(Error::Empty { what });
    }
    if d == 0 || !x.len().is_multiple_of(d) {
        return Err(Error::DimensionMismatch {
            what,
            got: x.len(),
            expected: d * (x.len() / d.max(1)).max(1),
        });
    }
    check_finite(what, x)?;
    Ok(x.len() / d)
}

pub(crate) fn check_finite(what: &'static str, x: &[f32]) -> Result<()> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(Error::NonFinite {
            what,
            index,
            value: x[index],
        }),
        None => Ok(()),
    }
}
