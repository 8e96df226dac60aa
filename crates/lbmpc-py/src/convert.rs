//! numpy ↔ Rust conversion. Arrays in are float64 (anything else, lists
//! included, is converted by numpy first); arrays out are fresh float64
//! numpy arrays. Shape errors name the argument and the expected shape.

use faer::{Mat, MatRef};
use lbmpc_sim::limits::Limit;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::exceptions::PyOverflowError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyInt};

use crate::errors::value_error;

/// A numpy array of `obj` as float64 (no copy if it already is one).
/// Complex values are refused rather than silently made real.
fn as_f64_array<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    let py = obj.py();
    let np = py.import("numpy")?;
    if np.call_method1("iscomplexobj", (obj,)).and_then(|c| c.is_truthy()).unwrap_or(false) {
        return Err(value_error(format!("{name}: complex values are not accepted, the model is real")));
    }
    np.call_method1("asarray", (obj, "float64"))
        .map_err(|e| value_error(format!("{name}: cannot convert to a float64 array: {e}")))
}

/// An integer argument as given from Python: any `int` (or object with
/// `__index__`, such as numpy integers) is taken, whatever its size, and
/// anything else is kept as its `repr`, so that the range check of
/// [`IntArg::check`] reports a bad value as a `ValueError` naming the
/// argument and its range, never as an `OverflowError` or a bare
/// `TypeError` of the conversion.
#[derive(Debug, Clone)]
pub enum IntArg {
    /// An integer that fits i128.
    Int(i128),
    /// An integer beyond i128, as its decimal text.
    Huge(String),
    /// Not an integer (a float, a bool, a string, …): its repr.
    NotInt(String),
}

impl<'a, 'py> FromPyObject<'a, 'py> for IntArg {
    type Error = PyErr;

    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let repr = || obj.repr().map_or_else(|_| "?".to_owned(), |r| r.to_string());
        // bool is an int subclass in Python; `episodes=True` is a mistake.
        if obj.is_instance_of::<PyBool>() {
            return Ok(Self::NotInt(repr()));
        }
        let index = if obj.is_instance_of::<PyInt>() {
            obj.to_owned()
        } else {
            match obj.py().import("operator")?.call_method1("index", (obj,)) {
                Ok(i) => i,
                Err(_) => return Ok(Self::NotInt(repr())),
            }
        };
        match index.extract::<i128>() {
            Ok(v) => Ok(Self::Int(v)),
            Err(e) if e.is_instance_of::<PyOverflowError>(obj.py()) => Ok(Self::Huge(index.str()?.to_string())),
            Err(e) => Err(e),
        }
    }
}

impl From<u64> for IntArg {
    fn from(v: u64) -> Self {
        Self::Int(v.into())
    }
}

impl IntArg {
    /// The value if it is an integer within `limit`, else a `ValueError`
    /// `NAME = VALUE: must be an integer in MIN..=MAX`.
    pub fn check(&self, name: &str, limit: Limit) -> PyResult<u64> {
        match self {
            Self::Int(v) => limit.check(name, *v).map_err(|e| value_error(e.to_string())),
            Self::Huge(text) => Err(value_error(limit.error(name, text).to_string())),
            Self::NotInt(repr) => {
                Err(value_error(format!("{name} = {repr}: must be an integer in {}..={}", limit.min, limit.max)))
            }
        }
    }

    /// [`IntArg::check`] as a `usize`.
    pub fn check_usize(&self, name: &str, limit: Limit) -> PyResult<usize> {
        let v = self.check(name, limit)?;
        usize::try_from(v).map_err(|_| value_error(limit.error(name, v).to_string()))
    }
}

/// [`IntArg::check`] of an optional argument.
pub fn opt_u64(arg: Option<&IntArg>, name: &str, limit: Limit) -> PyResult<Option<u64>> {
    arg.map(|a| a.check(name, limit)).transpose()
}

/// [`IntArg::check_usize`] of an optional argument.
pub fn opt_usize(arg: Option<&IntArg>, name: &str, limit: Limit) -> PyResult<Option<usize>> {
    arg.map(|a| a.check_usize(name, limit)).transpose()
}

/// Refuses a state dimension n or input dimension m outside
/// [`lbmpc_sim::limits::DIMENSION`], naming the array it comes from.
pub fn check_dim(name: &str, what: &str, value: usize) -> PyResult<()> {
    let limit = lbmpc_sim::limits::DIMENSION;
    if limit.contains(value as u64) {
        Ok(())
    } else {
        Err(value_error(format!("{name}: {what} = {value}: must be in {}..={}", limit.min, limit.max)))
    }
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
            owned = column_as_vector(as_f64_array(obj, name)?)?;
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

/// A column (k, 1) array as its k-vector (do-mpc and python-control write
/// vectors so); any other array as it is.
fn column_as_vector(array: Bound<'_, PyAny>) -> PyResult<Bound<'_, PyAny>> {
    let shape: Vec<usize> = array.getattr("shape")?.extract()?;
    if let [_, 1] = shape[..] { array.call_method1("reshape", (-1,)) } else { Ok(array) }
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
