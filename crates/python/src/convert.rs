//! Numpy in and out: every array argument is converted to a float64 vector of the expected length,
//! and every result comes back as a new C-contiguous float64 array.

use nalgebra::DMatrix;
use numpy::ndarray::{Array2, ArrayView2};
use numpy::{AllowTypeChange, PyArray1, PyArray2, PyArrayLikeDyn, PyArrayMethods, PyUntypedArrayMethods, ToPyArray};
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
        let value = v[index];
        let err = NonFiniteError::new_err(format!(
            "{argument} contains a non-finite value at index {index} ({value}); all entries must be finite"
        ));
        let val = err.value(py);
        let _ = val.setattr("argument", argument);
        let _ = val.setattr("index", index);
        let _ = val.setattr("value", value);
        return Err(err);
    }
    Ok(v)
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
