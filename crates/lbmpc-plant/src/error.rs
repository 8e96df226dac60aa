//! Errors of the plant crate.

use alloc::borrow::ToOwned;
use alloc::string::String;

/// Everything that can be wrong with a plant, a noise model or a lifting request.
///
/// Every variant names the offending quantity so a caller can print it as is.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// A matrix or vector has the wrong shape.
    #[error("{what} has shape {got}, expected {expected}")]
    Shape {
        /// The quantity, e.g. `"B"` or `"u"`.
        what: String,
        /// The shape that was required, e.g. `"2×2"`.
        expected: String,
        /// The shape that was given.
        got: String,
    },
    /// A vector has the wrong length.
    #[error("{what} has length {got}, expected {expected}")]
    Length {
        /// The quantity, e.g. `"x"`.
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
    /// A scalar parameter is outside its admissible range.
    #[error("{name} = {value} is invalid: {reason}")]
    Invalid {
        /// The parameter, e.g. `"kappa"`.
        name: String,
        /// Its value.
        value: f64,
        /// What it must satisfy.
        reason: String,
    },
    /// A matrix that must be symmetric positive definite is not.
    #[error("{what} is not symmetric positive definite: {reason}")]
    NotPositiveDefinite {
        /// The quantity, e.g. `"R"`.
        what: String,
        /// Why (the asymmetric pair or the smallest eigenvalue).
        reason: String,
    },
}

/// Result with [`PlantError`].
pub type Result<T> = core::result::Result<T, PlantError>;

impl PlantError {
    pub(crate) fn invalid(name: &str, value: f64, reason: &str) -> Self {
        Self::Invalid { name: name.to_owned(), value, reason: reason.to_owned() }
    }
}
