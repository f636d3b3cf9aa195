//! # py_bindings — drape from Python (`import drape`)
//!
//! The extension module `drape._drape` (pyo3 + rust-numpy, abi3 for CPython ≥ 3.9) exposes
//! every stage of the pipeline of Li, Chen & Allen (Fig. 2) on numpy arrays; the pure-Python
//! package `drape` (in `crates/py_bindings/drape/`) adds the scikit-learn estimators, the lazy
//! `Dataset` and config helpers on top. The logic stays in Rust.
//!
//! | Python | Rust |
//! |---|---|
//! | `catalogue`, `Garment` | `cloth_sim::garment` (§III-C, Fig. 3–4) |
//! | `drape_garment` | `cloth_sim::sim::drape` (XPBD drape to rest, §III-A) |
//! | `dome`, `rotation_capture`, `Renderer`, `apply_sensor`, `crop_to_mask` | `depth_render` (§III-B, §IV-A) |
//! | `generate_shard`, `generate_dataset`, `read_shard`, `write_shard`, `read_manifest`, `preview` | `drape::generate`, `drape::dataset`, `drape::preview` |
//! | `DatasetLock`, `generate_plan`, `generate_one`, `generate_finish` (`drape.distributed`) | `drape::lock`, `drape::generate::{prepare, make_planned_shard, finish}` |
//! | `DenseSift`, `depth_to_intensity` | `features` (dense SIFT, §IV-A) |
//! | `encode`, `DictionaryLearner`, `load_codebook`, `save_codebook` | `sparse_code` (eq. 3, §IV-B-1) |
//! | `spatial_pyramid_pool[_csr]`, `LinearSvm`, `RbfSvm`, `TwoLayer`, `label_pruning` | `classifier` (eq. 4, §IV-B-2, §IV-D, Alg. 1) |
//! | `Recognizer`, `train`, `synthetic_dataset`, `within_tolerance` | `drape::pipeline` (the model file of `drape train`, `drape recognize`'s path, §IV; Fig. 7's curve) |
//!
//! ## Conventions
//! * Inputs are borrowed without a copy when they are C-contiguous numpy arrays of the dtype
//!   named in the docstring (float32 images and features, uint8 masks, uint32 ids); anything
//!   else raises `TypeError` (dtype) or `ValueError` (shape, layout). The Python layer
//!   converts other layouts before calling in. Outputs are new arrays that own the Rust
//!   buffers (no copy).
//! * Configurations cross as JSON text of the stage's serde `Config` (`""` = the stage's
//!   defaults; `default_config(stage)` gives them). The package builds that text from keyword
//!   arguments in Python spelling (`drape._config`: snake_case enum values, `alpha` for the
//!   Lasso weight) and reads configurations back in that spelling (`convert::config_to_py`).
//! * Errors: bad input → `ValueError`, files → `OSError`, damaged files / divergence / GPU →
//!   `drape.DrapeError`. A Rust panic is caught at the boundary and raised as `DrapeError`
//!   (`errors::guarded`); no unwind crosses into the interpreter.
//! * The GIL is released during every heavy call (`Python::detach`), so Python threads run
//!   concurrently with Rust work.

mod arrays;
mod classify;
mod convert;
mod dataset;
mod distributed;
mod errors;
mod estimator;
mod features;
mod garments;
mod recognize;
mod scene;
mod sparse;

use pyo3::prelude::*;

