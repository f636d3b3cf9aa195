//! Small conversions shared by the modules: serde values to Python objects (through the `json`
//! module, so nested metadata arrives as plain dicts and lists).

use pyo3::prelude::*;
use pyo3::types::PyDict;

/// `json.loads(text)`.
pub fn json_to_py<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// Any `Serialize` value as Python objects.
pub fn to_py<'py, T: serde::Serialize>(py: Python<'py>, v: &T) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v)
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(format!("serialisation: {e}")))?;
    json_to_py(py, &text)
}

/// A configuration (any `Serialize` stage config) as Python objects in the package's
/// spelling: snake_case enum values and `alpha` for the Lasso weight, through
/// `drape._config.to_python` (the one table of those names, shared with the keyword arguments).
pub fn config_to_py<'py, T: serde::Serialize>(
    py: Python<'py>,
    v: &T,
) -> PyResult<Bound<'py, PyAny>> {
    let raw = to_py(py, v)?;
    py.import("drape._config")?
        .call_method1("to_python", (raw,))
}

/// A new dict from `(key, value)` pairs of already-converted objects.
pub fn dict<'py>(
    py: Python<'py>,
    items: Vec<(&str, Bound<'py, PyAny>)>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in items {
        d.set_item(k, v)?;
    }
    Ok(d)
}

/// PLY bytes helper for Python (`bytes` or None).
pub fn bytes_or_none<'py>(py: Python<'py>, b: Option<Vec<u8>>) -> Bound<'py, PyAny> {
    match b {
        Some(b) => pyo3::types::PyBytes::new(py, &b).into_any(),
        None => py.None().into_bound(py),
    }
}

/// An `f32` constant as the Python float a user would write for it: the shortest decimal that
/// reads back as the same `f32` (`0.015`, not `0.014999999664723873`), so that passing it back
/// gives the same bits.
pub fn f32_as_py(v: f32) -> f64 {
    v.to_string().parse().unwrap_or(f64::from(v))
}
