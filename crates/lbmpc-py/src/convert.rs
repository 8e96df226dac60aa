//! numpy ↔ Rust conversion. Arrays in are float64 (anything else, lists
//! included, is converted by numpy first); arrays out are fresh float64
//! numpy arrays. Shape errors name the argument and the expected shape.

use faer::{Mat, MatRef};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::errors::value_error;

/// A numpy array of `obj` as float64 (no copy if it already is one).
fn as_f64_array<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    let py = obj.py();
    let np = py.import("numpy")?;
    np.call_method1("asarray", (obj, "float64"))
        .map_err(|e| value_error(format!("{name}: cannot convert to a float64 array: {e}")))
}

fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        s => format!("({})", s.iter().map(ToString::to_string).collect::<Vec<_>>().join(", ")),
    }
}

fn check_finite(name: &str, shape: &[usize], values: &[f64]) -> PyResult<()> {
    if let Some(k) = values.iter().position(|v| !v.is_finite()) {
        let index = match shape {
            [_, cols] => format!("[{}, {}]", k / cols, k % cols),
            _ => format!("[{k}]"),
        };
        return Err(value_error(format!("{name}{index} = {}: must be finite", values[k])));
    }
    Ok(())
}

/// Copies a 1-d array of length `len` (if given) into `out`, checking
/// shape and finiteness. The fast path (a float64 numpy array) does not
/// allocate.
pub fn read_vec_into(obj: &Bound<'_, PyAny>, name: &str, out: &mut Vec<f64>, len: Option<usize>) -> PyResult<()> {
    let fast = obj.extract::<PyReadonlyArray1<'_, f64>>();
    let owned;
    let array = match fast {
        Ok(a) => a,
        Err(_) => {
            owned = as_f64_array(obj, name)?;
            let ndim: usize = owned.getattr("ndim")?.extract()?;
            if ndim != 1 {
                let shape: Vec<usize> = owned.getattr("shape")?.extract()?;
                let expected = len.map_or("(n,)".to_owned(), |l| format!("({l},)"));
                return Err(value_error(format!("{name}: expected shape {expected}, got {}", shape_text(&shape))));
            }
            owned.extract::<PyReadonlyArray1<'_, f64>>()?
        }
    };
    let n = array.len();
    if let Some(l) = len {
        if n != l {
            return Err(value_error(format!("{name}: expected shape ({l},), got ({n},)")));
        }
    }
    out.clear();
    match array.as_slice() {
        Ok(s) => out.extend_from_slice(s),
        Err(_) => out.extend(array.as_array().iter().copied()),
    }
    check_finite(name, &[n], out)
}

/// A 1-d array as a `Vec`.
pub fn read_vec(obj: &Bound<'_, PyAny>, name: &str, len: Option<usize>) -> PyResult<Vec<f64>> {
    let mut v = Vec::new();
    read_vec_into(obj, name, &mut v, len)?;
    Ok(v)
}

/// A 2-d array as a faer matrix, of shape `(rows, cols)` where given.
pub fn read_mat(obj: &Bound<'_, PyAny>, name: &str, rows: Option<usize>, cols: Option<usize>) -> PyResult<Mat<f64>> {
    let array = as_f64_array(obj, name)?;
    let shape: Vec<usize> = array.getattr("shape")?.extract()?;
    let expected = || {
        let r = rows.map_or("r".to_owned(), |r| r.to_string());
        let c = cols.map_or("c".to_owned(), |c| c.to_string());
        format!("({r}, {c})")
    };
    let [r, c] = shape[..] else {
        return Err(value_error(format!(
            "{name}: expected a 2-d array of shape {}, got shape {}",
            expected(),
            shape_text(&shape)
        )));
    };
    if rows.is_some_and(|x| x != r) || cols.is_some_and(|x| x != c) || r == 0 || c == 0 {
        return Err(value_error(format!("{name}: expected shape {}, got {}", expected(), shape_text(&shape))));
    }
    let array = array.cast_into::<PyArray2<f64>>().map_err(|e| value_error(format!("{name}: {e}")))?;
    let view = array.readonly();
    let view = view.as_array();
    let m = Mat::from_fn(r, c, |i, j| view[(i, j)]);
    let flat: Vec<f64> = view.iter().copied().collect();
    check_finite(name, &[r, c], &flat)?;
    Ok(m)
}

/// A fresh 1-d numpy array.
pub fn vec_out<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// A fresh 2-d numpy array of a faer matrix.
pub fn mat_out<'py>(py: Python<'py>, m: MatRef<'_, f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (r, c) = (m.nrows(), m.ncols());
    let flat: Vec<f64> = (0..r).flat_map(|i| (0..c).map(move |j| m[(i, j)])).collect();
    PyArray1::from_vec(py, flat).reshape([r, c])
}

/// A fresh 2-d numpy array of row-major `data` with `cols` columns.
pub fn rows_out(py: Python<'_>, data: Vec<f64>, cols: usize) -> PyResult<Bound<'_, PyArray2<f64>>> {
    let rows = data.len().checked_div(cols).unwrap_or(0);
    PyArray1::from_vec(py, data).reshape([rows, cols])
}
