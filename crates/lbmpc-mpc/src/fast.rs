//! The dedicated solver: projected Newton with a Riccati-structured step.
//!
//! The objective J(û) = Σ Qσ(x̂_i) + û_iᵀRû_i is smooth and strongly convex
//! in û (σ is convex, x̂ is affine in û, R ≻ 0) and the only constraints are
//! the box ‖û_i‖∞ ≤ b. Each iteration
//!
//! 1. rolls the model out and forms the stage gradients/Hessians of Qσ,
//!    W_i = Q[c₁I + (c₂ − c₁)x̂x̂ᵀ/|x̂|²] with c₁ = f'(r)/r, c₂ = f''(r),
//!    f(r) = (e^r − 1)²;
//! 2. finds the ε-active set (Bertsekas' projected Newton, ε the larger of
//!    the projected gradient and the last Newton step): inputs at or
//!    within ε of a bound whose gradient pushes outward are moved onto that
//!    bound and held there;
//! 3. computes the Newton step on the free inputs by a backward Riccati
//!    recursion over the stages (cost O(N(n³ + n²κm + (κm)³)), linear in N;
//!    no condensed N·κm × N·κm Hessian is ever formed);
//! 4. backtracks along the projection arc P(û + αd) with an Armijo test.
//!
//! It stops when a full, undamped Newton step moves no input by more than
//! `step_tol·b`, changes J only at round-off level, or quadratic convergence
//! predicts the next step below `newton_tol·b`; or when the Frank–Wolfe gap
//! Σ_j (g_j û_j + b|g_j|) ≥ J(û) − J* is at round-off level. The objective
//! is scaled by e^{−2h}, h = max_i |x̂_i| of the starting point, so that it
//! is O(1) even when J itself overflows f64 (|x| ≳ 354).
//!
//! Starting point: the better (lower cost) of the deadbeat sequence and the
//! warm start — the previous solution shifted by one stage and corrected to
//! first order with the feedback gains K_i of its last Newton step,
//! û'_i = clamp(û_{i+1} + K_{i+1}(x̂'_i − x̂_{i+1})), so that the noise
//! between the predicted and the measured state costs one Newton iteration
//! less (2 instead of 3 for 97 % of the paper bench's solves). Every
//! accepted step decreases J, or at round-off level at least does not
//! increase it beyond the rounding of its N + 1 terms, so Y_MPC ≤ Y_DB holds
//! to that rounding; every iterate is feasible.

use crate::dense::{
    Dims, Fixed, Stage, StageStorage, StageVecs, mat_mat, mat_t_mat, matvec, matvec_add, matvec_t_add, norm, spd_apply,
    spd_factor,
};
use crate::error::{Result, invalid};
use crate::problem::{MpcProblem, Scale};
use crate::solver::{MpcInfo, MpcSolver, SolveStatus};

/// Settings of [`FastSolver`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(default, deny_unknown_fields))]
pub struct FastSettings {
    /// Newton iteration limit (≥ 1).
    pub max_iter: usize,
    /// Stop when no input moves by more than `step_tol·(u_max − C)`.
    pub step_tol: f64,
    /// Also stop after two consecutive full Newton steps (α = 1, active set
    /// unchanged) when the quadratic-convergence estimate of the *next* step,
    /// s_{k+1} ≈ (s_k/s_{k−1}²)·s_k², is below `newton_tol·(u_max − C)`:
    /// that step would change no input by more than this.
    pub newton_tol: f64,
    /// Start from the previous solution — shifted by one stage and corrected
    /// with its feedback gains — when it is cheaper than the deadbeat
    /// sequence.
    pub warm_start: bool,
}

impl Default for FastSettings {
    fn default() -> Self {
        Self { max_iter: 100, step_tol: 1e-11, newton_tol: 1e-10, warm_start: true }
    }
}

impl FastSettings {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<()> {
        if self.max_iter == 0 {
            return Err(invalid("max_iter", 0.0, "must be ≥ 1"));
        }
        if !self.step_tol.is_finite() || self.step_tol <= 0.0 {
            return Err(invalid("step_tol", self.step_tol, "must be finite and > 0"));
        }
        if !self.newton_tol.is_finite() || self.newton_tol < 0.0 {
            return Err(invalid("newton_tol", self.newton_tol, "must be finite and ≥ 0"));
        }
        Ok(())
    }
}

