//! Rust errors → Python exceptions, and the guard that keeps panics on the Rust side.
//!
//! Bad input (a value out of its domain, a wrong shape, NaN, an unknown garment) raises
//! `ValueError`; a missing or unreadable file raises `OSError` (`FileNotFoundError` when it does
//! not exist); a damaged file, a diverged simulation or a GPU failure raises `drape.DrapeError`.
//! Every message is the stage's own, which names the field and value at fault; the pipeline's
//! errors (`drape::Error`, of `Recognizer` and `train`) keep their file path.

use std::panic::{AssertUnwindSafe, catch_unwind};

use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyPermissionError, PyValueError};
use pyo3::prelude::*;
use pyo3::{PyErr, Python};

pyo3::create_exception!(
    drape,
    DrapeError,
    pyo3::exceptions::PyException,
    "A drape stage failed on well-formed input: a corrupt model, codebook or dataset file, a \
     diverged simulation, a GPU error, or an internal error (a Rust panic, caught)."
);

/// Everything a stage can fail with, flattened to the three Python kinds.
pub enum Failure {
    Value(String),
    Io(std::io::ErrorKind, String),
    Drape(String),
}

impl From<Failure> for PyErr {
    fn from(f: Failure) -> PyErr {
        match f {
            Failure::Value(m) => PyValueError::new_err(m),
            Failure::Io(std::io::ErrorKind::NotFound, m) => PyFileNotFoundError::new_err(m),
            Failure::Io(std::io::ErrorKind::PermissionDenied, m) => PyPermissionError::new_err(m),
            Failure::Io(_, m) => PyOSError::new_err(m),
            Failure::Drape(m) => DrapeError::new_err(m),
        }
    }
}

impl From<features::Error> for Failure {
    fn from(e: features::Error) -> Self {
        // Every features error is about the input image or the configuration.
        Failure::Value(e.to_string())
    }
}

impl From<cloth_sim::Error> for Failure {
    fn from(e: cloth_sim::Error) -> Self {
        use cloth_sim::Error as E;
        let m = e.to_string();
        match &e {
            E::UnknownGarment { .. } | E::LabelOutOfRange { .. } | E::InvalidParameter { .. } => {
                Failure::Value(m)
            }
            E::Material { .. } => Failure::Value(m),
            E::Io { source, .. } => Failure::Io(source.kind(), m),
            E::Obj { .. } | E::Labels { .. } | E::Mesh(_) | E::Urdf { .. } => Failure::Drape(m),
            E::Diverged { .. } => Failure::Drape(m),
        }
    }
}

impl From<depth_render::Error> for Failure {
    fn from(e: depth_render::Error) -> Self {
        use depth_render::Error as E;
        let m = e.to_string();
        match e {
            E::NoAdapter { .. } | E::AdapterLimit { .. } | E::Gpu(_) => Failure::Drape(m),
            _ => Failure::Value(m),
        }
    }
}

impl From<sparse_code::Error> for Failure {
    fn from(e: sparse_code::Error) -> Self {
        use sparse_code::Error as E;
        let m = e.to_string();
        match &e {
            E::Io { source, .. } => Failure::Io(source.kind(), m),
            E::CodebookFile { .. } => Failure::Drape(m),
            _ => Failure::Value(m),
        }
    }
}

impl From<classifier::Error> for Failure {
    fn from(e: classifier::Error) -> Self {
        use classifier::Error as E;
        let m = e.to_string();
        match &e {
            E::Io { source, .. } => Failure::Io(source.kind(), m),
            E::Solver(_) | E::VersionMismatch { .. } | E::Corrupt { .. } => Failure::Drape(m),
            _ => Failure::Value(m),
        }
    }
}

impl From<matrix::ShapeError> for Failure {
    fn from(e: matrix::ShapeError) -> Self {
        Failure::Value(e.to_string())
    }
}

impl From<drape::Error> for Failure {
    fn from(e: drape::Error) -> Self {
        use drape::Error as E;
        let m = e.to_string();
        match e {
            E::Cloth(e) => e.into(),
            E::Render(e) => e.into(),
            E::Features(e) => e.into(),
            E::SparseCode(e) => e.into(),
            E::Classifier(e) => e.into(),
            E::Shape(e) => e.into(),
            E::Io { source, .. } => Failure::Io(source.kind(), m),
            // Frames without a garment, too small, all no-return; a dataset that cannot train
            // the two layers; a configuration field out of its domain.
            E::Input { .. } | E::Training { .. } | E::InvalidParameter { .. } => Failure::Value(m),
            // A damaged dataset or model, another drape version's model, a held lock.
            _ => Failure::Drape(m),
        }
    }
}

impl From<drape::pipeline::distributed::Error> for Failure {
    fn from(e: drape::pipeline::distributed::Error) -> Self {
        // Bytes that are not this kind of message at all: the caller handed the wrong thing;
        // otherwise damaged, cut short, another drape's format, or contradicting itself.
        if e.is_another_kind() {
            Failure::Value(e.to_string())
        } else {
            Failure::Drape(e.to_string())
        }
    }
}

impl From<serde_json::Error> for Failure {
    fn from(e: serde_json::Error) -> Self {
        Failure::Value(format!("invalid configuration: {e}"))
    }
}

/// Result of the Rust side of a binding.
pub type Res<T> = Result<T, Failure>;

/// Runs `f` without the GIL (so other Python threads run during heavy work) and turns a panic
/// into `DrapeError` instead of letting it unwind into the interpreter.
pub fn heavy<T: Send, F: FnOnce() -> Res<T> + Send>(py: Python<'_>, f: F) -> PyResult<T> {
    py.detach(|| guarded(f)).map_err(PyErr::from)
}

/// [`heavy`] without releasing the GIL (for work that touches Python objects or is tiny).
pub fn guarded<T, F: FnOnce() -> Res<T>>(f: F) -> Res<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown panic".into());
            Err(Failure::Drape(format!(
                "internal error in drape (a bug; please report it): {msg}"
            )))
        }
    }
}

/// Parses a JSON configuration (`""` = the stage's defaults).
pub fn config<T: serde::de::DeserializeOwned + Default>(json: &str) -> Res<T> {
    if json.trim().is_empty() {
        Ok(T::default())
    } else {
        Ok(serde_json::from_str(json)?)
    }
}
