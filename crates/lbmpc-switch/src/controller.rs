//! The controller of Algorithm 1: decisions every κ steps, blocks in between,
//! RLS after every step.

use faer::MatRef;
use lbmpc_mpc::{CostValue, MpcInfo, MpcProblem, MpcSolver, Solver, SolverKind};
use lbmpc_plant::InputError;
use lbmpc_plant::matrix::{check_finite_vec, check_len};
use lbmpc_rls::Rls;
use rand::{Rng, RngExt};

use crate::decision::{ControllerStats, Decision};
use crate::error::Result;
use crate::settings::{ControllerConfig, Mode};

/// A solve whose value exceeds Y_DB by more than this (in ln Y, i.e. about
/// this relative amount) is wrong — the deadbeat sequence is feasible, so
/// Y_MPC ≤ Y_DB — and counts as a failure. The fast solver starts from the
/// deadbeat sequence and only descends, so it never comes near; the slack is
/// for Clarabel's finite accuracy when π_DB is (nearly) optimal.
const ABOVE_Y_DB_SLACK: f64 = 1e-6;

/// A nominal input within this relative distance of its bound (u_max − C in
/// ‖·‖∞ for π_MPC, in |·|₂ for π_DB) counts as saturated: the solver and the
/// saturation return the bound up to a few roundings.
const SATURATION_TOL: f64 = 1e-9;

/// The learning-based MPC–deadbeat switching controller (Algorithm 1 of the
/// paper; see the crate docs for the math and the exact shortcuts).
///
/// Call [`input`](Self::input) with the measured x_t, apply the returned
/// u_t, then report x_{t+1} with [`observe`](Self::observe); repeat.
///
/// Memory: the estimator, one [`MpcProblem`] and one [`Solver`] (reused
/// across decisions, so the fast solver's warm start carries over) and
/// 2n + m + κm doubles of its own, all allocated in [`new`](Self::new),
/// which also sizes the fast solver's workspace with one solve at x = 0.
/// After that no step allocates: not the decision (model refresh in place,
/// Y_DB in the problem's kept buffers, whose rollout the fast solver then
/// starts from), not the solve, not the RLS update
/// (`crates/lbmpc-switch/tests/no_alloc.rs` counts it for κ = 1 and 3). The
/// Clarabel reference solver allocates on every solve.
#[derive(Debug)]
pub struct Controller {
    config: ControllerConfig,
    n: usize,
    m: usize,
    rls: Rls,
    problem: MpcProblem,
    solver: Solver,
    mode: Mode,
    /// ū_τ = π_{s_{τ+1}}(x̄_τ) + v̄_τ (κm), clamped to ±u_max.
    u_bar: Vec<f64>,
    /// (x_t, u_t) waiting for x_{t+1} in [`observe`](Self::observe).
    x_prev: Vec<f64>,
    u_prev: Vec<f64>,
    pending: bool,
    /// The time t of the next input.
    t: usize,
    last_decision: Option<Decision>,
    stats: ControllerStats,
    /// Whether the nominal law of the current block is at its bound.
    nominal_saturated: bool,
    /// Steps whose nominal input was saturated, and steps in MPC mode.
    saturated_steps: usize,
    mpc_steps: usize,
    /// A mode every decision takes instead of eq. `eq:switch` (experiments;
    /// `None`, the default, is Algorithm 1).
    forced: Option<Mode>,
}

