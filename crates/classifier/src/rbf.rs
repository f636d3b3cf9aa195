//! RBF-kernel SVM: C-SVC with `K(x, z) = exp(−γ ‖x − z‖²)`, one-vs-one multi-class.
//!
//! Each pair of classes `(a, b)`, `a < b` in sorted class order, is a binary dual solved
//! by [`crate::smo`] (or exactly by clarabel for small problems), with `y = +1` for `a`.
//! The pair's decision value is `f_ab(x) = Σ_i α_i y_i K(x_i, x) − ρ`; `f_ab > 0` votes
//! for `a`; the class with most votes wins (ties: the lower class index, as LIBSVM).
//! Kernel rows are computed on demand into a memory-bounded LRU cache
//! (`cache_mb`, never the full kernel matrix) and in parallel when a row is long enough
//! to pay for it; each entry is computed independently, so results do not depend on
//! the thread count. The pairs are independent and train in parallel.
//!
//! Optional Platt probabilities follow LIBSVM: per pair, a sigmoid
//! `P(a | f) = 1 / (1 + exp(A f + B))` fitted (Lin, Lin, Weng 2007) to decision values
//! from an internal 5-fold cross-validation, then coupled across pairs (Wu, Lin, Weng 2004).

use std::sync::Arc;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::cache::RowCache;
use crate::data::{Csr, encode_labels};
use crate::error::{Error, Result};
use crate::linalg;
use crate::smo::{self, QMatrix};
use matrix::MatrixView;

/// Dual solver of each pair.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum RbfSolver {
    /// SMO with second-order working-set selection and shrinking (the default).
    Smo,
    /// clarabel on the dense dual (O(l²) memory): exact, small problems only.
    Clarabel,
}

/// RBF SVM hyper-parameters (defaults: LIBSVM's, γ = 1 for L2-normalised features).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RbfSvmConfig {
    /// Misclassification cost `C > 0`.
    pub c: f64,
    /// Kernel width `γ > 0` in `exp(−γ‖x − z‖²)`.
    pub gamma: f64,
    /// Kernel row cache bound in MiB, shared by the pairs training at the same time.
    pub cache_mb: f64,
    /// Stopping tolerance on the maximal violating pair (LIBSVM `-e`).
    pub tol: f64,
    /// Shrink bounded variables (LIBSVM `-h 1`).
    pub shrinking: bool,
    /// Fit Platt sigmoids for class probabilities (LIBSVM `-b 1`).
    pub probability: bool,
    /// Seed of the cross-validation folds of the probability fit.
    pub seed: u64,
    /// Solver of each pair's dual.
    pub solver: RbfSolver,
}

impl Default for RbfSvmConfig {
    fn default() -> Self {
        RbfSvmConfig {
            c: 1.0,
            gamma: 1.0,
            cache_mb: 200.0,
            tol: 1e-3,
            shrinking: true,
            probability: false,
            seed: 0,
            solver: RbfSolver::Smo,
        }
    }
}

impl RbfSvmConfig {
    pub(crate) fn validate(&self) -> Result<()> {
        if !(self.c > 0.0 && self.c.is_finite()) {
            return Err(Error::invalid("c", self.c, "finite and > 0"));
        }
        if !(self.gamma > 0.0 && self.gamma.is_finite()) {
            return Err(Error::invalid("gamma", self.gamma, "finite and > 0"));
        }
        if !(self.cache_mb > 0.0 && self.cache_mb.is_finite()) {
            return Err(Error::invalid("cache_mb", self.cache_mb, "finite and > 0"));
        }
        if !(self.tol > 0.0 && self.tol.is_finite()) {
            return Err(Error::invalid("tol", self.tol, "finite and > 0"));
        }
        Ok(())
    }
}

