//! The trained model of `drape train` from Python: [`drape::pipeline::Model`] (the versioned,
//! checksummed model file) and [`drape::pipeline::recognize::Recognizer`] (the recognition
//! path of `drape recognize`), wrapped without re-implementing any of it.
//!
//! Recognition of one grasp (paper Fig. 2, right half; §IV-A–D): each frame is segmented (the
//! nearest connected object) unless a mask is given, cropped to the garment and resized, dense
//! SIFT runs on the crop, the descriptors are Lasso-coded over the model's codebook (eq. 3) and
//! max-pooled over the spatial pyramid (eq. 4); the frames' feature vectors go to the
//! two-layer classifier as one group (layer-1 vote with the model's threshold, layer 2,
//! Algorithm 1). The answer is the CLI's [`Recognition`], field for field (`drape recognize
//! --json` prints the same object).
//!
//! Depth conventions are the CLI readers': metres, and zero, negative or non-finite values are
//! "no return" (they become NaN before recognition, as `drape recognize` does on `.npy` input).

use drape::progress::Progress;
use std::path::PathBuf;
use std::sync::Arc;

use drape::pipeline::camera::{Calibration, Pinhole, read_calibration};
use drape::pipeline::input::{DepthImage, FrameCamera};
use drape::pipeline::recognize::{Recognition, Recognizer, StageTimes};
use drape::pipeline::{Model, PipelineConfig};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;

use crate::arrays::{In, out};
use crate::convert::{config_to_py, dict};
use crate::errors::{Res, heavy};

/// A model file written by `drape train`, prepared for recognition (dense SIFT extractor and the
/// codebook's Gram matrix built once). The Rust [`Recognizer`] owns its model.
#[pyclass(name = "Recognizer", module = "drape._drape", frozen)]
pub struct PyRecognizer {
    rec: Recognizer,
    /// The same model segmenting with the hold found in the frame (`hold_from_frame=True`),
    /// prepared on first use.
    held: std::sync::OnceLock<Recognizer>,
}

impl PyRecognizer {
    pub(crate) fn from_model(model: Model) -> Res<Self> {
        Self::new(model)
    }

    fn new(model: Model) -> Res<Self> {
        Ok(PyRecognizer {
            rec: Recognizer::shared(Arc::new(model))?,
            held: std::sync::OnceLock::new(),
        })
    }

    pub(crate) fn model(&self) -> &Model {
        &self.rec.model
    }

    /// The recogniser that segments as `hold_from_frame` asks.
    fn recognizer(&self, hold_from_frame: bool) -> Res<&Recognizer> {
        if !hold_from_frame {
            return Ok(&self.rec);
        }
        if let Some(r) = self.held.get() {
            return Ok(r);
        }
        let mut r = Recognizer::shared(self.rec.model.clone())?;
        r.segment.hold_from_frame = true;
        Ok(self.held.get_or_init(|| r))
    }
}

/// The frames of one grasp (`[h, w]` or `[n, h, w]`, with an optional mask of the same shape)
/// as the CLI's [`DepthImage`]s; no-return values become NaN as the CLI's readers make them.
fn depth_images(
    depth: &[f32],
    mask: Option<&[u8]>,
    n: usize,
    h: usize,
    w: usize,
) -> Vec<DepthImage> {
    (0..n)
        .map(|i| {
            let r = i * w * h..(i + 1) * w * h;
            DepthImage {
                width: w,
                height: h,
                depth: depth[r.clone()]
                    .iter()
                    // `0 < d < ∞` is "finite and positive" (NaN fails both) in a form
                    // that compiles to a vector compare-and-select.
                    .map(|&d| {
                        if d > 0.0 && d < f32::INFINITY {
                            d
                        } else {
                            f32::NAN
                        }
                    })
                    .collect(),
                mask: mask.map(|m| m[r].to_vec()),
                source: if n == 1 {
                    "depth".into()
                } else {
                    format!("depth[{i}]")
                },
                camera: None,
                stamp: None,
                gripper: None,
                tf: None,
            }
        })
        .collect()
}

