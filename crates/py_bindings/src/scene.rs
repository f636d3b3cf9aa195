//! Simulation and rendering: the XPBD drape at a grasp point label (cloth_sim::sim), camera
//! layouts (dome, rotation capture), depth rendering, the Kinect sensor model, the crop to the
//! object, and whole shards / datasets exactly as `drape generate` makes them.
//!
//! Views travel as a dict of arrays: `rotation` float64 `[n, 3, 3]` (world ← camera, ROS optical
//! frame, columns = camera axes), `translation` float64 `[n, 3]` (camera centre, metres),
//! `height_group` uint8 `[n]` (1–5 on the dome, 0 for the rotation capture), `azimuth_deg`
//! and `elevation_deg` float64 `[n]`.

use std::path::PathBuf;

use cloth_sim::gripper::Gripper;
use cloth_sim::sim::{self, DrapeConfig};
use depth_render::{
    DepthFrame, DomeConfig, Intrinsics, Mesh, RenderConfig, Renderer, RotationConfig, SensorModel,
    View,
};
use drape::generate::{self, GenerateConfig};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::arrays::{In, out, out_rows, rows};
use crate::convert::{dict, to_py};
use crate::errors::{Failure, config, guarded, heavy};
use crate::garments::PyGarment;

/// A scene mesh copied out of Python: vertices, faces, and whether it is the garment.
type OwnedMesh = (Vec<[f32; 3]>, Vec<[u32; 3]>, bool);
/// `crop_to_mask`'s answer: the cropped depth and mask and the crop's origin `(x0, y0)`.
type Crop<'py> = (Bound<'py, PyAny>, Bound<'py, PyAny>, usize, usize);

/// Drapes `garment` held at grasp point label `label` (1-based) by the default two-finger
/// gripper until it comes to rest. `config` is a `DrapeConfig` as JSON (`""` = defaults).
/// Returns a dict: `vertices` float32 `[n, 3]` (world metres, z up, the gripper's pinch point at the origin),
/// `faces` uint32 `[m, 3]`, `vertex_labels` uint32 `[n]`, `held` uint32, `label`, `yaw` (rad),
/// `stats` (dict).
#[pyfunction]
#[pyo3(signature = (garment, label, config = ""))]
pub fn drape_garment<'py>(
    py: Python<'py>,
    garment: &PyGarment,
    label: u32,
    config: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg: DrapeConfig = self::config(config)?;
    let g = &garment.inner;
    let d = heavy(py, move || {
        Ok(sim::drape(g, label, &Gripper::default_two_finger(), &cfg)?)
    })?;
    let n = d.vertex_labels.len();
    let nh = d.held.len();
    dict(
        py,
        vec![
            ("vertices", out_rows(py, &d.vertices)?.into_any()),
            ("faces", out_rows(py, &d.faces)?.into_any()),
            ("vertex_labels", out(py, d.vertex_labels, &[n])?.into_any()),
            ("held", out(py, d.held, &[nh])?.into_any()),
            ("label", d.label_id.into_pyobject(py)?.into_any()),
            ("yaw", d.yaw.into_pyobject(py)?.into_any()),
            ("stats", to_py(py, &d.stats)?),
        ],
    )
}

fn views_to_py<'py>(py: Python<'py>, views: &[View]) -> PyResult<Bound<'py, PyDict>> {
    let n = views.len();
    let rot: Vec<f64> = views
        .iter()
        .flat_map(|v| v.world_from_camera.0.into_iter().flatten())
        .collect();
    let t: Vec<[f64; 3]> = views.iter().map(|v| v.world_from_camera.1).collect();
    dict(
        py,
        vec![
            ("rotation", out(py, rot, &[n, 3, 3])?.into_any()),
            ("translation", out_rows(py, &t)?.into_any()),
            (
                "height_group",
                out(py, views.iter().map(|v| v.height_group).collect(), &[n])?.into_any(),
            ),
            (
                "azimuth_deg",
                out(py, views.iter().map(|v| v.azimuth_deg).collect(), &[n])?.into_any(),
            ),
            (
                "elevation_deg",
                out(py, views.iter().map(|v| v.elevation_deg).collect(), &[n])?.into_any(),
            ),
        ],
    )
}

