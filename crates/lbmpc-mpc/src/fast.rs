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
//! "Solved" is certified, by one of three optimality certificates of the
//! box-constrained problem (its KKT conditions):
//!
//! - the Frank–Wolfe gap Σ_j (g_j û_j + b|g_j|) ≥ J(û) − J* at round-off
//!   level;
//! - the Newton decrement −gᵀd = g_Fᵀ H_FF⁻¹ g_F on an unchanged active set
//!   at round-off level (stationarity in the metric of the Hessian, the held
//!   inputs' gradients pushing outward);
//! - the strong-convexity bound J̃(û) − J̃* ≤ Σ_j max_t (g_j t − μt²/2)
//!   (`derivatives::suboptimality_bound`; stationarity of the free inputs
//!   and the multipliers' sign of the held ones in one number) below
//!   `KKT_TOL`·J̃, checked at the new point when the step-based tests
//!   below predict convergence, or when steps stop changing J̃.
//!
//! The step-based tests — a full, undamped Newton step moves no input by
//! more than `step_tol·b`, changes J only at round-off level, or quadratic
//! convergence predicts the next step below `newton_tol·b` — only *predict*
//! convergence (relative to b they say nothing when the box is wide): if the
//! certificate at the new point fails, the iteration goes on. The objective
//! is scaled to J̃ = e^{−2h}J/Q, h = max_i |x̂_i| of the starting point, so
//! that it is O(1) even when J itself overflows f64 (|x| ≳ 354) or Q is
//! extreme; the reported ln Y is that of the returned inputs, recomputed at
//! their own scale if J̃ left [1e-100, 1e100].
//!
//! Starting point: the better (lower cost) of the deadbeat sequence and the
//! warm start — the previous solution shifted by one stage and corrected to
//! first order with the feedback gains K_i of its last Newton step,
//! û'_i = clamp(û_{i+1} + K_{i+1}(x̂'_i − x̂_{i+1})), so that the noise
//! between the predicted and the measured state costs one Newton iteration
//! less (2 instead of 3 for 97 % of the paper bench's solves). Where the
//! warm start is clearly the cheaper one, the deadbeat sequence's cost is
//! not evaluated: a lower bound of it without exponentials (σ(x) ≥ |x|²),
//! checked stage by stage while that sequence is rolled out, decides the
//! same choice the comparison of the two costs would (`start`). Every
//! accepted step decreases J, or at round-off level at least does not
//! increase it beyond the rounding of its N + 1 terms, so Y_MPC ≤ Y_DB holds
//! to that rounding; every iterate is feasible.
//!
//! The code follows these steps, one file each under `fast/`: `start`
//! (starting point, warm start, scale), `derivatives` (stage derivatives,
//! gradient, Frank–Wolfe gap), `active_set` (ε-active set and the choice of
//! direction), `riccati` (the Newton direction), `line_search`
//! (backtracking and extrapolation) and `certify` (the stopping tests);
//! every tolerance is a named constant in `tolerances` with its reason.

mod active_set;
mod certify;
mod derivatives;
mod line_search;
mod riccati;
mod start;
mod tolerances;

use alloc::vec;
use alloc::vec::Vec;

use crate::dense::{Dims, StageVecs, clamp, with_dims};
use crate::error::{Result, invalid};
use crate::isa::Isa;
use crate::problem::{FirstStage, MpcProblem, Scale, StageCache};
use crate::solver::{MpcInfo, MpcSolver, SolveStatus};
#[cfg(test)]
pub(crate) use riccati::DAMPED_CALLS;
use start::Start;
use tolerances::{DECREASE_TOL, DECREMENT_TOL, GAP_TOL, KKT_TOL, VALUE_RANGE};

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
    /// The current iterate, the line search's trial point and the
    /// extrapolation's probe.
    cur: Iterate,
    trial: Iterate,
    probe: Iterate,
    /// The search direction d (N·κm, stage-major).
    d: Vec<f64>,
    /// ∇J̃(û) (N·κm, stage-major).
    g: Vec<f64>,
    /// Stage gradients q_i ((N+1)·n) and Hessians W_i ((N+1) row-major
    /// n × n blocks) of e^{−2h}Qσ at x̂_i.
    qx: Vec<f64>,
    w: Vec<f64>,
    /// Feedback gains K_i (N row-major κm × n blocks) and feedforward
    /// terms k_i (N·κm) of the last Newton direction.
    kgain: Vec<f64>,
    kff: Vec<f64>,
    /// Per input: −1 held at the lower bound, +1 at the upper, 0 free.
    active: Vec<i8>,
    /// The free inputs of one stage (κm).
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
    /// |x̂_0| and e^{|x̂_0|} − 1 of the current solve.
    first: FirstStage,
}

