//! Step 1, the starting point: the deadbeat sequence or the warm start,
//! whichever is cheaper; the scale of the objective; and, at the end of a
//! solve, storing the warm start for the next one.

#[cfg(not(feature = "std"))]
use lbmpc_plant::math::Float as _;

use super::tolerances::{FLOOR_MARGIN, RESCALE_DRIFT};
use super::{FastSolver, Progress};
use crate::cost::CostValue;
use crate::dense::{Dims, clamp, matvec, matvec_add, norm};
use crate::problem::{FirstStage, MpcProblem, Scale, input_sum, max_stage_norm};
use crate::solver::{MpcInfo, SolveStatus};

/// Where the iteration starts.
pub(super) enum Start {
    /// The predicted states overflow f64: nothing to optimize (the deadbeat
    /// sequence is left in place).
    Overflow,
    /// J = 0 (x0 = 0, û = 0): already optimal.
    Origin(Scale),
    /// A feasible point (in `cur`) with its scale and scaled cost.
    Point(Scale, f64),
}

impl FastSolver {
    /// Puts the starting point into `cur`: the deadbeat sequence, or the warm
    /// start if that is cheaper. The chosen one's stage cache is kept for
    /// the first iteration.
    #[inline(always)]
    pub(super) fn start<D: Dims>(&mut self, problem: &MpcProblem, d: D, x0: &[f64], b: f64) -> Start {
        self.gains_valid = false;
        // The deadbeat sequence into `cur`, with its scale and scaled cost if
        // Y_DB computed them at this x0 (`MpcProblem::deadbeat_cost_kept`:
        // the numbers `deadbeat_point` would compute).
        let kept = if let Some(kept) = problem.kept_at(x0) {
            self.cur.u.copy_from_slice(&kept.u);
            self.cur.xs.copy_from_slice(&kept.xs);
            self.cur.sc.copy_from_slice(&kept.sc);
            self.first = kept.first;
            let scale = Scale::new(kept.h, problem.cost());
            Some((scale, kept.jt, scale.log_of(kept.jt)))
        } else {
            self.first = FirstStage::of(x0);
            problem.deadbeat_rollout(d, x0, &mut self.cur.u, &mut self.cur.xs);
            None
        };
        let warm = (self.settings.warm_start && self.has_warm).then(|| {
            let scale = Scale::new(self.warm_candidate(problem, d, x0, b), problem.cost());
            let jt = self.trial.cost(problem, d, scale, self.first);
            (scale, jt, scale.log_of(jt))
        });
        let (scale, jt, log_j) = match warm {
            // Cheaper than the deadbeat sequence whatever the rounding of
            // either cost: the deadbeat's exponentials are not needed (the
            // choice is the one the comparison below would make).
            Some(w) if kept.is_none() && w.2 < self.deadbeat_log_floor(problem, d) => {
                core::mem::swap(&mut self.cur, &mut self.trial);
                w
            }
            Some(w) => {
                let db = kept.unwrap_or_else(|| self.deadbeat_point(problem, d));
                if w.2 < db.2 {
                    core::mem::swap(&mut self.cur, &mut self.trial);
                    w
                } else {
                    db
                }
            }
            None => kept.unwrap_or_else(|| self.deadbeat_point(problem, d)),
        };
        if log_j == f64::INFINITY {
            problem.deadbeat_rollout(d, x0, &mut self.cur.u, &mut self.cur.xs);
            self.has_warm = false;
            Start::Overflow
        } else if log_j == f64::NEG_INFINITY {
            Start::Origin(scale)
        } else {
            Start::Point(scale, jt)
        }
    }

    /// The scale, scaled cost J̃ and ln J of the deadbeat sequence rolled out
    /// in `cur` (filling its stage cache).
    #[inline(always)]
    fn deadbeat_point<D: Dims>(&mut self, problem: &MpcProblem, d: D) -> (Scale, f64, f64) {
        let (n, nh) = (d.n(), d.horizon());
        let scale = Scale::new(max_stage_norm(&self.cur.xs[..(nh + 1) * n], n), problem.cost());
        let jt = self.cur.cost(problem, d, scale, self.first);
        (scale, jt, scale.log_of(jt))
    }

