//! Batched Lasso coding of descriptors against a codebook.
//!
//! Each descriptor `x` (length d) is coded by
//! `w* = argmin_w ½‖x − Dᵀw‖² + λ‖w‖₁` (optionally with `w ≥ 0`), the form of SPAMS
//! `lasso(mode=2)` and of scikit-learn's `sparse_encode(alpha=λ)` (which divides α by
//! n_features before calling LassoLars, whose loss is itself divided by n_features, so the
//! two scalings cancel). The paper's eq. 3 and ScSPM's feature-sign code minimise
//! `‖x − Dᵀw‖² + γ‖w‖₁` without the ½: their γ is 2λ here (ScSPM's γ = 0.15 is λ = 0.075).
//!
//! Descriptors are processed in blocks of [`LassoConfig::batch_size`]: the block's
//! correlations `C = XDᵀ` are one faer GEMM, the Gram matrix `G = DDᵀ` is computed once per
//! [`Encoder`], and blocks run in parallel on rayon. The result of every block is independent
//! of the thread that ran it, so codes are bit-identical for any thread count.

pub(crate) mod active_set;
pub(crate) mod fista;
pub(crate) mod gap;
pub(crate) mod kernels;

pub use gap::duality_gap;

use std::borrow::Cow;

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::codebook::Codebook;
use crate::codes::Codes;
use crate::error::{Error, Result, check_rows};

/// Lasso solver.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Solver {
    /// Exact, sparsity-exploiting: LARS-style working set on the Gram matrix solved by
    /// feature-sign steps (coordinate descent as fallback). The fastest; the default.
    #[default]
    ActiveSet,
    /// Accelerated proximal gradient with adaptive restart, batched as GEMMs.
    Fista,
    /// Plain proximal gradient (iterative shrinkage-thresholding), batched as GEMMs.
    Ista,
}

/// Configuration of Lasso coding.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LassoConfig {
    /// λ of `½‖x − Dᵀw‖² + λ‖w‖₁` (SPAMS `lambda1`, scikit-learn `alpha`; the paper's eq. 3
    /// λ and ScSPM's γ are 2λ). Default 0.15, the value of the reference benchmark ([`crate`]'s benches);
    /// the pipeline's value is to be chosen by validation of the classifier.
    pub lambda: f32,
    pub solver: Solver,
    /// Stop when the relative duality gap `(P(w) − D(ν)) / P(w)` is at most this.
    pub tol: f64,
    /// Maximum iterations per code: working-set additions for [`Solver::ActiveSet`],
    /// proximal steps for ISTA/FISTA.
    pub max_iter: usize,
    /// Constrain codes to `w ≥ 0` (SPAMS `pos=True`, scikit-learn `positive=True`).
    pub non_negative: bool,
    /// Descriptors per GEMM block (and per parallel task).
    pub batch_size: usize,
}

impl Default for LassoConfig {
    fn default() -> Self {
        Self {
            lambda: 0.15,
            solver: Solver::ActiveSet,
            tol: 1e-6,
            max_iter: 1000,
            non_negative: false,
            batch_size: 256,
        }
    }
}

impl LassoConfig {
    /// Checks every field's range.
    pub fn validate(&self) -> Result<()> {
        if !(self.lambda > 0.0 && self.lambda.is_finite()) {
            return Err(Error::invalid("lambda", self.lambda, "finite and > 0"));
        }
        if !(self.tol > 0.0 && self.tol.is_finite()) {
            return Err(Error::invalid("tol", self.tol, "finite and > 0"));
        }
        if self.max_iter == 0 {
            return Err(Error::invalid("max_iter", self.max_iter, "≥ 1"));
        }
        if self.batch_size == 0 {
            return Err(Error::invalid("batch_size", self.batch_size, "≥ 1"));
        }
        Ok(())
    }
}

/// A codebook prepared for coding: holds the Gram matrix (and, for ISTA/FISTA, its f64 copy and
/// Lipschitz constant) so that many batches reuse it.
pub struct Encoder<'a> {
    codebook: Cow<'a, Codebook>,
    cfg: LassoConfig,
    gram: Vec<f32>,
    gram64: Vec<f64>,
    lipschitz: f64,
}