/// The CLI's [`Recognition`] as the dict `json.loads(drape recognize --json)` gives, key for
/// key (built directly: a serde → JSON → `json.loads` trip would cost more than the rest of
/// the Python layer; tests/test_recognize_cli.py checks the equality).
fn recognition_to_py(py: Python<'_>, r: Recognition) -> PyResult<Bound<'_, PyDict>> {
    let xyz = r.flat_xyz.map(|p| p.to_vec());
    let estimate = r.estimate_xyz.map(|p| p.to_vec());
    // The point estimate is nested and small: one JSON trip keeps it key for key the CLI's.
    let point = match &r.point {
        Some(p) => {
            let json = serde_json::to_string(p)
                .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
            py.import("json")?.call_method1("loads", (json,))?
        }
        None => py.None().into_bound(py),
    };
    let nearest_xyz = r.point_nearest_label_xyz.map(|p| p.to_vec());
    dict(
        py,
        vec![
            ("category", r.category.into_pyobject(py)?.into_any()),
            ("garment", r.garment.into_pyobject(py)?.into_any()),
            ("vote_share", r.vote_share.into_pyobject(py)?.into_any()),
            ("label", r.label.into_pyobject(py)?.into_any()),
            ("flat_xyz", xyz.into_pyobject(py)?.into_any()),
            ("estimate_xyz", estimate.into_pyobject(py)?.into_any()),
            ("kept_labels", r.kept_labels.into_pyobject(py)?.into_any()),
            ("point", point),
            (
                "point_nearest_label",
                r.point_nearest_label.into_pyobject(py)?.into_any(),
            ),
            (
                "point_nearest_label_xyz",
                nearest_xyz.into_pyobject(py)?.into_any(),
            ),
            ("point_frame", r.point_frame.into_pyobject(py)?.into_any()),
            ("frames", r.frames.into_pyobject(py)?.into_any()),
            ("frames_used", r.frames_used.into_pyobject(py)?.into_any()),
            (
                "frame_categories",
                r.frame_categories.into_pyobject(py)?.into_any(),
            ),
            ("frame_labels", r.frame_labels.into_pyobject(py)?.into_any()),
            ("skipped", r.skipped.into_pyobject(py)?.into_any()),
            ("reason", r.reason.into_pyobject(py)?.into_any()),
            ("intrinsics", via_json(py, &r.intrinsics)?),
            (
                "intrinsics_source",
                r.intrinsics_source.into_pyobject(py)?.into_any(),
            ),
            (
                "intrinsics_assumed",
                r.intrinsics_assumed
                    .into_pyobject(py)?
                    .to_owned()
                    .into_any(),
            ),
            ("stamp", via_json(py, &r.stamp)?),
            ("grasp_in_camera", via_json(py, &r.grasp_in_camera)?),
            ("regrasp", via_json(py, &r.regrasp)?),
            (
                "regrasp_unavailable",
                r.regrasp_unavailable.into_pyobject(py)?.into_any(),
            ),
        ],
    )
}

/// A small nested value as `json.loads` of the CLI's JSON gives it, key for key.
fn via_json<'py, T: serde::Serialize>(py: Python<'py>, v: &T) -> PyResult<Bound<'py, PyAny>> {
    let json = serde_json::to_string(v)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (json,))
}

