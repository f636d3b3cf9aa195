//! The phases of `drape generate` and `drape train` one by one, for a coordinator that runs the
//! shards in other processes (`drape.distributed`, on Ray): the dataset lock, the plan, one
//! shard, the final manifest; training's shard tasks and the `Training` that gathers them.
//! `generate_dataset` and `train` run the same phases in one process, so both write the same
//! bytes. What crosses between the processes is the core's wire format
//! (`drape::pipeline::distributed`: checksummed CBOR messages); this module only moves the
//! messages between Python bytes and the Rust phases.

use drape::progress::Progress;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use depth_render::{RenderConfig, Renderer};
use drape::generate::{self, GenerateConfig, Plan, PlannedShard, ShardOutcome};
use drape::lock;
use drape::pipeline::distributed as wire;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyTuple};

use crate::errors::{Failure, Res, config, guarded, heavy};

/// A message as Python bytes.
fn encode<M: wire::Message>(m: &M) -> Res<Vec<u8>> {
    Ok(wire::encode(m)?)
}

/// The message in a Python buffer (decoded as it is, no copy first).
fn decode<M: wire::Message>(b: &[u8]) -> Res<M> {
    Ok(wire::decode(b)?)
}

/// The lock of a dataset directory (created if missing): one writer at a time, as `drape
/// generate` takes it. Held from construction until `release()` or the end of a `with` block;
/// the kernel drops it if the process dies.
#[pyclass(name = "DatasetLock", module = "drape._drape", frozen)]
pub struct PyDatasetLock {
    inner: Mutex<Option<lock::DatasetLock>>,
    dir: PathBuf,
}

impl PyDatasetLock {
    fn with<T>(&self, f: impl FnOnce(&lock::DatasetLock) -> Res<T>) -> Res<T> {
        let held = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        match held.as_ref() {
            Some(l) => f(l),
            None => Err(Failure::Value(format!(
                "the lock of {} was released",
                self.dir.display()
            ))),
        }
    }
}

#[pymethods]
impl PyDatasetLock {
    #[new]
    fn new(py: Python<'_>, out_dir: PathBuf) -> PyResult<Self> {
        let dir = out_dir.clone();
        let l = heavy(py, move || {
            std::fs::create_dir_all(&out_dir)
                .map_err(|e| Failure::Io(e.kind(), format!("{}: {e}", out_dir.display())))?;
            Ok(lock::DatasetLock::acquire(&out_dir)?)
        })?;
        Ok(Self {
            inner: Mutex::new(Some(l)),
            dir,
        })
    }

    /// The dataset directory.
    #[getter]
    fn path(&self) -> String {
        self.dir.display().to_string()
    }

    /// Whether the lock is still held.
    #[getter]
    fn held(&self) -> bool {
        self.inner
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .is_some()
    }

    /// Releases the lock (again: nothing).
    fn release(&self) {
        self.inner.lock().unwrap_or_else(|e| e.into_inner()).take();
    }

    fn __enter__(slf: Py<Self>) -> Py<Self> {
        slf
    }

    #[pyo3(signature = (*_args))]
    fn __exit__(&self, _args: &Bound<'_, PyTuple>) -> bool {
        self.release();
        false
    }

    fn __repr__(&self) -> String {
        format!(
            "DatasetLock({:?}, held={})",
            self.dir.display().to_string(),
            if self.held() { "True" } else { "False" }
        )
    }
}

/// The first phase of `generate_dataset`, under `lock`: checks the config (`GenerateConfig`
/// JSON) against the manifest (a changed one is refused unless `force`), removes partial
/// files, re-verifies finished shards and writes the incomplete manifest. Returns the plan as a
/// message of the core's wire format (`drape::pipeline::distributed`), for `plan_todo` and
/// `generate_finish`.
#[pyfunction]
#[pyo3(signature = (lock, config = "", force = false))]
pub fn generate_plan<'py>(
    py: Python<'py>,
    lock: Py<PyDatasetLock>,
    config: &str,
    force: bool,
) -> PyResult<Bound<'py, PyBytes>> {
    let cfg: GenerateConfig = self::config(config)?;
    let b = heavy(py, move || {
        let plan = lock
            .get()
            .with(|l| Ok(generate::prepare(l, &cfg, force)?))?;
        encode(&plan)
    })?;
    Ok(PyBytes::new(py, &b))
}

