//! Step 1, the starting point: the deadbeat sequence or the warm start,
//! whichever is cheaper (decided by an exponential-free lower bound of the
//! deadbeat's cost where that suffices); the scale of the objective; and,
//! at the end of a solve, storing the warm start for the next one.

use super::tolerances::{FLOOR_MARGIN, RESCALE_DRIFT};
use super::{FastSolver, Progress};
use crate::cost::{CostValue, EXP_DIRECT_LIMIT};
use crate::dense::{Dims, clamp};
use crate::problem::{FirstStage, MpcProblem, Scale, input_sum, max_stage_norm};
use crate::solver::{MpcInfo, SolveStatus};
use lbmpc_plant::matrix::{mat_vec, mat_vec_add, norm2_unscaled};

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
        // Y_DB's deadbeat rollout at this x0 into `cur`, with its scale and
        // scaled cost (`MpcProblem::deadbeat_cost_kept`: the numbers
        // `deadbeat_point` would compute), if it was kept; otherwise the
        // deadbeat sequence is rolled out below. (`if`s, not `Option::map`
        // or `bool::then`: a closure would be compiled on its own, outside
        // the AVX2 copy of the solver.)
        let kept = if let Some(kept) = problem.kept_at(x0) {
            self.cur.u.copy_from_slice(&kept.u);
            self.cur.xs.copy_from_slice(&kept.xs);
            self.cur.sc.copy_from_slice(&kept.sc);
            self.first = kept.first;
            Some((Scale::new(kept.h, problem.cost()), kept.jt))
        } else {
            self.first = FirstStage::of(x0);
            None
        };
        let warm = if self.settings.warm_start && self.has_warm {
            let scale = Scale::new(self.warm_candidate(problem, d, x0, b), problem.cost());
            Some((scale, self.trial.cost(problem, d, scale, self.first)))
        } else {
            None
        };
        match (kept, warm) {
            // The comparison below would choose the warm start: the
            // deadbeat's cost evaluation (and the rest of its rollout) is
            // not needed.
            (None, Some((scale, jt))) if self.deadbeat_costs_more(problem, d, x0, scale, jt) => {
                core::mem::swap(&mut self.cur, &mut self.trial);
                return Start::Point(scale, jt);
            }
            // `deadbeat_costs_more` left the whole rollout in `cur`.
            (None, Some(_)) => {}
            (None, None) => problem.deadbeat_rollout(d, x0, &mut self.cur.u, &mut self.cur.xs),
            (Some(_), _) => {}
        }
        let (mut scale, mut jt) = match kept {
            Some(kept) => kept,
            None => self.deadbeat_point(problem, d),
        };
        let mut log_j = scale.log_of(jt);
        if let Some((scale_w, jt_w)) = warm {
            let log_w = scale_w.log_of(jt_w);
            if log_w < log_j {
                core::mem::swap(&mut self.cur, &mut self.trial);
                (scale, jt, log_j) = (scale_w, jt_w, log_w);
            }
        }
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

    /// The scale and scaled cost J̃ of the deadbeat sequence rolled out in
    /// `cur` (filling its stage cache).
    #[inline(always)]
    fn deadbeat_point<D: Dims>(&mut self, problem: &MpcProblem, d: D) -> (Scale, f64) {
        let (n, nh) = (d.n(), d.horizon());
        let scale = Scale::new(max_stage_norm(&self.cur.xs[..(nh + 1) * n], n), problem.cost());
        (scale, self.cur.cost(problem, d, scale, self.first))
    }

    /// Whether the deadbeat sequence from `x0` costs more than the warm start
    /// (`scale`, scaled cost `jt`) — so that `start`'s comparison of the two
    /// values, however they round, would choose the warm start — judged
    /// without exponentials while the sequence is rolled out into `cur`,
    /// stage by stage, stopping as soon as it does. When false, `cur` holds
    /// the whole rollout.
    ///
    /// σ(x) = (e^{|x|} − 1)² ≥ |x|², so after stage k
    /// J ≥ L_k = Qσ(x̂_0) + Σ_{i<k} (Q|x̂_{i+1}|² + û_iᵀRû_i), and
    /// L_k·e^{−2h}/Q > J̃_warm·(1 + [`FLOOR_MARGIN`]) puts ln J above the
    /// warm start's ln J by more than the rounding of either logarithm. That
    /// holds where every term of those logarithms is moderate: J̃_warm finite
    /// and positive, h < [`EXP_DIRECT_LIMIT`] (so 2h < 1400) with e^{−2h}/Q finite, L_k
    /// finite (ln L_k < 710), and each stage's û_iᵀRû_i ≥ 0 as computed.
    /// Elsewhere the test is off.
    #[inline(always)]
    fn deadbeat_costs_more<D: Dims>(&mut self, problem: &MpcProblem, d: D, x0: &[f64], scale: Scale, jt: f64) -> bool {
        let (n, p) = (d.n(), d.p());
        let (q, r_w) = (problem.cost().q(), &problem.r_w[..p * p]);
        let bar = jt * (1.0 + FLOOR_MARGIN);
        let mut floor = q * self.first.sigma();
        let mut usable =
            jt > 0.0 && bar.is_finite() && scale.h < EXP_DIRECT_LIMIT && scale.e2h.is_finite() && floor.is_finite();
        self.cur.xs[..n].copy_from_slice(x0);
        for i in 0..d.horizon() {
            problem.deadbeat_stage(d, i, &mut self.cur.u, &mut self.cur.xs);
            if usable {
                let next = &self.cur.xs[(i + 1) * n..(i + 2) * n];
                let input = input_sum(p, &self.cur.u[i * p..(i + 1) * p], r_w);
                floor += q * next.iter().map(|v| v * v).sum::<f64>() + input;
                usable = input >= 0.0 && floor.is_finite();
                if usable && floor * scale.e2h > bar {
                    return true;
                }
            }
        }
        false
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
            mat_vec(&gain[j * p * n..(j + 1) * p * n], p, n, dx, ui);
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
            mat_vec(abar, n, n, xi, next);
            mat_vec_add(rbar, n, p, ui, next);
            r_max = r_max.max(norm2_unscaled(next));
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
        let h_now = self.cur.sc[..nh + 1].iter().fold(0.0, |m: f64, s| m.max(s.r));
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
        let h_now = self.cur.sc[..nh + 1].iter().fold(0.0, |m: f64, s| m.max(s.r));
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

    /// `deadbeat_costs_more` answers true only where `start`'s comparison of
    /// the two logarithms would choose the warm start, and it leaves the
    /// whole deadbeat rollout in `cur` when it answers false. On random
    /// models, weights, horizons, boxes and states from 10⁻³ to 10³ (where the
    /// box binds and J overflows), against warm starts whose ln J lies just
    /// below, at and just above the deadbeat's (down to 10⁻¹² apart, where
    /// only the margin decides) and far below it, at scales h from 0 to 800.
    #[test]
    fn the_deadbeat_floor_decides_only_what_the_comparison_would() {
        let mut rng = ChaCha8Rng::seed_from_u64(31);
        let mut normal = || -> f64 { StandardNormal.sample(&mut rng) };
        // Cases with a warm start e^30 cheaper at a moderate scale, from
        // moderate states, and how many of them the floor decided.
        let (mut clear, mut clear_decided) = (0, 0);
        let mut solver = FastSolver::default();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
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
            let (mut u, mut xs) = (solver.cur.u.clone(), solver.cur.xs.clone());
            problem.deadbeat_rollout(d, &x, &mut u, &mut xs);
            solver.cur.u.copy_from_slice(&u);
            solver.cur.xs.copy_from_slice(&xs);
            let (scale_db, jt_db) = solver.deadbeat_point(&problem, d);
            let log_j = scale_db.log_of(jt_db);
            if !log_j.is_finite() {
                continue;
            }
            for (j, offset) in
                [-30.0, -1.0, -1e-6, -1e-9, -1e-10, -1e-12, 0.0, 1e-12, 1e-9, 1.0].into_iter().enumerate()
            {
                let h = [0.0, 0.5, 3.0, 40.0, 699.0, 800.0][(normal().abs() * 1e6) as usize % 6];
                let scale_w = Scale::new(h, problem.cost());
                let jt_w = (log_j + offset - 2.0 * h - problem.cost().ln_q()).exp();
                let log_w = scale_w.log_of(jt_w);
                solver.cur.u.fill(f64::NAN);
                solver.cur.xs.fill(f64::NAN);
                let is_clear = j == 0 && h <= 40.0 && scale <= 1.0;
                clear += usize::from(is_clear);
                if solver.deadbeat_costs_more(&problem, d, &x, scale_w, jt_w) {
                    clear_decided += usize::from(is_clear);
                    assert!(log_w < log_j, "ln J {log_j:e} ≤ warm {log_w:e} (offset {offset:e}, h {h}) at x = {x:?}");
                } else {
                    assert_eq!(bits(&solver.cur.u), bits(&u), "x = {x:?}");
                    assert_eq!(bits(&solver.cur.xs), bits(&xs), "x = {x:?}");
                }
            }
        }
        assert!(clear_decided * 10 >= clear * 9, "the floor decided {clear_decided} of {clear} clear cases");
    }
}
