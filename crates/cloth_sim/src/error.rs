//! Typed errors of the cloth stage: each names the file, field and value at fault.

use std::path::PathBuf;

/// Every failure of cloth_sim.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("unknown garment {name:?} (known: {known})")]
    UnknownGarment { name: String, known: String },
    #[error("grasp point label {label} out of range for {garment} (labels 1..={count})")]
    LabelOutOfRange {
        garment: String,
        label: u32,
        count: usize,
    },
    #[error("{path}: line {line}: {message}")]
    Obj {
        path: PathBuf,
        line: usize,
        message: String,
    },
    #[error("{path}: field {field}: {message}")]
    Labels {
        path: PathBuf,
        field: String,
        message: String,
    },
    #[error("mesh is not a valid garment: {0}")]
    Mesh(String),
    #[error("{path}: {message}")]
    Urdf { path: PathBuf, message: String },
    #[error("material {field} = {value} is invalid: {message}")]
    Material {
        field: &'static str,
        value: f64,
        message: String,
    },
    #[error("simulation diverged at step {step} (non-finite or exploding positions): {hint}")]
    Diverged { step: usize, hint: String },
    /// A parameter outside what it may be: `requirement` reads like "must be ≥ 1".
    #[error("invalid {field} = {value}: {requirement}")]
    InvalidParameter {
        field: String,
        value: String,
        requirement: String,
    },
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// [`Error::InvalidParameter`] of `field` at `value`.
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

    /// [`Error::Urdf`] at `path`: the gripper's URDF and its mesh files report through it,
    /// so that neither `gripper::urdf` nor `gripper::mesh` imports the other for it.
    pub(crate) fn urdf(path: &std::path::Path, message: impl Into<String>) -> Self {
        Error::Urdf {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}
