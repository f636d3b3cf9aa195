//! Dense SIFT (the `features` crate, paper §IV-A): frames and descriptors of a 2-D float32
//! image, fast (flat window) and Gaussian modes, multi-scale (`vl_phow`), on-object filtering
//! with a mask, and the depth → intensity mapping. Results are the Rust crate's, bit for bit.

use features::{DenseSift, DepthMapping, Descriptors, DsiftConfig, ImageView};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyList;

use crate::arrays::{In, out};
use crate::convert::config_to_py;
use crate::errors::{config, heavy};

type Triple<'py> = (Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>);

fn descriptors_to_py<'py>(py: Python<'py>, d: Descriptors) -> PyResult<Triple<'py>> {
    let n = d.len();
    Ok((
        out(py, d.frames.into_iter().flatten().collect(), &[n, 3])?.into_any(),
        out(py, d.descriptors, &[n, features::DESCRIPTOR_SIZE])?.into_any(),
        out(py, d.sizes, &[n])?.into_any(),
    ))
}

fn image<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<(In<'py, f32>, usize, usize)> {
    let a = In::<f32>::new(obj, name, Some(2))?;
    let (h, w) = (a.shape()[0], a.shape()[1]);
    Ok((a, w, h))
}

fn mask_like<'py>(obj: &Bound<'py, PyAny>, w: usize, h: usize) -> PyResult<In<'py, u8>> {
    let m = In::<u8>::new(obj, "mask", Some(2))?;
    if m.shape() != [h, w] {
        return Err(PyValueError::new_err(format!(
            "mask has shape {:?} but the image is [{h}, {w}]",
            m.shape()
        )));
    }
    Ok(m)
}

/// Dense SIFT extractor (`DsiftConfig` as JSON; `""` = the paper's settings: bin size 4,
/// step 4, fast mode). Every method returns `(frames float32 [n, 3] = (x, y, norm) 0-based
/// pixel centres, descriptors float32 [n, 128] in VLFeat's C bin order, sizes float32 [n])`.
#[pyclass(name = "DenseSift", module = "drape._drape", frozen)]
pub struct PyDenseSift {
    inner: DenseSift,
}

#[pymethods]
impl PyDenseSift {
    #[new]
    #[pyo3(signature = (config = ""))]
    fn new(config: &str) -> PyResult<Self> {
        let cfg: DsiftConfig = self::config(config)?;
        Ok(PyDenseSift {
            inner: DenseSift::new(cfg).map_err(crate::errors::Failure::from)?,
        })
    }

    /// The validated configuration (dict).
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        config_to_py(py, self.inner.config())
    }

    /// Dense SIFT of a float32 image `[h, w]` (intensities, typically in [0, 1]).
    fn extract<'py>(&self, py: Python<'py>, image: &Bound<'py, PyAny>) -> PyResult<Triple<'py>> {
        let (a, w, h) = self::image(image, "image")?;
        let (s, px) = (&self.inner, a.slice());
        let d = heavy(py, move || Ok(s.extract(px, w, h)?))?;
        descriptors_to_py(py, d)
    }

    /// As `extract`, descriptors quantised to uint8 (`min(512·d, 255)`, as `vl_dsift`).
    fn extract_u8<'py>(&self, py: Python<'py>, image: &Bound<'py, PyAny>) -> PyResult<Triple<'py>> {
        let (a, w, h) = self::image(image, "image")?;
        let (s, px) = (&self.inner, a.slice());
        let d = heavy(py, move || Ok(s.extract_u8(px, w, h)?))?;
        let n = d.frames.len();
        Ok((
            out(py, d.frames.into_iter().flatten().collect(), &[n, 3])?.into_any(),
            out(py, d.descriptors, &[n, features::DESCRIPTOR_SIZE])?.into_any(),
            out(py, d.sizes, &[n])?.into_any(),
        ))
    }

    /// Keeps the frames whose support covers at least `min_coverage` of object pixels
    /// (mask uint8 `[h, w]`, nonzero = object).
    #[pyo3(signature = (image, mask, min_coverage = 0.5))]
    fn extract_on_object<'py>(
        &self,
        py: Python<'py>,
        image: &Bound<'py, PyAny>,
        mask: &Bound<'py, PyAny>,
        min_coverage: f32,
    ) -> PyResult<Triple<'py>> {
        let (a, w, h) = self::image(image, "image")?;
        let m = mask_like(mask, w, h)?;
        let (s, px, ms) = (&self.inner, a.slice(), m.slice());
        let d = heavy(py, move || {
            Ok(s.extract_on_object(px, ms, w, h, min_coverage)?)
        })?;
        descriptors_to_py(py, d)
    }

    /// The paper's path from a depth crop (float32 metres, NaN = no return) and its mask:
    /// the configured depth mapping, then on-object extraction with the configured coverage.
    fn extract_depth<'py>(
        &self,
        py: Python<'py>,
        depth: &Bound<'py, PyAny>,
        mask: &Bound<'py, PyAny>,
    ) -> PyResult<Triple<'py>> {
        let (a, w, h) = self::image(depth, "depth")?;
        let m = mask_like(mask, w, h)?;
        let (s, px, ms) = (&self.inner, a.slice(), m.slice());
        let d = heavy(py, move || Ok(s.extract_depth(px, ms, w, h)?))?;
        descriptors_to_py(py, d)
    }

    /// `extract` over a list of images, in parallel (rayon); one triple per image.
    fn extract_batch<'py>(
        &self,
        py: Python<'py>,
        images: &Bound<'py, PyList>,
    ) -> PyResult<Vec<Triple<'py>>> {
        let arrays = images
            .iter()
            .enumerate()
            .map(|(i, o)| self::image(&o, &format!("images[{i}]")))
            .collect::<PyResult<Vec<_>>>()?;
        let views: Vec<ImageView> = arrays
            .iter()
            .map(|(a, w, h)| ImageView {
                pixels: a.slice(),
                width: *w,
                height: *h,
            })
            .collect();
        let s = &self.inner;
        let ds = heavy(py, move || Ok(s.extract_batch(&views)?))?;
        ds.into_iter().map(|d| descriptors_to_py(py, d)).collect()
    }
}

/// Maps a depth crop (float32 `[h, w]` metres, NaN = no return) and its mask to an
/// intensity image in [0, 1] (near = bright). `mapping` is a `DepthMapping` as JSON:
/// `"MinMax"` (default), `{"MedianCentred": {"range_m": r}}`, `{"FixedRange": {"near_m": a,
/// "far_m": b}}`.
#[pyfunction]
#[pyo3(signature = (depth, mask, mapping = ""))]
pub fn depth_to_intensity<'py>(
    py: Python<'py>,
    depth: &Bound<'py, PyAny>,
    mask: &Bound<'py, PyAny>,
    mapping: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let mapping: DepthMapping = config(mapping)?;
    let (a, w, h) = image(depth, "depth")?;
    let m = mask_like(mask, w, h)?;
    let (px, ms) = (a.slice(), m.slice());
    let v = heavy(py, move || {
        Ok(features::depth_to_intensity(px, ms, w, h, mapping)?)
    })?;
    Ok(out(py, v, &[h, w])?.into_any())
}
