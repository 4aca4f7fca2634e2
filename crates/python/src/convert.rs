//! Numpy in and out: every array argument is converted to a float64 vector of the expected length,
//! and every result comes back as a new C-contiguous float64 array.

use nalgebra::DMatrix;
use numpy::ndarray::{Array2, ArrayView2};
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLikeDyn, PyArrayMethods, PyUntypedArrayMethods, ToPyArray};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;

use crate::errors::{shape_error, NonFiniteError};

/// Formats a shape as numpy prints it: `(3,)`, `(2, 3)`, `()`.
pub fn shape_string(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!("({})", shape.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", ")),
    }
}

/// Converts an array-like argument to a float64 vector of length `n` with finite entries.
///
/// # Errors
///
/// `TypeError` if it cannot be converted to float64 at all, `ShapeError` for a wrong number of
/// dimensions or a wrong length, `NonFiniteError` for NaN or infinity (first index reported).
pub fn vector(argument: &str, x: &Bound<'_, PyAny>, n: usize) -> PyResult<Vec<f64>> {
    let py = x.py();
    // the common case, a contiguous float64 array of the right length, copied straight out
    // (`to_vec` copies under the GIL and needs no borrow bookkeeping); anything else goes the
    // general way, which also names what is wrong
    if let Ok(a) = x.cast::<PyArray1<f64>>() {
        if a.len() == n {
            if let Ok(v) = a.to_vec() {
                return finite(py, argument, v);
            }
        }
    }
    let array = match x.extract::<PyArrayLikeDyn<'_, f64, AllowTypeChange>>() {
        Ok(a) => a,
        Err(e) => {
            let err = PyTypeError::new_err(format!("{argument} must be array-like with float64 entries: {}", e.value(py)));
            err.set_cause(py, Some(e));
            return Err(err);
        }
    };
    let shape = array.shape();
    if shape.len() != 1 || shape[0] != n {
        return Err(shape_error(py, argument, &shape_string(&[n]), &shape_string(shape)));
    }
    let v: Vec<f64> = match array.as_slice() {
        Ok(slice) => slice.to_vec(),
        Err(_) => array.as_array().iter().copied().collect(),
    };
    finite(py, argument, v)
}

/// `v` if all its entries are finite, else a `NonFiniteError` naming the first index.
fn finite(py: Python<'_>, argument: &str, v: Vec<f64>) -> PyResult<Vec<f64>> {
    if let Some(index) = v.iter().position(|x| !x.is_finite()) {
        return Err(non_finite_error(py, argument, &index.to_string(), pyo3::types::PyInt::new(py, index).into_any(), v[index]));
    }
    Ok(v)
}

/// The `NonFiniteError` for `value` at `index` of `argument` (`shown` is how the message writes
/// the index), with those three as attributes.
fn non_finite_error(py: Python<'_>, argument: &str, shown: &str, index: Bound<'_, PyAny>, value: f64) -> PyErr {
    let err = NonFiniteError::new_err(format!("{argument} contains a non-finite value at index {shown} ({value}); all entries must be finite"));
    let val = err.value(py);
    let _ = val.setattr("argument", argument);
    let _ = val.setattr("index", index);
    let _ = val.setattr("value", value);
    err
}

/// An argument given as one row `(n,)` or as a stack of rows `(N, n)`, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Rows {
    /// The entries, row after row.
    pub data: Vec<f64>,
    /// `None` for one row given as a 1-D array, `Some(N)` for a 2-D array of `N` rows.
    pub count: Option<usize>,
    /// Entries per row.
    pub width: usize,
}

impl Rows {
    /// Row `k` (`0` for a 1-D argument).
    pub fn row(&self, k: usize) -> &[f64] {
        &self.data[k * self.width..(k + 1) * self.width]
    }

    /// The number of rows (1 for a 1-D argument).
    pub fn len(&self) -> usize {
        self.count.unwrap_or(1)
    }

    /// Whether there are no rows (`(0, n)`).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Its shape as numpy prints it.
    pub fn shape(&self) -> String {
        match self.count {
            None => shape_string(&[self.width]),
            Some(m) => shape_string(&[m, self.width]),
        }
    }
}

