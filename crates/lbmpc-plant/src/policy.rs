//! The interface through which a closed-loop runner drives any controller.
//!
//! A [`Policy`] is called twice per plant step, exactly as Algorithm 1 is
//! (docs/architecture.md, "Data flow of one control step"):
//! [`input`](Policy::input) with the measured x_t returns u_t, and
//! [`observe`](Policy::observe) reports x_{t+1}. Randomness (the excitation
//! v̄ of eq. `controlall`) comes from the caller's RNG, so a runner can hand
//! every controller the same stream — common random numbers.
//!
//! The trait is object safe (`Box<dyn Policy>`). It needs the `std`
//! feature (for `rand`), like the noise models.

use alloc::string::String;
use faer::MatRef;
use rand::Rng;

/// Counters every policy keeps since construction or [`Policy::reset`].
/// A policy that has no such event leaves the counter at 0.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct PolicyStats {
    /// Inputs returned (plant steps).
    pub steps: usize,
    /// Steps whose *nominal* input (before the excitation) was cut by the
    /// input constraint: the deadbeat saturation, an active MPC box, or the
    /// box clip of a linear gain.
    pub saturated_steps: usize,
    /// Steps whose input came from an MPC law.
    pub mpc_steps: usize,
    /// MPC solves run.
    pub solves: usize,
    /// Solves that failed and fell back to the deadbeat law.
    pub solver_failures: usize,
    /// Gain (re)computations attempted, e.g. DAREs of a certainty-equivalent LQR.
    pub gain_updates: usize,
    /// Gain computations refused (no stabilizing solution for the estimate):
    /// the previous gain was kept.
    pub gain_failures: usize,
    /// Mode switches of a switching controller.
    pub switches: usize,
}

impl core::ops::AddAssign<&PolicyStats> for PolicyStats {
    /// Counter by counter (the totals of several episodes).
    fn add_assign(&mut self, s: &PolicyStats) {
        self.steps += s.steps;
        self.saturated_steps += s.saturated_steps;
        self.mpc_steps += s.mpc_steps;
        self.solves += s.solves;
        self.solver_failures += s.solver_failures;
        self.gain_updates += s.gain_updates;
        self.gain_failures += s.gain_failures;
        self.switches += s.switches;
    }
}

/// What went wrong in a [`PolicyError`]: the caller's mistake, or the
/// numbers of the closed loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PolicyFailure {
    /// The call itself was wrong: a vector of the wrong length, or `input`
    /// and `observe` out of order. A runner reports it as an error.
    Misuse,
    /// The closed loop broke down numerically: a non-finite or overflowing
    /// state or estimate, data the estimator cannot absorb, an MPC problem
    /// that cannot be formed. A runner counts the episode as diverged there.
    Numerical,
}

/// Why a policy refused a call. Names the policy, says whether the call or
/// the numbers were at fault ([`PolicyFailure`]), and what was wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{policy}: {message}")]
pub struct PolicyError {
    /// The policy's name, e.g. `"ce_lqr"`.
    pub policy: String,
    /// Misuse or numerical breakdown.
    pub failure: PolicyFailure,
    /// What was wrong, e.g. `"x[1] = NaN is not finite"`.
    pub message: String,
}

impl PolicyError {
    /// A misuse of `policy` (see [`PolicyFailure::Misuse`]).
    pub fn misuse(policy: &str, message: impl core::fmt::Display) -> Self {
        Self::with(policy, PolicyFailure::Misuse, message)
    }

    /// A numerical breakdown of `policy` (see [`PolicyFailure::Numerical`]).
    pub fn numerical(policy: &str, message: impl core::fmt::Display) -> Self {
        Self::with(policy, PolicyFailure::Numerical, message)
    }

    /// An error of `policy` of the given kind.
    pub fn with(policy: &str, failure: PolicyFailure, message: impl core::fmt::Display) -> Self {
        use alloc::string::ToString;
        Self { policy: policy.into(), failure, message: message.to_string() }
    }

    /// Whether the closed loop broke down (rather than being misused).
    pub fn is_numerical(&self) -> bool {
        self.failure == PolicyFailure::Numerical
    }
}

/// A feedback controller of the plant x_{t+1} = A x_t + B u_t + w_t with the
/// hard bound ‖u_t‖∞ ≤ u_max.
///
/// Calls alternate `input(x_0)`, `observe(x_1)`, `input(x_1)`, …; a policy may
/// refuse calls out of order, with the message of
/// [`InputError::Order`](crate::InputError::Order) ("observe() called out of
/// order: input() must come first"). Implementations must keep ‖u‖∞ ≤ u_max for
/// every finite x, whatever their internal estimate is.
pub trait Policy {
    /// A short snake_case name, e.g. `"algorithm1"`.
    fn name(&self) -> &str;

    /// The input u_t (length m) at the measured state x_t (length n); draws
    /// any randomness it needs from `rng`.
    fn input(&mut self, x: &[f64], rng: &mut dyn Rng, u: &mut [f64]) -> Result<(), PolicyError>;

    /// Reports x_{t+1} after the last [`input`](Self::input) (learning
    /// policies update their estimate here).
    fn observe(&mut self, x_next: &[f64]) -> Result<(), PolicyError>;

    /// The current estimate θ̂_t = [Â B̂] (n×(n+m)), or `None` if the policy
    /// uses a known model.
    fn theta_hat(&self) -> Option<MatRef<'_, f64>>;

    /// The counters.
    fn stats(&self) -> PolicyStats;

    /// Back to t = 0 and the initial estimate, counters zeroed: the same rng
    /// stream then reproduces the same inputs.
    fn reset(&mut self);
}
