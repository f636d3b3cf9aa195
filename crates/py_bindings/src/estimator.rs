//! The estimators' contract in Python: one macro makes the Python class of every Rust
//! estimator (the SVMs, the two-layer classifier, the dictionary learner) over the
//! [`matrix::estimator`] traits, with the array conversions they share. A class is its
//! configuration's constructor, the trait methods its kind has (class-id `fit` /
//! `decision_function` / `predict` / `model`, or unsupervised `fit` / `transform`), JSON and
//! model-file persistence where the estimator has them, and its own methods.

use matrix::estimator::{Decide, Predict, Supervised, Unsupervised};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::arrays::{In, out};
use crate::errors::{Failure, heavy};

pub(crate) fn matrix<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<(In<'py, f32>, usize, usize)> {
    let a = In::<f32>::new(obj, name, Some(2))?;
    let (n, d) = (a.shape()[0], a.shape()[1]);
    Ok((a, n, d))
}

pub(crate) fn labels<'py>(obj: &Bound<'py, PyAny>, name: &str, n: usize) -> PyResult<In<'py, u32>> {
    let y = In::<u32>::new(obj, name, Some(1))?;
    if y.shape()[0] != n {
        return Err(PyValueError::new_err(format!(
            "{name} has {} entries but x has {n} rows",
            y.shape()[0]
        )));
    }
    Ok(y)
}

/// The estimators' Python classes, each a thin wrapper of one Rust estimator (its
/// `inner`). Every class gets `__new__(config = "")` from its JSON configuration, `to_json` /
/// `from_json` and `save` / `load`; a `classifier` section adds the class-id estimator's
/// `fit(x, y)`, `decision_function`, `predict` and `model` (through the
/// [`matrix::estimator`] traits, so one body serves every SVM); `methods` are the class's
/// own. Docstrings are passed as tokens (`[/// …]`) so they reach pyo3 as written.
macro_rules! estimator_class {
    (
        $(#$cattr:tt)*
        $py:ident as $name:literal wraps $rust:ident $(($cfg:ty))?;
        $(constructor { $($ctor:tt)* })?
        $(classifier {
            decision: [$($ddoc:tt)*]
            predict: [$($pdoc:tt)*]
            model: [$($mdoc:tt)*]
        })?
        $(unsupervised {
            fit: [$($ufdoc:tt)*]
            transform: [$($utdoc:tt)*] check $tcheck:path => $tconv:path
        })?
        $(persistent { $($persist:tt)* })?
        methods { $($extra:tt)* }
    ) => {
        $(#$cattr)*
        #[pyclass(name = $name, module = "drape._drape")]
        pub struct $py {
            inner: $rust,
        }

        #[pymethods]
        impl $py {
            $(
            #[new]
            #[pyo3(signature = (config = ""))]
            fn new(config: &str) -> PyResult<Self> {
                let cfg: $cfg = $crate::errors::config(config)?;
                Ok($py {
                    inner: $rust::new(cfg),
                })
            }
            )?

            $($($ctor)*)?

            $(
            /// Trains on float32 `x [n, d]` with uint32 class ids `y [n]`.
            fn fit(
                &mut self,
                py: Python<'_>,
                x: &Bound<'_, PyAny>,
                y: &Bound<'_, PyAny>,
            ) -> PyResult<()> {
                $crate::estimator::fit_classes(py, &mut self.inner, x, y)
            }

            $($ddoc)*
            fn decision_function<'py>(
                &self,
                py: Python<'py>,
                x: &Bound<'py, PyAny>,
            ) -> PyResult<Bound<'py, PyAny>> {
                $crate::estimator::decision(py, &self.inner, x)
            }

            $($pdoc)*
            fn predict<'py>(
                &self,
                py: Python<'py>,
                x: &Bound<'py, PyAny>,
            ) -> PyResult<Bound<'py, PyAny>> {
                $crate::estimator::predict_classes(py, &self.inner, x)
            }

            $($mdoc)*
            fn model<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
                $crate::convert::to_py(py, &self.inner.model())
            }
            )?

            $(
            $($ufdoc)*
            fn fit(&mut self, py: Python<'_>, x: &Bound<'_, PyAny>) -> PyResult<()> {
                $crate::estimator::fit_rows(py, &mut self.inner, x)
            }

            $($utdoc)*
            fn transform<'py>(
                &self,
                py: Python<'py>,
                x: &Bound<'py, PyAny>,
            ) -> PyResult<Bound<'py, PyAny>> {
                let (a, _, d) = $crate::estimator::matrix(x, "x")?;
                $tcheck(&self.inner, d)?;
                let (est, xs) = (&self.inner, a.matrix()?);
                let t = $crate::errors::heavy(py, move || Ok(::matrix::estimator::Transform::transform(est, xs)?))?;
                Ok($tconv(py, t)?.into_pyobject(py)?.into_any())
            }
            )?

            $($extra)*

            $(
            $($persist)*
            /// The estimator (configuration and model) as JSON.
            fn to_json(&self) -> PyResult<String> {
                Ok($crate::errors::guarded(|| Ok(serde_json::to_string(&self.inner)?))?)
            }

            /// The estimator from `to_json()`'s text.
            #[staticmethod]
            fn from_json(text: &str) -> PyResult<Self> {
                Ok($py {
                    inner: $crate::errors::guarded(|| Ok(serde_json::from_str(text)?))?,
                })
            }

            /// Writes the model to drape's versioned, checksummed model file.
            fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
                let m = &self.inner;
                $crate::errors::heavy(py, move || Ok(m.save(&path)?))
            }

            /// Reads a model file written by `save` (a corrupt file raises DrapeError).
            #[staticmethod]
            fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
                Ok($py {
                    inner: $crate::errors::heavy(py, move || Ok($rust::load(&path)?))?,
                })
            }
            )?
        }
    };
}