impl<'a> Encoder<'a> {
    /// Validates `cfg` and computes `G = DDᵀ` (one k×d×k GEMM).
    pub fn new(codebook: &'a Codebook, cfg: &LassoConfig) -> Result<Self> {
        Self::build(Cow::Borrowed(codebook), cfg)
    }

    /// As [`Encoder::new`], owning `codebook`: an encoder that borrows nothing, for a holder
    /// that keeps it beside shared data (e.g. a recognizer owning its model).
    pub fn owned(codebook: Codebook, cfg: &LassoConfig) -> Result<Encoder<'static>> {
        Encoder::build(Cow::Owned(codebook), cfg)
    }

    fn build(codebook: Cow<'a, Codebook>, cfg: &LassoConfig) -> Result<Self> {
        cfg.validate()?;
        let (k, d) = (codebook.k, codebook.d);
        if k == 0 {
            return Err(Error::Empty {
                what: "codebook atoms (k = 0)",
            });
        }
        if codebook.atoms.len() != k * d {
            return Err(Error::DimensionMismatch {
                what: "codebook atoms length (k·d)",
                got: codebook.atoms.len(),
                expected: k * d,
            });
        }
        let mut gram = vec![0.0f32; k * k];
        let dm = MatRef::from_row_major_slice(&codebook.atoms, k, d);
        let par = if rayon::current_num_threads() > 1 {
            Par::rayon(0)
        } else {
            Par::Seq
        };
        matmul(
            MatMut::from_row_major_slice_mut(&mut gram, k, k),
            Accum::Replace,
            dm,
            dm.transpose(),
            1.0f32,
            par,
        );
        let (gram64, lipschitz) = if cfg.solver == Solver::ActiveSet {
            (Vec::new(), 0.0)
        } else {
            // The f64 Gram is formed from the f32 atoms directly so that FISTA's iterates are
            // not limited by f32 rounding.
            let atoms64: Vec<f64> = codebook.atoms.iter().map(|&v| v as f64).collect();
            let a = MatRef::from_row_major_slice(&atoms64, k, d);
            let mut g = vec![0.0f64; k * k];
            matmul(
                MatMut::from_row_major_slice_mut(&mut g, k, k),
                Accum::Replace,
                a,
                a.transpose(),
                1.0f64,
                par,
            );
            let l = fista::lipschitz(&g, k);
            (g, l)
        };
        Ok(Self {
            codebook,
            cfg: cfg.clone(),
            gram,
            gram64,
            lipschitz,
        })
    }

    /// The Gram matrix `DDᵀ` (k × k).
    pub fn gram(&self) -> &[f32] {
        &self.gram
    }

    /// Codes `n` descriptors (`x` is `n × d` row-major).
    pub fn encode(&self, x: &[f32]) -> Result<Codes> {
        self.encode_impl(x, None)
    }

    /// Codes `x` starting from `init` (e.g. the codes of the same descriptors against a
    /// slightly different codebook); `init` must have the same number of rows and atoms.
    pub fn encode_warm(&self, x: &[f32], init: &Codes) -> Result<Codes> {
        self.encode_impl(x, Some(init))
    }

    fn encode_impl(&self, x: &[f32], warm: Option<&Codes>) -> Result<Codes> {
        let (k, d) = (self.codebook.k, self.codebook.d);
        let n = check_rows("descriptors", x, d)?;
        if let Some(w) = warm {
            if w.n != n {
                return Err(Error::DimensionMismatch {
                    what: "warm-start codes rows",
                    got: w.n,
                    expected: n,
                });
            }
            if w.k != k {
                return Err(Error::DimensionMismatch {
                    what: "warm-start codes atoms",
                    got: w.k,
                    expected: k,
                });
            }
        }
        let bs = self.cfg.batch_size;
        let blocks: Vec<Codes> = x
            .par_chunks(bs * d)
            .enumerate()
            .map(|(b, xb)| self.encode_block(xb, b * bs, warm))
            .collect();
        let mut out = Codes::with_k(k);
        for b in &blocks {
            out.append(b);
        }
        Ok(out)
    }

    fn encode_block(&self, xb: &[f32], row0: usize, warm: Option<&Codes>) -> Codes {
        let (k, d) = (self.codebook.k, self.codebook.d);
        let nb = xb.len() / d;
        let mut c = vec![0.0f32; nb * k];
        matmul(
            MatMut::from_row_major_slice_mut(&mut c, nb, k),
            Accum::Replace,
            MatRef::from_row_major_slice(xb, nb, d),
            MatRef::from_row_major_slice(&self.codebook.atoms, k, d).transpose(),
            1.0f32,
            Par::Seq,
        );
        let xx: Vec<f64> = xb
            .chunks_exact(d)
            .map(|r| r.iter().map(|&v| v as f64 * v as f64).sum())
            .collect();
        let mut out = Codes::with_k(k);
        let lambda = self.cfg.lambda as f64;
        match self.cfg.solver {
            Solver::ActiveSet => {
                let p = active_set::Problem {
                    g: &self.gram,
                    k,
                    atoms: &self.codebook.atoms,
                    d,
                    lambda,
                    non_negative: self.cfg.non_negative,
                    tol: self.cfg.tol,
                    max_iter: self.cfg.max_iter,
                };
                let mut ws = active_set::Workspace::default();
                let (mut idx, mut val) = (Vec::new(), Vec::new());
                for i in 0..nb {
                    idx.clear();
                    val.clear();
                    let w0 = warm.map(|w| w.row(row0 + i));
                    let gap = active_set::solve(
                        &p,
                        &xb[i * d..(i + 1) * d],
                        &c[i * k..(i + 1) * k],
                        xx[i],
                        w0,
                        &mut ws,
                        &mut idx,
                        &mut val,
                    );
                    out.push_row(&idx, &val, gap as f32);
                }
            }
            Solver::Fista | Solver::Ista => {
                let p = fista::BlockProblem {
                    g: &self.gram64,
                    k,
                    lipschitz: self.lipschitz,
                    lambda,
                    non_negative: self.cfg.non_negative,
                    tol: self.cfg.tol,
                    max_iter: self.cfg.max_iter,
                    accelerated: self.cfg.solver == Solver::Fista,
                };
                // Correlations in f64 from the data directly, for the same reason as gram64.
                let atoms64: Vec<f64> = self.codebook.atoms.iter().map(|&v| v as f64).collect();
                let xb64: Vec<f64> = xb.iter().map(|&v| v as f64).collect();
                let mut c64 = vec![0.0f64; nb * k];
                matmul(
                    MatMut::from_row_major_slice_mut(&mut c64, nb, k),
                    Accum::Replace,
                    MatRef::from_row_major_slice(&xb64, nb, d),
                    MatRef::from_row_major_slice(&atoms64, k, d).transpose(),
                    1.0f64,
                    Par::Seq,
                );
                let mut w = vec![0.0f64; nb * k];
                if let Some(init) = warm {
                    for i in 0..nb {
                        let (idx, val) = init.row(row0 + i);
                        for (&j, &v) in idx.iter().zip(val) {
                            w[i * k + j as usize] = v as f64;
                        }
                    }
                }
                fista::solve_block(&p, &c64, &xx, &mut w);
                // Round to f32 and certify the returned codes.
                w.iter_mut().for_each(|v| *v = *v as f32 as f64);
                let mut gw = vec![0.0f64; nb * k];
                fista::gemm(&w, &self.gram64, &mut gw, nb, k);
                let (mut idx, mut val) = (Vec::new(), Vec::new());
                for i in 0..nb {
                    idx.clear();
                    val.clear();
                    let wr = &w[i * k..(i + 1) * k];
                    let gap = fista::row_gap(
                        wr,
                        &gw[i * k..(i + 1) * k],
                        &c64[i * k..(i + 1) * k],
                        xx[i],
                        lambda,
                        self.cfg.non_negative,
                    );
                    for (j, &v) in wr.iter().enumerate() {
                        if v != 0.0 {
                            idx.push(j as u32);
                            val.push(v as f32);
                        }
                    }
                    out.push_row(&idx, &val, gap as f32);
                }
            }
        }
        out
    }
}

/// Codes `n` descriptors (`x`: `n × d` row-major) against `codebook`.
pub fn encode(codebook: &Codebook, x: &[f32], cfg: &LassoConfig) -> Result<Codes> {
    Encoder::new(codebook, cfg)?.encode(x)
}

/// As [`encode`], warm-started from `init`.
pub fn encode_warm(
    codebook: &Codebook,
    x: &[f32],
    cfg: &LassoConfig,
    init: &Codes,
) -> Result<Codes> {
    Encoder::new(codebook, cfg)?.encode_warm(x, init)
}
