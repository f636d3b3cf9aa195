//! The whole recognition path of one grasp in one call (paper Fig. 2, right half): for each
//! depth frame, crop to the object mask (§IV-A), dense SIFT on the crop, Lasso codes over the
//! codebook (§IV-B-1), spatial pyramid max pooling (eq. 4), then the two-layer classifier
//! (§IV-D) over the frames of the grasp → category, grasp point label, vote share.
//!
//! Descriptor positions for pooling are the frame centres normalised by the crop size,
//! `(x / w, y / h)` ∈ [0, 1)². A `Recognizer` is saved as one JSON file (format
//! `drape-recognizer`, version 1) holding every stage's configuration, the codebook and the
//! trained classifier; issue 7's trained-model file will supersede it.

use std::path::PathBuf;

use classifier::{CodesView, PyramidConfig, TwoLayerClassifier};
use features::{DenseSift, DsiftConfig};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sparse_code::{Codebook, Encoder, LassoConfig};

use crate::arrays::{In, out};
use crate::classify::{PyTwoLayer, decision_to_py};
use crate::errors::{Failure, Res, config, guarded, heavy};

const FORMAT: &str = "drape-recognizer";
const VERSION: u32 = 1;

#[derive(Clone, Serialize, Deserialize)]
struct Model {
    format: String,
    version: u32,
    dsift: DsiftConfig,
    lasso: LassoConfig,
    pyramid: PyramidConfig,
    crop_margin: usize,
    codebook: Codebook,
    classifier: Option<TwoLayerClassifier>,
}

/// Feature extractor + classifier of the recognition path (see the module documentation).
#[pyclass(name = "Recognizer", module = "drape._drape", frozen)]
pub struct PyRecognizer {
    model: Model,
    sift: DenseSift,
}

impl PyRecognizer {
    fn build(model: Model) -> Res<Self> {
        let sift = DenseSift::new(model.dsift.clone())?;
        model.lasso.validate()?;
        if model.codebook.d != features::DESCRIPTOR_SIZE {
            return Err(Failure::Value(format!(
                "codebook atoms have d = {} but dense SIFT descriptors have {}",
                model.codebook.d,
                features::DESCRIPTOR_SIZE
            )));
        }
        Ok(PyRecognizer { model, sift })
    }

    /// The pooled feature vector of one frame.
    fn frame_features(
        &self,
        enc: &Encoder<'_>,
        depth: &[f32],
        mask: &[u8],
        w: usize,
        h: usize,
    ) -> Res<Vec<f32>> {
        let frame = depth_render::DepthFrame {
            width: w,
            height: h,
            depth: depth.to_vec(),
            mask: mask.to_vec(),
        };
        let crop = depth_render::crop_to_mask(&frame, self.model.crop_margin).ok_or_else(|| {
            Failure::Value("the frame's object mask is empty: nothing to recognise".into())
        })?;
        let d = self
            .sift
            .extract_depth(&crop.depth, &crop.mask, crop.width, crop.height)?;
        let codes = enc.encode(&d.descriptors)?;
        let pos: Vec<[f32; 2]> = d
            .frames
            .iter()
            .map(|f| [f[0] / crop.width as f32, f[1] / crop.height as f32])
            .collect();
        Ok(classifier::spatial_pyramid_pool(
            CodesView::Csr {
                indptr: &codes.indptr,
                indices: &codes.indices,
                values: &codes.values,
                k: codes.k,
            },
            &pos,
            &self.model.pyramid,
        )?)
    }

    /// Pooled features of `n` frames (rayon over frames, results in input order).
    fn batch_features(
        &self,
        depth: &[f32],
        mask: &[u8],
        n: usize,
        w: usize,
        h: usize,
    ) -> Res<Vec<f32>> {
        let enc = Encoder::new(&self.model.codebook, &self.model.lasso)?;
        let per = (0..n)
            .into_par_iter()
            .map(|i| {
                let r = i * w * h..(i + 1) * w * h;
                self.frame_features(&enc, &depth[r.clone()], &mask[r], w, h)
            })
            .collect::<Res<Vec<_>>>()?;
        Ok(per.concat())
    }
}

fn frames<'py>(
    depth: &Bound<'py, PyAny>,
    mask: &Bound<'py, PyAny>,
) -> PyResult<(In<'py, f32>, In<'py, u8>, usize, usize, usize)> {
    let d = In::<f32>::new(depth, "depth", None)?;
    let m = In::<u8>::new(mask, "mask", None)?;
    let s = d.shape().to_vec();
    if !(s.len() == 2 || s.len() == 3) || m.shape() != s.as_slice() {
        return Err(PyValueError::new_err(format!(
            "depth must be [h, w] or [n, h, w] and mask the same shape; got {:?} and {:?}",
            s,
            m.shape()
        )));
    }
    let n = if s.len() == 3 { s[0] } else { 1 };
    let (h, w) = (s[s.len() - 2], s[s.len() - 1]);
    Ok((d, m, n, h, w))
}

