//! Errors of the MPC crate.

use lbmpc_deadbeat::DeadbeatError;
use lbmpc_plant::InputError;

/// Bad input to the MPC problem or solvers. Non-convergence is *not* an
/// error: it is a [`SolveStatus`](crate::SolveStatus) in the returned info.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MpcError {
    /// A scalar parameter out of range (e.g. `horizon`), a malformed model
    /// or vector (shape, non-finite entry), or an R that is not symmetric
    /// positive definite: the shared [`InputError`] of `lbmpc-plant`.
    #[error(transparent)]
    Input(#[from] InputError),
    /// Bad deadbeat data (radius).
    #[error(transparent)]
    Deadbeat(#[from] DeadbeatError),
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

/// [`InputError::Invalid`], wrapped.
pub(crate) fn invalid(what: &'static str, value: f64, reason: &'static str) -> MpcError {
    InputError::invalid(what, value, reason).into()
}
