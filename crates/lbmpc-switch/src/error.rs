//! Errors of the switching controller.

use lbmpc_mpc::MpcError;
use lbmpc_rls::RlsError;

/// Everything that can be wrong with a controller configuration or a call.
///
/// Every variant names the offending quantity (the config key where there is
/// one: `u_max`, `c`, `c_mpc`, `c_db`, `c3`, `kappa`, `horizon`, `q`, `a0`,
/// `b0`, `r`) so a caller can print it as is. Solver non-convergence is *not*
/// an error: it is a fallback recorded in the [`Decision`](crate::Decision).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SwitchError {
    /// A scalar parameter is outside its admissible range.
    #[error("{name} = {value} is invalid: {reason}")]
    Invalid {
        /// The config key, e.g. `"c_db"`.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must satisfy.
        reason: String,
    },
    /// A matrix or vector has the wrong shape.
    #[error("{what} has shape {got}, expected {expected}")]
    Shape {
        /// The quantity, e.g. `"b0"` or `"x"`.
        what: &'static str,
        /// The required shape, e.g. `"2×2"` or `"length 2"`.
        expected: String,
        /// The given shape.
        got: String,
    },
    /// A matrix or vector entry is NaN or infinite.
    #[error("{what}[{index}] = {value} is not finite")]
    NonFinite {
        /// The quantity, e.g. `"x"`.
        what: &'static str,
        /// The entry, `"i"` for vectors or `"i,j"` for matrices.
        index: String,
        /// The bad value.
        value: f64,
    },
    /// [`Controller::input`](crate::Controller::input) and
    /// [`Controller::observe`](crate::Controller::observe) must alternate,
    /// starting with `input`.
    #[error("{call}() called out of order: {reason}")]
    Order {
        /// The call that was refused.
        call: &'static str,
        /// What was expected instead.
        reason: &'static str,
    },
    /// Bad MPC data (R not symmetric positive definite, …) from `lbmpc-mpc`.
    #[error(transparent)]
    Mpc(#[from] MpcError),
    /// Bad estimator settings or sample from `lbmpc-rls`.
    #[error(transparent)]
    Rls(#[from] RlsError),
}

/// Result with [`SwitchError`].
pub type Result<T> = std::result::Result<T, SwitchError>;

pub(crate) fn invalid(name: &'static str, value: f64, reason: impl Into<String>) -> SwitchError {
    SwitchError::Invalid { name, value, reason: reason.into() }
}

pub(crate) fn check_len(what: &'static str, v: &[f64], len: usize) -> Result<()> {
    if v.len() != len {
        return Err(SwitchError::Shape { what, expected: format!("length {len}"), got: format!("length {}", v.len()) });
    }
    Ok(())
}

pub(crate) fn check_finite_vec(what: &'static str, v: &[f64]) -> Result<()> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(SwitchError::NonFinite { what, index: i.to_string(), value: v[i] }),
        None => Ok(()),
    }
}

pub(crate) fn check_mat(what: &'static str, m: faer::MatRef<'_, f64>, nrows: usize, ncols: usize) -> Result<()> {
    if m.nrows() != nrows || m.ncols() != ncols {
        return Err(SwitchError::Shape {
            what,
            expected: format!("{nrows}×{ncols}"),
            got: format!("{}×{}", m.nrows(), m.ncols()),
        });
    }
    for j in 0..ncols {
        for i in 0..nrows {
            let value = m[(i, j)];
            if !value.is_finite() {
                return Err(SwitchError::NonFinite { what, index: format!("{i},{j}"), value });
            }
        }
    }
    Ok(())
}