/// What a coordinator hands out of a plan (`generate_plan`'s bytes): the shards to make, longest
/// first, each as `(file, message for generate_one)`; the number of shards of the dataset; and
/// how many finished ones an earlier run left.
#[pyfunction]
#[allow(clippy::type_complexity)]
pub fn plan_todo<'py>(
    py: Python<'py>,
    plan: &[u8],
) -> PyResult<(Vec<(String, Bound<'py, PyBytes>)>, usize, usize)> {
    let plan: Plan = guarded(|| decode(plan))?;
    let todo = plan
        .todo
        .iter()
        .map(|s| Ok((s.file.clone(), PyBytes::new(py, &encode(s)?))))
        .collect::<Res<Vec<_>>>()?;
    Ok((todo, plan.shards.len(), plan.skipped))
}

/// The renderer of the last `generate_one` call in this process, kept for the next one with the
/// same settings (a GPU renderer takes a while to start).
static RENDERER: Mutex<Option<(String, Arc<Renderer>)>> = Mutex::new(None);

fn renderer(json: &str) -> Res<Arc<Renderer>> {
    let mut cached = RENDERER.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((k, r)) = cached.as_ref()
        && k == json
    {
        return Ok(r.clone());
    }
    let rcfg: RenderConfig = config(json)?;
    let r = Arc::new(Renderer::new(&rcfg)?);
    *cached = Some((json.to_string(), r.clone()));
    Ok(r)
}

/// Makes and writes one shard of a plan (`shard`: one of `plan_todo`'s messages) into `out_dir`,
/// as `generate_dataset` does; takes no lock (the coordinator holds it), so it runs in any
/// process that sees the directory. The file is written atomically. Returns the shard's outcome
/// (its file, whether the drape came to rest and how it ended) as a message for
/// `generate_finish`.
#[pyfunction]
#[pyo3(signature = (out_dir, config, shard, render = ""))]
pub fn generate_one<'py>(
    py: Python<'py>,
    out_dir: PathBuf,
    config: &str,
    shard: &[u8],
    render: &str,
) -> PyResult<Bound<'py, PyBytes>> {
    let cfg: GenerateConfig = self::config(config)?;
    let shard: PlannedShard = guarded(|| decode(shard))?;
    let render = render.to_string();
    let o = heavy(py, move || {
        let r = renderer(&render)?;
        encode(&generate::make_planned_shard(&out_dir, &cfg, &shard, &r)?)
    })?;
    Ok(PyBytes::new(py, &o))
}

/// The last phase of `generate_dataset`, under `lock`, once every shard of the plan's todo is
/// written: `plan` = `generate_plan`'s bytes, `results` = what `generate_one` returned, one per
/// shard. Verifies and hashes the shards and writes the complete manifest; refuses (leaving it
/// incomplete) while a shard is missing. Returns the report as `generate_dataset` does.
#[pyfunction]
pub fn generate_finish<'py>(
    py: Python<'py>,
    lock: Py<PyDatasetLock>,
    config: &str,
    plan: &[u8],
    results: Vec<Vec<u8>>,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg: GenerateConfig = self::config(config)?;
    let plan: Plan = guarded(|| decode(plan))?;
    let outcomes = results
        .iter()
        .map(|r| decode::<ShardOutcome>(r))
        .collect::<Res<Vec<_>>>()?;
    let report = heavy(py, move || {
        lock.get()
            .with(|l| Ok(generate::finish(l, &cfg, &plan, &outcomes)?))
    })?;
    crate::scene::report_to_py(py, report)
}

// --- training shard by shard (`drape::pipeline::train::Training`) --------------------------
//
// The shard tasks hand their parts back as opaque bytes in the core's wire format
// (`drape::pipeline::distributed`: a checksummed envelope around CBOR, floats bit for bit, one
// buffer for Ray to move); this side only moves them between Python and Rust.

use drape::dataset::Dataset;
use drape::pipeline::PipelineConfig;
use drape::pipeline::model::GarmentInfo;
use drape::pipeline::train::{self, FeatureSet, Training};

