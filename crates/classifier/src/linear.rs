//! Linear SVM trained by dual coordinate descent (Hsieh, Chang, Lin, Keerthi,
//! Sundararajan, ICML 2008), as LIBLINEAR's `-s 1` (L2-loss) and `-s 3` (L1-loss).
//!
//! For a binary problem with `y_i ∈ {±1}` the dual is
//! `min_α ½ αᵀ Q̄ α − eᵀα, 0 ≤ α_i ≤ U`, with `Q̄ = Q + D`, `Q_ij = y_i y_j x_iᵀx_j`,
//! and `U = C, D = 0` (L1 loss, hinge) or `U = ∞, D_ii = 1/(2C)` (L2 loss, squared hinge).
//! The bias is LIBLINEAR's: an extra constant feature of value `B`, regularised with
//! the rest of `w`. Coordinates are visited in a fresh random permutation each epoch;
//! bounded coordinates whose projected gradient points outside the box are shrunk
//! away, and the active set is restored once the shrunk problem converges (the final
//! check is on the full problem). Multi-class is one-vs-rest, one machine per class
//! (a binary problem trains one machine whose positive class is `classes[1]`). The
//! machines are independent: on sparse rows they train jointly by default, in groups
//! of classes that share each pass over a sample's non-zeros (`joint_cd.rs`), the
//! groups in parallel; on dense rows (or with [`LinearSolver::DualCdPerClass`]) one at
//! a time, in parallel. Both are deterministic for a seed, whatever the thread count.
//! [`Multiclass::CrammerSinger`] instead solves one joint multi-class problem
//! (see `crammer_singer.rs`).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::data::{FeatureMatrix, encode_labels};
use crate::error::{Error, Result};
use crate::linear_config::{
    BinaryMachine, LinearSolver, LinearSvmConfig, Multiclass, dual_objective_from_w, loss_terms,
};
use matrix::MatrixView;

/// Trained linear model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinearModel {
    /// Sorted class ids.
    pub classes: Vec<u32>,
    /// Feature count `d`.
    pub n_features: usize,
    /// Bias feature value, if any.
    pub bias: Option<f64>,
    /// One machine (binary) or one per class (one-vs-rest).
    pub machines: Vec<BinaryMachine>,
}

/// Linear SVM estimator.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinearSvm {
    /// Hyper-parameters.
    pub config: LinearSvmConfig,
    model: Option<LinearModel>,
}

pub(crate) struct BinaryProblem<'a> {
    pub x: FeatureMatrix<'a>,
    pub y: Vec<f64>,
    pub bias: Option<f64>,
    /// `‖x_i‖²`, shared by the one-vs-rest machines.
    pub sq_norms: &'a [f64],
}

impl BinaryProblem<'_> {
    #[inline]
    fn dot(&self, i: usize, w: &[f64]) -> f64 {
        let d = self.x.n_features();
        let mut s = self.x.dot(i, w);
        if let Some(b) = self.bias {
            s += w[d] * b;
        }
        s
    }
    #[inline]
    fn axpy(&self, i: usize, a: f64, w: &mut [f64]) {
        let d = self.x.n_features();
        self.x.axpy(i, a, w);
        if let Some(b) = self.bias {
            w[d] += a * b;
        }
    }
    fn w_len(&self) -> usize {
        self.x.n_features() + usize::from(self.bias.is_some())
    }
}

/// Dual coordinate descent on one binary problem (LIBLINEAR's `solve_l2r_l1l2_svc`).
pub(crate) fn dual_cd(
    p: &BinaryProblem<'_>,
    cfg: &LinearSvmConfig,
    seed: u64,
) -> (BinaryMachine, Vec<f64>) {
    let l = p.x.n_samples();
    let (diag, upper) = loss_terms(cfg.loss, cfg.c);
    let mut w = vec![0.0f64; p.w_len()];
    let mut alpha = vec![0.0; l];
    let bias_sq = p.bias.map_or(0.0, |b| b * b);
    let qd: Vec<f64> = p.sq_norms.iter().map(|s| diag + s + bias_sq).collect();
    let mut index: Vec<usize> = (0..l).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut active = l;
    let (mut pg_max_old, mut pg_min_old) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut iter = 0;
    while iter < cfg.max_iter {
        let (mut pg_max_new, mut pg_min_new) = (f64::NEG_INFINITY, f64::INFINITY);
        for i in 0..active {
            let j = rng.random_range(i..active);
            index.swap(i, j);
        }
        let mut s = 0;
        while s < active {
            let i = index[s];
            let yi = p.y[i];
            let g = yi * p.dot(i, &w) - 1.0 + alpha[i] * diag;
            let mut pg = 0.0;
            if alpha[i] == 0.0 {
                if g > pg_max_old && cfg.shrinking {
                    active -= 1;
                    index.swap(s, active);
                    continue;
                } else if g < 0.0 {
                    pg = g;
                }
            } else if alpha[i] == upper {
                if g < pg_min_old && cfg.shrinking {
                    active -= 1;
                    index.swap(s, active);
                    continue;
                } else if g > 0.0 {
                    pg = g;
                }
            } else {
                pg = g;
            }
            pg_max_new = pg_max_new.max(pg);
            pg_min_new = pg_min_new.min(pg);
            if pg.abs() > 1e-12 {
                let old = alpha[i];
                alpha[i] = (alpha[i] - g / qd[i]).max(0.0).min(upper);
                let delta = (alpha[i] - old) * yi;
                p.axpy(i, delta, &mut w);
            }
            s += 1;
        }
        iter += 1;
        if pg_max_new - pg_min_new <= cfg.tol {
            if active == l {
                break;
            }
            // Converged on the shrunk problem: verify on the full one.
            active = l;
            pg_max_old = f64::INFINITY;
            pg_min_old = f64::NEG_INFINITY;
            continue;
        }
        pg_max_old = if pg_max_new <= 0.0 {
            f64::INFINITY
        } else {
            pg_max_new
        };
        pg_min_old = if pg_min_new >= 0.0 {
            f64::NEG_INFINITY
        } else {
            pg_min_new
        };
    }
    let dual_objective = dual_objective_from_w(&w, &alpha, diag);
    let n_support = alpha.iter().filter(|&&a| a > 0.0).count();
    (
        BinaryMachine {
            w,
            dual_objective,
            iterations: iter,
            n_support,
        },
        alpha,
    )
}