/// The dedicated MPC solver. Holds its workspace: after the first solve for
/// given (n, κm, N) a solve allocates nothing. The workspace holds
/// Nκm(2n + 7) + (N+1)(n² + 5n + 9) + 3n² + 6n + 3nκm + 2(κm)² + 2κm
/// doubles plus Nκm bytes and κm indices — 296 doubles (2.3 KiB) for the
/// paper problem (n = κm = 2, N = 5). It is re-sized when the dimensions
/// change. (For the monomorphized sizes the Riccati step's per-stage
/// matrices live on the stack instead of in the last five terms' buffers.)
///
/// # Example
/// ```
/// use faer::Mat;
/// use lbmpc_mpc::{FastSolver, MpcCost, MpcProblem, MpcSolver};
/// let c = std::f64::consts::FRAC_1_SQRT_2;
/// let a = Mat::from_fn(2, 2, |i, j| [[c, c], [-c, c]][i][j]);
/// let b = Mat::from_fn(2, 2, |i, j| [[1.0, 0.2], [-0.3, 1.0]][i][j]);
/// let r = Mat::from_fn(2, 2, |i, j| if i == j { 0.1 } else { 0.0 });
/// let problem = MpcProblem::new(a.as_ref(), b.as_ref(), 1, MpcCost::builder(r).build().unwrap()).unwrap();
/// let mut solver = FastSolver::default();
/// let info = solver.solve(&problem, &[0.5, -0.3]).unwrap();
/// assert!(info.status.is_ok());
/// assert!((info.value() - 0.654535412).abs() < 1e-8);
/// assert!((solver.first_input(&problem)[0] + 0.225499).abs() < 1e-6);
/// ```
#[derive(Debug, Clone, Default)]
pub struct FastSolver {
    settings: FastSettings,
    n: usize,
    p: usize,
    horizon: usize,
    u: Vec<f64>,
    u_try: Vec<f64>,
    d: Vec<f64>,
    g: Vec<f64>,
    xs: Vec<f64>,
    xs_try: Vec<f64>,
    u_ext: Vec<f64>,
    xs_ext: Vec<f64>,
    /// Per stage (|x̂_i|, scaled e^{|x̂_i|} − 1, scaled e^{|x̂_i|}) of the
    /// current, trial and extrapolated iterates (3(N+1) each).
    sc: Vec<f64>,
    sc_try: Vec<f64>,
    sc_ext: Vec<f64>,
    qx: Vec<f64>,
    w: Vec<f64>,
    kgain: Vec<f64>,
    kff: Vec<f64>,
    active: Vec<i8>,
    idx: Vec<usize>,
    /// The Riccati step's per-stage matrices for run-time dimensions (the
    /// monomorphized sizes keep them on the stack).
    stage: StageVecs,
    /// Two n-vectors for the adjoint recursion and the warm start.
    vec_n: Vec<f64>,
    vec_n2: Vec<f64>,
    /// The last solution û, its trajectory and the feedback gains of its
    /// last Newton step, for the next warm start.
    warm: Vec<f64>,
    warm_xs: Vec<f64>,
    warm_gain: Vec<f64>,
    has_warm: bool,
    /// Whether `kgain` holds the gains of a successful Newton step of the
    /// current solve.
    gains_valid: bool,
}

impl FastSolver {
    /// A solver with the given settings.
    pub fn new(settings: FastSettings) -> Result<Self> {
        settings.validate()?;
        Ok(Self { settings, ..Self::default() })
    }

    /// The settings.
    pub fn settings(&self) -> &FastSettings {
        &self.settings
    }

    fn ensure(&mut self, problem: &MpcProblem) {
        let (n, p, nh) = (problem.n(), problem.input_dim(), problem.horizon());
        if (n, p, nh) == (self.n, self.p, self.horizon) {
            return;
        }
        (self.n, self.p, self.horizon) = (n, p, nh);
        let z = |len: usize| vec![0.0; len];
        self.u = z(nh * p);
        self.u_try = z(nh * p);
        self.d = z(nh * p);
        self.g = z(nh * p);
        self.xs = z((nh + 1) * n);
        self.xs_try = z((nh + 1) * n);
        self.u_ext = z(nh * p);
        self.xs_ext = z((nh + 1) * n);
        self.sc = z(3 * (nh + 1));
        self.sc_try = z(3 * (nh + 1));
        self.sc_ext = z(3 * (nh + 1));
        self.qx = z((nh + 1) * n);
        self.w = z((nh + 1) * n * n);
        self.kgain = z(nh * p * n);
        self.kff = z(nh * p);
        self.active = vec![0; nh * p];
        self.idx = vec![0; p];
        self.stage = StageVecs::new(n, p);
        self.vec_n = z(n);
        self.vec_n2 = z(n);
        self.warm = z(nh * p);
        self.warm_xs = z((nh + 1) * n);
        self.warm_gain = z(nh * p * n);
        self.has_warm = false;
    }

