//! Borrowed views of a sample matrix (n samples × d features), dense row-major or CSR.

use crate::error::{Error, Result};
use crate::linalg;
use matrix::MatrixView;
use rayon::prelude::*;

/// A borrowed n × d sample matrix.
#[derive(Clone, Copy, Debug)]
pub enum FeatureMatrix<'a> {
    /// Row-major dense values (the view's shape was checked when it was made).
    Dense(MatrixView<'a>),
    /// Compressed sparse rows: row `i` holds `indices[indptr[i]..indptr[i+1]]`
    /// (column ids `< d`, strictly increasing) with `values` alongside.
    Csr {
        indptr: &'a [usize],
        indices: &'a [u32],
        values: &'a [f32],
        d: usize,
    },
}

impl<'a> From<MatrixView<'a>> for FeatureMatrix<'a> {
    fn from(x: MatrixView<'a>) -> Self {
        FeatureMatrix::Dense(x)
    }
}

impl<'a> FeatureMatrix<'a> {
    /// CSR view; checks the structure.
    pub fn csr(
        indptr: &'a [usize],
        indices: &'a [u32],
        values: &'a [f32],
        d: usize,
    ) -> Result<Self> {
        if d == 0 {
            return Err(crate::error::Error::invalid("d", d, "≥ 1"));
        }
        if indptr.is_empty() || indptr[0] != 0 {
            return Err(Error::MalformedCsr("indptr must start with 0".into()));
        }
        if indices.len() != values.len() || *indptr.last().unwrap() != indices.len() {
            return Err(Error::MalformedCsr(format!(
                "indptr ends at {}, indices has {}, values has {}",
                indptr.last().unwrap(),
                indices.len(),
                values.len()
            )));
        }
        for r in 0..indptr.len() - 1 {
            if indptr[r + 1] < indptr[r] {
                return Err(Error::MalformedCsr(format!("indptr decreases at row {r}")));
            }
            let idx = &indices[indptr[r]..indptr[r + 1]];
            for (t, &c) in idx.iter().enumerate() {
                if c as usize >= d {
                    return Err(Error::MalformedCsr(format!(
                        "row {r}: column {c} ≥ d = {d}"
                    )));
                }
                if t > 0 && idx[t - 1] >= c {
                    return Err(Error::MalformedCsr(format!(
                        "row {r}: column ids not strictly increasing"
                    )));
                }
            }
        }
        Ok(FeatureMatrix::Csr {
            indptr,
            indices,
            values,
            d,
        })
    }

    /// Re-checks a CSR view's structure (its variant fields are public, so a view may
    /// not have come through [`FeatureMatrix::csr`]); the solvers rely on it. A dense
    /// view's shape cannot be wrong: [`MatrixView`] checks it when it is made.
    pub fn validate(&self) -> Result<()> {
        match *self {
            FeatureMatrix::Dense(_) => Ok(()),
            FeatureMatrix::Csr {
                indptr,
                indices,
                values,
                d,
            } => FeatureMatrix::csr(indptr, indices, values, d).map(|_| ()),
        }
    }

    /// Number of samples.
    pub fn n_samples(&self) -> usize {
        match self {
            FeatureMatrix::Dense(m) => m.rows(),
            FeatureMatrix::Csr { indptr, .. } => indptr.len() - 1,
        }
    }

    /// Number of features.
    pub fn n_features(&self) -> usize {
        match self {
            FeatureMatrix::Dense(m) => m.cols(),
            FeatureMatrix::Csr { d, .. } => *d,
        }
    }

    /// Fraction of entries that are non-zero (stored CSR entries count as non-zeros).
    pub(crate) fn density(&self) -> f64 {
        let nnz = match self {
            FeatureMatrix::Dense(m) => m.as_slice().iter().filter(|v| **v != 0.0).count(),
            FeatureMatrix::Csr { values, .. } => values.len(),
        };
        let total = self.n_samples() * self.n_features();
        if total == 0 {
            0.0
        } else {
            nnz as f64 / total as f64
        }
    }

    /// Errors on the first NaN / infinite stored value.
    pub fn check_finite(&self, what: &'static str) -> Result<()> {
        match self {
            FeatureMatrix::Dense(m) => {
                let (values, d) = (m.as_slice(), m.cols());
                if let Some(p) = values.iter().position(|v| !v.is_finite()) {
                    return Err(Error::NonFinite {
                        what,
                        row: p / d,
                        col: p % d,
                        value: values[p] as f64,
                    });
                }
            }
            FeatureMatrix::Csr {
                indptr,
                indices,
                values,
                ..
            } => {
                if let Some(p) = values.iter().position(|v| !v.is_finite()) {
                    let row = indptr.partition_point(|&s| s <= p) - 1;
                    return Err(Error::NonFinite {
                        what,
                        row,
                        col: indices[p] as usize,
                        value: values[p] as f64,
                    });
                }
            }
        }
        Ok(())
    }

