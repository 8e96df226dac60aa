//! Errors of the bounds crate.

use lbmpc_plant::InputError;

/// Everything that can be wrong with the inputs of a theorem-constant or
/// estimation-bound computation.
///
/// Every variant names the offending quantity and its value so a caller can
/// print it as is, e.g. `delta = 1.5 is invalid: must be in (0, 1)`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BoundsError {
    /// A scalar parameter (or a count such as `horizon` or `samples`) out
    /// of its admissible range or not finite, a matrix or vector of the
    /// wrong shape, a weight that is not symmetric positive definite, or a
    /// malformed model (A, B, κ) or noise model: the shared [`InputError`]
    /// of `lbmpc-plant`.
    #[error(transparent)]
    Input(#[from] InputError),
    /// The deadbeat law of a (perturbed) model could not be built.
    #[error(transparent)]
    Deadbeat(#[from] lbmpc_deadbeat::DeadbeatError),
    /// An MPC problem of the numerical checks could not be built or solved
    /// (bad input only; non-convergence is reported in the check items).
    #[error(transparent)]
    Mpc(#[from] lbmpc_mpc::MpcError),
    /// The controller of a closed-loop item's episodes was misused or could
    /// not be built ([`Episodes`](crate::Episodes), run by the caller).
    #[error(transparent)]
    Policy(#[from] lbmpc_plant::PolicyError),
    /// (A, B) is not κ-step reachable: σ_min(R_κ(A,B)) is zero up to the rank
    /// tolerance, so p = 1 and γ = ∞ — the theorem constants do not exist.
    #[error(
        "R_kappa(A,B) with kappa = {kappa} is rank deficient (sigma_min = {sigma_min}): \
         p = 1 and gamma = inf, Assumption 2 fails"
    )]
    NotReachable {
        /// The κ examined.
        kappa: usize,
        /// σ_min(R_κ(A,B)).
        sigma_min: f64,
    },
    /// A computed quantity overflowed or is otherwise not finite (the inputs
    /// are finite but extreme, e.g. σ_min(R*)(u_max − C) ≈ 0 so γ = ∞).
    #[error("computed {what} = {value} is not finite")]
    NonFinite {
        /// The computed quantity, e.g. `"gamma"`.
        what: String,
        /// Its value.
        value: f64,
    },
}

/// Result with [`BoundsError`].
pub type Result<T> = std::result::Result<T, BoundsError>;

impl BoundsError {
    /// [`InputError::Invalid`], wrapped.
    pub(crate) fn invalid(what: &str, value: f64, reason: &str) -> Self {
        InputError::invalid(what, value, reason).into()
    }
}

/// `value` must be finite and `> 0`.
pub(crate) fn check_positive(name: &str, value: f64) -> Result<()> {
    if !value.is_finite() || value <= 0.0 {
        return Err(BoundsError::invalid(name, value, "must be finite and > 0"));
    }
    Ok(())
}

/// `value` must be finite and in the open interval (`lo`, `hi`).
pub(crate) fn check_open(name: &str, value: f64, lo: f64, hi: f64) -> Result<()> {
    if !value.is_finite() || value <= lo || value >= hi {
        return Err(BoundsError::invalid(name, value, &format!("must be in ({lo}, {hi})")));
    }
    Ok(())
}

/// A computed quantity must be finite.
pub(crate) fn check_computed(what: &str, value: f64) -> Result<f64> {
    if value.is_finite() { Ok(value) } else { Err(BoundsError::NonFinite { what: what.to_owned(), value }) }
}