fn item<'py>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<Bound<'py, PyAny>> {
    d.get_item(key)?
        .ok_or_else(|| PyValueError::new_err(format!("views lacks the key {key:?}")))
}

fn views_from_py(d: &Bound<'_, PyDict>) -> PyResult<Vec<View>> {
    let rot = In::<f64>::new(&item(d, "rotation")?, "views['rotation']", Some(3))?;
    let n = rot.shape()[0];
    rot.expect_dim("views['rotation']", 1, 3)?;
    rot.expect_dim("views['rotation']", 2, 3)?;
    let t = In::<f64>::new(&item(d, "translation")?, "views['translation']", Some(2))?;
    t.expect_dim("views['translation']", 0, n)?;
    let t: Vec<[f64; 3]> = rows(&t, "views['translation']")?;
    let get1 = |key: &str| -> PyResult<Vec<f64>> {
        match d.get_item(key)? {
            None => Ok(vec![0.0; n]),
            Some(o) => {
                let a = In::<f64>::new(&o, key, Some(1))?;
                a.expect_dim(key, 0, n)?;
                Ok(a.slice().to_vec())
            }
        }
    };
    let hg: Vec<u8> = match d.get_item("height_group")? {
        None => vec![0; n],
        Some(o) => {
            let a = In::<u8>::new(&o, "views['height_group']", Some(1))?;
            a.expect_dim("views['height_group']", 0, n)?;
            a.slice().to_vec()
        }
    };
    let (az, el) = (get1("azimuth_deg")?, get1("elevation_deg")?);
    let r = rot.slice();
    Ok((0..n)
        .map(|i| {
            let mut m = [[0.0; 3]; 3];
            for (a, row) in m.iter_mut().enumerate() {
                row.copy_from_slice(&r[i * 9 + a * 3..i * 9 + a * 3 + 3]);
            }
            View {
                world_from_camera: (m, t[i]),
                height_group: hg[i],
                azimuth_deg: az[i],
                elevation_deg: el[i],
            }
        })
        .collect())
}

/// Views of the camera dome (`DomeConfig` JSON, `""` = the paper's 90 cameras in rings of
/// 9/18/36/18/9 at 1.5 m) looking at `target` (world metres).
#[pyfunction]
#[pyo3(signature = (config = "", target = [0.0, 0.0, -0.45]))]
pub fn dome<'py>(py: Python<'py>, config: &str, target: [f64; 3]) -> PyResult<Bound<'py, PyDict>> {
    let cfg: DomeConfig = self::config(config)?;
    let v = guarded(|| Ok(depth_render::dome(&cfg, target)?))?;
    views_to_py(py, &v)
}

/// Views of the rotating-garment capture (`RotationConfig` JSON) about the vertical axis
/// through `target`.
#[pyfunction]
#[pyo3(signature = (config = "", target = [0.0, 0.0, -0.45]))]
pub fn rotation_capture<'py>(
    py: Python<'py>,
    config: &str,
    target: [f64; 3],
) -> PyResult<Bound<'py, PyDict>> {
    let cfg: RotationConfig = self::config(config)?;
    let v = guarded(|| Ok(depth_render::rotation_capture(&cfg, target)?))?;
    views_to_py(py, &v)
}

fn frames_to_py<'py>(
    py: Python<'py>,
    frames: Vec<DepthFrame>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let n = frames.len();
    let (w, h) = frames
        .first()
        .map(|f| (f.width, f.height))
        .unwrap_or((0, 0));
    let mut depth = Vec::with_capacity(n * w * h);
    let mut mask = Vec::with_capacity(n * w * h);
    for f in frames {
        depth.extend_from_slice(&f.depth);
        mask.extend_from_slice(&f.mask);
    }
    Ok((
        out(py, depth, &[n, h, w])?.into_any(),
        out(py, mask, &[n, h, w])?.into_any(),
    ))
}