/// One trained pair `(a, b)` of class indices.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PairMachine {
    /// Class index voted for by a positive decision value.
    pub a: usize,
    /// Class index voted for otherwise.
    pub b: usize,
    /// Support vectors of this pair: index into [`RbfModel::support_vectors`] rows.
    pub sv: Vec<u32>,
    /// `α_i y_i` of each support vector.
    pub coef: Vec<f64>,
    /// Offset ρ in `f = Σ coef K − ρ`.
    pub rho: f64,
    /// Dual objective `½ αᵀQα − eᵀα` at the solution.
    pub dual_objective: f64,
    /// SMO iterations (0 for clarabel).
    pub iterations: usize,
    /// Platt sigmoid `(A, B)`, when probabilities were fitted.
    pub platt: Option<(f64, f64)>,
}

/// Trained RBF model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RbfModel {
    /// Sorted class ids.
    pub classes: Vec<u32>,
    /// Feature count `d`.
    pub n_features: usize,
    /// Kernel width γ.
    pub gamma: f64,
    /// Support vectors (union over pairs), row-major `n_sv × d`.
    pub support_vectors: Vec<f32>,
    /// Index of each support vector in the training set.
    pub support_indices: Vec<usize>,
    /// `‖sv‖²` of each support vector.
    pub sv_sq_norms: Vec<f64>,
    /// CSR copy of the support vectors when they are sparse (pooled codes usually are).
    pub sparse_support_vectors: Option<Csr>,
    /// Pairs in LIBSVM order (0,1), (0,2), …, (1,2), ….
    pub pairs: Vec<PairMachine>,
}

/// RBF SVM estimator.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RbfSvm {
    /// Hyper-parameters.
    pub config: RbfSvmConfig,
    model: Option<RbfModel>,
}

/// Q rows of one binary sub-problem, computed from the dense training matrix.
struct RbfQ<'a> {
    x: &'a [f32],
    d: usize,
    idx: &'a [usize],
    sq: &'a [f64],
    y: &'a [f64],
    gamma: f64,
    /// CSR copy of the training matrix when it is sparse: dots cost nnz, not d.
    csr: Option<&'a Csr>,
    cache: RowCache,
}

/// Rows shorter than this many multiply-adds are computed on one thread.
const PARALLEL_ROW_WORK: usize = 1 << 16;

impl QMatrix for RbfQ<'_> {
    fn row(&mut self, i: usize) -> Arc<[f32]> {
        let (x, d, idx, sq, y, gamma, csr) = (
            self.x, self.d, self.idx, self.sq, self.y, self.gamma, self.csr,
        );
        self.cache.get(i, || {
            let oi = idx[i];
            let xi = &x[oi * d..(oi + 1) * d];
            let entry = |j: usize| -> f32 {
                let oj = idx[j];
                let dot = match csr {
                    Some(c) => c.dot_dense(oj, xi),
                    None => linalg::dot_f32(xi, &x[oj * d..(oj + 1) * d]),
                };
                let dist = (sq[oi] + sq[oj] - 2.0 * dot).max(0.0);
                (y[i] * y[j] * (-gamma * dist).exp()) as f32
            };
            let l = idx.len();
            let work = match csr {
                Some(c) => l * (c.values.len() / (c.indptr.len() - 1)).max(1),
                None => l * d,
            };
            if work >= PARALLEL_ROW_WORK {
                (0..l).into_par_iter().with_min_len(16).map(entry).collect()
            } else {
                (0..l).map(entry).collect()
            }
        })
    }
    fn diag(&self, _i: usize) -> f64 {
        1.0
    }
}

/// Dense f64 Q (clarabel path), served as f32 rows for the shared ρ rule.
struct DenseQ {
    q: Vec<f64>,
    l: usize,
}

impl QMatrix for DenseQ {
    fn row(&mut self, i: usize) -> Arc<[f32]> {
        self.q[i * self.l..(i + 1) * self.l]
            .iter()
            .map(|&v| v as f32)
            .collect()
    }
    fn diag(&self, i: usize) -> f64 {
        self.q[i * self.l + i]
    }
}

/// A pair's sample rows, ±1 labels, solution and Platt sigmoid.
type TrainedPair = (Vec<usize>, Vec<f64>, PairFit, Option<(f64, f64)>);

