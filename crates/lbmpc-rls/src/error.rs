//! Errors of the RLS crate.

use alloc::borrow::ToOwned;
use alloc::string::String;
use lbmpc_plant::PlantError;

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
    /// A matrix or vector has the wrong shape, or an entry is not finite
    /// (the shared checks of `lbmpc-plant`).
    #[error(transparent)]
    Plant(#[from] PlantError),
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
