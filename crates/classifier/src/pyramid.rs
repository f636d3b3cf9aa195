//! Spatial pyramid max pooling (paper eq. 4, after Yang et al.'s ScSPM).
//!
//! For a pyramid level with `L × L` cells, descriptor `i` at normalised crop position
//! `(x_i, y_i) ∈ [0,1]²` falls in cell `(⌊L·x_i⌋, ⌊L·y_i⌋)` (clamped to `L − 1`, so the
//! far edge belongs to the last cell). Each cell yields `r_j = max_i |w_ij|` over its
//! descriptors (0 for an empty cell). Cells are concatenated level by level, and within
//! a level row-major (`y` outer, `x` inner), giving `Σ L² · k` dimensions (21·k for
//! levels 1, 2, 4); the whole vector is then L2-normalised.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use matrix::MatrixView;

/// A borrowed n × k matrix of sparse codes (one row per descriptor).
#[derive(Clone, Copy, Debug)]
pub enum CodesView<'a> {
    /// Row-major dense codes, n rows of k (the shape was checked when the view was made).
    Dense(MatrixView<'a>),
    /// CSR codes: row `i` has atoms `indices[indptr[i]..indptr[i+1]]` (< k) with `values`.
    Csr {
        indptr: &'a [usize],
        indices: &'a [u32],
        values: &'a [f32],
        k: usize,
    },
}

impl<'a> From<MatrixView<'a>> for CodesView<'a> {
    fn from(x: MatrixView<'a>) -> Self {
        CodesView::Dense(x)
    }
}

/// Pyramid levels and normalisation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PyramidConfig {
    /// Cells per side of each pyramid level (paper / ScSPM: 1, 2, 4).
    pub levels: Vec<u32>,
    /// L2-normalise the pooled vector (ScSPM does).
    pub normalize: bool,
}

impl Default for PyramidConfig {
    fn default() -> Self {
        PyramidConfig {
            levels: vec![1, 2, 4],
            normalize: true,
        }
    }
}

impl PyramidConfig {
    /// Total cell count `Σ L²` (21 for the default levels).
    pub fn n_cells(&self) -> usize {
        self.levels.iter().map(|&l| (l * l) as usize).sum()
    }

    /// Length of the pooled vector for a codebook of `k` atoms.
    pub fn output_dim(&self, k: usize) -> usize {
        self.n_cells() * k
    }
}

/// Max-pools `|codes|` over the pyramid cells; returns `cfg.output_dim(k)` values.
pub fn spatial_pyramid_pool(
    codes: CodesView<'_>,
    positions: &[[f32; 2]],
    cfg: &PyramidConfig,
) -> Result<Vec<f32>> {
    let k = check_pool_input(codes, positions, cfg)?;
    // Cell offset (in units of k) of each descriptor at each level.
    let mut level_base = Vec::with_capacity(cfg.levels.len());
    let mut base = 0usize;
    for &l in &cfg.levels {
        level_base.push(base);
        base += (l * l) as usize;
    }
    let mut out = vec![0.0f32; base * k];
    let cell_of = |p: [f32; 2], l: u32| -> usize {
        let cx = ((p[0] * l as f32) as u32).min(l - 1);
        let cy = ((p[1] * l as f32) as u32).min(l - 1);
        (cy * l + cx) as usize
    };
    for (i, &p) in positions.iter().enumerate() {
        for (li, &l) in cfg.levels.iter().enumerate() {
            let off = (level_base[li] + cell_of(p, l)) * k;
            let cell = &mut out[off..off + k];
            match codes {
                CodesView::Dense(m) => max_abs_into(cell, i, m.row(i).iter().copied().enumerate())?,
                CodesView::Csr {
                    indptr,
                    indices,
                    values,
                    ..
                } => max_abs_into(
                    cell,
                    i,
                    (indptr[i]..indptr[i + 1]).map(|t| (indices[t] as usize, values[t])),
                )?,
            }
        }
    }
    if cfg.normalize {
        let norm = out
            .iter()
            .map(|v| (*v as f64) * (*v as f64))
            .sum::<f64>()
            .sqrt();
        if norm > 0.0 {
            let inv = 1.0 / norm;
            for v in &mut out {
                *v = (*v as f64 * inv) as f32;
            }
        }
    }
    Ok(out)
}

/// Checks the levels, the codes' structure and the positions (one per code row, inside the
/// crop); returns `k`.
fn check_pool_input(
    codes: CodesView<'_>,
    positions: &[[f32; 2]],
    cfg: &PyramidConfig,
) -> Result<usize> {
    if cfg.levels.is_empty() {
        return Err(Error::invalid(
            "levels",
            "[]",
            "a non-empty list of cells per side",
        ));
    }
    if let Some(&l) = cfg.levels.iter().find(|&&l| l == 0) {
        return Err(Error::invalid("levels", l, "≥ 1 cells per side"));
    }
    let (n, k) = match codes {
        CodesView::Dense(m) => (m.rows(), m.cols()),
        CodesView::Csr {
            indptr,
            indices,
            values,
            k,
        } => {
            if k == 0 {
                return Err(Error::invalid("k", k, "≥ 1"));
            }
            crate::data::FeatureMatrix::csr(indptr, indices, values, k)?;
            (indptr.len() - 1, k)
        }
    };
    if positions.len() != n {
        return Err(Error::DimensionMismatch {
            what: "positions vs. code rows",
            expected: n,
            got: positions.len(),
        });
    }
    for (i, p) in positions.iter().enumerate() {
        if !(0.0..=1.0).contains(&p[0]) || !(0.0..=1.0).contains(&p[1]) {
            return Err(Error::PositionOutOfCrop {
                index: i,
                x: p[0],
                y: p[1],
            });
        }
    }
    Ok(k)
}

/// `cell_j ← max(cell_j, |v|)` for the `(j, v)` of code row `i`; a non-finite code is an error.
#[inline]
fn max_abs_into(cell: &mut [f32], i: usize, row: impl Iterator<Item = (usize, f32)>) -> Result<()> {
    for (j, v) in row {
        if !v.is_finite() {
            return Err(Error::NonFinite {
                what: "codes",
                row: i,
                col: j,
                value: v as f64,
            });
        }
        let a = v.abs();
        if a > cell[j] {
            cell[j] = a;
        }
    }
    Ok(())
}
