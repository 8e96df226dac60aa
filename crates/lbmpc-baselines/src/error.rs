//! Errors of the baseline controllers and of the DARE solver.

use lbmpc_mpc::MpcError;
use lbmpc_plant::InputError;
use lbmpc_rls::RlsError;

/// Why the DARE solver refused to return a gain.
///
/// A refusal is the honest answer for an estimate (Â, B̂) that has no
/// stabilizing solution — e.g. the paper's initial guess Â₀ = I, B̂₀ = 0 —
/// instead of a gain that does not stabilize even the estimated model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DareError {
    /// A matrix has the wrong shape: the shared [`InputError`] of
    /// `lbmpc-plant`.
    #[error(transparent)]
    Input(#[from] InputError),
    /// A matrix entry is not finite, or a weight is not symmetric or not
    /// (semi-)definite as the DARE needs: Q positive semi-definite, R
    /// positive definite (e.g. `R: must be positive definite`).
    #[error("{what}: {reason}")]
    Matrix {
        /// The quantity (`"A"`, `"B"`, `"Q"`, `"R"`).
        what: &'static str,
        /// What it must satisfy.
        reason: String,
    },
    /// (A, B) has no stabilizing DARE solution for these weights: the
    /// doubling iteration diverged or did not converge, or its limit does not
    /// make A − BK Schur stable.
    #[error("no stabilizing DARE solution: {reason}")]
    NotStabilizable {
        /// What was observed (divergence, iterations, spectral radius).
        reason: String,
    },
}

/// Everything that can be wrong with a baseline's settings or a call.
/// Every variant names the offending quantity.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BaselineError {
    /// A bad setting, shape, vector or call, as the shared [`InputError`]
    /// of `lbmpc-plant`, exactly as in `lbmpc-switch` (its `what`
    /// names the setting or argument): a scalar setting out of range, e.g.
    /// `c` or `lqr_every` ([`InputError::Invalid`]), a matrix of the wrong
    /// shape, e.g. `lqr_q` ([`InputError::Shape`]), a vector of the wrong
    /// length or a non-finite entry ([`InputError::Length`],
    /// [`InputError::NonFinite`]), or `input` and `observe` out of order —
    /// they must alternate, starting with `input` ([`InputError::Order`]).
    #[error(transparent)]
    Input(#[from] InputError),
    /// Bad LQR weights (a DARE refusal during a run is counted, not an error).
    #[error(transparent)]
    Dare(#[from] DareError),
    /// Bad MPC data from `lbmpc-mpc`.
    #[error(transparent)]
    Mpc(#[from] MpcError),
    /// Bad estimator settings or sample from `lbmpc-rls`.
    #[error(transparent)]
    Rls(#[from] RlsError),
}

impl BaselineError {
    /// Whether this error of a baseline's `input`/`observe` is a numerical
    /// breakdown of the closed loop rather than a misuse (the rule of
    /// `lbmpc-switch`: [`InputError::is_numerical`], and every DARE, MPC and
    /// estimator error).
    pub fn is_numerical(&self) -> bool {
        match self {
            Self::Input(e) => e.is_numerical(),
            Self::Dare(_) | Self::Mpc(_) | Self::Rls(_) => true,
        }
    }

    /// The [`PolicyError`](lbmpc_plant::PolicyError) of the policy `policy`
    /// for this error.
    pub fn to_policy_error(&self, policy: &str) -> lbmpc_plant::PolicyError {
        use lbmpc_plant::{PolicyError, PolicyFailure};
        let failure = if self.is_numerical() { PolicyFailure::Numerical } else { PolicyFailure::Misuse };
        PolicyError::with(policy, failure, self)
    }
}

/// Result with [`BaselineError`].
pub type Result<T> = std::result::Result<T, BaselineError>;