/// A depth renderer (`RenderConfig` JSON: backend `"Auto"`/`"Wgpu"`/`"Reference"`, near plane,
/// intrinsics, dome, rotation, sensor). Holds the GPU pipeline between calls.
#[pyclass(name = "Renderer", module = "drape._drape", frozen)]
pub struct PyRenderer {
    inner: Renderer,
    config: RenderConfig,
}

#[pymethods]
impl PyRenderer {
    #[new]
    #[pyo3(signature = (config = ""))]
    fn new(py: Python<'_>, config: &str) -> PyResult<Self> {
        let cfg: RenderConfig = self::config(config)?;
        let c = cfg.clone();
        let inner = heavy(py, move || Ok(Renderer::new(&c)?))?;
        Ok(PyRenderer { inner, config: cfg })
    }

    /// `"reference"` or `"wgpu <backend> <adapter> (<type>)"`.
    #[getter]
    fn description(&self) -> String {
        self.inner.description()
    }

    /// The configuration (dict).
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::convert::config_to_py(py, &self.config)
    }

    /// Renders every view of the scene `meshes` (a list of `(vertices float32 [n, 3], faces
    /// uint32 [m, 3], is_object)`; the garment has `is_object = True`). Returns `(depth
    /// float32 [n, h, w] metres with NaN = no return, mask uint8 [n, h, w] 255 on the object)`
    /// with the renderer's intrinsics. No sensor model is applied (see `apply_sensor`).
    fn render<'py>(
        &self,
        py: Python<'py>,
        meshes: &Bound<'py, PyList>,
        views: &Bound<'py, PyDict>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let views = views_from_py(views)?;
        let mut owned: Vec<OwnedMesh> = Vec::new();
        for (i, m) in meshes.iter().enumerate() {
            let (v, f, obj): (Bound<PyAny>, Bound<PyAny>, bool) = m.extract().map_err(|_| {
                PyValueError::new_err(format!(
                    "meshes[{i}] must be a tuple (vertices, faces, is_object)"
                ))
            })?;
            let v = In::<f32>::new(&v, "vertices", Some(2))?;
            let f = In::<u32>::new(&f, "faces", Some(2))?;
            owned.push((rows(&v, "vertices")?, rows(&f, "faces")?, obj));
        }
        let r = &self.inner;
        let intr = self.config.intrinsics;
        let frames = heavy(py, move || {
            let ms: Vec<Mesh> = owned
                .iter()
                .map(|(v, f, o)| Mesh {
                    vertices: v,
                    faces: f,
                    is_object: *o,
                })
                .collect();
            Ok(r.render(&ms, &views, &intr)?)
        })?;
        frames_to_py(py, frames)
    }
}

