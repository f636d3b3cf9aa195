//! Sparse coding (the `sparse_code` crate, paper §IV-B-1): Lasso codes of descriptors over a
//! codebook, `½‖x − Dᵀw‖² + λ‖w‖₁` (λ = scikit-learn's `alpha`), and online dictionary
//! learning with `fit` / `partial_fit` / `transform`. Codes come back as CSR parts
//! `(indptr int64 [n+1], indices uint32 [nnz], values float32 [nnz], gap float32 [n])`.

use std::path::PathBuf;

use pyo3::prelude::*;
use sparse_code::{Codebook, Codes, DictConfig, DictionaryLearner, LassoConfig};

use crate::arrays::out;
use crate::errors::{Failure, config, guarded, heavy};
use crate::estimator::{estimator_class, matrix};

type Csr<'py> = (
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
);

fn codes_to_py(py: Python<'_>, c: Codes) -> PyResult<Csr<'_>> {
    let (n, nnz) = (c.n, c.values.len());
    let indptr: Vec<i64> = c.indptr.iter().map(|&p| p as i64).collect();
    Ok((
        out(py, indptr, &[n + 1])?.into_any(),
        out(py, c.indices, &[nnz])?.into_any(),
        out(py, c.values, &[nnz])?.into_any(),
        out(py, c.gap, &[n])?.into_any(),
    ))
}

fn codebook_from(atoms: &Bound<'_, PyAny>) -> PyResult<Codebook> {
    let (a, k, d) = matrix(atoms, "dictionary")?;
    let v = a.slice().to_vec();
    Ok(guarded(|| Ok(Codebook::new(k, d, v)?))?)
}

/// Lasso codes of the rows of `x` (float32 `[n, d]`) over `dictionary` (float32 `[k, d]`,
/// unit-norm rows). `config` is a `LassoConfig` as JSON (lambda, solver, tol, max_iter,
/// non_negative, batch_size).
#[pyfunction]
#[pyo3(signature = (dictionary, x, config = ""))]
pub fn encode<'py>(
    py: Python<'py>,
    dictionary: &Bound<'py, PyAny>,
    x: &Bound<'py, PyAny>,
    config: &str,
) -> PyResult<Csr<'py>> {
    let cfg: LassoConfig = self::config(config)?;
    let cb = codebook_from(dictionary)?;
    let (a, _, d) = matrix(x, "x")?;
    if d != cb.d {
        return Err(Failure::Value(format!(
            "x has {d} features per row but the dictionary atoms have {}",
            cb.d
        ))
        .into());
    }
    let xs = a.slice();
    let c = heavy(py, move || Ok(sparse_code::encode(&cb, xs, &cfg)?))?;
    codes_to_py(py, c)
}

/// Reads a codebook file written by drape (float32 `[k, d]`).
#[pyfunction]
pub fn load_codebook(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyAny>> {
    let cb = heavy(py, move || Ok(Codebook::load(&path)?))?;
    Ok(out(py, cb.atoms, &[cb.k, cb.d])?.into_any())
}

/// Writes a codebook (float32 `[k, d]`, unit-norm rows) in drape's versioned file format.
#[pyfunction]
pub fn save_codebook(py: Python<'_>, path: PathBuf, dictionary: &Bound<'_, PyAny>) -> PyResult<()> {
    let cb = codebook_from(dictionary)?;
    heavy(py, move || Ok(cb.save(&path)?))
}

estimator_class! {
    /// Online dictionary learner (`DictConfig` as JSON), optionally started from `init`
    /// (float32 `[k, d]`).
    PyDictionaryLearner as "DictionaryLearner" wraps DictionaryLearner;
    constructor {
        #[new]
        #[pyo3(signature = (config = "", init = None))]
        fn new(config: &str, init: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
            let cfg: DictConfig = self::config(config)?;
            let inner = match init {
                None => guarded(|| Ok(DictionaryLearner::new(cfg)?))?,
                Some(a) => {
                    let cb = codebook_from(a)?;
                    guarded(|| Ok(DictionaryLearner::with_init(cfg, cb)?))?
                }
            };
            Ok(PyDictionaryLearner { inner })
        }
    }
    unsupervised {
        fit: [
            /// Learns the codebook from `x` (float32 `[n, d]`) with the configured passes.
        ]
        transform: [
            /// Codes `x` against the current codebook (CSR parts).
        ] check atoms_match => codes_to_py
    }
    methods {
    /// One online step on a mini-batch (float32 `[b, d]`); returns its mean objective.
    fn partial_fit(&mut self, py: Python<'_>, batch: &Bound<'_, PyAny>) -> PyResult<f64> {
        let (a, _, _) = matrix(batch, "batch")?;
        let (l, xs) = (&mut self.inner, a.matrix()?);
        heavy(py, move || Ok(l.partial_fit(xs)?))
    }

    /// The current codebook, float32 `[k, d]`.
    fn codebook<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let cb = self.inner.codebook().map_err(Failure::from)?;
        Ok(out(py, cb.atoms.clone(), &[cb.k, cb.d])?.into_any())
    }

    /// Mini-batches processed since initialisation.
    #[getter]
    fn n_steps(&self) -> usize {
        self.inner.n_steps()
    }

    /// Atom resamplings so far.
    #[getter]
    fn n_resampled(&self) -> usize {
        self.inner.n_resampled()
    }

    /// Mean Lasso objective of each mini-batch when it was coded.
    #[getter]
    fn batch_costs(&self) -> Vec<f64> {
        self.inner.batch_costs().to_vec()
    }
    }
}

/// Refuses rows whose width is not the codebook atoms' (before any coding).
fn atoms_match(l: &DictionaryLearner, d: usize) -> PyResult<()> {
    let cbd = l.codebook().map_err(Failure::from)?.d;
    if d != cbd {
        return Err(Failure::Value(format!(
            "x has {d} features per row but the codebook atoms have {cbd}"
        ))
        .into());
    }
    Ok(())
}
