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