    /// A lower bound of ln J for the deadbeat sequence rolled out in `cur`
    /// that needs no exponential: σ(x) = (e^{|x|} − 1)² ≥ |x|², so
    /// J ≥ L = Qσ(x̂_0) + QΣ_{i≥1}|x̂_i|² + Σ_i û_iᵀRû_i (σ(x̂_0) is
    /// computed once a solve). ln L is lowered by [`FLOOR_MARGIN`], more than
    /// the rounding of L and of the cost evaluation, so it lies below ln J
    /// as `deadbeat_point` computes it. −∞ (no bound) unless L is finite and
    /// positive and its input sum is ≥ 0.
    #[inline(always)]
    fn deadbeat_log_floor<D: Dims>(&self, problem: &MpcProblem, d: D) -> f64 {
        let (n, p, nh) = (d.n(), d.p(), d.horizon());
        let states: f64 = self.cur.xs[n..(nh + 1) * n].iter().map(|v| v * v).sum();
        let inputs = input_sum(p, &self.cur.u[..nh * p], &problem.r_w[..p * p]);
        let floor = problem.cost().q() * (self.first.sigma() + states) + inputs;
        if inputs >= 0.0 && floor > 0.0 && floor.is_finite() {
            let ln = floor.ln();
            ln - FLOOR_MARGIN * (1.0 + ln.abs())
        } else {
            f64::NEG_INFINITY
        }
    }

    /// The warm start for `x0`, in `trial.u` with its rollout in `trial.xs`;
    /// returns max_i |x̂_i|. It is the last solution shifted by one stage and
    /// corrected to first order for where the new trajectory deviates from
    /// the predicted one, with the feedback gains K_i of the last Newton step
    /// (the sensitivity du_i/dx_i of the solution):
    /// û'_i = clamp(û_j + K_j(x̂'_i − x̂_j)), j = min(i + 1, N − 1).
    #[inline(always)]
    fn warm_candidate<D: Dims>(&mut self, problem: &MpcProblem, d: D, x0: &[f64], b: f64) -> f64 {
        let (n, p, nh) = (d.n(), d.p(), d.horizon());
        let (u, xs) = (&mut self.trial.u[..nh * p], &mut self.trial.xs[..(nh + 1) * n]);
        let (warm, warm_xs, gain) =
            (&self.warm[..nh * p], &self.warm_xs[..(nh + 1) * n], &self.warm_gain[..nh * p * n]);
        let (abar, rbar) = (&problem.a_bar[..n * n], &problem.r_bar[..n * p]);
        let dx = &mut self.vec_n[..n];
        xs[..n].copy_from_slice(x0);
        let mut r_max = self.first.r;
        for i in 0..nh {
            let j = (i + 1).min(nh - 1);
            let (head, tail) = xs.split_at_mut((i + 1) * n);
            let xi = &head[i * n..];
            for ((e, x), r) in dx.iter_mut().zip(xi).zip(&warm_xs[j * n..(j + 1) * n]) {
                *e = x - r;
            }
            let ui = &mut u[i * p..(i + 1) * p];
            matvec(&gain[j * p * n..(j + 1) * p * n], p, n, dx, ui);
            // Added, then clamped, in two loops: both vectorize, so û'_i is
            // stored as wide as the rollout below reloads it (a reload wider
            // than the stores of the entries stalls).
            for (v, w) in ui.iter_mut().zip(&warm[j * p..(j + 1) * p]) {
                *v += w;
            }
            for v in ui.iter_mut() {
                *v = clamp(*v, -b, b);
            }
            let next = &mut tail[..n];
            matvec(abar, n, n, xi, next);
            matvec_add(rbar, n, p, ui, next);
            r_max = r_max.max(norm(next));
        }
        r_max
    }

    /// Re-centers the scale e^{−2h}, fixed within an iteration, when the
    /// iterates have moved far from the start (J dropped by many orders, as
    /// with wildly wrong estimates), so that the objective, its gradient and
    /// the tests stay O(1)-scaled. |x̂_i| of the current iterate is cached.
    #[inline(always)]
    pub(super) fn recenter<D: Dims>(&mut self, problem: &MpcProblem, d: D, it: &mut Progress) {
        let nh = d.horizon();
        let h_now = self.cur.sc[..3 * (nh + 1)].iter().step_by(3).fold(0.0, |m: f64, &r| m.max(r));
        if (h_now - it.scale.h).abs() > RESCALE_DRIFT {
            it.scale = Scale::new(h_now, problem.cost());
            it.jt = self.cur.cost(problem, d, it.scale, self.first);
            it.prev_full = false;
        }
    }