/// `intrinsics=`: `(fx, fy, cx, cy)` pixels, or the path of a calibration file (a ROS
/// camera_calibration YAML or CameraInfo-like JSON), as `drape recognize --intrinsics` takes.
fn intrinsics_arg(v: &Bound<'_, PyAny>) -> PyResult<(Calibration, String)> {
    if let Ok(p) = v.extract::<PathBuf>()
        && !v.is_instance_of::<pyo3::types::PyTuple>()
        && !v.is_instance_of::<pyo3::types::PyList>()
    {
        let cal = read_calibration(&p).map_err(|e| PyErr::from(crate::errors::Failure::from(e)))?;
        return Ok((cal, p.display().to_string()));
    }
    let k: Vec<f64> = v.extract().map_err(|_| {
        PyValueError::new_err(
            "intrinsics must be (fx, fy, cx, cy) in pixels or the path of a calibration file",
        )
    })?;
    let [fx, fy, cx, cy] = k[..] else {
        return Err(PyValueError::new_err(format!(
            "intrinsics must hold 4 numbers (fx, fy, cx, cy), got {}",
            k.len()
        )));
    };
    Ok((
        Calibration {
            pinhole: Pinhole { fx, fy, cx, cy },
            size: None,
        },
        "intrinsics=".into(),
    ))
}

/// Gives every frame the intrinsics and gripper position of the keyword arguments, checked
/// against each frame's size.
fn with_camera(
    imgs: &mut [DepthImage],
    cal: &Option<(Calibration, String)>,
    gripper: Option<[f64; 3]>,
) -> drape::Result<()> {
    for f in imgs.iter_mut() {
        if let Some((c, src)) = cal {
            c.check_frame(src, &f.source, f.width, f.height)?;
            f.camera = Some(FrameCamera {
                pinhole: c.pinhole,
                source: src.clone(),
            });
        }
        f.gripper = gripper;
    }
    Ok(())
}

/// `gripper_xyz=`: three finite numbers, metres.
fn gripper_arg(v: Option<[f64; 3]>) -> PyResult<Option<[f64; 3]>> {
    match v {
        Some(g) if !g.iter().all(|c| c.is_finite() && c.abs() <= 100.0) => {
            Err(PyValueError::new_err(format!(
                "gripper_xyz must be three finite numbers within ±100 m (camera frame), got {g:?}"
            )))
        }
        g => Ok(g),
    }
}

type Frames<'py> = (In<'py, f32>, Option<In<'py, u8>>, usize, usize, usize);

/// Borrows `depth` (float32 `[h, w]` / `[n, h, w]`) and `mask` (uint8, same shape, or None).
fn frames<'py>(
    depth: &Bound<'py, PyAny>,
    mask: Option<&Bound<'py, PyAny>>,
) -> PyResult<Frames<'py>> {
    let d = In::<f32>::new(depth, "depth", None)?;
    let s = d.shape().to_vec();
    if !(s.len() == 2 || s.len() == 3) {
        return Err(PyValueError::new_err(format!(
            "depth must be one frame [h, w] or the frames of one grasp [n, h, w], got shape {s:?}"
        )));
    }
    let m = match mask {
        Some(m) if !m.is_none() => {
            let m = In::<u8>::new(m, "mask", None)?;
            if m.shape() != s.as_slice() {
                return Err(PyValueError::new_err(format!(
                    "mask must have the shape of depth {s:?}, got {:?}",
                    m.shape()
                )));
            }
            Some(m)
        }
        _ => None,
    };
    let n = if s.len() == 3 { s[0] } else { 1 };
    if n == 0 {
        return Err(PyValueError::new_err(
            "depth holds no frame (shape [0, h, w])",
        ));
    }
    Ok((d, m, n, s[s.len() - 2], s[s.len() - 1]))
}

fn path_str(p: &std::path::Path) -> String {
    p.display().to_string()
}

