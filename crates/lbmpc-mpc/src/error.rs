//! Errors of the MPC crate.

use lbmpc_deadbeat::DeadbeatError;
use lbmpc_plant::PlantError;

/// Bad input to the MPC problem or solvers. Non-convergence is *not* an
/// error: it is a [`SolveStatus`](crate::SolveStatus) in the returned info.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MpcError {
    /// Malformed model or vector (shape, non-finite entry).
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// Bad deadbeat data (radius).
    #[error(transparent)]
    Deadbeat(#[from] DeadbeatError),
    /// A scalar parameter is out of range.
    #[error("{name} = {value} is invalid: {reason}")]
    Invalid {
        /// The parameter, e.g. `"horizon"`.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must satisfy.
        reason: &'static str,
    },
    /// The chosen solver is not compiled in (e.g. `SolverKind::Clarabel`
    /// without the `clarabel` feature of lbmpc-mpc).
    #[error("the {solver} solver is not available: lbmpc-mpc was built without its `{feature}` feature")]
    SolverUnavailable {
        /// The solver that was asked for, e.g. `"clarabel"`.
        solver: &'static str,
        /// The cargo feature that provides it.
        feature: &'static str,
    },
}

/// Result with [`MpcError`].
pub type Result<T> = core::result::Result<T, MpcError>;

pub(crate) fn invalid(name: &'static str, value: f64, reason: &'static str) -> MpcError {
    MpcError::Invalid { name, value, reason }
}