fn garment_names(names: &[String]) -> Vec<GarmentInfo> {
    names
        .iter()
        .map(|n| GarmentInfo {
            name: n.clone(),
            category: String::new(),
            labels: 0,
            flat: Vec::new(),
            euclidean_cm: Vec::new(),
        })
        .collect()
}

/// Training's first pass over shard `shard` of the dataset in `data` alone, as a task for any
/// process that sees the dataset: its codebook draw and view statistics, as bytes for
/// `_Training.add_sample`. `garments`: the category order (`_Training.garments`).
#[pyfunction]
pub fn train_sample_shard<'py>(
    py: Python<'py>,
    data: PathBuf,
    config: &str,
    shard: usize,
    garments: Vec<String>,
) -> PyResult<Bound<'py, PyBytes>> {
    let cfg: PipelineConfig = self::config(config)?;
    let b = heavy(py, move || {
        let ds = Dataset::open(&data)?;
        let s = train::shard_sample(&ds, shard, &garment_names(&garments), &cfg)?;
        encode(&s)
    })?;
    Ok(PyBytes::new(py, &b))
}

/// The pooled features of shard `shard` alone with a codebook (`_Training.learn_codebook`'s
/// bytes), as bytes for `_Training.add_features` or `merge_features`.
#[pyfunction]
pub fn train_features_shard<'py>(
    py: Python<'py>,
    data: PathBuf,
    config: &str,
    shard: usize,
    garments: Vec<String>,
    codebook: &[u8],
) -> PyResult<Bound<'py, PyBytes>> {
    let cfg: PipelineConfig = self::config(config)?;
    // The parts are decoded from Python's buffers as they are (no copy first).
    let b = heavy(py, move || {
        let cb: sparse_code::Codebook = decode(codebook)?;
        let ds = Dataset::open(&data)?;
        let f = train::shard_features(&ds, shard, &garment_names(&garments), &cfg, &cb)?;
        encode(&f)
    })?;
    Ok(PyBytes::new(py, &b))
}

/// `drape::pipeline::train::Training` for a coordinator: add every shard's sample in manifest
/// order, learn the codebook, add every shard's features in order, finish.
#[pyclass(name = "_Training", module = "drape._drape", frozen)]
pub struct PyTraining {
    inner: Mutex<Option<Training>>,
}

impl PyTraining {
    fn with<T>(&self, f: impl FnOnce(&mut Training) -> Res<T>) -> Res<T> {
        let mut held = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        match held.as_mut() {
            Some(t) => f(t),
            None => Err(Failure::Value("this training has finished".into())),
        }
    }
}

#[pymethods]
impl PyTraining {
    /// Checks `config` (the full `PipelineConfig` as JSON, `""` = the defaults) and the dataset.
    #[new]
    #[pyo3(signature = (data, config = ""))]
    fn new(py: Python<'_>, data: PathBuf, config: &str) -> PyResult<Self> {
        let cfg: PipelineConfig = self::config(config)?;
        let t = heavy(py, move || Ok(Training::new(&data, &cfg)?))?;
        Ok(Self {
            inner: Mutex::new(Some(t)),
        })
    }

    /// Shards in the dataset's manifest.
    #[getter]
    fn shards(&self) -> PyResult<usize> {
        Ok(self.with(|t| Ok(t.shards()))?)
    }

    /// Garment names in category-id order (what the shard tasks take).
    #[getter]
    fn garments(&self) -> PyResult<Vec<String>> {
        Ok(self.with(|t| Ok(t.garments().iter().map(|g| g.name.clone()).collect()))?)
    }

    /// Adds shard `shard`'s `train_sample_shard` bytes (shards in manifest order).
    fn add_sample(&self, py: Python<'_>, shard: usize, part: &[u8]) -> PyResult<()> {
        heavy(py, || {
            self.with(|t| Ok(t.add_sample(shard, decode(part)?)?))
        })
    }

