//! Errors of the deadbeat crate.

use lbmpc_plant::InputError;

/// Bad input to the deadbeat law.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DeadbeatError {
    /// The model (Â, B̂, κ) or a vector is malformed: the shared
    /// [`InputError`] of `lbmpc-plant`.
    #[error(transparent)]
    Input(#[from] InputError),
    /// The saturation radius is not a positive finite number.
    #[error("saturation radius r = {0} is invalid: must be finite and > 0 (r = u_max − C)")]
    Radius(f64),
}

/// Result with [`DeadbeatError`].
pub type Result<T> = core::result::Result<T, DeadbeatError>;
