//! What one decision records, and the running counters.

use lbmpc_mpc::{CostValue, MpcInfo};

use crate::settings::Mode;

/// One decision of eq. `eq:switch` (made every κ steps, at t = κτ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    /// The decision index τ.
    pub tau: usize,
    /// s_{τ+1}: the mode whose law was applied (after a fallback:
    /// [`Mode::Deadbeat`]).
    pub mode: Mode,
    /// Y_DB(θ̂_{κτ}, x̄_τ) (eq. `eq:Y2hat`), always computed. A non-finite
    /// rollout (an absurd estimate) gives NaN, which no threshold test
    /// passes, i.e. it counts as Y_DB = +∞.
    pub y_db: CostValue,
    /// Y_MPC(θ̂_{κτ}, x̄_τ) if a solve was run (the cost of the returned
    /// inputs, also when the solve then counted as failed).
    pub y_mpc: Option<CostValue>,
    /// The solver's report if a solve was run.
    pub solve: Option<MpcInfo>,
    /// A solve failed (status not ok, a non-finite value or input, or a value
    /// above Y_DB): the deadbeat law was applied instead and the mode set to
    /// DB.
    pub fallback: bool,
    /// s_τ = MPC and Qσ(x̄_τ) ≥ c_MPC: DB was decided from the exact lower
    /// bound Y_MPC ≥ Qσ(x̄_τ), without a solve.
    pub shortcut: bool,
}

/// Counters since construction or [`Controller::reset`](crate::Controller::reset).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ControllerStats {
    /// Inputs returned (plant steps).
    pub steps: usize,
    /// Decisions made (one every κ steps).
    pub decisions: usize,
    /// Decisions with s_{τ+1} = MPC.
    pub mpc_decisions: usize,
    /// Decisions with s_{τ+1} ≠ s_τ (the first decision compares with s_0 = DB).
    pub switches: usize,
    /// MPC solves run.
    pub solves: usize,
    /// Solver iterations summed over all solves.
    pub solver_iterations: usize,
    /// Solves that failed and triggered the deadbeat fallback.
    pub solver_failures: usize,
    /// Decisions s_τ = MPC → DB taken from Qσ(x̄_τ) ≥ c_MPC without a solve.
    pub shortcut_skips: usize,
}

impl core::ops::AddAssign<&ControllerStats> for ControllerStats {
    /// Counter by counter (the totals of several episodes).
    fn add_assign(&mut self, s: &ControllerStats) {
        self.steps += s.steps;
        self.decisions += s.decisions;
        self.mpc_decisions += s.mpc_decisions;
        self.switches += s.switches;
        self.solves += s.solves;
        self.solver_iterations += s.solver_iterations;
        self.solver_failures += s.solver_failures;
        self.shortcut_skips += s.shortcut_skips;
    }
}
