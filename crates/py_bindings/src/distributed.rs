//! The phases of `drape generate` one by one, for a coordinator that runs the shards in other
//! processes (`drape.distributed`, on Ray): the dataset lock, the plan, one shard, the final
//! manifest. `generate_dataset` runs the same phases in one process, so both write the same
//! bytes.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use depth_render::{RenderConfig, Renderer};
use drape::generate::{self, GenerateConfig, Plan, PlannedShard, ShardOutcome};
use drape::lock;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::convert::dict;
use crate::errors::{Failure, Res, config, guarded, heavy};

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
/// files, re-verifies finished shards and writes the incomplete manifest. Returns the plan as
/// JSON: `shards` (every shard: `id`, `file`, `garment`, `category`), `todo` (the shards to make,
/// longest first), `skipped`, `rewritten`.
#[pyfunction]
#[pyo3(signature = (lock, config = "", force = false))]
pub fn generate_plan(
    py: Python<'_>,
    lock: Py<PyDatasetLock>,
    config: &str,
    force: bool,
) -> PyResult<String> {
    let cfg: GenerateConfig = self::config(config)?;
    heavy(py, move || {
        let plan = lock
            .get()
            .with(|l| Ok(generate::prepare(l, &cfg, force)?))?;
        Ok(serde_json::to_string(&plan)?)
    })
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

/// Makes and writes one shard of a plan (`shard`: one element of its `todo`, as JSON) into
/// `out_dir`, as `generate_dataset` does; takes no lock (the coordinator holds it), so it runs in
/// any process that sees the directory. The file is written atomically. Returns `file` and
/// `rest_reached`.
#[pyfunction]
#[pyo3(signature = (out_dir, config, shard, render = ""))]
pub fn generate_one<'py>(
    py: Python<'py>,
    out_dir: PathBuf,
    config: &str,
    shard: &str,
    render: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg: GenerateConfig = self::config(config)?;
    let shard: PlannedShard = serde_json::from_str(shard).map_err(Failure::from)?;
    let render = render.to_string();
    let o = heavy(py, move || {
        let r = renderer(&render)?;
        Ok(generate::make_planned_shard(&out_dir, &cfg, &shard, &r)?)
    })?;
    dict(
        py,
        vec![
            ("file", o.file.into_pyobject(py)?.into_any()),
            (
                "rest_reached",
                pyo3::types::PyBool::new(py, o.rest_reached)
                    .to_owned()
                    .into_any(),
            ),
        ],
    )
}

/// The last phase of `generate_dataset`, under `lock`, once every shard of the plan's `todo` is
/// written: `results` = JSON list of what `generate_one` returned, one per shard. Verifies and
/// hashes the shards and writes the complete manifest; refuses (leaving it incomplete) while a
/// shard is missing. Returns the report as `generate_dataset` does.
#[pyfunction]
pub fn generate_finish<'py>(
    py: Python<'py>,
    lock: Py<PyDatasetLock>,
    config: &str,
    plan: &str,
    results: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg: GenerateConfig = self::config(config)?;
    let plan: Plan = guarded(|| Ok(serde_json::from_str(plan)?))?;
    let outcomes: Vec<ShardOutcome> = serde_json::from_str(results)
        .map_err(|e| PyValueError::new_err(format!("invalid results: {e}")))?;
    let report = heavy(py, move || {
        lock.get()
            .with(|l| Ok(generate::finish(l, &cfg, &plan, &outcomes)?))
    })?;
    crate::scene::report_to_py(py, report)
}