#[pymethods]
impl PyRecognizer {
    /// Reads a model file written by `drape train` (or `Recognizer.save`). A missing file
    /// raises FileNotFoundError; a damaged one, or one of another drape version, DrapeError.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        heavy(py, move || Self::new(Model::load(&path)?))
    }

    /// Writes the model file (the format `drape train` writes and `drape recognize` reads).
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        heavy(py, move || Ok(self.model().save(&path)?))
    }

    /// Recognises one grasp from its frames, exactly as `drape recognize` does: `depth` float32
    /// metres `[h, w]` (one frame) or `[n, h, w]` (the frames of one grasp, voted together);
    /// `mask` uint8 of the same shape (255 on the garment) or None to segment each frame as the
    /// nearest connected object. `intrinsics`: `(fx, fy, cx, cy)` pixels or a calibration
    /// file's path (assumed a Kinect's when None, and the answer says so); `gripper_xyz`: where
    /// the gripper holds the garment, camera frame, metres; `regrasp`: a regrasp target to
    /// locate, as `--regrasp` takes it (`"label:N"` or `"X,Y[,front|back]"`);
    /// `hold_from_frame`: `--hold-from-frame`. Returns the dict `drape recognize --json` prints.
    #[pyo3(signature = (depth, mask = None, intrinsics = None, gripper_xyz = None, regrasp = None, hold_from_frame = false))]
    // Python's keyword arguments, one each: the CLI's options.
    #[allow(clippy::too_many_arguments)]
    fn recognize<'py>(
        &self,
        py: Python<'py>,
        depth: &Bound<'py, PyAny>,
        mask: Option<&Bound<'py, PyAny>>,
        intrinsics: Option<&Bound<'py, PyAny>>,
        gripper_xyz: Option<[f64; 3]>,
        regrasp: Option<&str>,
        hold_from_frame: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let spec = regrasp
            .map(drape::pipeline::shape::TargetSpec::parse)
            .transpose()
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let (d, m, n, h, w) = frames(depth, mask)?;
        let cal = intrinsics
            .filter(|v| !v.is_none())
            .map(intrinsics_arg)
            .transpose()?;
        let gripper = gripper_arg(gripper_xyz)?;
        let (ds, ms) = (d.slice(), m.as_ref().map(|m| m.slice()));
        let rec: Recognition = heavy(py, move || {
            let mut imgs = depth_images(ds, ms, n, h, w);
            with_camera(&mut imgs, &cal, gripper)?;
            let rec = self.recognizer(hold_from_frame)?;
            Ok(rec.recognize_with(&imgs, spec.as_ref())?.0)
        })?;
        Ok(recognition_to_py(py, rec)?.into_any())
    }

    /// Pooled feature vectors of frames on the recognition (and training) path: `(x float32
    /// [m, n_features], used int64 [m])`, `used` the indices of the frames in which a garment
    /// with dense SIFT descriptors was found (the others are skipped, as in recognition).
    #[pyo3(signature = (depth, mask = None))]
    fn features<'py>(
        &self,
        py: Python<'py>,
        depth: &Bound<'py, PyAny>,
        mask: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let (d, m, n, h, w) = frames(depth, mask)?;
        let (ds, ms) = (d.slice(), m.as_ref().map(|m| m.slice()));
        let dim = self.model().classifier_dim();
        let (x, used) = heavy(py, move || {
            let imgs = depth_images(ds, ms, n, h, w);
            let per = imgs
                .par_iter()
                .map(|f| {
                    f.validate()?;
                    Ok(self.rec.frame_feature(f, &mut StageTimes::default())?)
                })
                .collect::<Res<Vec<_>>>()?;
            let mut x = Vec::new();
            let mut used = Vec::new();
            for (i, v) in per.into_iter().enumerate() {
                if let Some(v) = v {
                    x.extend(v);
                    used.push(i as i64);
                }
            }
            Ok((x, used))
        })?;
        let m = used.len();
        Ok((
            out(py, x, &[m, dim])?.into_any(),
            out(py, used, &[m])?.into_any(),
        ))
    }

    /// Pooled features of every view of a dataset directory with this model's codebook (what
    /// `drape eval` computes): dict of `x` float32 `[n, n_features]`, `category` (uint32, index
    /// into `garments`), `label` (uint32, 1-based), `height_group` (uint8), `shard` (int64,
    /// index in the manifest) and `skipped` (views without a garment or descriptors).
    fn dataset_features<'py>(
        &self,
        py: Python<'py>,
        data: PathBuf,
    ) -> PyResult<Bound<'py, PyDict>> {
        let model = self.model();
        let fs = heavy(py, move || {
            Ok(drape::pipeline::train::dataset_features(&data, model, Progress::NONE)?.1)
        })?;
        features_to_py(py, fs)
    }

    /// Benchmark hook (private; benches/overhead.py): seconds per `recognize` of these frames
    /// measured inside Rust over `reps` calls of `drape::pipeline::Recognizer::recognize` on
    /// ready `DepthImage`s (no argument conversion, no result objects), and seconds per
    /// conversion of the borrowed array into those `DepthImage`s (the copy `recognize` makes).
    #[pyo3(name = "_time_rust_recognize", signature = (depth, mask = None, reps = 10))]
    fn time_rust_recognize(
        &self,
        py: Python<'_>,
        depth: &Bound<'_, PyAny>,
        mask: Option<&Bound<'_, PyAny>>,
        reps: usize,
    ) -> PyResult<(f64, f64)> {
        let (d, m, n, h, w) = frames(depth, mask)?;
        let (ds, ms) = (d.slice(), m.as_ref().map(|m| m.slice()));
        heavy(py, move || {
            let reps = reps.max(1);
            let t = std::time::Instant::now();
            for _ in 0..reps {
                std::hint::black_box(depth_images(ds, ms, n, h, w));
            }
            let convert = t.elapsed().as_secs_f64() / reps as f64;
            let imgs = depth_images(ds, ms, n, h, w);
            let t = std::time::Instant::now();
            for _ in 0..reps {
                std::hint::black_box(self.rec.recognize(std::hint::black_box(&imgs))?);
            }
            Ok((t.elapsed().as_secs_f64() / reps as f64, convert))
        })
    }

    /// The garments the model knows, in layer-1 category-id order: dicts of `name`,
    /// `category`, `labels` (count), `flat` float64 `[labels, 3]` (flat-garment coordinates of
    /// each label, metres) and `euclidean_cm` float64 `[labels, labels]`.
    #[getter]
    fn garments<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.model()
            .garments
            .iter()
            .map(|g| {
                dict(
                    py,
                    vec![
                        ("name", g.name.clone().into_pyobject(py)?.into_any()),
                        ("category", g.category.clone().into_pyobject(py)?.into_any()),
                        ("labels", g.labels.into_pyobject(py)?.into_any()),
                        (
                            "flat",
                            out(
                                py,
                                g.flat.iter().flatten().copied().collect(),
                                &[g.flat.len(), 3],
                            )?
                            .into_any(),
                        ),
                        (
                            "euclidean_cm",
                            out(py, g.euclidean_cm.clone(), &[g.labels, g.labels])?.into_any(),
                        ),
                    ],
                )
            })
            .collect()
    }

    /// Category names in layer-1 category-id order.
    #[getter]
    fn categories(&self) -> Vec<String> {
        self.model()
            .garments
            .iter()
            .map(|g| g.category.clone())
            .collect()
    }

    /// The codebook, float32 `[k, 128]` (unit-norm atoms).
    #[getter]
    fn codebook<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let c = &self.model().codebook;
        Ok(out(py, c.atoms.clone(), &[c.k, c.d])?.into_any())
    }

    /// Codebook size k.
    #[getter]
    fn n_atoms(&self) -> usize {
        self.model().codebook.k
    }

    /// Length of the pooled feature vector of one frame (Σ L² · k).
    #[getter]
    fn n_features(&self) -> usize {
        self.model().classifier_dim()
    }

    /// The pipeline configuration the model was trained with (`PipelineConfig` as a dict, in
    /// the package's spelling: `drape.train(config=...)` takes it back).
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        config_to_py(py, &self.model().config)
    }

    /// What training saw and how long it took (`TrainingSummary` as a dict).
    #[getter]
    fn training<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        config_to_py(py, &self.model().training)
    }

    /// SHA-256 (hex) of what the model computes (configuration, codebook, classifier, garments,
    /// training range), not of its timings: equal for the same training on one machine or on a
    /// cluster (`drape::pipeline::Model::fingerprint`).
    #[getter]
    fn fingerprint(&self) -> String {
        self.model().fingerprint()
    }

    /// The drape version that wrote the model (a model loads only into the same version).
    #[getter]
    fn code_version(&self) -> String {
        self.model().code_version.clone()
    }

    fn __repr__(&self) -> String {
        format!(
            "Recognizer(garments={:?}, k={}, trained on {} views of {})",
            self.model()
                .garments
                .iter()
                .map(|g| g.name.as_str())
                .collect::<Vec<_>>(),
            self.model().codebook.k,
            self.model().training.views,
            self.model().training.dataset
        )
    }
}

