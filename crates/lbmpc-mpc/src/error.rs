//! Errors of the MPC crate.

use alloc::string::String;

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
    /// The input weight R is not symmetric positive definite.
    #[error("R is not symmetric positive definite: {reason}")]
    NotSpd {
        /// Why (asymmetry or a non-positive pivot).
        reason: String,
    },
}

/// Result with [`MpcError`].
pub type Result<T> = core::result::Result<T, MpcError>;

pub(crate) fn invalid(name: &'static str, value: f64, reason: &'static str) -> MpcError {
    MpcError::Invalid { name, value, reason }
}