/// An input sequence with its rollout and the stage cache of its cost.
#[derive(Debug, Clone, Default)]
struct Iterate {
    /// û_0..û_{N−1}, stage-major (N·κm).
    u: Vec<f64>,
    /// x̂_0..x̂_N, stage-major ((N+1)·n).
    xs: Vec<f64>,
    /// Per stage 0..=N, |x̂_i| and the scaled e^{|x̂_i|} − 1 and e^{|x̂_i|}
    /// of the last cost evaluation (N+1).
    sc: Vec<StageCache>,
}

impl Iterate {
    fn zeros(n: usize, p: usize, horizon: usize) -> Self {
        Self {
            u: vec![0.0; horizon * p],
            xs: vec![0.0; (horizon + 1) * n],
            sc: vec![StageCache::default(); horizon + 1],
        }
    }

    /// e^{−2h}J of `u` along the trajectory in `xs` (from x̂_0 = x, whose
    /// stage-0 quantities are `first`), filling the stage cache.
    #[inline(always)]
    fn cost<D: Dims>(&mut self, problem: &MpcProblem, d: D, scale: Scale, first: FirstStage) -> f64 {
        problem.scaled_cost_cached(d, &self.xs, &self.u, scale, first, Some(&mut self.sc))
    }

    /// Moves to P(base + α·dir), the projection onto the box, rolls it out
    /// from `x0` and returns its scaled cost.
    #[inline(always)]
    fn on_arc<D: Dims>(
        &mut self,
        problem: &MpcProblem,
        d: D,
        x0: &[f64],
        arc: Arc<'_>,
        scale: Scale,
        first: FirstStage,
    ) -> f64 {
        for ((t, u), dv) in self.u.iter_mut().zip(arc.base).zip(arc.dir) {
            *t = clamp(u + arc.alpha * dv, -arc.bound, arc.bound);
        }
        problem.rollout(d, x0, &self.u, &mut self.xs);
        self.cost(problem, d, scale, first)
    }
}

/// A point α of the projection arc P(û + αd) onto the box ‖·‖∞ ≤ `bound`.
#[derive(Clone, Copy)]
struct Arc<'a> {
    base: &'a [f64],
    dir: &'a [f64],
    alpha: f64,
    bound: f64,
}

/// What the iteration carries from one step to the next.
struct Progress {
    /// The scale e^{−2h} of the objective, fixed while h stays close.
    scale: Scale,
    /// J̃ = e^{−2h}J of the current iterate.
    jt: f64,
    /// ‖û_k − û_{k−1}‖∞ of the last step, and whether it was a full Newton
    /// step on an unchanged active set (then the next step can be predicted
    /// from it).
    prev_step: f64,
    prev_full: bool,
    /// ‖d‖∞ of the last Newton direction (widens the ε-active set).
    last_dir: f64,
    /// The last accepted step changed J̃ only at round-off level: the
    /// iteration may be stuck at an optimum no convergence test recognizes.
    stuck: bool,
}

/// Why no search direction was found.
#[derive(Clone, Copy, Debug)]
enum NoDirection {
    /// Every damped Riccati pass failed (non-finite or indefinite).
    Singular,
    /// Not even the steepest descent descends in f64.
    Stationary,
}

/// The search direction of one iteration (in `FastSolver::d`).
#[derive(Clone, Copy)]
struct Direction {
    /// gᵀd < 0.
    slope: f64,
    /// An undamped Newton direction (only those can certify convergence).
    newton: bool,
    /// The active set is the previous iteration's.
    same_active: bool,
    /// ‖d‖∞ of a Newton direction (damped or not), 0 for the
    /// projected-gradient fallback.
    newton_norm: f64,
}

