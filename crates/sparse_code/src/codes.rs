//! Sparse codes of a batch of descriptors in compressed sparse row (CSR) form.

use serde::{Deserialize, Serialize};

use crate::codebook::Codebook;

/// Codes of `n` descriptors against a `k`-atom codebook: row `i` is the code `w_i` of
/// descriptor `i`, stored as CSR (`indices[indptr[i]..indptr[i+1]]` are its non-zero atoms in
/// increasing order, `values` the matching coefficients).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Codes {
    /// Number of descriptors (rows).
    pub n: usize,
    /// Number of atoms (columns).
    pub k: usize,
    /// Row pointers, length `n + 1`.
    pub indptr: Vec<usize>,
    /// Atom index of each non-zero.
    pub indices: Vec<u32>,
    /// Coefficient of each non-zero.
    pub values: Vec<f32>,
    /// Relative duality gap `(P(w) − D(ν)) / P(w)` certified for each code, as evaluated by
    /// the solver (see [`crate::lasso::duality_gap`]).
    pub gap: Vec<f32>,
}

impl Codes {
    /// An empty code set with `k` columns.
    pub fn with_k(k: usize) -> Self {
        Self {
            n: 0,
            k,
            indptr: vec![0],
            ..Default::default()
        }
    }

    /// Non-zero atoms and coefficients of code `i`.
    pub fn row(&self, i: usize) -> (&[u32], &[f32]) {
        let (a, b) = (self.indptr[i], self.indptr[i + 1]);
        (&self.indices[a..b], &self.values[a..b])
    }

    /// Total number of non-zeros.
    pub fn nnz(&self) -> usize {
        self.values.len()
    }

    /// Mean number of non-zeros per code.
    pub fn mean_nnz(&self) -> f64 {
        self.nnz() as f64 / self.n.max(1) as f64
    }

    /// Largest certified relative duality gap over all codes.
    pub fn max_gap(&self) -> f32 {
        self.gap.iter().copied().fold(0.0, f32::max)
    }

    /// Dense `n × k` row-major copy.
    pub fn to_dense(&self) -> Vec<f32> {
        let mut out = vec![0.0; self.n * self.k];
        for i in 0..self.n {
            let (idx, val) = self.row(i);
            for (&j, &v) in idx.iter().zip(val) {
                out[i * self.k + j as usize] = v;
            }
        }
        out
    }

    /// Appends one code (its indices must be increasing).
    pub(crate) fn push_row(&mut self, idx: &[u32], val: &[f32], gap: f32) {
        self.indices.extend_from_slice(idx);
        self.values.extend_from_slice(val);
        self.indptr.push(self.indices.len());
        self.gap.push(gap);
        self.n += 1;
    }

    /// Appends all rows of `other` (same `k`).
    pub(crate) fn append(&mut self, other: &Codes) {
        let base = self.indices.len();
        self.indices.extend_from_slice(&other.indices);
        self.values.extend_from_slice(&other.values);
        self.indptr
            .extend(other.indptr[1..].iter().map(|p| p + base));
        self.gap.extend_from_slice(&other.gap);
        self.n += other.n;
    }

    /// Mean Lasso objective `(1/n) Σ_i ½‖x_i − Dᵀw_i‖² + λ‖w_i‖₁` of these codes, in f64.
    pub fn mean_objective(&self, codebook: &Codebook, x: &[f32], lambda: f32) -> f64 {
        self.objectives(codebook, x, lambda).iter().sum::<f64>() / self.n.max(1) as f64
    }

    /// Lasso objective `½‖x_i − Dᵀw_i‖² + λ‖w_i‖₁` of every code, in f64.
    pub fn objectives(&self, codebook: &Codebook, x: &[f32], lambda: f32) -> Vec<f64> {
        let d = codebook.d;
        let mut out = Vec::with_capacity(self.n);
        let mut r = vec![0.0f64; d];
        for i in 0..self.n {
            for (t, rt) in r.iter_mut().enumerate() {
                *rt = x[i * d + t] as f64;
            }
            let (idx, val) = self.row(i);
            let mut l1 = 0.0;
            for (&j, &v) in idx.iter().zip(val) {
                l1 += (v as f64).abs();
                for (rt, &a) in r.iter_mut().zip(codebook.atom(j as usize)) {
                    *rt -= v as f64 * a as f64;
                }
            }
            out.push(0.5 * r.iter().map(|v| v * v).sum::<f64>() + lambda as f64 * l1);
        }
        out
    }
}
