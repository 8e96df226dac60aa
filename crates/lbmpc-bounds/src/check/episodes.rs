//! The closed-loop episodes of items `non_asymp_bound` and `slya1`.
//!
//! This crate does not step a closed loop: the caller runs Algorithm 1 on
//! the true plant and shows the items every state. `lbmpc-studies`
//! (`lbmpc_studies::theorem::Algorithm1Episodes`) runs them through the
//! workspace's one closed loop (`lbmpc_sim::closed_loop::drive`) with the
//! episode's noise and excitation streams, so episode e of `lbmpc check` is
//! episode e of `lbmpc run` for the same config and seed.

use faer::MatRef;

use crate::error::Result;

/// One state x_t of an episode, before its input u_t.
#[derive(Debug, Clone, Copy)]
pub struct EpisodeState<'a> {
    /// The step t.
    pub t: u64,
    /// x_t (length n).
    pub x: &'a [f64],
    /// Whether the mode in force at x_t — s_τ, the mode of the last
    /// decision — is MPC (else deadbeat).
    pub mpc: bool,
    /// θ̂_t = [Â B̂] (n × (n+m)), the estimate after observing x_t.
    pub theta_hat: MatRef<'a, f64>,
}

/// Closed-loop episodes of Algorithm 1 on the true plant from the check's
/// x_0, with the controller of the check's settings (ψ, θ̂_0).
pub trait Episodes {
    /// Runs episode `episode` for `steps` steps from a fresh controller,
    /// calling `visit` at x_t for t = 0, …, `steps`. Returns `None` when
    /// every step ran, `Some(t)` when the loop broke down numerically at
    /// step t (a non-finite state, or data the controller cannot absorb);
    /// the episode ends there.
    ///
    /// # Errors
    /// A controller that cannot be built or is misused
    /// ([`BoundsError::Policy`](crate::BoundsError::Policy)).
    fn run(&mut self, episode: usize, steps: u64, visit: &mut dyn FnMut(&EpisodeState<'_>)) -> Result<Option<u64>>;
}