    /// Solves P_N(x0); see [`MpcSolver::solve`].
    pub fn solve(&mut self, problem: &MpcProblem, x0: &[f64]) -> Result<MpcInfo> {
        problem.check_state(x0)?;
        self.ensure(problem);
        // Monomorphized for common small sizes (n, κm); any other size runs
        // the same code with run-time dimensions.
        macro_rules! dispatch {
            ($(($n:literal, $p:literal)),*) => {
                match (problem.n(), problem.input_dim()) {
                    $(($n, $p) => self.solve_with(problem, x0, Fixed::<$n, $p>),)*
                    _ => self.solve_with(problem, x0, problem.dims()),
                }
            };
        }
        Ok(dispatch!((1, 1), (1, 2), (2, 1), (2, 2), (2, 4), (3, 1), (3, 2), (3, 3), (4, 2)))
    }

    #[inline(always)]
    fn solve_with<D: Dims>(&mut self, problem: &MpcProblem, x0: &[f64], d: D) -> MpcInfo {
        let b = problem.cost().bound();
        let n = d.n();
        let nh = self.horizon;

        let max_norm = |xs: &[f64]| xs[..(nh + 1) * n].chunks_exact(n).map(norm).fold(0.0, f64::max);

        self.gains_valid = false;
        // Starting point: deadbeat sequence, or the warm start if cheaper.
        // The chosen one's stage cache `sc` is kept for iteration 1.
        problem.deadbeat_rollout(d, x0, &mut self.u, &mut self.xs);
        let mut scale = Scale::new(max_norm(&self.xs));
        let mut jt = problem.scaled_cost_cached(d, &self.xs, &self.u, scale, Some(&mut self.sc));
        let mut log_j = scale.log_of(jt);
        if self.settings.warm_start && self.has_warm {
            let scale_w = Scale::new(self.warm_candidate(problem, d, x0, b));
            let jt_w = problem.scaled_cost_cached(d, &self.xs_try, &self.u_try, scale_w, Some(&mut self.sc_try));
            let log_w = scale_w.log_of(jt_w);
            if log_w < log_j {
                std::mem::swap(&mut self.u, &mut self.u_try);
                std::mem::swap(&mut self.xs, &mut self.xs_try);
                std::mem::swap(&mut self.sc, &mut self.sc_try);
                (scale, jt, log_j) = (scale_w, jt_w, log_w);
            }
        }
        if log_j == f64::INFINITY {
            // Predicted states overflow: no meaningful optimization possible.
            problem.deadbeat_rollout(d, x0, &mut self.u, &mut self.xs);
            self.has_warm = false;
            return MpcInfo { status: SolveStatus::NumericalError, iterations: 0, log_value: f64::INFINITY };
        }
        if log_j == f64::NEG_INFINITY {
            // J = 0: x0 = 0 and û = 0 is optimal.
            return self.finish(SolveStatus::Solved, 0, 0.0, scale);
        }

        let mut status = SolveStatus::MaxIterations;
        let mut iterations = 0;
        let (mut prev_step, mut prev_full) = (f64::INFINITY, false);
        let mut last_dir = 0.0; // ‖d‖∞ of the last Newton direction
        // The relative rounding error of a cost evaluation, a sum of N + 1
        // stage terms.
        let noise = 4.0 * f64::EPSILON * (nh + 1) as f64;
        while iterations < self.settings.max_iter {
            // The scale e^{−2h} is fixed within an iteration. If the iterates
            // have moved far from the start (J dropped by many orders, as
            // with wildly wrong estimates), re-center it so the objective,
            // its gradient and the tests below stay O(1)-scaled.
            // |x̂_i| of the current iterate is cached in `sc`.
            let h_now = self.sc[..3 * (nh + 1)].iter().step_by(3).fold(0.0, |m: f64, &r| m.max(r));
            if (h_now - scale.h).abs() > 1.0 {
                scale = Scale::new(h_now);
                jt = problem.scaled_cost_cached(d, &self.xs, &self.u, scale, Some(&mut self.sc));
                prev_full = false;
            }
            self.stage_derivatives(problem, d, scale);
            self.gradient(problem, d, scale);
            // The Frank–Wolfe gap bounds the suboptimality of a convex J on
            // the box: J(û) − J* ≤ max_v gᵀ(û − v) = Σ_j (g_j û_j + b|g_j|).
            // At round-off level the value is optimal to f64 precision —
            // also where some inputs are not determined in f64 (at
            // |x| ≳ 372 e^{−2h}R underflows, and inputs that only move a
            // negligible tail state leave J unchanged), where Newton steps
            // would only shuffle them. One pass for the gap and the projected
            // gradient ‖û − P(û − g)‖∞.
            let (gap, pg) = self.u.iter().zip(&self.g).fold((0.0, 0.0_f64), |(gap, pg), (u, g)| {
                (gap + g * u + b * g.abs(), pg.max((u - (u - g).clamp(-b, b)).abs()))
            });
            if gap <= 1e-15 * jt {
                status = SolveStatus::Solved;
                break;
            }
            // ε of the ε-active set: the projected gradient (Bertsekas), or
            // the last Newton step if longer — the gradient alone is not
            // scale-invariant, and when the Hessian is small an input that
            // converges onto its bound would otherwise approach it only
            // geometrically, the projection clipping each step.
            let eps = pg.max(last_dir).min(1e-3 * b);
            let mut same_active = self.mark_active(b, eps);
            let Some(mut mu) = self.damped_direction(problem, d, scale, b) else {
                status = SolveStatus::NumericalError;
                self.gains_valid = false;
                break;
            };
            let mut slope: f64 = self.g.iter().zip(&self.d).map(|(g, d)| g * d).sum();
            if (slope.is_nan() || slope >= 0.0) && eps > 0.0 {
                // The ε-active moves onto the bounds made it no descent
                // direction: hold only the inputs already on a bound (then
                // d is a descent direction unless the iterate is stationary).
                self.mark_active(b, 0.0);
                same_active = false;
                let Some(mu0) = self.damped_direction(problem, d, scale, b) else {
                    status = SolveStatus::NumericalError;
                    self.gains_valid = false;
                    break;
                };
                mu = mu0;
                slope = self.g.iter().zip(&self.d).map(|(g, d)| g * d).sum();
            }
            self.gains_valid = true;
            // Only an undamped Newton step can certify convergence below.
            let mut newton = mu == 0.0;
            last_dir = self.d.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
            if slope.is_nan() || slope >= 0.0 {
                // Still no descent direction (round-off at a stationary
                // point): fall back to a projected-gradient step.
                let gmax = self.g.iter().fold(0.0_f64, |m, g| m.max(g.abs()));
                for (d, g) in self.d.iter_mut().zip(&self.g) {
                    *d = -g * (b / gmax);
                }
                slope = self.g.iter().zip(&self.d).map(|(g, d)| g * d).sum();
                newton = false;
                last_dir = 0.0;
            }
            debug_assert!(slope < 0.0);
            // The full Newton step would lower J by ≈ |slope|/2: at round-off
            // level the iterate is optimal (and the line search would only
            // chase noise).
            if newton && same_active && -slope <= 1e-15 * jt {
                status = SolveStatus::Solved;
                break;
            }

            let mut alpha = 1.0;
            let mut accepted = None;
            let mut full = true; // the accepted step is the full (Newton) step
            for _ in 0..60 {
                for ((t, u), d) in self.u_try.iter_mut().zip(&self.u).zip(&self.d) {
                    *t = (u + alpha * d).clamp(-b, b);
                }
                problem.rollout(d, x0, &self.u_try, &mut self.xs_try);
                let jt_try = problem.scaled_cost_cached(d, &self.xs_try, &self.u_try, scale, Some(&mut self.sc_try));
                let pred: f64 = self.g.iter().zip(self.u_try.iter().zip(&self.u)).map(|(g, (t, u))| g * (t - u)).sum();
                // At round-off level (judged on the full step only) the Armijo
                // test is noise: accept a step that does not increase J by
                // more than the rounding of its N + 1 terms.
                let round_off = full && -pred <= noise * jt && jt_try <= jt * (1.0 + noise);
                if jt_try <= jt + 1e-4 * pred || round_off {
                    accepted = Some((jt_try, round_off, pred));
                    break;
                }
                alpha *= 0.5;
                full = false;
            }
            let Some((mut jt_try, round_off, pred)) = accepted else {
                status = SolveStatus::Stalled;
                break;
            };
            // Far from the optimum of an exponential cost, Newton under-steps
            // (for e^{2r} it moves r by only ½ per iteration). When the full
            // step did better than its linear prediction promises for a
            // quadratic model (decrease/|pred| = ½ there, but 1 − e⁻¹ ≈ 0.63
            // for a pure exponential), extrapolate along the projection arc
            // while the cost keeps falling.
            if full && jt - jt_try >= -0.6 * pred {
                let mut alpha_ext = 2.0;
                for _ in 0..30 {
                    for ((t, u), dd) in self.u_ext.iter_mut().zip(&self.u).zip(&self.d) {
                        *t = (u + alpha_ext * dd).clamp(-b, b);
                    }
                    problem.rollout(d, x0, &self.u_ext, &mut self.xs_ext);
                    let jt_ext =
                        problem.scaled_cost_cached(d, &self.xs_ext, &self.u_ext, scale, Some(&mut self.sc_ext));
                    if jt_ext.is_nan() || jt_ext >= jt_try {
                        break;
                    }
                    jt_try = jt_ext;
                    std::mem::swap(&mut self.u_try, &mut self.u_ext);
                    std::mem::swap(&mut self.xs_try, &mut self.xs_ext);
                    std::mem::swap(&mut self.sc_try, &mut self.sc_ext);
                    alpha_ext *= 2.0;
                    newton = false; // an extrapolated step certifies nothing
                }
            }
            let step = self.u_try.iter().zip(&self.u).map(|(t, u)| (t - u).abs()).fold(0.0, f64::max);
            // Quadratic convergence: s_{k+1} ≈ C s_k² with C ≈ s_k / s_{k−1}².
            let predicted_next = if prev_full { step * step * step / (prev_step * prev_step) } else { f64::INFINITY };
            std::mem::swap(&mut self.u, &mut self.u_try);
            std::mem::swap(&mut self.xs, &mut self.xs_try);
            std::mem::swap(&mut self.sc, &mut self.sc_try);
            let decrease = jt - jt_try;
            jt = jt_try;
            iterations += 1;
            // A short step after backtracking proves nothing; only a full,
            // undamped Newton step that (nearly) stands still does.
            let full_newton = full && newton;
            if full_newton
                && (step <= self.settings.step_tol * b
                    || round_off
                    || decrease <= 1e-15 * jt
                    || (same_active && predicted_next <= self.settings.newton_tol * b)
                    // The same quadratic model for the next step's decrease
                    // λ²_{k+1} ≈ λ²_k (s_{k+1}/s_k)², λ²_k = −slope: below a
                    // tenth of the round-off test at the top of the loop,
                    // that test would stop the next iteration anyway.
                    || (same_active && -slope * (predicted_next / step).powi(2) <= 1e-16 * jt))
            {
                status = SolveStatus::Solved;
                break;
            }
            (prev_step, prev_full) = (step, full_newton && same_active);
        }
        self.finish(status, iterations, jt, scale)
    }