/// Trains the two-layer model on a dataset directory exactly as `drape train` does
/// (`drape::pipeline::train::train`; `config` = the full `PipelineConfig` as JSON, `""` = the
/// defaults) and returns it as a `Recognizer`; with `out`, also writes the model file.
#[pyfunction]
#[pyo3(signature = (data, config = "", out = None))]
pub fn train(
    py: Python<'_>,
    data: PathBuf,
    config: &str,
    out: Option<PathBuf>,
) -> PyResult<PyRecognizer> {
    let cfg: PipelineConfig = crate::errors::config(config)?;
    heavy(py, move || {
        let model = drape::pipeline::train::train(&data, &cfg, Progress::NONE)?;
        if let Some(p) = &out {
            model.save(p)?;
        }
        PyRecognizer::new(model)
    })
}

/// Writes a small synthetic dataset (stand-in shapes, not draped garments) in the real on-disk
/// format, as `drape demo --synthetic` does (`drape::pipeline::synthetic::write_dataset`).
/// `views` = `"dome"` (`dome_cameras` per height-group ring) or `"rotate:N"`.
#[pyfunction]
#[pyo3(signature = (out, garments, labels, views = "dome", dome_cameras = vec![2, 2, 4, 2, 2], kinect = false, perturb = 0.0, seed = 0, width = 160))]
#[allow(clippy::too_many_arguments)]
pub fn synthetic_dataset(
    py: Python<'_>,
    out: PathBuf,
    garments: Vec<String>,
    labels: Vec<u32>,
    views: &str,
    dome_cameras: Vec<u32>,
    kinect: bool,
    perturb: f64,
    seed: u64,
    width: u32,
) -> PyResult<String> {
    use drape::generate::ViewSpec;
    let views = match views.split_once(':') {
        None if views == "dome" => ViewSpec::Dome,
        Some(("rotate", n)) => match n.parse::<usize>() {
            Ok(n) if n >= 1 => ViewSpec::Rotate(n),
            _ => {
                return Err(PyValueError::new_err(format!(
                    "views = {views:?}: the view count of rotate:N must be an integer ≥ 1"
                )));
            }
        },
        _ => {
            return Err(PyValueError::new_err(format!(
                "views = {views:?} is not \"dome\" or \"rotate:N\""
            )));
        }
    };
    if width < 32 {
        return Err(PyValueError::new_err(format!(
            "width = {width} must be ≥ 32 (recognition needs 32 × 32 pixels)"
        )));
    }
    if !(0.0..1.0).contains(&perturb) {
        return Err(PyValueError::new_err(format!(
            "perturb = {perturb} must lie in [0, 1)"
        )));
    }
    if garments.is_empty() || labels.is_empty() {
        return Err(PyValueError::new_err(
            "garments and labels must each name at least one",
        ));
    }
    let cfg = drape::pipeline::synthetic::SyntheticConfig {
        garments,
        labels,
        views,
        dome_cameras,
        kinect,
        perturb,
        seed,
        width,
    };
    let shown = path_str(&out);
    heavy(py, move || {
        drape::pipeline::synthetic::write_dataset(&out, &cfg)?;
        Ok(())
    })?;
    Ok(shown)
}

