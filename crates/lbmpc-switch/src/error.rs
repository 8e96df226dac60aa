//! Errors of the switching controller.

use lbmpc_mpc::MpcError;
use lbmpc_plant::InputError;
use lbmpc_rls::RlsError;

/// Everything that can be wrong with a controller configuration or a call.
///
/// Every variant names the offending quantity (the config key where there is
/// one: `u_max`, `c`, `c_mpc`, `c_db`, `c3`, `kappa`, `horizon`, `q`, `a0`,
/// `b0`, `r`) so a caller can print it as is. Solver non-convergence is *not*
/// an error: it is a fallback recorded in the [`Decision`](crate::Decision).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SwitchError {
    /// A bad setting, shape, vector or call, as the shared
    /// [`InputError`] of `lbmpc-plant` (its `what` names the key or
    /// argument): a scalar setting out of range
    /// ([`InputError::Invalid`]), a configuration matrix of the wrong shape
    /// for the others, e.g. `b0` against `a0`, `r` against κm
    /// ([`InputError::Shape`]), a vector of the wrong length or a non-finite
    /// entry ([`InputError::Length`], [`InputError::NonFinite`]), or
    /// [`Controller::input`](crate::Controller::input) and
    /// [`Controller::observe`](crate::Controller::observe) out of order —
    /// they must alternate, starting with `input` ([`InputError::Order`]).
    #[error(transparent)]
    Input(#[from] InputError),
    /// Bad MPC data (R not symmetric positive definite, …) from `lbmpc-mpc`.
    #[error(transparent)]
    Mpc(#[from] MpcError),
    /// Bad estimator settings or sample from `lbmpc-rls`.
    #[error(transparent)]
    Rls(#[from] RlsError),
}

impl SwitchError {
    /// Whether this error of [`Controller::input`](crate::Controller::input)
    /// or [`Controller::observe`](crate::Controller::observe) is a numerical
    /// breakdown of the closed loop (a non-finite or overflowing estimate,
    /// an MPC problem that cannot be formed), i.e. divergence, rather than a
    /// misuse of the controller (a wrong length, an out-of-order call); see
    /// [`InputError::is_numerical`].
    pub fn is_numerical(&self) -> bool {
        match self {
            Self::Input(e) => e.is_numerical(),
            Self::Mpc(_) | Self::Rls(_) => true,
        }
    }

    /// The [`PolicyError`](lbmpc_plant::PolicyError) of the policy `policy`
    /// for this error, of the kind [`SwitchError::is_numerical`] says.
    pub fn to_policy_error(&self, policy: &str) -> lbmpc_plant::PolicyError {
        use lbmpc_plant::{PolicyError, PolicyFailure};
        let failure = if self.is_numerical() { PolicyFailure::Numerical } else { PolicyFailure::Misuse };
        PolicyError::with(policy, failure, self)
    }
}

/// Result with [`SwitchError`].
pub type Result<T> = std::result::Result<T, SwitchError>;