/// drape's native extension; import the `drape` package instead.
#[pymodule]
fn _drape(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("DrapeError", py.get_type::<errors::DrapeError>())?;
    // The Rust defaults, for the Python wrappers' signatures (one home for each number).
    m.add(
        "DEFAULT_EDGE_LENGTH",
        convert::f32_as_py(cloth_sim::garment::DEFAULT_EDGE_LENGTH),
    )?;
    m.add(
        "DEFAULT_LAYER_GAP",
        convert::f32_as_py(cloth_sim::garment::DEFAULT_LAYER_GAP),
    )?;
    m.add(
        "DEMO_EDGE_LENGTH",
        convert::f32_as_py(drape::pipeline::demo::DEMO_EDGE_LENGTH),
    )?;
    m.add_function(wrap_pyfunction!(garments::catalogue, m)?)?;
    m.add_class::<garments::PyGarment>()?;
    m.add_function(wrap_pyfunction!(scene::drape_garment, m)?)?;
    m.add_function(wrap_pyfunction!(scene::dome, m)?)?;
    m.add_function(wrap_pyfunction!(scene::rotation_capture, m)?)?;
    m.add_class::<scene::PyRenderer>()?;
    m.add_function(wrap_pyfunction!(scene::apply_sensor, m)?)?;
    m.add_function(wrap_pyfunction!(scene::crop_to_mask, m)?)?;
    m.add_function(wrap_pyfunction!(scene::generate_shard, m)?)?;
    m.add_function(wrap_pyfunction!(scene::generate_dataset, m)?)?;
    m.add_function(wrap_pyfunction!(scene::default_config, m)?)?;
    m.add_class::<distributed::PyDatasetLock>()?;
    m.add_function(wrap_pyfunction!(distributed::generate_plan, m)?)?;
    m.add_function(wrap_pyfunction!(distributed::plan_todo, m)?)?;
    m.add_function(wrap_pyfunction!(distributed::generate_one, m)?)?;
    m.add_function(wrap_pyfunction!(distributed::generate_finish, m)?)?;
    m.add_class::<distributed::PyTraining>()?;
    m.add_function(wrap_pyfunction!(distributed::train_sample_shard, m)?)?;
    m.add_function(wrap_pyfunction!(distributed::train_features_shard, m)?)?;
    m.add_function(wrap_pyfunction!(distributed::merge_features, m)?)?;
    m.add_function(wrap_pyfunction!(distributed::features_task_args, m)?)?;
    m.add_function(wrap_pyfunction!(distributed::variation_preset, m)?)?;
    m.add_function(wrap_pyfunction!(distributed::train_options_config, m)?)?;
    m.add_function(wrap_pyfunction!(distributed::check_generate_config, m)?)?;
    m.add_function(wrap_pyfunction!(dataset::read_shard, m)?)?;
    m.add_function(wrap_pyfunction!(dataset::read_manifest, m)?)?;
    m.add_function(wrap_pyfunction!(dataset::write_shard, m)?)?;
    m.add_function(wrap_pyfunction!(dataset::preview, m)?)?;
    m.add_class::<features::PyDenseSift>()?;
    m.add_function(wrap_pyfunction!(features::depth_to_intensity, m)?)?;
    m.add_function(wrap_pyfunction!(sparse::encode, m)?)?;
    m.add_function(wrap_pyfunction!(sparse::load_codebook, m)?)?;
    m.add_function(wrap_pyfunction!(sparse::save_codebook, m)?)?;
    m.add_class::<sparse::PyDictionaryLearner>()?;
    m.add_function(wrap_pyfunction!(classify::spatial_pyramid_pool, m)?)?;
    m.add_function(wrap_pyfunction!(classify::spatial_pyramid_pool_csr, m)?)?;
    m.add_class::<classify::PyLinearSvm>()?;
    m.add_class::<classify::PyRbfSvm>()?;
    m.add_class::<classify::PyTwoLayer>()?;
    m.add_function(wrap_pyfunction!(classify::label_pruning, m)?)?;
    m.add_class::<recognize::PyRecognizer>()?;
    m.add_function(wrap_pyfunction!(recognize::train, m)?)?;
    m.add_function(wrap_pyfunction!(recognize::demo, m)?)?;
    m.add_function(wrap_pyfunction!(recognize::synthetic_dataset, m)?)?;
    m.add_function(wrap_pyfunction!(recognize::within_tolerance, m)?)?;
    Ok(())
}