/// Applies a sensor model (`SensorModel` JSON: `"Ideal"` or `{"Kinect": {...}}`; `"kinect"`
/// is accepted for the default Kinect v1 constants) to depth frames float32 `[h, w]` or
/// `[n, h, w]` with masks uint8 of the same shape. Frame `i` uses seed `seed + i` (as
/// `drape generate` does). Returns new `(depth, mask)` arrays; the inputs are not modified.
#[pyfunction]
#[pyo3(signature = (depth, mask, sensor = "kinect", intrinsics = "", seed = 0))]
pub fn apply_sensor<'py>(
    py: Python<'py>,
    depth: &Bound<'py, PyAny>,
    mask: &Bound<'py, PyAny>,
    sensor: &str,
    intrinsics: &str,
    seed: u64,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let model: SensorModel = match sensor.trim() {
        "kinect" => SensorModel::Kinect(Default::default()),
        "ideal" => SensorModel::Ideal,
        s => config(s)?,
    };
    let intr: Intrinsics = config(intrinsics)?;
    let d = In::<f32>::new(depth, "depth", None)?;
    let m = In::<u8>::new(mask, "mask", None)?;
    let shape = d.shape().to_vec();
    if !(shape.len() == 2 || shape.len() == 3) || m.shape() != shape.as_slice() {
        return Err(PyValueError::new_err(format!(
            "depth must be [h, w] or [n, h, w] and mask the same shape; got {:?} and {:?}",
            shape,
            m.shape()
        )));
    }
    let (h, w) = (shape[shape.len() - 2], shape[shape.len() - 1]);
    let (ds, msk) = (d.slice(), m.slice());
    let frames = heavy(py, move || {
        let n = ds.len().checked_div(h * w).unwrap_or(0);
        let mut frames = Vec::with_capacity(n);
        for i in 0..n {
            let mut f = DepthFrame {
                width: w,
                height: h,
                depth: ds[i * h * w..(i + 1) * h * w].to_vec(),
                mask: msk[i * h * w..(i + 1) * h * w].to_vec(),
            };
            model.apply(&mut f, &intr, seed.wrapping_add(i as u64))?;
            frames.push(f);
        }
        Ok(frames)
    })?;
    let mut dd = Vec::with_capacity(ds.len());
    let mut mm = Vec::with_capacity(ds.len());
    for f in frames {
        dd.extend_from_slice(&f.depth);
        mm.extend_from_slice(&f.mask);
    }
    Ok((
        out(py, dd, &shape)?.into_any(),
        out(py, mm, &shape)?.into_any(),
    ))
}

/// Crops a frame (depth float32 `[h, w]`, mask uint8 `[h, w]`) to the bounding box of its
/// mask grown by `margin` pixels (section IV-A). Returns `(depth, mask, x0, y0)` or `None`
/// when the mask is empty.
#[pyfunction]
#[pyo3(signature = (depth, mask, margin = 8))]
pub fn crop_to_mask<'py>(
    py: Python<'py>,
    depth: &Bound<'py, PyAny>,
    mask: &Bound<'py, PyAny>,
    margin: usize,
) -> PyResult<Option<Crop<'py>>> {
    let d = In::<f32>::new(depth, "depth", Some(2))?;
    let m = In::<u8>::new(mask, "mask", Some(2))?;
    if d.shape() != m.shape() {
        return Err(PyValueError::new_err(format!(
            "depth {:?} and mask {:?} must have the same shape",
            d.shape(),
            m.shape()
        )));
    }
    let frame = DepthFrame {
        width: d.shape()[1],
        height: d.shape()[0],
        depth: d.slice().to_vec(),
        mask: m.slice().to_vec(),
    };
    let Some(c) = depth_render::crop_to_mask(&frame, margin) else {
        return Ok(None);
    };
    Ok(Some((
        out(py, c.depth, &[c.height, c.width])?.into_any(),
        out(py, c.mask, &[c.height, c.width])?.into_any(),
        c.x0,
        c.y0,
    )))
}

/// One shard exactly as `drape generate` makes it: drape `garment` at `label`, render the
/// configured views (dome or rotation) with the gripper, apply the sensor model with the
/// per-view seeds. `config` is a `GenerateConfig` as JSON (its `garments`/`labels` fields are
/// ignored here), `render` a `RenderConfig` as JSON. Returns a dict like `read_shard`'s plus
/// `rest_reached`.
#[pyfunction]
#[pyo3(signature = (garment, label, config = "", render = ""))]
pub fn generate_shard<'py>(
    py: Python<'py>,
    garment: &PyGarment,
    label: u32,
    config: &str,
    render: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg: GenerateConfig = self::config(config)?;
    let rcfg: RenderConfig = self::config(render)?;
    let g = &garment.inner;
    let (meta, views, ply, rest) = heavy(py, move || {
        let renderer = Renderer::new(&rcfg)?;
        Ok(generate::make_shard(
            g,
            label,
            &cfg,
            &Gripper::default_two_finger(),
            &renderer,
            |_| {},
        )?)
    })?;
    let d = crate::dataset::shard_to_py(py, &meta, views, Some(ply))?;
    d.set_item("rest_reached", rest)?;
    Ok(d)
}