struct PairFit {
    alpha: Vec<f64>,
    rho: f64,
    objective: f64,
    iterations: usize,
}

fn exact_sq_dist(x: &[f32], d: usize, a: usize, b: usize) -> f64 {
    x[a * d..(a + 1) * d]
        .iter()
        .zip(&x[b * d..(b + 1) * d])
        .map(|(p, q)| {
            let t = *p as f64 - *q as f64;
            t * t
        })
        .sum()
}

/// Trains one binary problem on rows `idx` of `x` with labels `y`.
#[allow(clippy::too_many_arguments)]
fn fit_binary(
    x: &[f32],
    d: usize,
    csr: Option<&Csr>,
    sq: &[f64],
    idx: &[usize],
    y: &[f64],
    cfg: &RbfSvmConfig,
    cache_bytes: usize,
) -> Result<PairFit> {
    let l = idx.len();
    match cfg.solver {
        RbfSolver::Smo => {
            let mut q = RbfQ {
                x,
                d,
                idx,
                sq,
                y,
                gamma: cfg.gamma,
                csr,
                cache: RowCache::new(l, l, cache_bytes),
            };
            let s = smo::solve(&mut q, y, cfg.c, cfg.tol, cfg.shrinking);
            Ok(PairFit {
                alpha: s.alpha,
                rho: s.rho,
                objective: s.objective,
                iterations: s.iterations,
            })
        }
        RbfSolver::Clarabel => {
            crate::qp::check_exact_size(l)?;
            let mut qm = vec![0.0; l * l];
            for i in 0..l {
                for j in i..l {
                    let v = y[i] * y[j] * (-cfg.gamma * exact_sq_dist(x, d, idx[i], idx[j])).exp();
                    qm[i * l + j] = v;
                    qm[j * l + i] = v;
                }
            }
            let alpha = crate::qp::solve_svm_dual(&qm, l, Some(y), cfg.c)?;
            let mut obj = 0.0;
            for i in 0..l {
                if alpha[i] != 0.0 {
                    let mut s = 0.0;
                    for j in 0..l {
                        s += qm[i * l + j] * alpha[j];
                    }
                    obj += alpha[i] * (0.5 * s - 1.0);
                }
            }
            let mut dq = DenseQ { q: qm, l };
            let (rho, _) = smo::rho_from_alpha(&mut dq, y, &alpha, cfg.c);
            Ok(PairFit {
                alpha,
                rho,
                objective: obj,
                iterations: 0,
            })
        }
    }
}

/// Decision value of a binary fit at training-matrix row `t` (for cross-validation).
#[allow(clippy::too_many_arguments)]
fn decision_at(
    x: &[f32],
    d: usize,
    sq: &[f64],
    idx: &[usize],
    y: &[f64],
    fit: &PairFit,
    gamma: f64,
    t: usize,
) -> f64 {
    let xt = &x[t * d..(t + 1) * d];
    let mut s = -fit.rho;
    for (k, &a) in fit.alpha.iter().enumerate() {
        if a != 0.0 {
            let o = idx[k];
            let dist = (sq[o] + sq[t] - 2.0 * linalg::dot_f32(&x[o * d..(o + 1) * d], xt)).max(0.0);
            s += a * y[k] * (-gamma * dist).exp();
        }
    }
    s
}

impl RbfSvm {
    /// Unfitted estimator.
    pub fn new(config: RbfSvmConfig) -> Self {
        RbfSvm {
            config,
            model: None,
        }
    }

    /// Wraps an existing model (e.g. deserialised).
    pub fn from_model(config: RbfSvmConfig, model: RbfModel) -> Self {
        RbfSvm {
            config,
            model: Some(model),
        }
    }

    /// The trained model.
    pub fn model(&self) -> Option<&RbfModel> {
        self.model.as_ref()
    }