/// The point the line search accepted (in `FastSolver::trial`).
#[derive(Clone, Copy)]
struct Accepted {
    /// Its scaled cost.
    jt: f64,
    /// gᵀ(û' − û), the linear prediction of the change of J̃.
    pred: f64,
    /// The full step α = 1, not backtracked and not extrapolated.
    full: bool,
    /// Accepted by the round-off test, not the Armijo test.
    round_off: bool,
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
        self.cur = Iterate::zeros(n, p, nh);
        self.trial = Iterate::zeros(n, p, nh);
        self.probe = Iterate::zeros(n, p, nh);
        self.d = z(nh * p);
        self.g = z(nh * p);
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
        let isa = Isa::detect();
        // Monomorphized for common small sizes (n, κm, N); any other size
        // runs the same code with run-time dimensions.
        Ok(with_dims!(problem.dims(), |d| self.solve_on(problem, x0, d, isa)))
    }

    /// [`solve_with`](Self::solve_with) compiled for `isa` (the same bits
    /// on each, see [`crate::isa`]).
    #[inline(always)]
    fn solve_on<D: Dims>(&mut self, problem: &MpcProblem, x0: &[f64], d: D, isa: Isa) -> MpcInfo {
        match isa {
            Isa::Baseline => self.solve_with(problem, x0, d),
            #[cfg(all(feature = "std", target_arch = "x86_64"))]
            // SAFETY: an `Isa::Avx2` holds the proof (made only by
            // `Isa::detect`) that this CPU has AVX2.
            #[allow(unsafe_code)]
            Isa::Avx2(_) => unsafe { self.solve_with_avx2(problem, x0, d) },
        }
    }

    /// [`solve_with`](Self::solve_with) compiled with AVX2 enabled (with
    /// everything it inlines, among it the undamped Riccati pass).
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    #[target_feature(enable = "avx2")]
    fn solve_with_avx2<D: Dims>(&mut self, problem: &MpcProblem, x0: &[f64], d: D) -> MpcInfo {
        self.solve_with(problem, x0, d)
    }

    /// The projected-Newton iteration, as the named steps of the module
    /// docs: start, derivatives, optimality test, direction (active set and
    /// Riccati step), line search, certification.
    #[inline(always)]
    fn solve_with<D: Dims>(&mut self, problem: &MpcProblem, x0: &[f64], d: D) -> MpcInfo {
        let b = problem.cost().bound();
        let (scale, jt) = match self.start(problem, d, x0, b) {
            Start::Overflow => {
                return MpcInfo { status: SolveStatus::NumericalError, iterations: 0, log_value: f64::INFINITY };
            }
            Start::Origin(scale) => return self.finish(d, SolveStatus::Solved, 0, 0.0, scale),
            Start::Point(scale, jt) => (scale, jt),
        };
        let mut it = Progress { scale, jt, prev_step: f64::INFINITY, prev_full: false, last_dir: 0.0, stuck: false };
        let mut status = SolveStatus::MaxIterations;
        let mut iterations = 0;
        while iterations < self.settings.max_iter {
            self.recenter(problem, d, &mut it);
            self.stage_derivatives(d, it.scale);
            self.gradient(problem, d, it.scale);
            let (gap, pg) = self.gap_and_projected_gradient(b);
            // The Frank–Wolfe gap bounds J̃ − J̃* from above (it is the
            // certificate of `kkt_certified` with μ = 0): optimal to f64
            // precision, no further check needed.
            if gap <= GAP_TOL * it.jt {
                status = SolveStatus::Solved;
                break;
            }
            // Steps that no longer change J̃ (round-off) but pass no
            // convergence test: stop if the point is certified.
            if it.stuck && self.certify_here(problem, it.jt, it.scale, b) == SolveStatus::Solved {
                status = SolveStatus::Solved;
                break;
            }
            let dir = match self.direction(problem, d, it.scale, b, pg.max(it.last_dir)) {
                Ok(dir) => dir,
                Err(NoDirection::Singular) => {
                    status = SolveStatus::NumericalError;
                    self.gains_valid = false;
                    break;
                }
                Err(NoDirection::Stationary) => {
                    status = self.certify_here(problem, it.jt, it.scale, b);
                    break;
                }
            };
            it.last_dir = dir.newton_norm;
            // The Newton decrement −gᵀd = g_Fᵀ H_FF⁻¹ g_F on an unchanged active
            // set (whose held inputs have outward gradients): stationarity in
            // the metric of the Hessian, the second certificate.
            if dir.newton && dir.same_active && -dir.slope <= DECREMENT_TOL * it.jt {
                status = SolveStatus::Solved;
                break;
            }
            let Some(acc) = self.line_search(problem, d, x0, &it, b) else {
                // No step made progress: solved only if certified as it is.
                status = self.certify_here(problem, it.jt, it.scale, b);
                break;
            };
            let step = self.cur.u.iter().zip(&self.trial.u).map(|(u, t)| (t - u).abs()).fold(0.0, f64::max);
            core::mem::swap(&mut self.cur, &mut self.trial);
            let decrease = it.jt - acc.jt;
            it.jt = acc.jt;
            iterations += 1;
            let full_newton = acc.full && dir.newton;
            // The convergence tests predict optimality; the certificate at
            // the new point decides (if it fails, iterate on from there).
            if full_newton
                && self.certified(&it, &dir, &acc, step, decrease, b)
                && self.kkt_at_new_point(problem, d, &mut it, b)
            {
                status = SolveStatus::Solved;
                break;
            }
            (it.prev_step, it.prev_full) = (step, full_newton && dir.same_active);
            it.stuck = decrease <= DECREASE_TOL * it.jt;
        }
        if !(VALUE_RANGE.0..=VALUE_RANGE.1).contains(&it.jt) {
            // J̃ under- or overflowed at the scale of an earlier iterate: the
            // value is that of the returned inputs at their own scale.
            self.recenter_exact(problem, d, &mut it);
        }
        self.finish(d, status, iterations, it.jt, it.scale)
    }
}