impl Controller {
    /// Validates `config` (see [`ControllerConfig::validate`]; typed errors
    /// naming the quantity) and builds the estimator at θ̂_0 = [a0 b0], the MPC
    /// problem and the solver. Mode s_0 = DB.
    pub fn new(config: ControllerConfig) -> Result<Self> {
        let cost = config.cost()?;
        let (n, m, kappa) = (config.n(), config.m(), config.kappa);
        let rls = Rls::from_ab(config.a0.as_ref(), config.b0.as_ref(), config.rls)?;
        let mut problem = MpcProblem::new(config.a0.as_ref(), config.b0.as_ref(), kappa, cost)?;
        let mut solver = Solver::new(&config.solver)?;
        if solver.kind() == SolverKind::Fast {
            // Size the fast solver's workspace now, so that the first real
            // solve does not allocate (x = 0 is a trivial problem); no warm
            // start is kept.
            solver.solve(&problem, &vec![0.0; n])?;
            solver.reset();
        }
        // Size the problem's Y_DB buffers now (no allocation at the first decision).
        problem.deadbeat_cost_kept(&vec![0.0; n])?;
        Ok(Self {
            config,
            n,
            m,
            rls,
            problem,
            solver,
            mode: Mode::Deadbeat,
            u_bar: vec![0.0; kappa * m],
            x_prev: vec![0.0; n],
            u_prev: vec![0.0; m],
            pending: false,
            t: 0,
            last_decision: None,
            stats: ControllerStats::default(),
            nominal_saturated: false,
            saturated_steps: 0,
            mpc_steps: 0,
            forced: None,
        })
    }

    /// State dimension n.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Input dimension m.
    pub fn m(&self) -> usize {
        self.m
    }

    /// The decision period κ.
    pub fn kappa(&self) -> usize {
        self.config.kappa
    }

    /// The configuration the controller was built with.
    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// The input u_t (length m) to apply at the measured state x_t (length
    /// n, finite).
    ///
    /// At decision times t = κτ it runs the decision of eq. `eq:switch` with
    /// θ̂ = θ̂_t and x̄_τ = x_t, draws v̄_τ ~ U[−C, C]^{κm} from `rng` (always
    /// κm draws, whatever the mode) and forms ū_τ (eq. `controlall`); at
    /// t = κτ + i it returns block i of ū_τ. Always ‖u_t‖∞ ≤ u_max.
    ///
    /// Errors on a wrong length or non-finite x, and if the previous input
    /// has not been followed by [`observe`](Self::observe).
    pub fn input<R: Rng + ?Sized>(&mut self, x: &[f64], rng: &mut R, u: &mut [f64]) -> Result<()> {
        if self.pending {
            return Err(InputError::order("input", "observe() must report x_{t+1} first").into());
        }
        check_len("x", x, self.n)?;
        check_finite_vec("x", x)?;
        check_len("u", u, self.m)?;
        let i = self.t % self.config.kappa;
        if i == 0 {
            self.decide(x, rng)?;
        }
        u.copy_from_slice(&self.u_bar[i * self.m..(i + 1) * self.m]);
        self.x_prev.copy_from_slice(x);
        self.u_prev.copy_from_slice(u);
        self.pending = true;
        self.stats.steps += 1;
        self.saturated_steps += usize::from(self.nominal_saturated);
        self.mpc_steps += usize::from(self.mode == Mode::Mpc);
        Ok(())
    }

    /// Reports the measured x_{t+1} after the last [`input`](Self::input):
    /// the RLS update with (x_t, u_t, x_{t+1}) gives θ̂_{t+1} (eq. `RLS`).
    ///
    /// Errors (leaving the controller unchanged) on a wrong length or
    /// non-finite x_{t+1}, a sample so large that the estimator sums would
    /// overflow, or if there is no input to pair it with.
    pub fn observe(&mut self, x_next: &[f64]) -> Result<()> {
        if !self.pending {
            return Err(InputError::order("observe", "input() must come first").into());
        }
        self.rls.update(&self.x_prev, &self.u_prev, x_next)?;
        self.pending = false;
        self.t += 1;
        Ok(())
    }