/// Fig. 7's curve (`drape eval`'s): for each tolerance (cm, float64 `[t]`), the fraction of the
/// grasps whose predicted grasp point lies within it of the true one on the flat garment;
/// `distances` float64 `[n]` in cm, NaN = not recognised (a wrong or no category), which counts
/// as a miss at every tolerance.
#[pyfunction]
pub fn within_tolerance<'py>(
    py: Python<'py>,
    distances: &Bound<'py, PyAny>,
    tolerances: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let d = In::<f64>::new(distances, "distances", Some(1))?;
    let t = In::<f64>::new(tolerances, "tolerances", Some(1))?;
    let ds: Vec<Option<f64>> = d
        .slice()
        .iter()
        .map(|&v| if v.is_nan() { None } else { Some(v) })
        .collect();
    let v = drape::pipeline::eval::cumulative_within(&ds, t.slice());
    let n = v.len();
    Ok(out(py, v, &[n])?.into_any())
}

/// A feature set as the dict `Recognizer.dataset_features` returns.
pub(crate) fn features_to_py(
    py: Python<'_>,
    fs: drape::pipeline::train::FeatureSet,
) -> PyResult<Bound<'_, PyDict>> {
    let n = fs.len();
    let col = |f: &dyn Fn(&drape::pipeline::train::ViewMeta) -> u32| -> Vec<u32> {
        fs.meta.iter().map(f).collect()
    };
    dict(
        py,
        vec![
            ("category", out(py, col(&|m| m.category), &[n])?.into_any()),
            ("label", out(py, col(&|m| m.label), &[n])?.into_any()),
            (
                "height_group",
                out(py, fs.meta.iter().map(|m| m.height_group).collect(), &[n])?.into_any(),
            ),
            (
                "shard",
                out(py, fs.meta.iter().map(|m| m.shard as i64).collect(), &[n])?.into_any(),
            ),
            ("skipped", fs.skipped.into_pyobject(py)?.into_any()),
            ("x", out(py, fs.x, &[n, fs.d])?.into_any()),
        ],
    )
}