pub(crate) use estimator_class;

/// `fit(x, y)` of an estimator on class ids: float32 `x [n, d]`, uint32 `y [n]`.
pub(crate) fn fit_classes<E>(
    py: Python<'_>,
    est: &mut E,
    x: &Bound<'_, PyAny>,
    y: &Bound<'_, PyAny>,
) -> PyResult<()>
where
    E: for<'t> Supervised<Target<'t> = &'t [u32]> + Send,
    Failure: From<E::Error>,
{
    let (a, n, _) = matrix(x, "x")?;
    let y = labels(y, "y", n)?;
    let (xs, ys) = (a.matrix()?, y.slice());
    heavy(py, move || Ok(est.fit(xs, ys)?))
}

/// Decision values of float32 `x [n, d]` as float64 `[n, m]`.
pub(crate) fn decision<'py, E>(
    py: Python<'py>,
    est: &E,
    x: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>>
where
    E: Decide + Sync,
    Failure: From<E::Error>,
{
    let (a, n, _) = matrix(x, "x")?;
    let xs = a.matrix()?;
    let v = heavy(py, move || Ok(est.decision(xs)?))?;
    let cols = v.len().checked_div(n).unwrap_or(0);
    Ok(out(py, v, &[n, cols])?.into_any())
}

/// Predicted class ids of float32 `x [n, d]`, uint32 `[n]`.
pub(crate) fn predict_classes<'py, E>(
    py: Python<'py>,
    est: &E,
    x: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>>
where
    E: Predict<Output = Vec<u32>> + Sync,
    Failure: From<E::Error>,
{
    let (a, n, _) = matrix(x, "x")?;
    let xs = a.matrix()?;
    let v = heavy(py, move || Ok(est.predict(xs)?))?;
    Ok(out(py, v, &[n])?.into_any())
}

/// `fit(x)` of an unsupervised estimator on float32 `x [n, d]`.
pub(crate) fn fit_rows<E>(py: Python<'_>, est: &mut E, x: &Bound<'_, PyAny>) -> PyResult<()>
where
    E: Unsupervised + Send,
    Failure: From<E::Error>,
{
    let (a, _, _) = matrix(x, "x")?;
    let xs = a.matrix()?;
    heavy(py, move || Ok(Unsupervised::fit(est, xs)?))
}
