//! The controllers that, like Algorithm 1, decide every κ steps on the
//! lifted model and apply the lifted input ū_τ block by block:
//! `oracle`, `oracle_mpc`, `ce_mpc` and `deadbeat_only`.

use faer::MatRef;
use lbmpc_mpc::{CostValue, MpcInfo, MpcProblem, MpcSolver, Solver};
use lbmpc_plant::matrix::{norm_inf, norm2};
use lbmpc_plant::{Policy, PolicyError, PolicyStats};
use lbmpc_rls::Rls;
use rand::{Rng, RngExt};

use crate::error::Result;
use crate::settings::{BaselineSettings, Exploration};
use crate::step::Alternation;

/// A solve whose value exceeds Y_DB by more than this (in ln Y) is wrong
/// (the deadbeat sequence is feasible, so Y_MPC ≤ Y_DB) and counts as a
/// failure — the rule of `lbmpc-switch`.
const ABOVE_Y_DB_SLACK: f64 = 1e-6;

/// A nominal input within this relative distance of u_max − C counts as
/// saturated (the rule of `lbmpc-switch`).
const SATURATION_TOL: f64 = 1e-9;

/// The nominal law of a block controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BlockLaw {
    /// Algorithm 1's hysteresis between π_DB and π_MPC (eq. `eq:switch`).
    Switching,
    /// π_MPC at every decision; a failed solve falls back to π_DB (counted).
    Mpc,
    /// π_DB at every decision (eq. `controllaw_sat`).
    Deadbeat,
}

/// A κ-step block controller: a nominal law ([`BlockLaw`]) on either the
/// true model or the RLS estimate, plus (optionally) Algorithm 1's uniform
/// excitation v̄_τ ~ U[−C, C]^{κm}, drawn as κm uniforms per decision in
/// block order exactly as `lbmpc-switch` draws them.
///
/// | name | model | law | excitation |
/// |---|---|---|---|
/// | `oracle` | true (A, B) | switching (eq. `eq:switch`) | none |
/// | `oracle_mpc` | true (A, B) | MPC | none |
/// | `ce_mpc` | RLS θ̂_t | MPC | U[−C, C] |
/// | `ce_mpc_decaying` | RLS θ̂_t | MPC | U[−C_t, C_t], C_t = C·min(1, (t/t₀)^{−α}) |
/// | `deadbeat_only` | RLS θ̂_t | π_DB | U[−C, C] |
///
/// All nominal laws keep ‖π‖∞ ≤ u_max − C (the MPC box, the deadbeat
/// saturation), so ‖u‖∞ ≤ u_max for any estimate; a final clamp removes
/// the round-off of the addition, and a non-finite nominal input (only
/// from an overflowing estimate) is replaced by 0.
#[derive(Debug)]
pub struct BlockController {
    name: &'static str,
    law: BlockLaw,
    settings: BaselineSettings,
    /// `None`: the model is known (the problem holds the true lifted model).
    rls: Option<Rls>,
    /// The excitation schedule; `None`: no excitation (the oracles).
    exploration: Option<Exploration>,
    problem: MpcProblem,
    solver: Solver,
    mpc_mode: bool,
    nominal_saturated: bool,
    u_bar: Vec<f64>,
    step: Alternation,
    stats: PolicyStats,
}

