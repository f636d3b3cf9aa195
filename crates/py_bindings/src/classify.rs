//! The classifier stage (paper §IV-B-2, §IV-D): spatial pyramid max pooling, the linear SVM
//! (LIBLINEAR's dual coordinate descent), the RBF SVM (LIBSVM's SMO, one-vs-one, Platt
//! probabilities) and the two-layer category / grasp point classifier. Models serialise to
//! JSON (`to_json` / `from_json`, what the Python estimators pickle) and to drape's versioned
//! model files (`save` / `load`).

use std::path::PathBuf;

use classifier::{
    CodesView, GraspTargets, LinearSvm, LinearSvmConfig, Predict, PyramidConfig, RbfSvm,
    RbfSvmConfig, Supervised, TwoLayerClassifier, TwoLayerConfig,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::arrays::{In, out, rows};
use crate::convert::dict;
use crate::errors::{config, guarded, heavy};
use crate::estimator::{estimator_class, labels, matrix};

/// Max-pools `|codes|` (dense float32 `[n, k]`) at crop positions (float32 `[n, 2]` in
/// [0, 1]²) over the pyramid (`PyramidConfig` JSON; default levels 1, 2, 4, L2-normalised).
/// Returns float32 `[Σ L² · k]`.
#[pyfunction]
#[pyo3(signature = (codes, positions, config = ""))]
pub fn spatial_pyramid_pool<'py>(
    py: Python<'py>,
    codes: &Bound<'py, PyAny>,
    positions: &Bound<'py, PyAny>,
    config: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let cfg: PyramidConfig = self::config(config)?;
    let (c, n, _) = matrix(codes, "codes")?;
    let p = In::<f32>::new(positions, "positions", Some(2))?;
    p.expect_dim("positions", 0, n)?;
    let pos: Vec<[f32; 2]> = rows(&p, "positions")?;
    let vals = c.matrix()?;
    let v = heavy(py, move || {
        Ok(classifier::spatial_pyramid_pool(
            CodesView::Dense(vals),
            &pos,
            &cfg,
        )?)
    })?;
    let len = v.len();
    Ok(out(py, v, &[len])?.into_any())
}

/// [`spatial_pyramid_pool`] of CSR codes (`indptr` int64 `[n+1]`, `indices` uint32, `values`
/// float32, `k` atoms), as `encode` returns them.
#[pyfunction]
#[pyo3(signature = (indptr, indices, values, k, positions, config = ""))]
#[allow(clippy::too_many_arguments)]
pub fn spatial_pyramid_pool_csr<'py>(
    py: Python<'py>,
    indptr: &Bound<'py, PyAny>,
    indices: &Bound<'py, PyAny>,
    values: &Bound<'py, PyAny>,
    k: usize,
    positions: &Bound<'py, PyAny>,
    config: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let cfg: PyramidConfig = self::config(config)?;
    let ip = In::<i64>::new(indptr, "indptr", Some(1))?;
    let ix = In::<u32>::new(indices, "indices", Some(1))?;
    let vs = In::<f32>::new(values, "values", Some(1))?;
    let p = In::<f32>::new(positions, "positions", Some(2))?;
    let pos: Vec<[f32; 2]> = rows(&p, "positions")?;
    let ipv: Vec<usize> = ip
        .slice()
        .iter()
        .map(|&v| usize::try_from(v))
        .collect::<Result<_, _>>()
        .map_err(|_| PyValueError::new_err("indptr must be non-negative"))?;
    let (ixs, vss) = (ix.slice(), vs.slice());
    let v = heavy(py, move || {
        Ok(classifier::spatial_pyramid_pool(
            CodesView::Csr {
                indptr: &ipv,
                indices: ixs,
                values: vss,
                k,
            },
            &pos,
            &cfg,
        )?)
    })?;
    let len = v.len();
    Ok(out(py, v, &[len])?.into_any())
}

estimator_class! {
    /// Linear SVM (`LinearSvmConfig` JSON: c, loss "L1"/"L2", bias, tol, max_iter, seed,
    /// shrinking, solver, multiclass). Class ids are uint32.
    PyLinearSvm as "LinearSvm" wraps LinearSvm(LinearSvmConfig);
    classifier {
        decision: [
            /// Decision values float64 `[n, machines]` (one machine for two classes: > 0 ⇒ the
            /// larger class id).
        ]
        predict: [
            /// Predicted class ids, uint32 `[n]`.
        ]
        model: [
            /// The trained model as a dict (`classes`, `n_features`, `bias`, `machines` with `w`,
            /// `dual_objective`, `iterations`, `n_support`), or None before `fit`.
        ]
    }
    persistent {}
    methods {}
}