    /// Re-centers the scale on the current iterate unconditionally (for the
    /// reported value: J̃ of `cur` at its own scale).
    pub(super) fn recenter_exact<D: Dims>(&mut self, problem: &MpcProblem, d: D, it: &mut Progress) {
        let nh = d.horizon();
        let h_now = self.cur.sc[..3 * (nh + 1)].iter().step_by(3).fold(0.0, |m: f64, &r| m.max(r));
        it.scale = Scale::new(h_now, problem.cost());
        it.jt = self.cur.cost(problem, d, it.scale, self.first);
    }

    /// Stores the warm start and reports; `jt` is the scaled cost of `cur`.
    #[inline(always)]
    pub(super) fn finish<D: Dims>(
        &mut self,
        d: D,
        status: SolveStatus,
        iterations: usize,
        jt: f64,
        scale: Scale,
    ) -> MpcInfo {
        let log_value = scale.log_of(jt);
        let (n, p, nh) = (d.n(), d.p(), d.horizon());
        self.warm[..nh * p].copy_from_slice(&self.cur.u[..nh * p]);
        self.warm_xs[..(nh + 1) * n].copy_from_slice(&self.cur.xs[..(nh + 1) * n]);
        let gains = &mut self.warm_gain[..nh * p * n];
        if self.gains_valid {
            gains.copy_from_slice(&self.kgain[..nh * p * n]);
        } else {
            gains.fill(0.0);
        }
        self.has_warm = true;
        let status = if status == SolveStatus::Solved && !(CostValue { log_value }).is_representable() {
            SolveStatus::ValueOverflow
        } else {
            status
        };
        MpcInfo { status, iterations, log_value }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::MpcCost;
    use faer::Mat;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};

    /// The exponential-free floor of the deadbeat sequence's ln J lies below
    /// ln J as the cost evaluation computes it: on random models, weights,
    /// horizons, boxes and states from 10⁻³ to 10³ (where the box binds and
    /// J overflows), and it is usable (finite) on most of them.
    #[test]
    fn the_deadbeat_floor_is_below_the_computed_cost() {
        let mut rng = ChaCha8Rng::seed_from_u64(31);
        let mut normal = || -> f64 { StandardNormal.sample(&mut rng) };
        let (mut usable, mut cases) = (0, 0);
        let mut solver = FastSolver::default();
        for k in 0..3000 {
            let a = Mat::from_fn(2, 2, |_, _| normal());
            let b = Mat::from_fn(2, 2, |i, j| if i == j { 1.0 } else { 0.0 } + 0.3 * normal());
            let r = Mat::from_fn(2, 2, |i, j| if i == j { 0.01 + normal().abs() } else { 0.0 });
            let (q, horizon, bound) = (0.1 + 3.0 * normal().abs(), 2 + k % 7, 0.5 + 2.0 * normal().abs());
            let cost = MpcCost::builder(r).q(q).horizon(horizon).bound(bound).build().unwrap();
            let Ok(problem) = MpcProblem::new(a.as_ref(), b.as_ref(), 1, cost) else {
                continue;
            };
            let scale = [1e-3, 0.1, 1.0, 10.0, 100.0, 1000.0][k % 6];
            let x = [scale * normal(), scale * normal()];
            solver.solve(&problem, &x).unwrap(); // sizes the workspace
            let d = problem.dims();
            solver.first = FirstStage::of(&x);
            problem.deadbeat_rollout(d, &x, &mut solver.cur.u, &mut solver.cur.xs);
            let floor = solver.deadbeat_log_floor(&problem, d);
            let (_, _, log_j) = solver.deadbeat_point(&problem, d);
            cases += 1;
            if floor.is_finite() {
                usable += 1;
                assert!(floor < log_j, "floor {floor:e} ≥ ln J {log_j:e} at x = {x:?}");
            } else {
                assert!(floor.is_infinite() && floor < 0.0, "floor {floor:e} at x = {x:?}");
            }
        }
        assert!(usable * 10 >= cases * 6, "floor usable in {usable} of {cases} cases");
    }
}