    /// One decision at τ = t/κ (eq. `eq:switch`, `controlall`); writes ū_τ.
    fn decide<R: Rng + ?Sized>(&mut self, x: &[f64], rng: &mut R) -> Result<()> {
        let s = self.config.switch;
        self.problem.set_model(self.rls.a_hat(), self.rls.b_hat())?;
        let y_db = self.problem.deadbeat_cost_kept(x)?;
        let prev = self.mode;
        let mut d = Decision {
            tau: self.t / self.config.kappa,
            mode: prev,
            y_db,
            y_mpc: None,
            solve: None,
            fallback: false,
            shortcut: false,
        };
        let mpc = if let Some(forced) = self.forced {
            // An experiment's fixed mode: MPC still falls back to the
            // deadbeat law when the solve fails (counted), so the input
            // bound and the fallback accounting hold as in Algorithm 1.
            forced == Mode::Mpc && self.solve(x, &mut d).is_some()
        } else if y_db.lt(s.c_db) {
            // Line 1. Y_MPC ≤ Y_DB < c_DB < c_MPC, so line 2 cannot fire:
            // the solve is needed for π_MPC only.
            self.solve(x, &mut d).is_some()
        } else if prev == Mode::Deadbeat {
            // Lines 2 and 3 both give DB (line 3 keeps s_τ = DB): Y_MPC is
            // not needed, no solve.
            false
        } else if self.problem.lower_bound(x)?.ge(s.c_mpc) {
            // Y_MPC ≥ Qσ(x̄) ≥ c_MPC: line 2 fires without a solve.
            d.shortcut = true;
            self.stats.shortcut_skips += 1;
            false
        } else {
            // s_τ = MPC in the band: line 2 (DB) or line 3 (stay MPC).
            self.solve(x, &mut d).is_some_and(|info| info.cost().lt(s.c_mpc))
        };
        d.mode = if mpc { Mode::Mpc } else { Mode::Deadbeat };

        match d.mode {
            Mode::Mpc => self.u_bar.copy_from_slice(self.solver.first_input(&self.problem)),
            // π_DB(x̄) is the first input of Y_DB's rollout.
            Mode::Deadbeat => match self.problem.kept_deadbeat_inputs(x) {
                Some(u) => {
                    let p = self.u_bar.len();
                    self.u_bar.copy_from_slice(&u[..p]);
                }
                None => self.problem.deadbeat().input_unchecked(x, &mut self.u_bar),
            },
        }
        let bound = s.nominal_bound() * (1.0 - SATURATION_TOL);
        self.nominal_saturated = match d.mode {
            Mode::Mpc => lbmpc_plant::matrix::norm_inf(&self.u_bar) >= bound,
            Mode::Deadbeat => lbmpc_plant::matrix::norm2(&self.u_bar) >= bound,
        };
        for u in &mut self.u_bar {
            // π_DB is NaN only if the estimated model overflows (|θ̂| ≳
            // 1e300^{1/κ}); the zero input is then the only sane nominal law.
            if !u.is_finite() {
                *u = 0.0;
            }
            *u += s.c * (2.0 * rng.random::<f64>() - 1.0);
            // |π| ≤ u_max − C and |v| ≤ C, so this only removes round-off.
            *u = u.clamp(-s.u_max, s.u_max);
        }

        self.stats.decisions += 1;
        self.stats.mpc_decisions += usize::from(mpc);
        self.stats.switches += usize::from(d.mode != prev);
        self.mode = d.mode;
        self.last_decision = Some(d);
        Ok(())
    }

    /// Runs the MPC solver at x̄ for the current model and records it in `d`.
    /// Returns the info if the solve is usable; otherwise marks the fallback
    /// (counted, warm start dropped) and returns `None`.
    fn solve(&mut self, x: &[f64], d: &mut Decision) -> Option<MpcInfo> {
        // `x` is checked by `input` and the problem was just set, so the only
        // possible `Err` (bad input) cannot occur; treat it as a failure anyway.
        let info = self.solver.solve(&self.problem, x).ok();
        self.stats.solves += 1;
        if let Some(info) = info {
            self.stats.solver_iterations += info.iterations;
            d.solve = Some(info);
            d.y_mpc = Some(info.cost());
        }
        let usable = info.filter(|info| usable(info, d.y_db, self.solver.first_input(&self.problem)));
        if usable.is_none() {
            d.fallback = true;
            self.stats.solver_failures += 1;
            // A failed solve's iterate is no trustworthy warm start.
            self.solver.reset();
        }
        usable
    }

