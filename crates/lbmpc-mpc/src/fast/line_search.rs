//! Step 4, the line search along the projection arc P(û + αd): Armijo
//! backtracking from the full step, with a round-off acceptance, and an
//! extrapolation when the full step did better than a quadratic model.

use super::tolerances::{ARMIJO, EXTRAPOLATE_RATIO, MAX_DOUBLINGS, MAX_HALVINGS, ROUND_OFF_PER_TERM};
use super::{Accepted, Arc, FastSolver, Progress};
use crate::dense::Dims;
use crate::problem::MpcProblem;

impl FastSolver {
    /// The accepted point into `trial`; `None` if no step length passed.
    #[inline(always)]
    pub(super) fn line_search<D: Dims>(
        &mut self,
        problem: &MpcProblem,
        d: D,
        x0: &[f64],
        it: &Progress,
        b: f64,
    ) -> Option<Accepted> {
        let (scale, jt) = (it.scale, it.jt);
        // The relative rounding error of a cost evaluation, a sum of N + 1
        // stage terms.
        let noise = ROUND_OFF_PER_TERM * (d.horizon() + 1) as f64;
        let mut arc = Arc { base: &self.cur.u, dir: &self.d, alpha: 1.0, bound: b };
        let mut full = true;
        let mut accepted = None;
        for _ in 0..MAX_HALVINGS {
            let jt_try = self.trial.on_arc(problem, d, x0, arc, scale, self.first);
            let pred: f64 =
                self.g.iter().zip(self.trial.u.iter().zip(&self.cur.u)).map(|(g, (t, u))| g * (t - u)).sum();
            // At round-off level (judged on the full step only) the Armijo
            // test is noise: accept a step that does not increase J by more
            // than the rounding of its N + 1 terms.
            let round_off = full && -pred <= noise * jt && jt_try <= jt * (1.0 + noise);
            if jt_try <= jt + ARMIJO * pred || round_off {
                accepted = Some(Accepted { jt: jt_try, pred, full, round_off });
                break;
            }
            arc.alpha *= 0.5;
            full = false;
        }
        let mut acc = accepted?;
        // Far from the optimum of an exponential cost, Newton under-steps
        // (for e^{2r} it moves r by only ½ per iteration). When the full
        // step did better than its linear prediction promises for a
        // quadratic model (decrease/|pred| = ½ there, but 1 − e⁻¹ ≈ 0.63
        // for a pure exponential), extrapolate along the projection arc
        // while the cost keeps falling.
        if acc.full && jt - acc.jt >= -EXTRAPOLATE_RATIO * acc.pred {
            self.extrapolate(problem, d, x0, it, b, &mut acc);
        }
        Some(acc)
    }

    /// Doubles the full step while the cost keeps falling, the best point
    /// in `trial`; an extrapolated step is no longer a full Newton step.
    #[inline(always)]
    fn extrapolate<D: Dims>(
        &mut self,
        problem: &MpcProblem,
        d: D,
        x0: &[f64],
        it: &Progress,
        b: f64,
        acc: &mut Accepted,
    ) {
        let mut alpha = 2.0;
        for _ in 0..MAX_DOUBLINGS {
            let arc = Arc { base: &self.cur.u, dir: &self.d, alpha, bound: b };
            let jt_ext = self.probe.on_arc(problem, d, x0, arc, it.scale, self.first);
            if jt_ext.is_nan() || jt_ext >= acc.jt {
                break;
            }
            acc.jt = jt_ext;
            acc.full = false; // an extrapolated step certifies nothing
            core::mem::swap(&mut self.trial, &mut self.probe);
            alpha *= 2.0;
        }
    }
}