impl FastSolver {
    /// The KKT certificate of `cur` (with `g` its gradient):
    /// [`Solved`](SolveStatus::Solved) if the suboptimality bound of
    /// [`suboptimality_bound`](Self::suboptimality_bound) is at most
    /// `KKT_TOL`·J̃, else [`Stalled`](SolveStatus::Stalled) (the iteration
    /// cannot improve the point, and it cannot be certified).
    fn certify_here(&self, problem: &MpcProblem, jt: f64, scale: Scale, b: f64) -> SolveStatus {
        let mu = 2.0 * scale.e2h * problem.cost().r_min();
        let bound = self.suboptimality_bound(b, mu);
        if jt.is_finite() && bound <= KKT_TOL * jt { SolveStatus::Solved } else { SolveStatus::Stalled }
    }

    /// The gradient at the point just accepted (re-centering the scale if
    /// the step moved it) and its KKT certificate.
    #[inline(always)]
    fn kkt_at_new_point<D: Dims>(&mut self, problem: &MpcProblem, d: D, it: &mut Progress, b: f64) -> bool {
        self.recenter(problem, d, it);
        self.stage_gradients(d, it.scale);
        self.gradient(problem, d, it.scale);
        self.certify_here(problem, it.jt, it.scale, b) == SolveStatus::Solved
    }

    /// [`solve`](Self::solve) through the given dimensions and instruction
    /// set (to compare the monomorphizations).
    #[cfg(test)]
    pub(crate) fn solve_as<D: Dims>(&mut self, problem: &MpcProblem, x0: &[f64], d: D, isa: Isa) -> MpcInfo {
        self.ensure(problem);
        self.solve_on(problem, x0, d, isa)
    }

    /// The number of doubles the workspace holds (for the documented size).
    #[cfg(test)]
    pub(crate) fn workspace_doubles(&self) -> usize {
        // A `StageCache` is three doubles.
        let iterates = [&self.cur, &self.trial, &self.probe].map(|it| it.u.len() + it.xs.len() + 3 * it.sc.len());
        let vecs = [
            &self.d,
            &self.g,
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
        iterates.iter().sum::<usize>() + vecs.iter().map(|v| v.len()).sum::<usize>() + self.stage.doubles()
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
        &self.cur.u
    }
    fn reset(&mut self) {
        self.has_warm = false;
    }
}