impl BlockController {
    fn build(
        name: &'static str,
        law: BlockLaw,
        settings: &BaselineSettings,
        truth: Option<(MatRef<'_, f64>, MatRef<'_, f64>)>,
        exploration: Option<Exploration>,
    ) -> Result<Self> {
        let cost = settings.validate()?;
        if let Some(e) = exploration {
            e.validate()?;
        }
        let (n, m, kappa) = (settings.n(), settings.m(), settings.kappa);
        let (rls, problem) = match truth {
            Some((a, b)) => {
                settings.check_truth(a, b)?;
                (None, MpcProblem::new(a, b, kappa, cost)?)
            }
            None => (
                Some(Rls::from_ab(settings.a0.as_ref(), settings.b0.as_ref(), settings.rls)?),
                MpcProblem::new(settings.a0.as_ref(), settings.b0.as_ref(), kappa, cost)?,
            ),
        };
        Ok(Self {
            name,
            law,
            settings: settings.clone(),
            rls,
            exploration,
            problem,
            solver: Solver::new(&settings.solver)?,
            mpc_mode: false,
            nominal_saturated: false,
            u_bar: vec![0.0; kappa * m],
            step: Alternation::new(n, m),
            stats: PolicyStats::default(),
        })
    }

    /// `oracle`: Algorithm 1's switching with the true (A, B) — no
    /// estimation, no excitation (v̄ ≡ 0), nominal inputs in u_max − C. The
    /// reference of regret.
    pub fn oracle(settings: &BaselineSettings, a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Result<Self> {
        Self::build("oracle", BlockLaw::Switching, settings, Some((a, b)), None)
    }

    /// `oracle_mpc`: π_MPC with the true (A, B) at every decision, no
    /// excitation, box u_max − C.
    pub fn oracle_mpc(settings: &BaselineSettings, a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Result<Self> {
        Self::build("oracle_mpc", BlockLaw::Mpc, settings, Some((a, b)), None)
    }

    /// `ce_mpc`: certainty-equivalent MPC on the RLS estimate without the
    /// hysteresis (π_MPC at every decision, π_DB when a solve fails), with
    /// Algorithm 1's excitation.
    pub fn ce_mpc(settings: &BaselineSettings) -> Result<Self> {
        Self::build("ce_mpc", BlockLaw::Mpc, settings, None, Some(Exploration::Constant))
    }

    /// `ce_mpc_decaying`: `ce_mpc` whose excitation shrinks,
    /// v̄ ~ U[−C_t, C_t]^{κm} with C_t = C·min(1, (t/t₀)^{−α}) at the
    /// decision time t ([`Exploration::Power`]); the nominal box stays
    /// u_max − C. The draws are those of `ce_mpc`, scaled by C_t/C.
    pub fn ce_mpc_decaying(settings: &BaselineSettings, t0: usize, alpha: f64) -> Result<Self> {
        Self::build("ce_mpc_decaying", BlockLaw::Mpc, settings, None, Some(Exploration::Power { t0, alpha }))
    }

    /// `deadbeat_only`: RLS plus the saturated deadbeat law plus the excitation.
    pub fn deadbeat_only(settings: &BaselineSettings) -> Result<Self> {
        Self::build("deadbeat_only", BlockLaw::Deadbeat, settings, None, Some(Exploration::Constant))
    }

    /// The nominal law.
    pub fn law(&self) -> BlockLaw {
        self.law
    }

    fn try_input(&mut self, x: &[f64], rng: &mut dyn Rng, u: &mut [f64]) -> Result<()> {
        self.step.check_input(x, u)?;
        let m = self.settings.m();
        let i = self.step.t() % self.settings.kappa;
        if i == 0 {
            self.decide(x, rng)?;
        }
        u.copy_from_slice(&self.u_bar[i * m..(i + 1) * m]);
        self.step.applied(x, u);
        self.stats.steps += 1;
        self.stats.saturated_steps += usize::from(self.nominal_saturated);
        self.stats.mpc_steps += usize::from(self.mpc_mode);
        Ok(())
    }

    /// One decision: the nominal law at x̄_τ = x, then the excitation.
    fn decide(&mut self, x: &[f64], rng: &mut dyn Rng) -> Result<()> {
        if let Some(rls) = &self.rls {
            self.problem.set_model(rls.a_hat(), rls.b_hat())?;
        }
        let y_db = self.problem.deadbeat_cost(x)?;
        let prev = self.mpc_mode;
        let mpc = match self.law {
            BlockLaw::Deadbeat => false,
            BlockLaw::Mpc => self.solve(x, y_db).is_some(),
            BlockLaw::Switching => {
                // eq. `eq:switch` with the exact shortcuts of lbmpc-switch
                // (see its crate docs): Y_DB < c_DB → MPC (the solve only
                // gives π_MPC); s_τ = DB otherwise → DB without a solve;
                // Qσ(x̄) ≥ c_MPC → DB without a solve; else the solve decides.
                let s = &self.settings;
                if y_db.lt(s.c_db) {
                    self.solve(x, y_db).is_some()
                } else if !prev || self.problem.lower_bound(x)?.ge(s.c_mpc) {
                    false
                } else {
                    let c_mpc = s.c_mpc;
                    self.solve(x, y_db).is_some_and(|info| info.cost().lt(c_mpc))
                }
            }
        };
        if mpc {
            self.u_bar.copy_from_slice(self.solver.first_input(&self.problem));
        } else {
            self.problem.deadbeat().input_unchecked(x, &mut self.u_bar);
        }
        let bound = self.settings.nominal_bound() * (1.0 - SATURATION_TOL);
        self.nominal_saturated = if mpc { norm_inf(&self.u_bar) >= bound } else { norm2(&self.u_bar) >= bound };
        let u_max = self.settings.u_max;
        let half_width = self.exploration.map(|e| e.half_width(self.settings.c, self.step.t()));
        for u in &mut self.u_bar {
            if !u.is_finite() {
                *u = 0.0;
            }
            if let Some(c) = half_width {
                *u += c * (2.0 * rng.random::<f64>() - 1.0);
            }
            *u = u.clamp(-u_max, u_max);
        }
        self.stats.switches += usize::from(self.law == BlockLaw::Switching && mpc != prev);
        self.mpc_mode = mpc;
        Ok(())
    }

    /// Runs the solver; `Some` if the solve is usable (ok status, value not
    /// above Y_DB, finite π_MPC), else counts the failure and drops the warm
    /// start.
    fn solve(&mut self, x: &[f64], y_db: CostValue) -> Option<MpcInfo> {
        let info = self.solver.solve(&self.problem, x).ok();
        self.stats.solves += 1;
        let pi = self.solver.first_input(&self.problem);
        let usable = info.filter(|info| {
            info.status.is_ok()
                && !info.log_value.is_nan()
                && (y_db.log_value.is_nan() || info.log_value <= y_db.log_value + ABOVE_Y_DB_SLACK)
                && pi.iter().all(|u| u.is_finite())
        });
        if usable.is_none() {
            self.stats.solver_failures += 1;
            self.solver.reset();
        }
        usable
    }
}

impl Policy for BlockController {
    fn name(&self) -> &str {
        self.name
    }

    fn input(&mut self, x: &[f64], rng: &mut dyn Rng, u: &mut [f64]) -> std::result::Result<(), PolicyError> {
        self.try_input(x, rng, u).map_err(|e| e.to_policy_error(self.name))
    }

    fn observe(&mut self, x_next: &[f64]) -> std::result::Result<(), PolicyError> {
        self.step.observe(x_next, self.rls.as_mut()).map_err(|e| e.to_policy_error(self.name))
    }

    fn theta_hat(&self) -> Option<MatRef<'_, f64>> {
        self.rls.as_ref().map(Rls::theta)
    }

    fn stats(&self) -> PolicyStats {
        self.stats
    }

    fn reset(&mut self) {
        // The problem's model is set from θ̂ at every decision, so resetting
        // the estimator is enough.
        if let Some(rls) = &mut self.rls {
            rls.reset();
        }
        self.solver.reset();
        self.mpc_mode = false;
        self.nominal_saturated = false;
        self.u_bar.fill(0.0);
        self.step.reset();
        self.stats = PolicyStats::default();
    }
}
