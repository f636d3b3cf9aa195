//! numpy ↔ Rust slices. Inputs are borrowed without a copy when they are C-contiguous arrays of
//! the expected dtype (the Python layer converts other layouts first, saying so in its
//! docstrings); outputs move their `Vec` into the ndarray without a copy.

use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{Element, PyArrayDyn, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

use crate::errors::Failure;
use matrix::MatrixView;

/// A borrowed, read-only, C-contiguous input array.
pub struct In<'py, T: Element> {
    arr: PyReadonlyArrayDyn<'py, T>,
}

impl<'py, T: Element> In<'py, T> {
    /// Borrows `obj` as an array of `T` with `ndim` dimensions (any when `None`).
    pub fn new(obj: &Bound<'py, PyAny>, name: &str, ndim: Option<usize>) -> PyResult<Self> {
        let arr: PyReadonlyArrayDyn<'py, T> = obj.extract().map_err(|_| {
            let dtype = obj
                .getattr("dtype")
                .map(|d| d.to_string())
                .unwrap_or_else(|_| obj.get_type().to_string());
            let want = numpy::dtype::<T>(obj.py()).to_string();
            PyTypeError::new_err(format!(
                "{name} must be a numpy array of dtype {want}, got {dtype}"
            ))
        })?;
        if let Some(n) = ndim
            && arr.ndim() != n
        {
            return Err(PyValueError::new_err(format!(
                "{name} must be {n}-D, got shape {:?}",
                arr.shape()
            )));
        }
        if !arr.is_c_contiguous() {
            return Err(PyValueError::new_err(format!(
                "{name} must be C-contiguous (use numpy.ascontiguousarray)"
            )));
        }
        Ok(In { arr })
    }

    pub fn shape(&self) -> &[usize] {
        self.arr.shape()
    }

    pub fn slice(&self) -> &[T] {
        self.arr.as_slice().expect("checked C-contiguous")
    }

    /// A 2-D array's rows as a matrix view of its buffer (no copy). Fails only for zero
    /// columns, which no stage accepts.
    pub fn matrix(&self) -> PyResult<MatrixView<'_, T>> {
        let (rows, cols) = match self.shape() {
            [r, c] => (*r, *c),
            s => {
                return Err(PyValueError::new_err(format!(
                    "expected a 2-D array, got shape {s:?}"
                )));
            }
        };
        Ok(MatrixView::with_shape(self.slice(), rows, cols).map_err(Failure::from)?)
    }

    /// Checks that dimension `axis` has `n` entries.
    pub fn expect_dim(&self, name: &str, axis: usize, n: usize) -> PyResult<()> {
        if self.shape()[axis] != n {
            return Err(PyValueError::new_err(format!(
                "{name} must have {n} entries along axis {axis}, got shape {:?}",
                self.shape()
            )));
        }
        Ok(())
    }
}

/// `[f32; 3]`-style rows of an `n × N` array.
pub fn rows<T: Element + Copy + Default, const N: usize>(
    a: &In<'_, T>,
    name: &str,
) -> PyResult<Vec<[T; N]>> {
    a.expect_dim(name, 1, N)?;
    Ok(a.slice()
        .chunks_exact(N)
        .map(|c| {
            let mut r = [T::default(); N];
            r.copy_from_slice(c);
            r
        })
        .collect())
}

/// Moves `data` into a new ndarray of `shape`.
pub fn out<'py, T: Element>(
    py: Python<'py>,
    data: Vec<T>,
    shape: &[usize],
) -> PyResult<Bound<'py, PyArrayDyn<T>>> {
    let a = ArrayD::from_shape_vec(IxDyn(shape), data)
        .map_err(|e| PyValueError::new_err(format!("internal shape error: {e}")))?;
    Ok(PyArrayDyn::from_owned_array(py, a))
}

/// Flattens fixed-size rows and wraps them as an `n × N` ndarray.
pub fn out_rows<'py, T: Element + Copy, const N: usize>(
    py: Python<'py>,
    rows: &[[T; N]],
) -> PyResult<Bound<'py, PyArrayDyn<T>>> {
    out(
        py,
        rows.iter().flatten().copied().collect(),
        &[rows.len(), N],
    )
}
