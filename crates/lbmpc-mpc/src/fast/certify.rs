//! Step 5, certification: when an accepted step proves the iterate optimal.

#[cfg(not(feature = "std"))]
use lbmpc_plant::math::Float as _;

use super::tolerances::{DECREASE_TOL, NEXT_DECREMENT_TOL};
use super::{Accepted, Direction, FastSolver, Progress};

impl FastSolver {
    /// Whether the full, undamped Newton step just taken (`step` =
    /// ‖û_{k+1} − û_k‖∞, `decrease` = J̃_k − J̃_{k+1}, `it.jt` = J̃_{k+1})
    /// certifies convergence. A short step after backtracking proves
    /// nothing; only a full Newton step that (nearly) stands still does: it
    /// moved no input by more than `step_tol·b`, or changed J only at
    /// round-off level, or — on an unchanged active set, where Newton
    /// converges quadratically, s_{k+1} ≈ C s_k² with C ≈ s_k / s_{k−1}² —
    /// the predicted next step is below `newton_tol·b` or its predicted
    /// decrease λ²_{k+1} ≈ λ²_k (s_{k+1}/s_k)² (λ²_k = −gᵀd) is below a tenth
    /// of the round-off test at the top of the loop, which would stop the
    /// next iteration anyway.
    #[inline(always)]
    pub(super) fn certified(
        &self,
        it: &Progress,
        dir: &Direction,
        acc: &Accepted,
        step: f64,
        decrease: f64,
        b: f64,
    ) -> bool {
        let predicted_next =
            if it.prev_full { step * step * step / (it.prev_step * it.prev_step) } else { f64::INFINITY };
        let s = &self.settings;
        step <= s.step_tol * b
            || acc.round_off
            || decrease <= DECREASE_TOL * it.jt
            || (dir.same_active && predicted_next <= s.newton_tol * b)
            || (dir.same_active && -dir.slope * (predicted_next / step).powi(2) <= NEXT_DECREMENT_TOL * it.jt)
    }
}