    /// Marks the ε-active inputs — within ε of a bound (or on it, ε = 0)
    /// with the gradient pushing outward — in `active` (−1 lower, +1 upper,
    /// 0 free). Returns whether the set is unchanged.
    #[inline(always)]
    fn mark_active(&mut self, b: f64, eps: f64) -> bool {
        let mut same = true;
        for ((a, u), g) in self.active.iter_mut().zip(&self.u).zip(&self.g) {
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

    /// The Newton direction with a Levenberg–Marquardt safeguard: undamped
    /// first; if a reduced Hessian is (numerically) singular or the Riccati
    /// cost-to-go loses definiteness — only for wild estimates, e.g.
    /// rank-deficient B̂ with states ≫ 1 — retry with growing damping.
    /// Returns the damping used, `None` if every attempt failed.
    #[inline(always)]
    fn damped_direction<D: Dims>(&mut self, problem: &MpcProblem, d: D, scale: Scale, b: f64) -> Option<f64> {
        [0.0, 1e-8, 1e-5, 1e-2, 1.0].into_iter().find(|&mu| self.newton_direction(problem, d, scale, b, mu))
    }

    /// Stores the warm start and reports; `jt` is the scaled cost of `u`.
    fn finish(&mut self, status: SolveStatus, iterations: usize, jt: f64, scale: Scale) -> MpcInfo {
        let log_value = scale.log_of(jt);
        self.warm.copy_from_slice(&self.u);
        self.warm_xs.copy_from_slice(&self.xs);
        if self.gains_valid {
            self.warm_gain.copy_from_slice(&self.kgain);
        } else {
            self.warm_gain.fill(0.0);
        }
        self.has_warm = true;
        let status = if status == SolveStatus::Solved && !log_value.exp().is_finite() {
            SolveStatus::ValueOverflow
        } else {
            status
        };
        MpcInfo { status, iterations, log_value }
    }

    /// The number of doubles the workspace holds (for the documented size).
    #[cfg(test)]
    pub(crate) fn workspace_doubles(&self) -> usize {
        let vecs = [
            &self.u,
            &self.u_try,
            &self.d,
            &self.g,
            &self.xs,
            &self.xs_try,
            &self.u_ext,
            &self.xs_ext,
            &self.sc,
            &self.sc_try,
            &self.sc_ext,
            &self.qx,
            &self.w,
            &self.kgain,
            &self.kff,
            &self.vec_n,
            &self.vec_n2,
            &self.warm,
            &self.warm_xs,
            &self.warm_gain,
        ];
        vecs.iter().map(|v| v.len()).sum::<usize>() + self.stage.doubles()
    }

    /// The warm start for `x0`, in `u_try` with its rollout in `xs_try`;
    /// returns max_i |x̂_i|. It is the last solution shifted by one stage and
    /// corrected to first order for where the new trajectory deviates from
    /// the predicted one, with the feedback gains K_i of the last Newton step
    /// (the sensitivity du_i/dx_i of the solution):
    /// û'_i = clamp(û_j + K_j(x̂'_i − x̂_j)), j = min(i + 1, N − 1).
    #[inline(always)]
    fn warm_candidate<D: Dims>(&mut self, problem: &MpcProblem, d: D, x0: &[f64], b: f64) -> f64 {
        let (n, p, nh) = (d.n(), d.p(), self.horizon);
        let (u, xs) = (&mut self.u_try[..nh * p], &mut self.xs_try[..(nh + 1) * n]);
        let (warm, warm_xs, gain) =
            (&self.warm[..nh * p], &self.warm_xs[..(nh + 1) * n], &self.warm_gain[..nh * p * n]);
        let (abar, rbar) = (&problem.a_bar[..n * n], &problem.r_bar[..n * p]);
        let dx = &mut self.vec_n[..n];
        xs[..n].copy_from_slice(x0);
        let mut r_max = norm(x0);
        for i in 0..nh {
            let j = (i + 1).min(nh - 1);
            let (head, tail) = xs.split_at_mut((i + 1) * n);
            let xi = &head[i * n..];
            for ((e, x), r) in dx.iter_mut().zip(xi).zip(&warm_xs[j * n..(j + 1) * n]) {
                *e = x - r;
            }
            let ui = &mut u[i * p..(i + 1) * p];
            matvec(&gain[j * p * n..(j + 1) * p * n], p, n, dx, ui);
            for (v, w) in ui.iter_mut().zip(&warm[j * p..(j + 1) * p]) {
                *v = (*v + w).clamp(-b, b);
            }
            let next = &mut tail[..n];
            matvec(abar, n, n, xi, next);
            matvec_add(rbar, n, p, ui, next);
            r_max = r_max.max(norm(next));
        }
        r_max
    }

    /// Gradients q_i and Hessians W_i of e^{−2h}Qσ at x̂_1..x̂_N.
    #[inline(always)]
    fn stage_derivatives<D: Dims>(&mut self, problem: &MpcProblem, d: D, scale: Scale) {
        let n = d.n();
        let q = problem.cost().q();
        for i in 1..=self.horizon {
            let x = &self.xs[i * n..(i + 1) * n];
            // |x̂_i| and the scaled exponentials, from the last cost evaluation.
            let (r, a, bb) = (self.sc[3 * i], self.sc[3 * i + 1], self.sc[3 * i + 2]);
            // c1 = e^{−2h} f'(r)/r, c2 = e^{−2h} f''(r), f = (e^r − 1)²;
            // (e^r − 1)/r → 1 as r → 0.
            let c1 = if r > 0.0 { 2.0 * a * bb / r } else { 2.0 * scale.eh * bb };
            let c2 = 2.0 * bb * (bb + a);
            let qx = &mut self.qx[i * n..(i + 1) * n];
            for (o, xv) in qx.iter_mut().zip(x) {
                *o = q * c1 * xv;
            }
            let w = &mut self.w[i * n * n..(i + 1) * n * n];
            let rank1 = if r > 0.0 { q * (c2 - c1).max(0.0) / (r * r) } else { 0.0 };
            for j in 0..n {
                for k in 0..n {
                    w[j * n + k] = rank1 * x[j] * x[k] + if j == k { q * c1 } else { 0.0 };
                }
            }
        }
    }

    /// ∇J̃(û) by the adjoint recursion.
    #[inline(always)]
    fn gradient<D: Dims>(&mut self, problem: &MpcProblem, d: D, scale: Scale) {
        let (n, p, nh) = (d.n(), d.p(), self.horizon);
        let two_e = 2.0 * scale.e2h;
        let (lam, tmp) = (&mut self.vec_n[..n], &mut self.vec_n2[..n]);
        lam.copy_from_slice(&self.qx[nh * n..]);
        for i in (0..nh).rev() {
            let gi = &mut self.g[i * p..(i + 1) * p];
            matvec(&problem.r_w, p, p, &self.u[i * p..(i + 1) * p], gi);
            gi.iter_mut().for_each(|v| *v *= two_e);
            matvec_t_add(&problem.r_bar, n, p, lam, gi);
            if i > 0 {
                tmp.copy_from_slice(&self.qx[i * n..(i + 1) * n]);
                matvec_t_add(&problem.a_bar, n, n, lam, tmp);
                lam.copy_from_slice(tmp);
            }
        }
    }

    /// The projected-Newton direction by a backward Riccati recursion with
    /// the active inputs held at their bounds. Returns false if a reduced
    /// Hessian is not positive definite even after regularization.
    #[inline(always)]
    fn newton_direction<D: Dims>(&mut self, problem: &MpcProblem, dims: D, scale: Scale, b: f64, damping: f64) -> bool {
        let (n, p, nh) = (dims.n(), dims.p(), self.horizon);
        // The per-stage matrices: on the stack for compile-time dimensions,
        // in the workspace otherwise.
        let mut arrays = D::Stage::new();
        let Self { stage, kff: kff_all, kgain, idx, w, qx, u, active, d: dir, .. } = self;
        let Stage { pm, pv, pa, pb, tmp_nn, tmp_n, huu, hux, hu, mred, rk, rf, mut dx, mut dx_next } =
            match arrays.stage() {
                Some(on_stack) => on_stack,
                None => stage.stage(),
            };
        let idx = &mut idx[..p];
        let (w, qx, u, active) = (&w[..(nh + 1) * n * n], &qx[..(nh + 1) * n], &u[..nh * p], &active[..nh * p]);
        let (kff_all, kgain, dir) = (&mut kff_all[..nh * p], &mut kgain[..nh * p * n], &mut dir[..nh * p]);
        let (abar, rbar, r_w) = (&problem.a_bar[..n * n], &problem.r_bar[..n * p], &problem.r_w[..p * p]);
        let two_e = 2.0 * scale.e2h;
        pm.copy_from_slice(&w[nh * n * n..]);
        pv.copy_from_slice(&qx[nh * n..]);
        for i in (0..nh).rev() {
            let ui = &u[i * p..(i + 1) * p];
            let act = &active[i * p..(i + 1) * p];
            mat_mat(pm, abar, n, n, n, pa);
            mat_mat(pm, rbar, n, n, p, pb);
            mat_t_mat(rbar, pb, n, p, p, huu);
            for (hv, rv) in huu.iter_mut().zip(r_w) {
                *hv += two_e * rv;
            }
            mat_t_mat(rbar, pa, n, p, n, hux);
            matvec(r_w, p, p, ui, hu);
            hu.iter_mut().for_each(|v| *v *= two_e);
            matvec_t_add(rbar, n, p, pv, hu);

            let kff = &mut kff_all[i * p..(i + 1) * p];
            let kg = &mut kgain[i * p * n..(i + 1) * p * n];
            if act.iter().all(|&a| a == 0) {
                // All inputs free (the common case):
                // K = −H_uu⁻¹H_ux, k = −H_uu⁻¹h_u; with compile-time p the
                // whole block unrolls.
                mred.copy_from_slice(huu);
                damp(mred, p, damping);
                let Some(factor) = spd_factor(mred, p) else {
                    return false;
                };
                kg.copy_from_slice(hux);
                spd_apply(mred, p, factor, kg, n);
                kff.copy_from_slice(hu);
                spd_apply(mred, p, factor, kff, 1);
                kg.iter_mut().chain(kff.iter_mut()).for_each(|v| *v = -*v);
            } else {
                // Fixed moves of the active inputs onto their bounds.
                let mut f = 0;
                for j in 0..p {
                    kff[j] = match act[j] {
                        0 => {
                            idx[f] = j;
                            f += 1;
                            0.0
                        }
                        s => f64::from(s) * b - ui[j],
                    };
                }
                // The free inputs' reduced system.
                for (l, &j) in idx[..f].iter().enumerate() {
                    for (l2, &j2) in idx[..f].iter().enumerate() {
                        mred[l * f + l2] = huu[j * p + j2];
                    }
                    rk[l * n..(l + 1) * n].copy_from_slice(&hux[j * n..(j + 1) * n]);
                    let coupling: f64 = (0..p).filter(|&a| act[a] != 0).map(|a| huu[j * p + a] * kff[a]).sum();
                    rf[l] = hu[j] + coupling;
                }
                damp(&mut mred[..f * f], f, damping);
                let Some(factor) = spd_factor(&mut mred[..f * f], f) else {
                    return false;
                };
                spd_apply(&mred[..f * f], f, factor, &mut rk[..f * n], n);
                spd_apply(&mred[..f * f], f, factor, &mut rf[..f], 1);
                kg.fill(0.0);
                for (l, &j) in idx[..f].iter().enumerate() {
                    for c in 0..n {
                        kg[j * n + c] = -rk[l * n + c];
                    }
                    kff[j] = -rf[l];
                }
            }
            if i == 0 {
                break; // x̂_0 is fixed: P_0 is not needed.
            }
            if damping == 0.0 {
                // Standard Riccati update (cheapest):
                // P ← W_i + ĀᵀPĀ + Hux_Fᵀ K_F,  p ← q_i + Āᵀp + Hux_Aᵀ d_A + Hux_Fᵀ k_F.
                mat_t_mat(abar, pa, n, n, n, tmp_nn);
                tmp_n.copy_from_slice(&qx[i * n..(i + 1) * n]);
                matvec_t_add(abar, n, n, pv, tmp_n);
                for j in 0..p {
                    let hrow = &hux[j * n..(j + 1) * n];
                    let kj = &kg[j * n..(j + 1) * n];
                    for r in 0..n {
                        let hr = hrow[r];
                        tmp_n[r] += hr * kff[j];
                        for c in 0..n {
                            tmp_nn[r * n + c] += hr * kj[c];
                        }
                    }
                }
                let wi = &w[i * n * n..(i + 1) * n * n];
                for r in 0..n {
                    for c in 0..n {
                        pm[r * n + c] = wi[r * n + c] + 0.5 * (tmp_nn[r * n + c] + tmp_nn[c * n + r]);
                    }
                }
            } else {
                // Retries (damping > 0) use the cost-to-go of the policy
                // du = K dx + k in Joseph form,
                //   P ← W_i + KᵀR_uK + (Ā + R̄K)ᵀ P (Ā + R̄K),
                //   p ← q_i + Kᵀ R_u(û_i + k) + (Ā + R̄K)ᵀ (P R̄ k + p),
                // a sum of PSD terms: unlike W + ĀᵀPĀ − Hux_Fᵀ Huu⁻¹ Hux_F it cannot
                // turn indefinite through cancellation when Huu is nearly singular
                // (tiny e^{−2h}R with rank-deficient R̄ at large states).
                mat_mat(rbar, kg, n, p, n, tmp_nn); // R̄K
                for (t, a) in tmp_nn.iter_mut().zip(abar.iter()) {
                    *t += a; // A_cl = Ā + R̄K
                }
                matvec(rbar, n, p, kff, dx); // R̄k
                matvec(pm, n, n, dx, dx_next); // P R̄k
                for (v, pvv) in dx_next.iter_mut().zip(pv.iter()) {
                    *v += pvv;
                }
                mat_mat(pm, tmp_nn, n, n, n, pa); // P A_cl
                mat_t_mat(tmp_nn, pa, n, n, n, pm); // A_clᵀ P A_cl (P itself is no longer needed)
                tmp_n.copy_from_slice(&qx[i * n..(i + 1) * n]);
                matvec_t_add(tmp_nn, n, n, dx_next, tmp_n);
                // R_u K (p × n) into pb, then Kᵀ R_u K; R_u(û_i + k) into hu.
                mat_mat(r_w, kg, p, p, n, pb);
                for v in pb.iter_mut() {
                    *v *= two_e;
                }
                for (j, h) in hu.iter_mut().enumerate() {
                    let rrow = &r_w[j * p..(j + 1) * p];
                    *h = two_e * rrow.iter().zip(ui.iter().zip(kff.iter())).map(|(r, (u, k))| r * (u + k)).sum::<f64>();
                }
                matvec_t_add(kg, p, n, hu, tmp_n);
                mat_t_mat(kg, pb, p, n, n, tmp_nn); // KᵀR_uK
                let wi = &w[i * n * n..(i + 1) * n * n];
                for r in 0..n {
                    for c in 0..=r {
                        let v = wi[r * n + c]
                            + 0.5 * (pm[r * n + c] + pm[c * n + r])
                            + 0.5 * (tmp_nn[r * n + c] + tmp_nn[c * n + r]);
                        pm[r * n + c] = v;
                        pm[c * n + r] = v;
                    }
                }
            }
            // A cost-to-go with a negative diagonal is round-off garbage (the
            // Joseph form is PSD in exact arithmetic): reject this step.
            if (0..n).any(|r| pm[r * n + r].is_nan() || pm[r * n + r] < 0.0) {
                return false;
            }
            pv.copy_from_slice(tmp_n);
        }
        // Forward pass: d_i = K_i dx_i + k_i, dx_{i+1} = Ā dx_i + R̄ d_i.
        dx.fill(0.0);
        for i in 0..nh {
            let di = &mut dir[i * p..(i + 1) * p];
            matvec(&kgain[i * p * n..(i + 1) * p * n], p, n, dx, di);
            for (dv, kv) in di.iter_mut().zip(&kff_all[i * p..(i + 1) * p]) {
                *dv += kv;
            }
            matvec(abar, n, n, dx, dx_next);
            matvec_add(rbar, n, p, di, dx_next);
            std::mem::swap(&mut dx, &mut dx_next);
        }
        dir.iter().all(|v| v.is_finite())
    }
}

/// Adds `damping`·(largest diagonal entry) to the diagonal of an `f × f`
/// matrix (Levenberg–Marquardt); `damping` = 0 leaves it unchanged.
#[inline(always)]
fn damp(m: &mut [f64], f: usize, damping: f64) {
    if damping > 0.0 {
        let scale = (0..f).map(|j| m[j * f + j].abs()).fold(0.0, f64::max);
        for j in 0..f {
            m[j * f + j] += damping * scale + f64::MIN_POSITIVE;
        }
    }
}

impl MpcSolver for FastSolver {
    fn solve(&mut self, problem: &MpcProblem, x0: &[f64]) -> Result<MpcInfo> {
        FastSolver::solve(self, problem, x0)
    }
    fn inputs(&self) -> &[f64] {
        &self.u
    }
    fn reset(&mut self) {
        self.has_warm = false;
    }
}