    /// Trains on the rows of `x` (n samples × d features) with class ids `y`.
    pub fn fit(&mut self, x: MatrixView<'_>, y: &[u32]) -> Result<()> {
        self.config.validate()?;
        let xm = crate::data::FeatureMatrix::from(x);
        xm.check_finite("training features")?;
        // The solvers index rows of the flat data themselves.
        let (x, d) = (x.as_slice(), x.cols());
        let n = xm.n_samples();
        let (classes, yi) = encode_labels(y, n)?;
        let k = classes.len();
        let sq: Vec<f64> = (0..n)
            .map(|i| linalg::sq_norm_f32(&x[i * d..(i + 1) * d]))
            .collect();
        let csr = Csr::from_dense_if_sparse(x, d);
        let members: Vec<Vec<usize>> = (0..k)
            .map(|c| (0..n).filter(|&i| yi[i] == c).collect())
            .collect();
        let pairs: Vec<(usize, usize)> = (0..k)
            .flat_map(|a| (a + 1..k).map(move |b| (a, b)))
            .collect();
        let concurrent = pairs.len().min(rayon::current_num_threads()).max(1);
        let cache_bytes = (self.config.cache_mb * 1024.0 * 1024.0 / concurrent as f64) as usize;
        let cfg = &self.config;
        let fits: Vec<Result<TrainedPair>> = pairs
            .par_iter()
            .map(|&(a, b)| {
                let idx: Vec<usize> = members[a].iter().chain(&members[b]).copied().collect();
                let y: Vec<f64> = idx
                    .iter()
                    .map(|&i| if yi[i] == a { 1.0 } else { -1.0 })
                    .collect();
                let fit = fit_binary(x, d, csr.as_ref(), &sq, &idx, &y, cfg, cache_bytes)?;
                let platt = if cfg.probability {
                    Some(crate::platt::fit_pair(
                        &idx,
                        &y,
                        cfg.seed ^ ((a * k + b) as u64),
                        |tr_idx: &[usize], tr_y: &[f64]| {
                            fit_binary(x, d, csr.as_ref(), &sq, tr_idx, tr_y, cfg, cache_bytes)
                        },
                        |f: &PairFit, tr_idx: &[usize], tr_y: &[f64], t: usize| {
                            decision_at(x, d, &sq, tr_idx, tr_y, f, cfg.gamma, t)
                        },
                    )?)
                } else {
                    None
                };
                Ok((idx, y, fit, platt))
            })
            .collect();
        let fits = fits.into_iter().collect::<Result<Vec<_>>>()?;
        // Union of support vectors, in training order.
        let mut is_sv = vec![false; n];
        for (idx, _, f, _) in &fits {
            for (t, &a) in f.alpha.iter().enumerate() {
                if a > 0.0 {
                    is_sv[idx[t]] = true;
                }
            }
        }
        let support_indices: Vec<usize> = (0..n).filter(|&i| is_sv[i]).collect();
        let mut slot = vec![u32::MAX; n];
        for (s, &i) in support_indices.iter().enumerate() {
            slot[i] = s as u32;
        }
        let mut support_vectors = Vec::with_capacity(support_indices.len() * d);
        for &i in &support_indices {
            support_vectors.extend_from_slice(&x[i * d..(i + 1) * d]);
        }
        let machines = pairs
            .iter()
            .zip(fits)
            .map(|(&(a, b), (idx, y, f, platt))| {
                let mut sv = Vec::new();
                let mut coef = Vec::new();
                for (t, &al) in f.alpha.iter().enumerate() {
                    if al > 0.0 {
                        sv.push(slot[idx[t]]);
                        coef.push(al * y[t]);
                    }
                }
                PairMachine {
                    a,
                    b,
                    sv,
                    coef,
                    rho: f.rho,
                    dual_objective: f.objective,
                    iterations: f.iterations,
                    platt,
                }
            })
            .collect();
        let sv_sq_norms = support_indices.iter().map(|&i| sq[i]).collect();
        let sparse_support_vectors = Csr::from_dense_if_sparse(&support_vectors, d);
        self.model = Some(RbfModel {
            classes,
            n_features: d,
            gamma: self.config.gamma,
            support_vectors,
            support_indices,
            sv_sq_norms,
            sparse_support_vectors,
            pairs: machines,
        });
        Ok(())
    }