    /// `x_i · w[..d]`.
    #[inline]
    pub(crate) fn dot(&self, i: usize, w: &[f64]) -> f64 {
        match self {
            FeatureMatrix::Dense(m) => linalg::dot_f32_f64(m.row(i), &w[..m.cols()]),
            FeatureMatrix::Csr {
                indptr,
                indices,
                values,
                ..
            } => {
                // Four chains hide the add latency behind the gathers.
                let (s, e) = (indptr[i], indptr[i + 1]);
                let (idx, val) = (&indices[s..e], &values[s..e]);
                let mut acc = [0.0f64; 4];
                let mut t = 0;
                debug_assert!(idx.iter().all(|&c| (c as usize) < w.len()));
                while t + 4 <= idx.len() {
                    for k in 0..4 {
                        // SAFETY: column ids were validated `< d ≤ w.len()` (see `validate`).
                        acc[k] +=
                            val[t + k] as f64 * unsafe { *w.get_unchecked(idx[t + k] as usize) };
                    }
                    t += 4;
                }
                let mut sum = (acc[0] + acc[1]) + (acc[2] + acc[3]);
                while t < idx.len() {
                    sum += val[t] as f64 * w[idx[t] as usize];
                    t += 1;
                }
                sum
            }
        }
    }

    /// `w[..d] += a x_i`.
    #[inline]
    pub(crate) fn axpy(&self, i: usize, a: f64, w: &mut [f64]) {
        match self {
            FeatureMatrix::Dense(m) => linalg::axpy_f32_f64(a, m.row(i), &mut w[..m.cols()]),
            FeatureMatrix::Csr {
                indptr,
                indices,
                values,
                ..
            } => {
                let (s, e) = (indptr[i], indptr[i + 1]);
                debug_assert!(indices[s..e].iter().all(|&c| (c as usize) < w.len()));
                for (c, v) in indices[s..e].iter().zip(&values[s..e]) {
                    // SAFETY: column ids were validated `< d ≤ w.len()` (see `validate`).
                    unsafe { *w.get_unchecked_mut(*c as usize) += a * *v as f64 };
                }
            }
        }
    }

    /// Calls `f(column, value)` for the non-zeros of row `i`.
    #[inline]
    pub(crate) fn for_each_nz(&self, i: usize, mut f: impl FnMut(usize, f64)) {
        match self {
            FeatureMatrix::Dense(m) => {
                for (j, v) in m.row(i).iter().enumerate() {
                    if *v != 0.0 {
                        f(j, *v as f64);
                    }
                }
            }
            FeatureMatrix::Csr {
                indptr,
                indices,
                values,
                ..
            } => {
                for t in indptr[i]..indptr[i + 1] {
                    f(indices[t] as usize, values[t] as f64);
                }
            }
        }
    }

    /// `‖x_i‖²`.
    pub(crate) fn sq_norm(&self, i: usize) -> f64 {
        match self {
            FeatureMatrix::Dense(m) => linalg::sq_norm_f32(m.row(i)),
            FeatureMatrix::Csr { indptr, values, .. } => values[indptr[i]..indptr[i + 1]]
                .iter()
                .map(|v| *v as f64 * *v as f64)
                .sum(),
        }
    }

    /// `x_i · x_j` (used by the exact QP oracle).
    pub(crate) fn dot_rows(&self, i: usize, j: usize) -> f64 {
        match self {
            FeatureMatrix::Dense(m) => m
                .row(i)
                .iter()
                .zip(m.row(j))
                .map(|(a, b)| *a as f64 * *b as f64)
                .sum(),
            FeatureMatrix::Csr {
                indptr,
                indices,
                values,
                ..
            } => {
                let (mut a, ae) = (indptr[i], indptr[i + 1]);
                let (mut b, be) = (indptr[j], indptr[j + 1]);
                let mut acc = 0.0;
                while a < ae && b < be {
                    match indices[a].cmp(&indices[b]) {
                        std::cmp::Ordering::Less => a += 1,
                        std::cmp::Ordering::Greater => b += 1,
                        std::cmp::Ordering::Equal => {
                            acc += values[a] as f64 * values[b] as f64;
                            a += 1;
                            b += 1;
                        }
                    }
                }
                acc
            }
        }
    }
}

/// Sorted distinct class ids and each sample's class index into them.
pub(crate) fn encode_labels(y: &[u32], n: usize) -> Result<(Vec<u32>, Vec<usize>)> {
    if n == 0 {
        return Err(Error::Empty {
            what: "training set",
        });
    }
    if y.len() != n {
        return Err(Error::DimensionMismatch {
            what: "labels vs. samples",
            expected: n,
            got: y.len(),
        });
    }
    let mut classes: Vec<u32> = y.to_vec();
    classes.sort_unstable();
    classes.dedup();
    if classes.len() < 2 {
        return Err(Error::OneClass { class: classes[0] });
    }
    let idx = y
        .iter()
        .map(|c| classes.binary_search(c).unwrap())
        .collect();
    Ok((classes, idx))
}