    /// Overrides the mode s_τ the next decision starts from (tests reach the
    /// s_τ = MPC branches at a fixed estimate this way).
    #[cfg(test)]
    pub(crate) fn set_mode(&mut self, mode: Mode) {
        self.mode = mode;
    }

    /// The MPC plan of the last decision when it applied the MPC law: the
    /// solver's N lifted inputs (N·κm, stage-major: û_0 = π_MPC(x̄_τ) first)
    /// for the model of [`problem`](Self::problem); `None` before the first
    /// decision and after a deadbeat one (fallbacks included).
    pub fn planned_inputs(&self) -> Option<&[f64]> {
        let d = self.last_decision.as_ref()?;
        (d.mode == Mode::Mpc).then(|| self.solver.inputs())
    }

    /// Makes every later decision take `mode` (MPC: a solve each decision,
    /// the deadbeat law only when the solve fails; DB: no solve) instead of
    /// the switch of eq. `eq:switch`, for experiments; `None` (the default)
    /// restores Algorithm 1. Kept across [`reset`](Self::reset).
    pub fn force_mode(&mut self, mode: Option<Mode>) {
        self.forced = mode;
    }

    /// The mode set by [`force_mode`](Self::force_mode), if any.
    pub fn forced_mode(&self) -> Option<Mode> {
        self.forced
    }

    /// The current mode s (s_0 = DB; after a decision, s_{τ+1}).
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The current estimate θ̂_t = [Â_t B̂_t] (n×(n+m)).
    pub fn theta_hat(&self) -> MatRef<'_, f64> {
        self.rls.theta()
    }

    /// The estimator.
    pub fn rls(&self) -> &Rls {
        &self.rls
    }

    /// The MPC problem of the last decision (model θ̂_{κτ}); before the first
    /// decision, the one of θ̂_0.
    pub fn problem(&self) -> &MpcProblem {
        &self.problem
    }

    /// The lifted input ū_τ of the last decision (κm, stage-major blocks of
    /// length m: u_{κτ+i} is block i). Zero before the first decision.
    pub fn lifted_input(&self) -> &[f64] {
        &self.u_bar
    }

    /// The time t of the next [`input`](Self::input) (the number of completed
    /// steps).
    pub fn time(&self) -> usize {
        self.t
    }

    /// The last decision, if any.
    pub fn last_decision(&self) -> Option<&Decision> {
        self.last_decision.as_ref()
    }

    /// The counters.
    pub fn stats(&self) -> &ControllerStats {
        &self.stats
    }

    /// Steps whose nominal input π_s(x̄_τ) (before the excitation) was at its
    /// bound u_max − C: the deadbeat saturation cut it, or the MPC box was
    /// active in û_0.
    pub fn saturated_steps(&self) -> usize {
        self.saturated_steps
    }

    /// Steps whose input was computed in MPC mode.
    pub fn mpc_steps(&self) -> usize {
        self.mpc_steps
    }

    /// Back to t = 0, θ̂_0, s = DB, zero counters, no last decision and no
    /// solver warm start, without reallocating: the same rng seed then
    /// reproduces the same trajectory bitwise.
    pub fn reset(&mut self) {
        self.rls.reset();
        self.solver.reset();
        self.mode = Mode::Deadbeat;
        self.u_bar.fill(0.0);
        self.pending = false;
        self.t = 0;
        self.last_decision = None;
        self.stats = ControllerStats::default();
        self.nominal_saturated = false;
        self.saturated_steps = 0;
        self.mpc_steps = 0;
    }
}

/// Whether a solve can be used (see the crate docs, "Fallback policy"): an
/// ok status (`ValueOverflow` included), a non-NaN value not above Y_DB, and
/// a finite π_MPC.
pub(crate) fn usable(info: &MpcInfo, y_db: CostValue, pi: &[f64]) -> bool {
    info.status.is_ok()
        && !info.log_value.is_nan()
        // (A NaN Y_DB — an overflowing deadbeat rollout — bounds nothing.)
        && (y_db.log_value.is_nan() || info.log_value <= y_db.log_value + ABOVE_Y_DB_SLACK)
        && pi.iter().all(|u| u.is_finite())
}
