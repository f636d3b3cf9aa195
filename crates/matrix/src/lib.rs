//! A borrowed row-major matrix: the one shape in which drape's stages take a set of vectors —
//! descriptors to code or to learn a codebook from, pooled features to fit or score an SVM on.
//!
//! A [`MatrixView`] of `rows × cols` values borrows a slice `data` with `data.len() = rows ·
//! cols`; row `i` is `data[i·cols .. (i+1)·cols]`. This is NumPy's C order, so a
//! `numpy.ndarray` of shape `(rows, cols)` is viewed without a copy, and the stages keep
//! their contiguous rows (the Lasso and SVM inner loops stream one row at a time). The shape
//! is checked once, where the view is made, so a function that takes a view cannot be handed
//! a partial row, and a caller cannot state a row count that disagrees with the data.
//!
//! ```
//! use matrix::MatrixView;
//! let x = [1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0];
//! let m = MatrixView::new(&x, 3).unwrap();
//! assert_eq!((m.rows(), m.cols()), (2, 3));
//! assert_eq!(m.row(1), &[4.0, 5.0, 6.0]);
//! assert!(MatrixView::new(&x, 4).is_err());
//! ```

pub mod estimator;
pub mod simd;

/// Why a slice is not a matrix of the asked shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum ShapeError {
    #[error("a matrix needs cols ≥ 1 (got 0)")]
    NoColumns,
    #[error("{len} values are not whole rows of {cols}")]
    PartialRow { len: usize, cols: usize },
    #[error("{len} values are not {rows} rows of {cols}")]
    Shape {
        len: usize,
        rows: usize,
        cols: usize,
    },
}

/// A borrowed `rows × cols` row-major matrix (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MatrixView<'a, T = f32> {
    data: &'a [T],
    rows: usize,
    cols: usize,
}

impl<'a, T> MatrixView<'a, T> {
    /// Rows of `cols` values each; `data.len()` must be a multiple of `cols` (0 rows allowed:
    /// the stages say themselves when they need at least one).
    pub fn new(data: &'a [T], cols: usize) -> Result<Self, ShapeError> {
        if cols == 0 {
            return Err(ShapeError::NoColumns);
        }
        if !data.len().is_multiple_of(cols) {
            return Err(ShapeError::PartialRow {
                len: data.len(),
                cols,
            });
        }
        Ok(Self {
            data,
            rows: data.len() / cols,
            cols,
        })
    }

    /// Exactly `rows × cols` values.
    pub fn with_shape(data: &'a [T], rows: usize, cols: usize) -> Result<Self, ShapeError> {
        if cols == 0 {
            return Err(ShapeError::NoColumns);
        }
        if rows.checked_mul(cols) != Some(data.len()) {
            return Err(ShapeError::Shape {
                len: data.len(),
                rows,
                cols,
            });
        }
        Ok(Self { data, rows, cols })
    }

    pub fn rows(&self) -> usize {
        self.rows
    }

    pub fn cols(&self) -> usize {
        self.cols
    }

    pub fn is_empty(&self) -> bool {
        self.rows == 0
    }

    /// All values, row after row.
    pub fn as_slice(&self) -> &'a [T] {
        self.data
    }

    /// Row `i` (panics past the last row, as slice indexing does).
    pub fn row(&self, i: usize) -> &'a [T] {
        &self.data[i * self.cols..(i + 1) * self.cols]
    }

    /// The rows in order.
    pub fn iter_rows(&self) -> std::slice::ChunksExact<'a, T> {
        self.data.chunks_exact(self.cols)
    }

    /// Rows `start..end` as a view of their own.
    pub fn slice_rows(&self, start: usize, end: usize) -> Self {
        Self {
            data: &self.data[start * self.cols..end * self.cols],
            rows: end - start,
            cols: self.cols,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_are_checked_once_and_rows_borrowed() {
        let x: Vec<f32> = (0..12).map(|v| v as f32).collect();
        let m = MatrixView::new(&x, 4).unwrap();
        assert_eq!((m.rows(), m.cols(), m.is_empty()), (3, 4, false));
        assert_eq!(m.row(2), &[8.0, 9.0, 10.0, 11.0]);
        assert_eq!(m.iter_rows().count(), 3);
        assert_eq!(m.slice_rows(1, 3).row(0), &[4.0, 5.0, 6.0, 7.0]);
        assert_eq!(m.as_slice().as_ptr(), x.as_ptr());
        assert_eq!(MatrixView::with_shape(&x, 2, 6).unwrap().row(1)[0], 6.0);
        assert_eq!(
            MatrixView::new(&x, 5),
            Err(ShapeError::PartialRow { len: 12, cols: 5 })
        );
        assert_eq!(MatrixView::new(&x, 0), Err(ShapeError::NoColumns));
        assert_eq!(
            MatrixView::with_shape(&x, 2, 5).unwrap_err().to_string(),
            "12 values are not 2 rows of 5"
        );
        assert!(MatrixView::<f32>::new(&[], 3).unwrap().is_empty());
        assert!(MatrixView::with_shape(&x, usize::MAX, 2).is_err());
    }
}