/// Exact dual by clarabel (dense Gram matrix; small problems).
pub(crate) fn dual_clarabel(
    p: &BinaryProblem<'_>,
    cfg: &LinearSvmConfig,
) -> Result<(BinaryMachine, Vec<f64>)> {
    let l = p.x.n_samples();
    crate::qp::check_exact_size(l)?;
    let (diag, upper) = loss_terms(cfg.loss, cfg.c);
    let bias_sq = p.bias.map_or(0.0, |b| b * b);
    let mut q = vec![0.0; l * l];
    for i in 0..l {
        for j in i..l {
            let v =
                p.y[i] * p.y[j] * (p.x.dot_rows(i, j) + bias_sq) + if i == j { diag } else { 0.0 };
            q[i * l + j] = v;
            q[j * l + i] = v;
        }
    }
    let alpha = crate::qp::solve_svm_dual(&q, l, None, upper)?;
    let mut w = vec![0.0; p.w_len()];
    for (i, &a) in alpha.iter().enumerate() {
        if a != 0.0 {
            p.axpy(i, a * p.y[i], &mut w);
        }
    }
    let dual_objective = dual_objective_from_w(&w, &alpha, diag);
    let n_support = alpha.iter().filter(|&&a| a > 0.0).count();
    Ok((
        BinaryMachine {
            w,
            dual_objective,
            iterations: 0,
            n_support,
        },
        alpha,
    ))
}

/// Per-machine seed: distinct streams, independent of scheduling.
fn machine_seed(seed: u64, m: usize) -> u64 {
    seed ^ (m as u64)
        .wrapping_add(1)
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
}

impl LinearSvm {
    /// Unfitted estimator.
    pub fn new(config: LinearSvmConfig) -> Self {
        LinearSvm {
            config,
            model: None,
        }
    }

    /// Trains on the dense rows of `x` (n samples × d features) with class ids `y`.
    pub fn fit(&mut self, x: MatrixView<'_>, y: &[u32]) -> Result<()> {
        // fit_matrix checks finiteness on whichever form is used (NaN / ∞ are non-zeros).
        match crate::data::Csr::from_dense_if_sparse(x.as_slice(), x.cols()) {
            Some(csr) => self.fit_matrix(csr.view(), y),
            None => self.fit_matrix(x.into(), y),
        }
    }

