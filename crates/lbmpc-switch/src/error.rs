//! Errors of the switching controller.

use lbmpc_mpc::MpcError;
use lbmpc_plant::PlantError;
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
    /// A configuration matrix has the wrong shape for the others (e.g. `b0`
    /// against `a0`, `r` against κm).
    #[error("{what} has shape {got}, expected {expected}")]
    Shape {
        /// The quantity, e.g. `"b0"` or `"x"`.
        what: &'static str,
        /// The required shape, e.g. `"2×2"` or `"length 2"`.
        expected: String,
        /// The given shape.
        got: String,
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
    /// A vector of the wrong length or a non-finite entry (the shared
    /// checks of `lbmpc-plant`; `what` names the argument or key).
    #[error(transparent)]
    Plant(#[from] PlantError),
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