estimator_class! {
    /// RBF-kernel SVM (`RbfSvmConfig` JSON: c, gamma, cache_mb, tol, shrinking, probability,
    /// seed, solver), one-vs-one.
    PyRbfSvm as "RbfSvm" wraps RbfSvm(RbfSvmConfig);
    classifier {
        decision: [
            /// Pairwise decision values float64 `[n, pairs]`, pairs (0,1), (0,2), …, (1,2), … over
            /// the sorted classes; > 0 votes for the first class of the pair.
        ]
        predict: [
            /// Predicted class ids by one-vs-one voting, uint32 `[n]`.
        ]
        model: [
            /// The trained model as a dict (classes, support vectors, pairs with coef and rho), or
            /// None before `fit`.
        ]
    }
    persistent {}
    methods {
        /// Class probabilities float64 `[n, classes]` (needs `probability = true` at fit).
        fn predict_proba<'py>(
            &self,
            py: Python<'py>,
            x: &Bound<'py, PyAny>,
        ) -> PyResult<Bound<'py, PyAny>> {
            let (a, n, _) = matrix(x, "x")?;
            let (m, xs) = (&self.inner, a.matrix()?);
            let v = heavy(py, move || Ok(m.predict_proba(xs)?))?;
            let cols = v.len().checked_div(n).unwrap_or(0);
            Ok(out(py, v, &[n, cols])?.into_any())
        }

        /// Indices of the support vectors in the training set (int64), or None before `fit`.
        fn support_indices<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
            match self.inner.model() {
                None => Ok(None),
                Some(m) => {
                    let v: Vec<i64> = m.support_indices.iter().map(|&i| i as i64).collect();
                    let n = v.len();
                    Ok(Some(out(py, v, &[n])?.into_any()))
                }
            }
        }
    }
}

pub fn decision_to_py<'py>(
    py: Python<'py>,
    d: &classifier::Decision,
) -> PyResult<Bound<'py, PyDict>> {
    let m = d.image_categories.len();
    let ml = d.image_labels.len();
    dict(
        py,
        vec![
            ("category", d.category.into_pyobject(py)?.into_any()),
            ("label", d.label.into_pyobject(py)?.into_any()),
            ("vote_share", d.vote_share.into_pyobject(py)?.into_any()),
            (
                "image_categories",
                out(py, d.image_categories.clone(), &[m])?.into_any(),
            ),
            (
                "image_labels",
                out(py, d.image_labels.clone(), &[ml])?.into_any(),
            ),
        ],
    )
}

estimator_class! {
    /// The two-layer classifier of Fig. 5 (`TwoLayerConfig` JSON: layer1 RBF SVM, layer2 linear
    /// SVM, vote_threshold, xi, layer1_features).
    PyTwoLayer as "TwoLayer" wraps TwoLayerClassifier(TwoLayerConfig);
    persistent {}
    methods {
        /// Trains both layers: float32 `x [n, d]` image features, uint32 `category [n]`
        /// (0-based ids), uint32 `label [n]` (1-based grasp point labels), `geometry` a list
        /// (index = category id) of float64 `[L, 3]` label coordinates.
        fn fit(
            &mut self,
            py: Python<'_>,
            x: &Bound<'_, PyAny>,
            category: &Bound<'_, PyAny>,
            label: &Bound<'_, PyAny>,
            geometry: &Bound<'_, PyList>,
        ) -> PyResult<()> {
            let (a, n, _) = matrix(x, "x")?;
            let c = labels(category, "category", n)?;
            let l = labels(label, "label", n)?;
            let mut geo = Vec::new();
            for (i, g) in geometry.iter().enumerate() {
                let g = In::<f64>::new(&g, &format!("geometry[{i}]"), Some(2))?;
                geo.push(rows::<f64, 3>(&g, "geometry")?);
            }
            let (m, xs) = (&mut self.inner, a.matrix()?);
            let y = GraspTargets {
                category: c.slice(),
                label: l.slice(),
                geometry: &geo,
            };
            heavy(py, move || Ok(Supervised::fit(m, xs, y)?))
        }

        /// Classifies one grasp from its `m` images' features (float32 `[m, d]`): dict of
        /// `category` (None = undecided, regrasp), `label` (None when undecided), `vote_share`,
        /// `image_categories`, `image_labels`.
        fn predict_group<'py>(
            &self,
            py: Python<'py>,
            x: &Bound<'py, PyAny>,
        ) -> PyResult<Bound<'py, PyDict>> {
            let (a, _, _) = matrix(x, "x")?;
            let (m, xs) = (&self.inner, a.matrix()?);
            let dec = heavy(py, move || Ok(Predict::predict(m, xs)?))?;
            decision_to_py(py, &dec)
        }

        /// Classifies many grasps: `x` float32 `[n, d]` holds the images of grasp `j` in rows
        /// `offsets[j]..offsets[j + 1]` (`offsets` int64 `[g + 1]`, from 0 to n). Returns
        /// `(category int64 [g] (−1 = undecided), label int64 [g] (0 = undecided), vote_share
        /// float64 [g], image_categories uint32 [n], image_labels uint32 [n])`, the per-image layer-2
        /// labels being those of the decided category (0 for undecided grasps).
        #[allow(clippy::type_complexity)]
        fn predict_groups<'py>(
            &self,
            py: Python<'py>,
            x: &Bound<'py, PyAny>,
            offsets: &Bound<'py, PyAny>,
        ) -> PyResult<(
            Bound<'py, PyAny>,
            Bound<'py, PyAny>,
            Bound<'py, PyAny>,
            Bound<'py, PyAny>,
            Bound<'py, PyAny>,
        )> {
            predict_groups(py, &self.inner, x, offsets)
        }
    }
}