    /// Learns the codebook once every sample is in; returns it as bytes for the feature tasks.
    fn learn_codebook<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let b = heavy(py, || {
            self.with(|t| encode(t.learn_codebook(Progress::NONE)?))
        })?;
        Ok(PyBytes::new(py, &b))
    }

    /// Adds shard `shard`'s `train_features_shard` bytes (shards in manifest order).
    fn add_features(&self, py: Python<'_>, shard: usize, part: &[u8]) -> PyResult<()> {
        heavy(py, || {
            self.with(|t| Ok(t.add_features(shard, decode(part)?)?))
        })
    }

    /// Fits the two layers and returns the model as a `Recognizer`; with `out`, also writes the
    /// model file (atomically). The training cannot be used afterwards.
    #[pyo3(signature = (out = None))]
    fn finish(
        &self,
        py: Python<'_>,
        out: Option<PathBuf>,
    ) -> PyResult<crate::recognize::PyRecognizer> {
        heavy(py, || {
            let t = self
                .inner
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .take()
                .ok_or_else(|| Failure::Value("this training has finished".into()))?;
            let model = t.finish(Progress::NONE)?;
            if let Some(p) = &out {
                model.save(p)?;
            }
            crate::recognize::PyRecognizer::from_model(model)
        })
    }
}

/// The parts of `train_features_shard` for every shard of a dataset, in manifest order, as the
/// dict `Recognizer.dataset_features` returns.
#[pyfunction]
pub fn merge_features<'py>(py: Python<'py>, parts: Vec<Vec<u8>>) -> PyResult<Bound<'py, PyDict>> {
    let fs = heavy(py, move || {
        let mut fs = FeatureSet::default();
        for p in &parts {
            fs.append(decode(p)?);
        }
        Ok(fs)
    })?;
    crate::recognize::features_to_py(py, fs)
}

/// What the feature tasks of a trained model take, for `drape.distributed.dataset_features`:
/// its configuration (JSON, every height group), garment names in category order, and its
/// codebook as bytes.
#[pyfunction]
pub fn features_task_args<'py>(
    py: Python<'py>,
    model: PyRef<'py, crate::recognize::PyRecognizer>,
) -> PyResult<(String, Vec<String>, Bound<'py, PyBytes>)> {
    let m = model.model();
    let cfg = m.config.every_group();
    Ok((
        serde_json::to_string(&cfg).map_err(Failure::from)?,
        m.garments.iter().map(|g| g.name.clone()).collect(),
        PyBytes::new(py, &encode(&m.codebook)?),
    ))
}

/// The variation preset `name` of `drape generate --vary` (`none`, `train`, `test`) as JSON, for
/// the `variation` field of a generate configuration.
#[pyfunction]
pub fn variation_preset(name: &str) -> PyResult<String> {
    Ok(guarded(|| {
        let v = drape::variation::Variation::preset(name)?;
        Ok(serde_json::to_string(&v)?)
    })?)
}

/// `drape train`'s options as the full `PipelineConfig` JSON it trains with
/// (`drape::pipeline::train::TrainOptions`): `config` = a JSON file in the CLI's spelling.
#[pyfunction]
#[pyo3(signature = (config = None, small = false, seed = None, codebook_size = None, lambda_ = None, step = None, bin = None, crop_size = None, groups = None))]
#[allow(clippy::too_many_arguments)]
pub fn train_options_config(
    config: Option<PathBuf>,
    small: bool,
    seed: Option<u64>,
    codebook_size: Option<usize>,
    lambda_: Option<f32>,
    step: Option<usize>,
    bin: Option<usize>,
    crop_size: Option<usize>,
    groups: Option<Vec<u8>>,
) -> PyResult<String> {
    Ok(guarded(|| {
        let cfg = train::TrainOptions {
            config,
            small,
            seed,
            codebook_size,
            lambda: lambda_,
            step,
            bin,
            crop_size,
            groups,
        }
        .config()?;
        Ok(serde_json::to_string(&cfg)?)
    })?)
}

/// Checks a generate configuration (`GenerateConfig` JSON) as `generate_plan` would, without a
/// directory: a coordinator calls it before it creates and locks one.
#[pyfunction]
pub fn check_generate_config(config: &str) -> PyResult<()> {
    let cfg: GenerateConfig = self::config(config)?;
    Ok(guarded(|| Ok(cfg.validate()?))?)
}
