//! Garments (cloth_sim's `garment` module): the template catalogue, built-in templates, user
//! OBJ + labels files, and each garment's mesh, grasp point labels and geometry table as numpy
//! arrays.

use std::path::PathBuf;

use cloth_sim::garment::{self, TemplateConfig};
use cloth_sim::{Garment, Size};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{out, out_rows};
use crate::convert::{dict, to_py};
use crate::errors::{Failure, guarded, heavy};

/// The built-in templates (the paper's sweater, jeans and shorts, then the t-shirt and towel),
/// as a list of dicts: `name`, `category`, `labels` (count), `openings`, `sizes`,
/// `paper_max_label_distance_cm`.
#[pyfunction]
pub fn catalogue(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
    to_py(py, &garment::catalogue())
}

fn parse_size(size: &str) -> Result<Size, Failure> {
    Size::from_name(size).ok_or_else(|| {
        Failure::Value(format!(
            "size = {size:?} must be one of \"S\", \"M\", \"L\""
        ))
    })
}

/// A garment ready to drape: rest mesh (metres, laid flat), grasp point labels (1-based ids),
/// material and geometry table. Build one with `Garment.template(...)` or `Garment.load(...)`.
#[pyclass(name = "Garment", module = "drape._drape", frozen)]
pub struct PyGarment {
    pub inner: Garment,
}

#[pymethods]
impl PyGarment {
    /// The built-in garment `name` (see `catalogue()`) at `size` ("XS", "S", "M", "L", "XL"), meshed at
    /// `edge_length` metres with `layer_gap` metres between its front and back layers.
    #[staticmethod]
    #[pyo3(signature = (name, size = "M", edge_length = garment::DEFAULT_EDGE_LENGTH, layer_gap = garment::DEFAULT_LAYER_GAP))]
    fn template(
        py: Python<'_>,
        name: &str,
        size: &str,
        edge_length: f32,
        layer_gap: f32,
    ) -> PyResult<Self> {
        let size = parse_size(size)?;
        let cfg = TemplateConfig {
            size,
            edge_length,
            layer_gap,
            ..TemplateConfig::default()
        };
        let name = name.to_string();
        let inner = heavy(py, move || Ok(garment::build(&name, &cfg)?))?;
        Ok(PyGarment { inner })
    }

    /// Loads and validates a user garment from an OBJ mesh and its labels JSON file.
    #[staticmethod]
    fn load(py: Python<'_>, obj: PathBuf, labels: PathBuf) -> PyResult<Self> {
        let inner = heavy(py, move || Ok(garment::io::load(&obj, &labels)?))?;
        Ok(PyGarment { inner })
    }

    /// Writes `DIR/NAME.obj` and `DIR/NAME.labels.json`; returns both paths.
    fn export(&self, py: Python<'_>, dir: PathBuf) -> PyResult<(PathBuf, PathBuf)> {
        let g = &self.inner;
        heavy(py, move || Ok(garment::io::export(g, &dir)?))
    }

    /// Template or user name.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// Category name (`sweater`, `jeans`, `shorts`, `tshirt`, `towel`).
    #[getter]
    fn category(&self) -> &'static str {
        self.inner.category.name()
    }

    /// Size ("S", "M" or "L").
    #[getter]
    fn size(&self) -> &'static str {
        self.inner.size.name()
    }

    /// Rest vertex positions, float32 `[n, 3]`, metres.
    #[getter]
    fn vertices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        Ok(out_rows(py, &self.inner.vertices)?.into_any())
    }

    /// Triangles, uint32 `[m, 3]`, counter-clockwise seen from outside.
    #[getter]
    fn faces<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        Ok(out_rows(py, &self.inner.faces)?.into_any())
    }

    /// Grasp point label ids, uint32 `[L]` (1..=L).
    #[getter]
    fn label_ids<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v = self.inner.labels.iter().map(|l| l.id).collect::<Vec<_>>();
        let n = v.len();
        Ok(out(py, v, &[n])?.into_any())
    }

    /// The mesh vertex of each label, uint32 `[L]`.
    #[getter]
    fn label_vertices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v = self
            .inner
            .labels
            .iter()
            .map(|l| l.vertex)
            .collect::<Vec<_>>();
        let n = v.len();
        Ok(out(py, v, &[n])?.into_any())
    }

    /// Per-vertex label id, uint32 `[n]` (0 where no label sits).
    #[getter]
    fn vertex_labels<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v = self.inner.vertex_labels();
        let n = v.len();
        Ok(out(py, v, &[n])?.into_any())
    }

    /// The labels as dicts: `id`, `vertex`, `panel` (`[name, [u, v]]` or None).
    #[getter]
    fn labels<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.labels)
    }

    /// Material parameters (dict: name, density kg/m², compliances, damping, friction).
    #[getter]
    fn material<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.material)
    }

    /// Geometry table: dict of `flat` (float64 `[L, 3]`, metres, label positions on the flat
    /// garment), `euclidean_cm` and `geodesic_cm` (float64 `[L, L]`).
    #[getter]
    fn geometry<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let g = &self.inner.geometry;
        let l = g.flat.len();
        dict(
            py,
            vec![
                ("flat", out_rows(py, &g.flat)?.into_any()),
                (
                    "euclidean_cm",
                    out(py, g.euclidean_cm.clone(), &[l, l])?.into_any(),
                ),
                (
                    "geodesic_cm",
                    out(py, g.geodesic_cm.clone(), &[l, l])?.into_any(),
                ),
            ],
        )
    }

    /// Largest Euclidean distance between two labels on the flat garment, cm.
    #[getter]
    fn max_label_distance_cm(&self) -> f64 {
        self.inner.max_label_distance_cm()
    }

    /// Total surface area, m².
    #[getter]
    fn surface_area(&self) -> f64 {
        self.inner.surface_area()
    }

    /// The whole garment as JSON (mesh, labels, material, geometry).
    fn to_json(&self) -> PyResult<String> {
        Ok(guarded(|| Ok(serde_json::to_string(&self.inner)?))?)
    }

    /// A garment from `to_json()`'s text (re-validated).
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        let g: Garment = guarded(|| Ok(serde_json::from_str(text)?))?;
        let inner = guarded(|| {
            Ok(Garment::new(
                g.name, g.category, g.size, g.vertices, g.faces, g.labels, g.material,
            )?)
        })?;
        Ok(PyGarment { inner })
    }

    fn __repr__(&self) -> String {
        format!(
            "Garment(name={:?}, category={:?}, size={:?}, vertices={}, faces={}, labels={})",
            self.inner.name,
            self.inner.category.name(),
            self.inner.size.name(),
            self.inner.vertices.len(),
            self.inner.faces.len(),
            self.inner.labels.len()
        )
    }
}
