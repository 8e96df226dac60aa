//! Step 3, the search direction: the ε-active set (Bertsekas' projected
//! Newton), the Newton direction on the free inputs (module `riccati`), and
//! the fallbacks when that is no descent direction.

use super::tolerances::ACTIVE_EPS_CAP;
use super::{Direction, FastSolver, NoDirection};
use crate::dense::Dims;
use crate::problem::{MpcProblem, Scale};

impl FastSolver {
    /// The search direction into `d`, from the ε-active set with
    /// ε = min(`eps`, 10⁻³b). [`NoDirection::Singular`] if no Newton
    /// direction could be computed, [`NoDirection::Stationary`] if not even
    /// the steepest descent descends in f64 (the gradient is zero or
    /// underflows: the iterate is stationary to round-off, and only the
    /// optimality certificate can tell whether it is optimal).
    ///
    /// `eps` is the larger of the projected gradient (Bertsekas) and the last
    /// Newton step: the gradient alone is not scale-invariant, and when the
    /// Hessian is small an input that converges onto its bound would
    /// otherwise approach it only geometrically, the projection clipping each
    /// step.
    #[inline(always)]
    pub(super) fn direction<D: Dims>(
        &mut self,
        problem: &MpcProblem,
        d: D,
        scale: Scale,
        b: f64,
        eps: f64,
    ) -> Result<Direction, NoDirection> {
        let eps = eps.min(ACTIVE_EPS_CAP * b);
        let mut same_active = self.mark_active(b, eps);
        let mut damping = self.damped_direction(problem, d, scale, b).ok_or(NoDirection::Singular)?;
        let mut slope = self.slope();
        if !is_descent(slope) && eps > 0.0 {
            // The ε-active moves onto the bounds made it no descent
            // direction: hold only the inputs already on a bound (then d is a
            // descent direction unless the iterate is stationary).
            self.mark_active(b, 0.0);
            same_active = false;
            damping = self.damped_direction(problem, d, scale, b).ok_or(NoDirection::Singular)?;
            slope = self.slope();
        }
        self.gains_valid = true;
        let mut newton = damping == 0.0;
        let mut newton_norm = self.d.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
        if !is_descent(slope) {
            // Still no descent direction (round-off at a stationary point):
            // fall back to a projected-gradient step.
            slope = self.gradient_direction(b);
            newton = false;
            newton_norm = 0.0;
        }
        if !is_descent(slope) {
            return Err(NoDirection::Stationary);
        }
        Ok(Direction { slope, newton, same_active, newton_norm })
    }

    /// Marks the ε-active inputs — within ε of a bound (or on it, ε = 0)
    /// with the gradient pushing outward — in `active` (−1 lower, +1 upper,
    /// 0 free). Returns whether the set is unchanged.
    #[inline(always)]
    fn mark_active(&mut self, b: f64, eps: f64) -> bool {
        let mut same = true;
        for ((a, u), g) in self.active.iter_mut().zip(&self.cur.u).zip(&self.g) {
            let old = *a;
            *a = if *u <= -b + eps && *g > 0.0 {
                -1
            } else if *u >= b - eps && *g < 0.0 {
                1
            } else {
                0
            };
            same &= old == *a;
        }
        same
    }

    /// gᵀd.
    #[inline(always)]
    fn slope(&self) -> f64 {
        self.g.iter().zip(&self.d).map(|(g, d)| g * d).sum()
    }

    /// d = −b·g/‖g‖∞, the steepest descent scaled to the box; returns gᵀd
    /// (NaN for g = 0). g/‖g‖∞ ∈ [−1, 1] is formed first: b/‖g‖∞ overflows
    /// when the gradient is tiny and the box wide.
    #[inline(always)]
    fn gradient_direction(&mut self, b: f64) -> f64 {
        let gmax = self.g.iter().fold(0.0_f64, |m, g| m.max(g.abs()));
        for (d, g) in self.d.iter_mut().zip(&self.g) {
            *d = -b * (g / gmax);
        }
        self.slope()
    }
}

/// Whether a direction with this slope gᵀd descends (false for NaN).
#[inline(always)]
fn is_descent(slope: f64) -> bool {
    slope < 0.0
}