    /// Trains on a dense or CSR matrix (a [`MatrixView`] converts with `.into()`; unlike
    /// [`Self::fit`] a dense one is used as given, not converted to CSR when mostly zeros).
    pub fn fit_matrix(&mut self, x: FeatureMatrix<'_>, y: &[u32]) -> Result<()> {
        self.config.validate()?;
        x.validate()?;
        x.check_finite("training features")?;
        let (classes, yi) = encode_labels(y, x.n_samples())?;
        if self.config.multiclass == Multiclass::CrammerSinger {
            let k = classes.len();
            let sol = crate::crammer_singer::solve(
                x,
                self.config.bias,
                &yi,
                k,
                self.config.c,
                self.config.tol,
                self.config.max_iter,
                self.config.seed,
            );
            let machines = sol
                .w
                .into_iter()
                .map(|w| BinaryMachine {
                    w,
                    dual_objective: sol.dual_objective,
                    iterations: sol.iterations,
                    n_support: sol.n_support,
                })
                .collect();
            self.model = Some(LinearModel {
                classes,
                n_features: x.n_features(),
                bias: self.config.bias,
                machines,
            });
            return Ok(());
        }
        let n_machines = if classes.len() == 2 { 1 } else { classes.len() };
        let positive = |m: usize| if n_machines == 1 { 1 } else { m };
        let sq_norms: Vec<f64> = (0..x.n_samples()).map(|i| x.sq_norm(i)).collect();
        let joint = match self.config.solver {
            LinearSolver::DualCdJoint => n_machines > 1,
            // By fill ratio, not layout, so a matrix and its CSR form get the same solver.
            LinearSolver::DualCd => {
                n_machines > 1 && x.density() < crate::data::SPARSE_BELOW_DENSITY
            }
            _ => false,
        };
        if joint {
            let seed = self.config.seed;
            let machines = crate::joint_cd::one_vs_rest(
                x,
                &yi,
                n_machines,
                self.config.bias,
                &sq_norms,
                &self.config,
                |g| machine_seed(seed, g),
            );
            self.model = Some(LinearModel {
                classes,
                n_features: x.n_features(),
                bias: self.config.bias,
                machines,
            });
            return Ok(());
        }
        let machines: Vec<Result<BinaryMachine>> = (0..n_machines)
            .into_par_iter()
            .map(|m| {
                let pos = positive(m);
                let prob = BinaryProblem {
                    x,
                    y: yi
                        .iter()
                        .map(|&c| if c == pos { 1.0 } else { -1.0 })
                        .collect(),
                    bias: self.config.bias,
                    sq_norms: &sq_norms,
                };
                match self.config.solver {
                    LinearSolver::DualCd
                    | LinearSolver::DualCdJoint
                    | LinearSolver::DualCdPerClass => {
                        Ok(dual_cd(&prob, &self.config, machine_seed(self.config.seed, m)).0)
                    }
                    LinearSolver::Clarabel => dual_clarabel(&prob, &self.config).map(|r| r.0),
                }
            })
            .collect();
        let machines = machines.into_iter().collect::<Result<Vec<_>>>()?;
        self.model = Some(LinearModel {
            classes,
            n_features: x.n_features(),
            bias: self.config.bias,
            machines,
        });
        Ok(())
    }

    /// The trained model.
    pub fn model(&self) -> Option<&LinearModel> {
        self.model.as_ref()
    }

    /// Wraps an existing model (e.g. deserialised).
    pub fn from_model(config: LinearSvmConfig, model: LinearModel) -> Self {
        LinearSvm {
            config,
            model: Some(model),
        }
    }

    /// Decision values, n × (1 if binary else n_classes), row-major. Binary: `> 0` ⇒ `classes[1]`.
    pub fn decision_function(&self, x: MatrixView<'_>) -> Result<Vec<f64>> {
        match crate::data::Csr::from_dense_if_sparse(x.as_slice(), x.cols()) {
            Some(csr) => self.decision_function_matrix(csr.view()),
            None => self.decision_function_matrix(x.into()),
        }
    }

    /// Decision values of a dense or CSR matrix.
    pub fn decision_function_matrix(&self, x: FeatureMatrix<'_>) -> Result<Vec<f64>> {
        let m = self.model.as_ref().ok_or(Error::NotFitted)?;
        m.decision_function(x)
    }

    /// Predicted class ids.
    pub fn predict(&self, x: MatrixView<'_>) -> Result<Vec<u32>> {
        let m = self.model.as_ref().ok_or(Error::NotFitted)?;
        let dv = self.decision_function(x)?;
        Ok(m.classes_from_decisions(&dv))
    }

    /// Predicted class ids of a dense or CSR matrix.
    pub fn predict_matrix(&self, x: FeatureMatrix<'_>) -> Result<Vec<u32>> {
        let m = self.model.as_ref().ok_or(Error::NotFitted)?;
        let dv = m.decision_function(x)?;
        Ok(m.classes_from_decisions(&dv))
    }
}

impl LinearModel {
    /// Decision values (see [`LinearSvm::decision_function`]).
    pub fn decision_function(&self, x: FeatureMatrix<'_>) -> Result<Vec<f64>> {
        if x.n_features() != self.n_features {
            return Err(Error::DimensionMismatch {
                what: "features per sample vs. trained model",
                expected: self.n_features,
                got: x.n_features(),
            });
        }
        x.validate()?;
        x.check_finite("features")?;
        let k = self.machines.len();
        let n = x.n_samples();
        let mut out = vec![0.0; n * k];
        let d = self.n_features;
        out.par_chunks_mut(k).enumerate().for_each(|(i, row)| {
            for (r, mach) in row.iter_mut().zip(&self.machines) {
                let mut s = x.dot(i, &mach.w);
                if let Some(b) = self.bias {
                    s += mach.w[d] * b;
                }
                *r = s;
            }
        });
        Ok(out)
    }

    pub(crate) fn classes_from_decisions(&self, dv: &[f64]) -> Vec<u32> {
        let k = self.machines.len();
        dv.chunks(k)
            .map(|row| {
                if k == 1 {
                    self.classes[usize::from(row[0] > 0.0)]
                } else {
                    // First maximum wins, as LIBLINEAR.
                    let mut best = 0;
                    for (j, v) in row.iter().enumerate() {
                        if *v > row[best] {
                            best = j;
                        }
                    }
                    self.classes[best]
                }
            })
            .collect()
    }
}