/// Pooled sparse codes are mostly zeros at the fine pyramid levels; below this fill
/// ratio dense inputs are converted to CSR so that the solvers touch only non-zeros.
pub(crate) const SPARSE_BELOW_DENSITY: f64 = 0.3;

/// Appends the column ids and values of `row`'s non-zeros. Sixteen entries are
/// compared at once into a bit mask, so the mostly-zero stretches of pooled codes cost
/// no per-entry branch.
pub(crate) fn push_nonzeros(row: &[f32], idx: &mut Vec<u32>, val: &mut Vec<f32>) {
    const W: usize = 16;
    let chunks = row.chunks_exact(W);
    let tail = chunks.remainder();
    for (b, ch) in chunks.enumerate() {
        let mut mask = 0u32;
        for (k, v) in ch.iter().enumerate() {
            mask |= u32::from(*v != 0.0) << k;
        }
        while mask != 0 {
            let k = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            idx.push((b * W + k) as u32);
            val.push(ch[k]);
        }
    }
    let base = row.len() - tail.len();
    for (k, &v) in tail.iter().enumerate() {
        if v != 0.0 {
            idx.push((base + k) as u32);
            val.push(v);
        }
    }
}

/// Owned CSR matrix.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Csr {
    /// Row starts, `n + 1` entries.
    pub indptr: Vec<usize>,
    /// Column ids of the non-zeros.
    pub indices: Vec<u32>,
    /// Non-zero values.
    pub values: Vec<f32>,
    /// Column count.
    pub d: usize,
}

impl Csr {
    /// CSR copy of dense row-major `values` if its fill ratio is below `SPARSE_BELOW_DENSITY`.
    pub(crate) fn from_dense_if_sparse(values: &[f32], d: usize) -> Option<Csr> {
        if values.is_empty() || d == 0 {
            return None;
        }
        // Count on a strided sample first: dense inputs bail out after a few percent of a pass.
        let probe = values.iter().step_by(61).filter(|v| **v != 0.0).count();
        if probe as f64 >= 1.5 * SPARSE_BELOW_DENSITY * values.len().div_ceil(61) as f64 {
            return None;
        }
        let limit = (SPARSE_BELOW_DENSITY * values.len() as f64) as usize;
        // Blocks of rows scanned in parallel and joined in order (the result does not
        // depend on the thread count); each block gives up once the whole matrix
        // cannot fit under the limit.
        const ROWS_PER_BLOCK: usize = 64;
        let n = values.len() / d;
        // Per block: row ends (relative), column ids, values.
        type Block = (Vec<usize>, Vec<u32>, Vec<f32>);
        let blocks: Option<Vec<Block>> = values
            .par_chunks(ROWS_PER_BLOCK * d)
            .map(|block| {
                let rows = block.len() / d;
                let cap = (SPARSE_BELOW_DENSITY * block.len() as f64) as usize;
                let (mut ends, mut idx, mut val) = (
                    Vec::with_capacity(rows),
                    Vec::with_capacity(cap),
                    Vec::with_capacity(cap),
                );
                for row in block.chunks_exact(d) {
                    push_nonzeros(row, &mut idx, &mut val);
                    if idx.len() > limit {
                        return None;
                    }
                    ends.push(idx.len());
                }
                Some((ends, idx, val))
            })
            .collect();
        let blocks = blocks?;
        let nnz: usize = blocks.iter().map(|b| b.1.len()).sum();
        if nnz > limit {
            return None;
        }
        let mut c = Csr {
            indptr: Vec::with_capacity(n + 1),
            indices: Vec::with_capacity(nnz),
            values: Vec::with_capacity(nnz),
            d,
        };
        c.indptr.push(0);
        for (ends, idx, val) in blocks {
            let base = c.indices.len();
            c.indptr.extend(ends.iter().map(|e| base + e));
            c.indices.extend_from_slice(&idx);
            c.values.extend_from_slice(&val);
        }
        Some(c)
    }

    pub(crate) fn view(&self) -> FeatureMatrix<'_> {
        FeatureMatrix::Csr {
            indptr: &self.indptr,
            indices: &self.indices,
            values: &self.values,
            d: self.d,
        }
    }

    /// `x_i · buf` where `buf` is a dense row.
    #[inline]
    pub(crate) fn dot_dense(&self, i: usize, buf: &[f32]) -> f64 {
        let (s, e) = (self.indptr[i], self.indptr[i + 1]);
        let mut acc = [0.0f32; 4];
        let idx = &self.indices[s..e];
        let val = &self.values[s..e];
        let mut t = 0;
        while t + 4 <= idx.len() {
            for k in 0..4 {
                acc[k] += val[t + k] * buf[idx[t + k] as usize];
            }
            t += 4;
        }
        let mut sum = acc.iter().map(|&a| a as f64).sum::<f64>();
        while t < idx.len() {
            sum += (val[t] * buf[idx[t] as usize]) as f64;
            t += 1;
        }
        sum
    }
}