/// [`PyTwoLayer::predict_groups`]'s body.
#[allow(clippy::type_complexity)]
fn predict_groups<'py>(
    py: Python<'py>,
    m: &TwoLayerClassifier,
    x: &Bound<'py, PyAny>,
    offsets: &Bound<'py, PyAny>,
) -> PyResult<(
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
)> {
    let (a, n, _) = matrix(x, "x")?;
    let o = In::<i64>::new(offsets, "offsets", Some(1))?;
    let os = o.slice();
    let ok = os.first() == Some(&0)
        && os.last() == Some(&(n as i64))
        && os.windows(2).all(|w| w[0] < w[1]);
    if !ok {
        return Err(PyValueError::new_err(format!(
            "offsets must rise strictly from 0 to the {n} rows of x"
        )));
    }
    let bounds: Vec<(usize, usize)> = os
        .windows(2)
        .map(|w| (w[0] as usize, w[1] as usize))
        .collect();
    let (xs, bs) = (a.matrix()?, &bounds);
    let decisions = heavy(py, move || {
        use rayon::prelude::*;
        bs.par_iter()
            .map(|&(s, e)| Ok(m.predict_group(xs.slice_rows(s, e))?))
            .collect::<crate::errors::Res<Vec<classifier::Decision>>>()
    })?;
    let g = decisions.len();
    let mut img_cat = Vec::with_capacity(n);
    let mut img_lab = Vec::with_capacity(n);
    for (dec, &(_, e)) in decisions.iter().zip(&bounds) {
        img_cat.extend_from_slice(&dec.image_categories);
        img_cat.resize(e, 0);
        // An undecided grasp has no layer-2 labels.
        img_lab.extend_from_slice(&dec.image_labels);
        img_lab.resize(e, 0);
    }
    let cat: Vec<i64> = decisions
        .iter()
        .map(|d| d.category.map_or(-1, i64::from))
        .collect();
    let lab: Vec<i64> = decisions
        .iter()
        .map(|d| d.label.map_or(0, i64::from))
        .collect();
    let share: Vec<f64> = decisions.iter().map(|d| d.vote_share).collect();
    Ok((
        out(py, cat, &[g])?.into_any(),
        out(py, lab, &[g])?.into_any(),
        out(py, share, &[g])?.into_any(),
        out(py, img_cat, &[n])?.into_any(),
        out(py, img_lab, &[n])?.into_any(),
    ))
}

/// Algorithm 1 (label pruning): reduces the grasp point labels predicted for the images of
/// one grasp (uint32, 1-based) to one label, using the label coordinates float64 `[L, 3]`
/// (row `l − 1` for label `l`) and the stopping threshold `xi` on the mean shift.
#[pyfunction]
#[pyo3(signature = (predicted, coords, xi = 0.01))]
pub fn label_pruning(
    predicted: &Bound<'_, PyAny>,
    coords: &Bound<'_, PyAny>,
    xi: f64,
) -> PyResult<u32> {
    let p = In::<u32>::new(predicted, "predicted", Some(1))?;
    let c = In::<f64>::new(coords, "coords", Some(2))?;
    let c: Vec<[f64; 3]> = rows(&c, "coords")?;
    let ps = p.slice();
    Ok(guarded(|| Ok(classifier::label_pruning(ps, &c, xi)?))?)
}