/// `drape demo` (`drape::pipeline::demo::run`): the README's main job at a small scale in
/// `out`; with `verbose`, what each step did is printed as it goes. Returns `report` (the test
/// report's path) and `seconds`.
#[pyfunction]
#[pyo3(signature = (out = PathBuf::from("out/demo"), labels = 6, edge_length = drape::pipeline::demo::DEMO_EDGE_LENGTH, test_views = 30, previews = false, synthetic = false, verbose = true))]
#[allow(clippy::too_many_arguments)]
pub fn demo<'py>(
    py: Python<'py>,
    out: PathBuf,
    labels: u32,
    edge_length: f32,
    test_views: usize,
    previews: bool,
    synthetic: bool,
    verbose: bool,
) -> PyResult<Bound<'py, PyDict>> {
    use drape::pipeline::demo::{DemoConfig, run};
    use drape::progress::Event;
    let cfg = DemoConfig {
        out,
        labels,
        edge_length,
        test_views,
        previews,
        synthetic,
    };
    let r = heavy(py, move || {
        let say = |e: Event<'_>| {
            if let Event::Note(line) = e {
                println!("{line}");
            }
        };
        let progress = if verbose {
            Progress::new(&say)
        } else {
            Progress::NONE
        };
        Ok(run(&cfg, progress)?)
    })?;
    dict(
        py,
        vec![
            (
                "report",
                r.report.display().to_string().into_pyobject(py)?.into_any(),
            ),
            ("seconds", r.seconds.into_pyobject(py)?.into_any()),
        ],
    )
}