/// Generates (or resumes) a dataset directory exactly as `drape generate` does: one MCAP shard
/// per (garment, label) and `manifest.json`. `config` = `GenerateConfig` JSON, `render` =
/// `RenderConfig` JSON, `jobs` = shards in parallel (0 = all cores; at most
/// `drape::limits::MAX_JOBS`). Returns the report dict
/// (`written`, `skipped`, `not_at_rest`).
#[pyfunction]
#[pyo3(signature = (out_dir, config = "", render = "", force = false, jobs = 0))]
pub fn generate_dataset<'py>(
    py: Python<'py>,
    out_dir: PathBuf,
    config: &str,
    render: &str,
    force: bool,
    jobs: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg: GenerateConfig = self::config(config)?;
    let rcfg: RenderConfig = self::config(render)?;
    let report = heavy(py, move || {
        let jobs = if jobs == 0 {
            drape::config_check::all_cores()
        } else {
            jobs
        };
        Ok(generate::generate(
            &out_dir,
            &cfg,
            force,
            jobs,
            &rcfg,
            drape::progress::Progress::NONE,
        )?)
    })?;
    report_to_py(py, report)
}

/// A generation report as the dict `generate_dataset` returns.
pub fn report_to_py(
    py: Python<'_>,
    report: generate::GenerateReport,
) -> PyResult<Bound<'_, PyDict>> {
    dict(
        py,
        vec![
            ("written", report.written.into_pyobject(py)?.into_any()),
            ("skipped", report.skipped.into_pyobject(py)?.into_any()),
            (
                "not_at_rest",
                report.not_at_rest.into_pyobject(py)?.into_any(),
            ),
        ],
    )
}

/// The default configuration of a stage as JSON: `"drape"`, `"render"`, `"generate"`,
/// `"dome"`, `"rotation"`, `"intrinsics"`, `"kinect"`, `"dsift"`, `"lasso"`, `"dictionary"`,
/// `"pyramid"`, `"linear_svm"`, `"rbf_svm"`, `"two_layer"`, `"pipeline"` (what `drape train`
/// uses), `"pipeline_small"` (`drape train --small`), `"segment"`.
#[pyfunction]
pub fn default_config(stage: &str) -> PyResult<String> {
    fn j<T: serde::Serialize + Default>() -> Result<String, Failure> {
        Ok(serde_json::to_string(&T::default())?)
    }
    Ok(match stage {
        "drape" => j::<DrapeConfig>(),
        "render" => j::<RenderConfig>(),
        "generate" => j::<GenerateConfig>(),
        "dome" => j::<DomeConfig>(),
        "rotation" => j::<RotationConfig>(),
        "intrinsics" => j::<Intrinsics>(),
        "kinect" => j::<depth_render::KinectConfig>(),
        "dsift" => j::<features::DsiftConfig>(),
        "lasso" => j::<sparse_code::LassoConfig>(),
        "dictionary" => j::<sparse_code::DictConfig>(),
        "pyramid" => j::<classifier::PyramidConfig>(),
        "linear_svm" => j::<classifier::LinearSvmConfig>(),
        "rbf_svm" => j::<classifier::RbfSvmConfig>(),
        "two_layer" => j::<classifier::TwoLayerConfig>(),
        "pipeline" => j::<drape::pipeline::PipelineConfig>(),
        "pipeline_small" => {
            serde_json::to_string(&drape::pipeline::PipelineConfig::small()).map_err(Failure::from)
        }
        "segment" => j::<drape::pipeline::input::SegmentConfig>(),
        other => Err(Failure::Value(format!(
            "stage = {other:?} is not one of drape, render, generate, dome, rotation, \
             intrinsics, kinect, dsift, lasso, dictionary, pyramid, linear_svm, rbf_svm, two_layer, \
             pipeline, pipeline_small, segment"
        ))),
    }?)
}
