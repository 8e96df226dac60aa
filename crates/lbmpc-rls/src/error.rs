//! Errors of the RLS crate.

use alloc::borrow::ToOwned;
use alloc::format;
use alloc::string::{String, ToString};

/// Everything that can be wrong with estimator settings, an initial estimate
/// or a sample.
///
/// Every variant names the offending quantity so a caller can print it as is.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RlsError {
    /// A scalar parameter is outside its admissible range.
    #[error("{name} = {value} is invalid: {reason}")]
    Invalid {
        /// The parameter, e.g. `"psi"`.
        name: String,
        /// Its value.
        value: f64,
        /// What it must satisfy.
        reason: String,
    },
    /// A matrix has the wrong shape.
    #[error("{what} has shape {got}, expected {expected}")]
    Shape {
        /// The quantity, e.g. `"theta0"`.
        what: String,
        /// The shape that was required, e.g. `"2×4"`.
        expected: String,
        /// The shape that was given.
        got: String,
    },
    /// A vector has the wrong length.
    #[error("{what} has length {got}, expected {expected}")]
    Length {
        /// The quantity, e.g. `"x_next"`.
        what: String,
        /// The required length.
        expected: usize,
        /// The given length.
        got: usize,
    },
    /// A matrix or vector entry is NaN or infinite.
    #[error("{what}[{index}] = {value} is not finite")]
    NonFinite {
        /// The quantity.
        what: String,
        /// The entry, `"i"` for vectors or `"i,j"` for matrices.
        index: String,
        /// The bad value.
        value: f64,
    },
    /// A finite sample is so large that adding it would make the estimator
    /// state overflow; the state was left unchanged.
    #[error("the sample makes {what} non-finite (overflow); the estimator state was left unchanged")]
    Overflow {
        /// The state quantity that would overflow, e.g. `"the Gram matrix"`.
        what: String,
    },
    /// The regularized Gram matrix Σ z zᵀ + ψI failed its Cholesky
    /// factorization (only possible when ψ is negligible against the data
    /// scale, i.e. its condition number exceeds 1/ε).
    #[error("the regularized Gram matrix is not numerically positive definite (psi = {psi})")]
    NotPositiveDefinite {
        /// The regularization ψ that was used.
        psi: f64,
    },
}

/// Result with [`RlsError`].
pub type Result<T> = core::result::Result<T, RlsError>;

impl RlsError {
    pub(crate) fn invalid(name: &str, value: f64, reason: &str) -> Self {
        Self::Invalid { name: name.to_owned(), value, reason: reason.to_owned() }
    }
}

/// Errors unless `v` has length `len`.
pub(crate) fn check_len(what: &str, v: &[f64], len: usize) -> Result<()> {
    if v.len() != len {
        return Err(RlsError::Length { what: what.to_owned(), expected: len, got: v.len() });
    }
    Ok(())
}

/// Errors on the first non-finite entry of `v`.
pub(crate) fn check_finite_vec(what: &str, v: &[f64]) -> Result<()> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(RlsError::NonFinite { what: what.to_owned(), index: i.to_string(), value: v[i] }),
        None => Ok(()),
    }
}

/// Errors on the first non-finite entry of `m` (column by column).
pub(crate) fn check_finite_mat(what: &str, m: faer::MatRef<'_, f64>) -> Result<()> {
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            let value = m[(i, j)];
            if !value.is_finite() {
                return Err(RlsError::NonFinite { what: what.to_owned(), index: format!("{i},{j}"), value });
            }
        }
    }
    Ok(())
}

/// Errors unless `m` is `nrows × ncols`.
pub(crate) fn check_shape(what: &str, m: faer::MatRef<'_, f64>, nrows: usize, ncols: usize) -> Result<()> {
    if m.nrows() != nrows || m.ncols() != ncols {
        return Err(RlsError::Shape {
            what: what.to_owned(),
            expected: format!("{nrows}×{ncols}"),
            got: format!("{}×{}", m.nrows(), m.ncols()),
        });
    }
    Ok(())
}