#[pymethods]
impl PyRecognizer {
    /// `codebook` float32 `[k, 128]` (unit-norm rows); configurations as JSON (`""` =
    /// defaults); `classifier` a trained `TwoLayer` (or None to use `features` only).
    #[new]
    #[pyo3(signature = (codebook, dsift = "", lasso = "", pyramid = "", crop_margin = 8, classifier = None))]
    fn new(
        codebook: &Bound<'_, PyAny>,
        dsift: &str,
        lasso: &str,
        pyramid: &str,
        crop_margin: usize,
        classifier: Option<&PyTwoLayer>,
    ) -> PyResult<Self> {
        let a = In::<f32>::new(codebook, "codebook", Some(2))?;
        let (k, d) = (a.shape()[0], a.shape()[1]);
        let atoms = a.slice().to_vec();
        let codebook = guarded(|| Ok(Codebook::new(k, d, atoms)?))?;
        let model = Model {
            format: FORMAT.into(),
            version: VERSION,
            dsift: config(dsift)?,
            lasso: config(lasso)?,
            pyramid: config(pyramid)?,
            crop_margin,
            codebook,
            classifier: classifier.map(|c| c.inner.clone()),
        };
        Ok(guarded(|| Self::build(model))?)
    }

    /// Pooled feature vectors float32 `[n, Σ L² · k]` of depth frames (`[h, w]` or
    /// `[n, h, w]`, metres, NaN = no return) with their masks (uint8, 255 on the garment).
    fn features<'py>(
        &self,
        py: Python<'py>,
        depth: &Bound<'py, PyAny>,
        mask: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (d, m, n, h, w) = frames(depth, mask)?;
        let (ds, ms) = (d.slice(), m.slice());
        let v = heavy(py, move || self.batch_features(ds, ms, n, w, h))?;
        let dim = if n == 0 { 0 } else { v.len() / n };
        Ok(out(py, v, &[n, dim])?.into_any())
    }

    /// Recognises one grasp from its frames (`[h, w]` for a single frame or `[n, h, w]`):
    /// dict of `category` (id, None = undecided), `label`, `vote_share`, `image_categories`,
    /// `image_labels`.
    fn recognize<'py>(
        &self,
        py: Python<'py>,
        depth: &Bound<'py, PyAny>,
        mask: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (d, m, n, h, w) = frames(depth, mask)?;
        let (ds, ms) = (d.slice(), m.slice());
        let dec = heavy(py, move || {
            let clf = self.model.classifier.as_ref().ok_or_else(|| {
                Failure::Value("this Recognizer has no trained classifier".into())
            })?;
            let x = self.batch_features(ds, ms, n, w, h)?;
            let dim = x.len() / n.max(1);
            Ok(clf.predict_group(&x, dim)?)
        })?;
        decision_to_py(py, &dec)
    }

    /// Seconds per `recognize` of these frames measured inside Rust over `reps` calls (the
    /// baseline of the Python-overhead benchmark: no argument conversion, no result objects).
    fn time_rust_recognize(
        &self,
        py: Python<'_>,
        depth: &Bound<'_, PyAny>,
        mask: &Bound<'_, PyAny>,
        reps: usize,
    ) -> PyResult<f64> {
        let (d, m, n, h, w) = frames(depth, mask)?;
        let (ds, ms) = (d.slice(), m.slice());
        heavy(py, move || {
            let clf = self.model.classifier.as_ref().ok_or_else(|| {
                Failure::Value("this Recognizer has no trained classifier".into())
            })?;
            let t = std::time::Instant::now();
            for _ in 0..reps.max(1) {
                let x = self.batch_features(ds, ms, n, w, h)?;
                std::hint::black_box(clf.predict_group(&x, x.len() / n.max(1))?);
            }
            Ok(t.elapsed().as_secs_f64() / reps.max(1) as f64)
        })
    }

    /// A copy with `classifier` (a trained `TwoLayer`) attached.
    fn with_classifier(&self, classifier: &PyTwoLayer) -> PyResult<Self> {
        let mut model = self.model.clone();
        model.classifier = Some(classifier.inner.clone());
        Ok(guarded(|| Self::build(model))?)
    }

    /// Codebook size k.
    #[getter]
    fn n_atoms(&self) -> usize {
        self.model.codebook.k
    }

    /// The model as JSON (what `save` writes).
    fn to_json(&self) -> PyResult<String> {
        Ok(guarded(|| Ok(serde_json::to_string(&self.model)?))?)
    }

    /// A recognizer from `to_json()`'s text.
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        Ok(guarded(|| parse(text, "text"))?)
    }

    /// Writes the model file.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let text = self.to_json()?;
        heavy(py, move || {
            std::fs::write(&path, text)
                .map_err(|e| Failure::Io(e.kind(), format!("{}: {e}", path.display())))
        })
    }

    /// Reads a model file written by `save`; a damaged file raises DrapeError.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        Ok(heavy(py, move || {
            let text = std::fs::read_to_string(&path)
                .map_err(|e| Failure::Io(e.kind(), format!("{}: {e}", path.display())))?;
            parse(&text, &path.display().to_string())
        })?)
    }
}

fn parse(text: &str, origin: &str) -> Res<PyRecognizer> {
    let model: Model = serde_json::from_str(text)
        .map_err(|e| Failure::Drape(format!("{origin}: corrupt recognizer model: {e}")))?;
    if model.format != FORMAT || model.version != VERSION {
        return Err(Failure::Drape(format!(
            "{origin}: model format {:?} version {} (this build reads {FORMAT:?} version {VERSION})",
            model.format, model.version
        )));
    }
    PyRecognizer::build(model)
}