/// Converts an array-like argument to rows of `n` finite float64 entries: a 1-D `(n,)` array is
/// one row (exactly as [`vector`]), a 2-D `(N, n)` array is `N` rows. With `like`, the argument
/// must have the shape of that earlier argument (all 1-D, or all `(N, n)` with one `N`).
///
/// # Errors
///
/// `TypeError` if it cannot be converted to float64; `ShapeError` naming the argument, the shape
/// expected (`(n,)`, `(N, n)` for a 2-D one of `N` rows, or the shape of `like`) and the actual
/// one; `NonFiniteError` for NaN or infinity, its `index` an `int` for a 1-D argument and
/// `(row, column)` for a 2-D one.
pub fn rows(argument: &str, x: &Bound<'_, PyAny>, n: usize, like: Option<&Rows>) -> PyResult<Rows> {
    let py = x.py();
    let array = match x.extract::<PyArrayLikeDyn<'_, f64, AllowTypeChange>>() {
        Ok(a) => a,
        Err(e) => {
            let err = PyTypeError::new_err(format!("{argument} must be array-like with float64 entries: {}", e.value(py)));
            err.set_cause(py, Some(e));
            return Err(err);
        }
    };
    let shape = array.shape().to_vec();
    let count = match (shape.as_slice(), like) {
        ([w], None) if *w == n => None,
        ([m, w], None) if *w == n => Some(*m),
        ([m, _], None) => return Err(shape_error(py, argument, &shape_string(&[*m, n]), &shape_string(&shape))),
        (_, None) => return Err(shape_error(py, argument, &shape_string(&[n]), &shape_string(&shape))),
        ([w], Some(l)) if *w == n && l.count.is_none() => None,
        ([m, w], Some(l)) if *w == n && l.count == Some(*m) => Some(*m),
        (_, Some(l)) => return Err(shape_error(py, argument, &l.shape(), &shape_string(&shape))),
    };
    let view = array.as_array();
    let data: Vec<f64> = match view.as_slice() {
        Some(s) => s.to_vec(),
        None => view.iter().copied().collect(),
    };
    if let Some(flat) = data.iter().position(|x| !x.is_finite()) {
        let value = data[flat];
        let (index, shown) = match count {
            None => (pyo3::types::PyInt::new(py, flat).into_any(), flat.to_string()),
            Some(_) => {
                let (r, c) = (flat / n.max(1), flat % n.max(1));
                ((r, c).into_pyobject(py)?.into_any(), format!("({r}, {c})"))
            }
        };
        return Err(non_finite_error(py, argument, &shown, index, value));
    }
    Ok(Rows { data, count, width: n })
}

/// A new C-contiguous float64 array of shape `shape` holding `data` (row-major; no copy).
///
/// # Errors
///
/// An internal error if `data` does not have the entries of `shape`.
pub fn array_out<'py>(py: Python<'py>, shape: &[usize], data: Vec<f64>) -> PyResult<Bound<'py, PyAny>> {
    let a = numpy::ndarray::ArrayD::from_shape_vec(numpy::ndarray::IxDyn(shape), data)
        .map_err(|e| crate::errors::AdaptarmError::new_err(format!("internal error: an output of shape {shape:?}: {e}")))?;
    Ok(a.into_pyarray(py).into_any())
}

/// A new 1-D float64 array holding `v`.
pub fn vector_out(py: Python<'_>, v: Vec<f64>) -> Bound<'_, PyArray1<f64>> {
    PyArray1::from_vec(py, v)
}

/// A new C-contiguous 2-D float64 array with the entries of `m`.
pub fn matrix_out<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    // nalgebra stores by columns, so the transpose's storage is `m` by rows; it is copied into
    // numpy's own buffer (cheaper than handing numpy a Rust allocation, which needs a Python object
    // to own it)
    let by_rows = m.transpose();
    match ArrayView2::from_shape((m.nrows(), m.ncols()), by_rows.as_slice()) {
        Ok(view) => view.to_pyarray(py),
        Err(_) => Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]).to_pyarray(py),
    }
}

#[cfg(test)]
mod tests {
    use super::shape_string;

    #[test]
    fn shapes_print_as_numpy_prints_them() {
        assert_eq!(shape_string(&[]), "()");
        assert_eq!(shape_string(&[7]), "(7,)");
        assert_eq!(shape_string(&[2, 3]), "(2, 3)");
    }
}
