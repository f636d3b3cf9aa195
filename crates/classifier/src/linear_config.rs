//! What the linear SVM's solvers share: the configuration (loss, solver, multi-class
//! scheme), one trained binary machine, and the two formulas of the dual
//! `min_α ½ αᵀQ̄α − eᵀα, 0 ≤ α_i ≤ U`, `Q̄ = Q + D` — the box `(D_ii, U)` of a loss and the
//! objective from `w = Σ α_i y_i x_i`. It sits below `linear.rs` (the estimator, the
//! per-class dual CD) and `joint_cd.rs` (the joint one-vs-rest solver) so that both
//! import it and neither imports the other.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Which loss the slack pays.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Loss {
    /// Hinge loss `max(0, 1 − y wᵀx)` (LIBLINEAR `-s 3`).
    L1,
    /// Squared hinge loss `max(0, 1 − y wᵀx)²` (LIBLINEAR `-s 1`, its default).
    L2,
}

/// Dual solver of each binary problem.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum LinearSolver {
    /// Dual coordinate descent (fast, the default): [`LinearSolver::DualCdJoint`] for
    /// one-vs-rest over more than two classes on sparse rows (under 30 % non-zero, as
    /// pooled codes), where each visited non-zero's cost is shared by many classes;
    /// [`LinearSolver::DualCdPerClass`] otherwise (dense rows: contiguous SIMD dots
    /// leave little to share, and the joint pass visits the union of the classes'
    /// shrunk active sets).
    DualCd,
    /// One-vs-rest dual CD for all classes jointly, classes in groups that share each
    /// row visit (`joint_cd.rs`); each class still runs its own dual CD with its own
    /// shrinking and stopping rule.
    DualCdJoint,
    /// Dual coordinate descent one class at a time (LIBLINEAR's loop, f64 weights);
    /// the reference the joint solver is tested against.
    DualCdPerClass,
    /// clarabel interior point on the dense dual QP; exact, for small problems only
    /// (it forms the n × n Gram matrix).
    Clarabel,
}

/// Multi-class scheme.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Multiclass {
    /// One binary machine per class (LIBLINEAR's default).
    OneVsRest,
    /// One joint problem (Crammer–Singer, LIBLINEAR `-s 4`); `loss` is ignored.
    CrammerSinger,
}

/// Linear SVM hyper-parameters (defaults: LIBLINEAR's, with a unit bias feature).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinearSvmConfig {
    /// Misclassification cost `C > 0`.
    pub c: f64,
    /// Slack loss.
    pub loss: Loss,
    /// Value `B` of the appended bias feature; `None` = no bias term.
    pub bias: Option<f64>,
    /// Stopping tolerance on the projected-gradient gap `max PG − min PG` (LIBLINEAR `-e`).
    pub tol: f64,
    /// Maximum epochs over the data per binary machine.
    pub max_iter: usize,
    /// Seed of the coordinate permutations.
    pub seed: u64,
    /// Shrink bounded coordinates.
    pub shrinking: bool,
    /// Solver of the dual.
    pub solver: LinearSolver,
    /// Multi-class scheme.
    pub multiclass: Multiclass,
}

impl Default for LinearSvmConfig {
    fn default() -> Self {
        LinearSvmConfig {
            c: 1.0,
            loss: Loss::L2,
            bias: Some(1.0),
            tol: 0.1,
            max_iter: 1000,
            seed: 0,
            shrinking: true,
            solver: LinearSolver::DualCd,
            multiclass: Multiclass::OneVsRest,
        }
    }
}

impl LinearSvmConfig {
    pub(crate) fn validate(&self) -> Result<()> {
        if !(self.c > 0.0 && self.c.is_finite()) {
            return Err(Error::invalid("c", self.c, "finite and > 0"));
        }
        if !(self.tol > 0.0 && self.tol.is_finite()) {
            return Err(Error::invalid("tol", self.tol, "finite and > 0"));
        }
        if self.max_iter == 0 {
            return Err(Error::invalid("max_iter", self.max_iter, "≥ 1"));
        }
        if let Some(b) = self.bias
            && !(b > 0.0 && b.is_finite())
        {
            return Err(Error::invalid(
                "bias",
                b,
                "finite and > 0 (use None for no bias)",
            ));
        }
        if self.multiclass == Multiclass::CrammerSinger && self.solver == LinearSolver::Clarabel {
            return Err(Error::invalid(
                "solver",
                "Clarabel",
                "DualCd for Crammer–Singer (the exact QP path covers one-vs-rest only)",
            ));
        }
        Ok(())
    }
}

/// One trained binary machine.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BinaryMachine {
    /// Weights, `d` values plus the bias weight last when the bias is on.
    pub w: Vec<f64>,
    /// Dual objective `½ αᵀQ̄α − eᵀα` at the solution (Crammer–Singer: the joint
    /// problem's dual objective, the same on every machine).
    pub dual_objective: f64,
    /// Epochs used (0 for clarabel).
    pub iterations: usize,
    /// Number of α_i > 0.
    pub n_support: usize,
}

/// `(diag, upper)` of the dual box for a loss.
pub(crate) fn loss_terms(loss: Loss, c: f64) -> (f64, f64) {
    match loss {
        Loss::L1 => (0.0, c),
        Loss::L2 => (0.5 / c, f64::INFINITY),
    }
}

/// `½ αᵀQ̄α − eᵀα = ½ (‖w‖² + Σ α_i (α_i D_ii − 2))` with `w = Σ α_i y_i x_i`.
pub(crate) fn dual_objective_from_w(w: &[f64], alpha: &[f64], diag: f64) -> f64 {
    let ww: f64 = w.iter().map(|v| v * v).sum();
    let s: f64 = alpha.iter().map(|a| a * (a * diag - 2.0)).sum();
    0.5 * (ww + s)
}
