//! Errors of the RLS crate.

use alloc::string::String;
use lbmpc_plant::InputError;

/// Everything that can be wrong with estimator settings, an initial estimate
/// or a sample.
///
/// Every variant names the offending quantity so a caller can print it as is.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RlsError {
    /// A setting out of range (e.g. `psi`), a matrix or vector of the wrong
    /// shape, or a non-finite entry: the shared [`InputError`] of
    /// `lbmpc-plant`.
    #[error(transparent)]
    Input(#[from] InputError),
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
    /// [`InputError::Invalid`], wrapped.
    pub(crate) fn invalid(what: &str, value: f64, reason: &str) -> Self {
        InputError::invalid(what, value, reason).into()
    }
}