    fn fitted(&self) -> Result<&RbfModel> {
        self.model.as_ref().ok_or(Error::NotFitted)
    }

    /// Pairwise decision values, n × n_pairs row-major (pair order of [`RbfModel::pairs`]).
    pub fn decision_function(&self, x: MatrixView<'_>) -> Result<Vec<f64>> {
        self.fitted()?.decision_function(x)
    }

    /// Predicted class ids by one-vs-one voting.
    pub fn predict(&self, x: MatrixView<'_>) -> Result<Vec<u32>> {
        let m = self.fitted()?;
        let dv = m.decision_function(x)?;
        Ok(m.vote(&dv))
    }

    /// Class probabilities, n × n_classes (requires `probability = true` at fit).
    pub fn predict_proba(&self, x: MatrixView<'_>) -> Result<Vec<f64>> {
        let m = self.fitted()?;
        if m.pairs.iter().any(|p| p.platt.is_none()) {
            return Err(Error::invalid(
                "probability",
                false,
                "true at fit time to predict probabilities",
            ));
        }
        let dv = m.decision_function(x)?;
        let k = m.classes.len();
        let np = m.pairs.len();
        Ok(dv
            .chunks(np)
            .flat_map(|row| {
                let mut r = vec![0.5; k * k];
                for (p, f) in m.pairs.iter().zip(row) {
                    let (a_, b_) = p.platt.unwrap();
                    let pa = crate::platt::sigmoid_predict(*f, a_, b_).clamp(1e-7, 1.0 - 1e-7);
                    r[p.a * k + p.b] = pa;
                    r[p.b * k + p.a] = 1.0 - pa;
                }
                crate::platt::couple(&r, k)
            })
            .collect())
    }
}

impl RbfModel {
    /// Number of distinct support vectors.
    pub fn n_support(&self) -> usize {
        self.support_indices.len()
    }

    /// See [`RbfSvm::decision_function`].
    pub fn decision_function(&self, x: MatrixView<'_>) -> Result<Vec<f64>> {
        let xm = crate::data::FeatureMatrix::from(x);
        let d = x.cols();
        if d != self.n_features {
            return Err(Error::DimensionMismatch {
                what: "features per sample vs. trained model",
                expected: self.n_features,
                got: d,
            });
        }
        xm.check_finite("features")?;
        let n = xm.n_samples();
        let nsv = self.n_support();
        let sv_sq = &self.sv_sq_norms;
        let sv_csr = &self.sparse_support_vectors;
        let np = self.pairs.len();
        let mut out = vec![0.0; n * np];
        out.par_chunks_mut(np).enumerate().for_each(|(i, row)| {
            let xi = x.row(i);
            let xsq = linalg::sq_norm_f32(xi);
            let kv: Vec<f64> = (0..nsv)
                .map(|s| {
                    let dot = match sv_csr {
                        Some(c) => c.dot_dense(s, xi),
                        None => linalg::dot_f32(xi, &self.support_vectors[s * d..(s + 1) * d]),
                    };
                    let dist = (xsq + sv_sq[s] - 2.0 * dot).max(0.0);
                    (-self.gamma * dist).exp()
                })
                .collect();
            for (r, p) in row.iter_mut().zip(&self.pairs) {
                let mut s = -p.rho;
                for (&sv, &c) in p.sv.iter().zip(&p.coef) {
                    s += c * kv[sv as usize];
                }
                *r = s;
            }
        });
        Ok(out)
    }

    /// One-vs-one voting of decision rows.
    pub(crate) fn vote(&self, dv: &[f64]) -> Vec<u32> {
        let k = self.classes.len();
        dv.chunks(self.pairs.len())
            .map(|row| {
                let mut votes = vec![0usize; k];
                for (p, f) in self.pairs.iter().zip(row) {
                    votes[if *f > 0.0 { p.a } else { p.b }] += 1;
                }
                let mut best = 0;
                for c in 1..k {
                    if votes[c] > votes[best] {
                        best = c;
                    }
                }
                self.classes[best]
            })
            .collect()
    }
}
