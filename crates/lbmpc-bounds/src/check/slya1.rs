//! Proposition `SLya1` (inequality `ineq:1`): the expected one-decision
//! drift of the switched ISS function, by Monte Carlo at states, modes and
//! estimates taken from the closed loop's own histories.
//!
//! **What the proof derives.** With $V(x, \mathrm{DB}) = Y_{\mathrm{DB}}(x)$,
//! $V(x, \mathrm{MPC}) = \rho(Y_{\mathrm{MPC}}(x))$ (true-model costs, eqs.
//! `eq:optimalcostsat`, `eq:OptimalCost`; ρ of eq. `eq:rhodefinition`) and
//! $g(\bar x) = A^\kappa\bar x + \mathcal{R}_*(\pi_{s_{\tau+1}}(\bar x,\hat\theta) + \bar v)
//! + R_\kappa(A,I)\bar w$, the last display of the proof reads
//!
//! $$\mathbb{E}V(g(\bar x), s_{\tau+1}) - V(\bar x, s_\tau) \le
//! \ell_1\,\sigma(\bar x) + 8\mu_1 K m_2^2\sigma(\bar x) + K E_w^2 + \frac{K}{\mu_1}(E_w^4 + E_w^2),$$
//!
//! with $\ell_1$ the left side of `ineq:1`, $K = q_3^{\max}Q\gamma$
//! ($= q_3^{\max}L/(1-p^2)$), for every $\mu_1 > 0$; the proposition needs
//! $\mu_1 < \bar\mu = |\ell_1|/(8Km_2^2)$. This module evaluates the right
//! side at its infimum over $\mu_1 \in (0, \bar\mu]$ (the proof claims the
//! inequality for each such $\mu_1$), with $E_w = \bar E_w$.
//!
//! **What can and cannot be decided.** $E_w \ge \bar E_w$ adds
//! $(D_{\mathrm{DB}} + D_{\mathrm{MPC}}(\bar x_s))\|\mathcal{R}_*\|\|\hat\theta-\theta^*\|$ to the
//! exponent, and the paper gives neither Lipschitz constant nor the
//! thresholds $\bar\epsilon_1, \bar\epsilon_2, \bar\epsilon_3$ of `ineq:2`.
//! At $\hat\theta = \theta^*$ both are moot ($E_w = \bar E_w$, `ineq:2`
//! holds), so a drift above the bound there is a violation. At a
//! history estimate $\hat\theta \ne \theta^*$ the bound with $\bar E_w$ is
//! the smallest the proposition can mean: a drift below it holds for the
//! true $E_w$ a fortiori; a drift above it is undecidable from the paper
//! (and `ineq:2` cannot be checked there either). Every history point is
//! therefore evaluated twice, with its $\hat\theta$ and with $\theta^*$; the
//! verdict rests on the $\theta^*$ evaluations, and the history ones are
//! reported next to it (count above the bound, the smallest estimation
//! error at which that happens).
//!
//! **ρ.** Eq. `eq:rhodefinition` sets $\rho' = 1/(2\gamma)$ on
//! $[0, c_{\mathrm{MPC}} - c_3 + c_4]$, $\rho' = q_2$ on
//! $[c_{\mathrm{MPC}} - c_4, \infty)$ and a linear ramp between, which is
//! consistent only when $c_{\mathrm{MPC}} - c_3 + c_4 < c_{\mathrm{MPC}} - c_4$,
//! i.e. $c_4 < c_3/2$ — the opposite of the premise $c_3/2 < c_4$ printed
//! with Lemma `lem:rho_nesic` (docs/errata.md, T-2). The check uses
//! $c_4 \in (0, c_3/2)$ ([`Slya1Settings::c4`](crate::Slya1Settings::c4), default $c_3/16$) and
//! $\rho(0) = 0$, and requires (premise) that this ρ meets eq. `eq:lemma2_2`,
//! $\rho(s) \ge 2\gamma s$ for $s \ge c_{\mathrm{MPC}} - c_4$, which fails for
//! larger $c_4$ (docs/errata.md T-3).
//!
//! **Monte Carlo.** Each point draws `noise_draws` pairs $(\bar v, \bar w)$;
//! a point exceeds the bound when the sample mean minus [`DRIFT_Z`]
//! standard errors is above it (beyond [`ROUND_OFF_RTOL`](crate::ROUND_OFF_RTOL)
//! relative to the magnitudes involved).

use faer::Mat;
use lbmpc_mpc::{FastSolver, MpcProblem, MpcSolver};
use lbmpc_plant::{Lifted, Noise};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::Value;

use crate::check::episodes::Episodes;
use crate::check::model::{Mode, TrueModel};
use crate::check::report::{CheckItem, Verdict, Worst, WorstTracker, context, leq, num};
use crate::check::sampling::{item, sample_seed};
use crate::check::settings::CheckSettings;
use crate::error::{BoundsError, Result};
use crate::ew::{EwEstimate, EwSettings, estimate_ew};

/// Standard errors subtracted from a point's Monte Carlo drift before it
/// is compared with the bound: a one-sided 3σ test, so a correct
/// inequality is reported violated at one point with probability ≈ 0.13 %.
pub const DRIFT_Z: f64 = 3.0;

/// The ρ of eq. `eq:rhodefinition` with ρ(0) = 0: slope $k_0 = 1/(2\gamma)$
/// up to $a = c_{\mathrm{MPC}} - c_3 + c_4$, slope $k_1 = q_2$ from
/// $b = c_{\mathrm{MPC}} - c_4$ on, linear in the slope between.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Rho {
    k0: f64,
    k1: f64,
    a: f64,
    b: f64,
}

impl Rho {
    /// Errors unless $0 < c_4 < c_3/2$ (else the pieces overlap, docs/errata.md T-2).
    pub(crate) fn new(gamma: f64, q2: f64, c_mpc: f64, c3: f64, c4: f64) -> Result<Self> {
        if !(c4 > 0.0 && c4 < 0.5 * c3) {
            return Err(BoundsError::invalid(
                "slya1.c4",
                c4,
                &format!("must be in (0, c3/2) = (0, {}): eq:rhodefinition is inconsistent otherwise", 0.5 * c3),
            ));
        }
        Ok(Self { k0: 0.5 / gamma, k1: q2, a: c_mpc - c3 + c4, b: c_mpc - c4 })
    }

    /// ρ(b) − 2γb at b = c_MPC − c₄. Eq. `eq:lemma2_2` asks ρ(s) ≥ 2γs for
    /// all s ≥ b; since ρ' = q₂ ≥ 2γ there, that holds iff this is ≥ 0.
    /// (Eq. `eq:lemma2_1`, ρ(s) ≤ 2s/(3γ) on [0, a], always holds: ρ' = 1/(2γ).)
    pub(crate) fn lemma2_2_gap(&self, gamma: f64) -> f64 {
        self.value(self.b) - 2.0 * gamma * self.b
    }

    /// ρ(s) for s ≥ 0 (+∞ for s = +∞).
    pub(crate) fn value(&self, s: f64) -> f64 {
        let Self { k0, k1, a, b } = *self;
        if s <= a {
            return k0 * s;
        }
        let ramp = |t: f64| k0 * t + 0.5 * (k1 - k0) * t * t / (b - a);
        if s <= b { k0 * a + ramp(s - a) } else { k0 * a + ramp(b - a) + k1 * (s - b) }
    }
}

/// The right side of the drift inequality at one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct DriftBound {
    /// ℓ₁, the left side of `ineq:1` at Ē_w.
    pub(crate) ell1: f64,
    /// K = q₃^max Qγ.
    pub(crate) k: f64,
    /// m₂².
    pub(crate) m2_sq: f64,
    /// Ē_w.
    pub(crate) ew: f64,
}

impl DriftBound {
    /// $\bar\mu = |\ell_1|/(8Km_2^2)$ (+∞ if m₂² = 0).
    pub(crate) fn mu_max(&self) -> f64 {
        self.ell1.abs() / (8.0 * self.k * self.m2_sq)
    }

    /// The infimum over μ₁ ∈ (0, μ̄] of the right side at σ(x̄) = `sigma`,
    /// and the μ₁ attaining it.
    pub(crate) fn at(&self, sigma: f64) -> (f64, f64) {
        let e2 = self.ew * self.ew;
        let lin = 8.0 * self.k * self.m2_sq * sigma;
        let inv = self.k * (e2 * e2 + e2);
        let mu_opt = if lin > 0.0 { (inv / lin).sqrt() } else { f64::INFINITY };
        let mu = mu_opt.min(self.mu_max());
        let noise_terms = if mu.is_finite() && mu > 0.0 { lin * mu + inv / mu } else { 0.0 };
        (self.ell1 * sigma + self.k * e2 + noise_terms, mu)
    }
}

/// One point of the check: a lifted state, the mode s_τ it was reached in
/// and the estimate θ̂ the controller held there.
#[derive(Debug, Clone)]
pub(crate) struct DriftPoint {
    pub(crate) x: Vec<f64>,
    pub(crate) mode: Mode,
    pub(crate) a_hat: Mat<f64>,
    pub(crate) b_hat: Mat<f64>,
}

/// The Monte Carlo drift at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Drift {
    /// Sample mean of V(g(x̄), s_{τ+1}) − V(x̄, s_τ).
    pub(crate) mean: f64,
    /// Its standard error.
    pub(crate) stderr: f64,
    /// V(x̄, s_τ).
    pub(crate) v_x: f64,
    /// s_{τ+1} (decided with θ̂).
    pub(crate) next_mode: Mode,
    /// σ(x̄).
    pub(crate) sigma: f64,
}

/// V(·, s) with the true model: Y_DB, or ρ∘Y_MPC.
pub(crate) struct IssFunction<'m> {
    problem: &'m MpcProblem,
    solver: FastSolver,
    rho: Rho,
}

impl<'m> IssFunction<'m> {
    pub(crate) fn new(problem: &'m MpcProblem, rho: Rho) -> Self {
        Self { problem, solver: FastSolver::default(), rho }
    }

    /// V(x, mode) (+∞ if a cost is beyond f64 or a solve fails: such a
    /// point is reported, never silently dropped).
    pub(crate) fn value(&mut self, x: &[f64], mode: Mode) -> Result<f64> {
        Ok(match mode {
            Mode::Deadbeat => self.problem.deadbeat_cost(x)?.value(),
            Mode::Mpc => {
                let info = self.solver.solve(self.problem, x)?;
                if info.status.is_ok() { self.rho.value(info.cost().value()) } else { f64::INFINITY }
            }
        })
    }
}

/// Evaluates the drift at points: the true lifted model and its V, the
/// controller's model (re-set per point) and the draws.
pub(crate) struct DriftEvaluator<'m> {
    lifted: &'m Lifted,
    noise: &'m lbmpc_plant::NoiseModel,
    /// Excitation level C.
    c: f64,
    /// (c_DB, c_MPC) of eq. `eq:switch`.
    c_db: f64,
    c_mpc: f64,
    v: IssFunction<'m>,
    estimate: MpcProblem,
    solver: FastSolver,
    draws: usize,
}

impl<'m> DriftEvaluator<'m> {
    pub(crate) fn new(model: &'m TrueModel<'m>, rho: Rho, draws: usize) -> Self {
        let inputs = model.inputs;
        Self {
            lifted: &model.lifted,
            noise: &inputs.noise,
            c: inputs.c,
            c_db: inputs.c_db,
            c_mpc: inputs.c_mpc,
            v: IssFunction::new(&model.problem, rho),
            estimate: model.problem.clone(),
            solver: FastSolver::default(),
            draws,
        }
    }

    /// The decision of eq. `eq:switch` at x̄ from s_τ with the model of
    /// `self.estimate` (θ̂), writing π_{s_{τ+1}}(x̄, θ̂) to `u`. A failed
    /// solve (or one above Y_DB) falls back to DB, as the controller does.
    fn decide(&mut self, x: &[f64], prev: Mode, u: &mut [f64]) -> Result<Mode> {
        let problem = &self.estimate;
        let y_db = problem.deadbeat_cost(x)?;
        let usable = |info: &lbmpc_mpc::MpcInfo| info.status.is_ok() && info.log_value <= y_db.log_value + 1e-6;
        self.solver.reset();
        let mode = if y_db.lt(self.c_db) {
            let info = self.solver.solve(problem, x)?;
            if usable(&info) { Mode::Mpc } else { Mode::Deadbeat }
        } else if prev == Mode::Deadbeat || problem.lower_bound(x)?.ge(self.c_mpc) {
            Mode::Deadbeat
        } else {
            let info = self.solver.solve(problem, x)?;
            if usable(&info) && info.cost().lt(self.c_mpc) { Mode::Mpc } else { Mode::Deadbeat }
        };
        match mode {
            Mode::Mpc => u.copy_from_slice(self.solver.first_input(problem)),
            Mode::Deadbeat => problem.deadbeat().input_unchecked(x, u),
        }
        Ok(mode)
    }

    /// The Monte Carlo drift at `point`, with (v̄, w̄) drawn from `rng`.
    pub(crate) fn drift(&mut self, point: &DriftPoint, rng: &mut ChaCha8Rng) -> Result<Drift> {
        let (n, km) = (point.x.len(), self.lifted.r_b().ncols());
        let kappa = self.lifted.kappa();
        self.estimate.set_model(point.a_hat.as_ref(), point.b_hat.as_ref())?;
        let mut pi = vec![0.0; km];
        let next_mode = self.decide(&point.x, point.mode, &mut pi)?;
        let v_x = self.v.value(&point.x, point.mode)?;
        let (mut u, mut w, mut next) = (vec![0.0; km], vec![0.0; kappa * n], vec![0.0; n]);
        let (mut mean, mut m2) = (0.0, 0.0);
        for k in 0..self.draws {
            for (ui, p) in u.iter_mut().zip(&pi) {
                *ui = p + self.c * (2.0 * rng.random::<f64>() - 1.0);
            }
            for block in w.chunks_exact_mut(n) {
                self.noise.sample(rng, block);
            }
            self.lifted.step_unchecked(&point.x, &u, &w, &mut next);
            let y = self.v.value(&next, next_mode)?;
            let delta = y - mean;
            mean += delta / (k + 1) as f64;
            m2 += delta * (y - mean);
        }
        let stderr = (m2 / (self.draws - 1) as f64 / self.draws as f64).sqrt();
        Ok(Drift { mean: mean - v_x, stderr, v_x, next_mode, sigma: lbmpc_mpc::sigma(&point.x) })
    }
}

/// The decision indices sampled in an episode of `decisions` decisions.
pub(crate) fn point_times(decisions: u64, points: usize) -> Vec<u64> {
    if decisions == 0 {
        return Vec::new();
    }
    let last = (decisions - 1) as f64;
    let mut taus: Vec<u64> = (0..points)
        .map(|j| if points == 1 { 0 } else { (last * (j as f64 / (points - 1) as f64).powi(2)).floor() as u64 })
        .collect();
    taus.dedup();
    taus
}

/// The points of episode `episode` at `taus` (x̄_τ, s_τ, θ̂_{κτ}), or the
/// step at which its closed loop broke down.
fn history(
    episodes: &mut dyn Episodes,
    episode: usize,
    settings: &CheckSettings,
    kappa: u64,
    taus: &[u64],
) -> Result<std::result::Result<Vec<DriftPoint>, u64>> {
    let mut points = Vec::with_capacity(taus.len());
    let mut wanted = taus.iter().peekable();
    let ended = episodes.run(episode, settings.slya1.steps, &mut |s| {
        if s.t % kappa == 0 && wanted.peek().is_some_and(|&&tau| tau == s.t / kappa) {
            wanted.next();
            let n = s.x.len();
            points.push(DriftPoint {
                x: s.x.to_vec(),
                mode: if s.mpc { Mode::Mpc } else { Mode::Deadbeat },
                a_hat: s.theta_hat.subcols(0, n).to_owned(),
                b_hat: s.theta_hat.subcols(n, s.theta_hat.ncols() - n).to_owned(),
            });
        }
    })?;
    Ok(ended.map_or(Ok(points), Err))
}

/// Tally of one family of points (history θ̂, or θ*).
#[derive(Default)]
struct Tally {
    count: usize,
    exceed: usize,
    unrepresentable: usize,
    /// The smallest (bound − drift)/(|bound| + V(x̄)) seen.
    min_margin: f64,
    /// The smallest ‖θ̂ − θ*‖₂ of a point above the bound.
    min_error_exceeding: f64,
    /// The largest ‖θ̂ − θ*‖₂ of a point.
    max_error: f64,
}

impl Tally {
    /// Empty, with the minima at +∞.
    fn new() -> Self {
        Self { min_margin: f64::INFINITY, min_error_exceeding: f64::INFINITY, ..Self::default() }
    }
}

/// What the premise of Proposition `SLya1` needs, as far as it is computable.
struct Premise {
    holds: bool,
    text: String,
}

fn premise(model: &TrueModel<'_>, ew: &EwEstimate, ell1: f64, rho_gap: f64) -> Premise {
    let inputs = model.inputs;
    let a2 = model.assumption2.holds;
    let h = model.constants.horizon_lemma();
    let thresholds = inputs.thresholds_ok();
    let moments = ew.expectation_finite;
    let ineq1 = moments && ell1 < 0.0;
    let yes = |b: bool| if b { "holds" } else { "fails" };
    let rho_ok = rho_gap >= 0.0;
    Premise {
        holds: a2 && h.holds && thresholds && ineq1 && rho_ok,
        text: format!(
            "Assumption 2 ({}); N = {} > 1 + gamma^2 = {:.6} ({}); c_MPC - c3 >= c_DB ({}); \
             exponential moments of the noise finite ({}); ineq:1 with E_w = {:.6}: lhs = {:.6} ({}); \
             rho of eq:rhodefinition meets eq:lemma2_2: rho(b) - 2 gamma b = {:.6} ({}); \
             ineq:2 not checkable (epsilon_1..3 not explicit) except at theta_hat = theta*",
            yes(a2),
            inputs.horizon,
            h.bound,
            yes(h.holds),
            yes(thresholds),
            yes(moments),
            ew.ew_bar,
            ell1,
            yes(ineq1),
            rho_gap,
            yes(rho_ok),
        ),
    }
}

/// ‖[Â B̂] − [A B]‖₂ of a point.
fn estimation_error(point: &DriftPoint, a: &Mat<f64>, b: &Mat<f64>) -> f64 {
    let (n, m) = (a.nrows(), b.ncols());
    let diff = Mat::from_fn(n, n + m, |i, j| {
        if j < n { point.a_hat[(i, j)] - a[(i, j)] } else { point.b_hat[(i, j - n)] - b[(i, j - n)] }
    });
    lbmpc_plant::matrix::spectral_norm(diff.as_ref())
}

/// The ρ of the item and its c₄ (`settings.slya1.c4`, default c₃/16);
/// errors unless 0 < c₄ < c₃/2. [`run_checks`](crate::run_checks) calls
/// it before the first item, so a bad c₄ fails fast.
pub(crate) fn rho_for(model: &TrueModel<'_>, settings: &CheckSettings) -> Result<(Rho, f64)> {
    let (inputs, k) = (model.inputs, &model.constants);
    let c4 = settings.slya1.c4.unwrap_or(inputs.c3 / 16.0);
    Ok((Rho::new(k.gamma, k.q2, inputs.c_mpc, inputs.c3, c4)?, c4))
}

/// Item `slya1`.
pub(crate) fn check_slya1(
    model: &TrueModel<'_>,
    settings: &CheckSettings,
    episodes: &mut dyn Episodes,
) -> Result<CheckItem> {
    let s = &settings.slya1;
    s.validate()?;
    let inputs = model.inputs;
    let k = &model.constants;
    let (rho, c4) = rho_for(model, settings)?;
    let ew = estimate_ew(
        &model.lifted,
        inputs.c,
        &inputs.noise,
        &EwSettings { samples: s.ew_samples, seed: settings.seed },
    )?;
    let ell1 = if ew.expectation_finite { k.condition_iss_lhs(ew.ew_bar) } else { f64::INFINITY };
    let bound = DriftBound { ell1, k: k.q3_max * k.q * k.gamma, m2_sq: k.m2_sq, ew: ew.ew_bar };
    let premise = premise(model, &ew, ell1, rho.lemma2_2_gap(k.gamma));

    let taus = point_times(s.steps.div_ceil(inputs.kappa as u64), s.points);
    let mut eval = DriftEvaluator::new(model, rho, s.noise_draws);
    let (a_star, b_star) = (inputs.a.clone(), inputs.b.clone());
    let mut worst = WorstTracker::default();
    let (mut hist, mut star) = (Tally::new(), Tally::new());
    let mut episode_errors = Vec::new();
    for e in 0..s.episodes {
        let points = match history(episodes, e, settings, inputs.kappa as u64, &taus)? {
            Ok(p) => p,
            Err(t) => {
                episode_errors.push(format!("episode {e}: the closed loop broke down at t = {t}"));
                continue;
            }
        };
        for (j, p) in points.iter().enumerate() {
            let at_star = DriftPoint { a_hat: a_star.clone(), b_hat: b_star.clone(), ..p.clone() };
            for (family, point, tally) in [("theta_hat", p, &mut hist), ("theta_star", &at_star, &mut star)] {
                let index = (e * taus.len() + j) * 2 + usize::from(family == "theta_star");
                let point_seed = sample_seed(settings.seed, item::SLYA1_DRAWS, index as u64);
                let mut rng = ChaCha8Rng::seed_from_u64(point_seed);
                let d = eval.drift(point, &mut rng)?;
                tally.count += 1;
                let (b, mu) = bound.at(d.sigma);
                if !(d.mean.is_finite() && d.v_x.is_finite() && b.is_finite()) {
                    tally.unrepresentable += 1;
                    continue;
                }
                let scale = b.abs() + d.v_x.abs() + (d.mean + d.v_x).abs();
                let exceeds = !leq(d.mean - DRIFT_Z * d.stderr, b, scale);
                tally.exceed += usize::from(exceeds);
                let error = estimation_error(point, &a_star, &b_star);
                tally.max_error = tally.max_error.max(error);
                if exceeds {
                    tally.min_error_exceeding = tally.min_error_exceeding.min(error);
                }
                let margin = (b - d.mean) / (b.abs() + d.v_x);
                tally.min_margin = tally.min_margin.min(margin);
                worst.offer(-margin, || Worst {
                    quantity: "(E V(g(x), s+) - V(x, s) - bound) / (|bound| + V(x, s))".into(),
                    value: -margin,
                    bound: Some(0.0),
                    sample: index,
                    sample_seed: point_seed,
                    state: p.x.clone(),
                    context: context([
                        ("estimate", Value::String(family.into())),
                        ("estimation_error", num(error)),
                        ("episode", num(e as f64)),
                        ("tau", num(taus[j] as f64)),
                        ("mode", Value::String(point.mode.as_str().into())),
                        ("next_mode", Value::String(d.next_mode.as_str().into())),
                        ("drift", num(d.mean)),
                        ("drift_stderr", num(d.stderr)),
                        ("bound", num(b)),
                        ("mu1", num(mu)),
                        ("v_x", num(d.v_x)),
                        ("sigma_x", num(d.sigma)),
                        ("c4", num(c4)),
                    ]),
                });
            }
        }
    }
    // Only θ̂ = θ* is decidable (module docs): the verdict rests on those
    // points; the history points are reported alongside.
    let verdict = if !premise.holds || star.count == star.unrepresentable {
        Verdict::NotApplicable
    } else if star.exceed > 0 {
        Verdict::Violated
    } else {
        Verdict::Holds
    };
    let family = |t: &Tally, what: &str| {
        format!(
            "{what}: {} of {} points above the bound{}{}, smallest margin (bound - drift)/(|bound| + V) = {:.4}",
            t.exceed,
            t.count,
            if t.exceed > 0 {
                format!(
                    " (all at ||theta_hat - theta*||_2 >= {:.4}; largest error sampled {:.4})",
                    t.min_error_exceeding, t.max_error
                )
            } else {
                String::new()
            },
            if t.unrepresentable > 0 {
                format!(" ({} beyond f64, not compared)", t.unrepresentable)
            } else {
                String::new()
            },
            t.min_margin
        )
    };
    let detail = format!(
        "E[V(g(x), s_tau+1)] - V(x, s_tau) <= ell1 sigma(x) + K E_w^2 + inf over mu1 in (0, {:.4e}] of \
         (8 mu1 K m2^2 sigma(x) + K (E_w^4 + E_w^2)/mu1), K = q3_max Q gamma = {:.6}, E_w = E_w bar = {:.6}, \
         {} draws per point, {DRIFT_Z} standard errors; {}; {}{}{}",
        bound.mu_max(),
        bound.k,
        ew.ew_bar,
        s.noise_draws,
        family(&star, "at theta*"),
        family(
            &hist,
            "at the history theta_hat (not in the verdict: E_w >= E_w bar there and ineq:2 is not checkable, \
             D_DB, D_MPC and epsilon_1..3 are not explicit)"
        ),
        if episode_errors.is_empty() { String::new() } else { format!("; stopped: {}", episode_errors.join("; ")) },
        if premise.holds { String::new() } else { "; the premise fails, so nothing is claimed".into() },
    );
    Ok(CheckItem {
        name: "slya1".into(),
        label: "SLya1".into(),
        verdict,
        worst: worst.into_worst(),
        samples: hist.count + star.count,
        premise: premise.text,
        detail,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::inputs::TheoremInputs;
    use lbmpc_plant::{NoiseModel, mat_from_rows};

    /// x⁺ = 0.5x + u + w, w ~ N(0, 0.01²), tuned so that every computable
    /// premise of Proposition `SLya1` holds (N = 35, u_max = 9, C = 0.05,
    /// R = 1e-5, c_MPC = 2c₃ = 100, c_DB = 40).
    fn scalar(horizon: usize) -> TheoremInputs {
        TheoremInputs {
            a: mat_from_rows("A", &[vec![0.5]]).unwrap(),
            b: mat_from_rows("B", &[vec![1.0]]).unwrap(),
            kappa: 1,
            u_max: 9.0,
            c: 0.05,
            q: 1.0,
            r: Mat::from_fn(1, 1, |_, _| 1e-5),
            horizon,
            c_mpc: 100.0,
            c_db: 40.0,
            c3: 50.0,
            noise: NoiseModel::gaussian(vec![0.01]).unwrap(),
            xi: None,
        }
    }

    /// Composite Simpson weights on `intervals` (even) sub-intervals of [lo, hi].
    fn simpson(lo: f64, hi: f64, intervals: usize) -> Vec<(f64, f64)> {
        let h = (hi - lo) / intervals as f64;
        (0..=intervals)
            .map(|i| {
                let w = if i == 0 || i == intervals {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                (lo + i as f64 * h, w * h / 3.0)
            })
            .collect()
    }

    /// E[V(g(x̄), DB)] − V(x̄, DB) at x̄ = 3 in closed form: the deadbeat input
    /// −1.5 sends x̄ to 0 exactly, so g = v + w, and from any n the deadbeat
    /// rollout is π = −n/2, then 0 forever: V(n, DB) = σ(n) + R n²/4. The
    /// expectation over v ~ U[−C, C], w ~ N(0, s²) is a 2-D Simpson rule
    /// (400 × 800 intervals, w over ±8s; error far below the Monte Carlo's).
    #[test]
    fn drift_matches_quadrature_on_a_scalar_system() {
        let inputs = scalar(35);
        let model = TrueModel::new(&inputs).unwrap();
        let k = &model.constants;
        let rho = Rho::new(k.gamma, k.q2, 100.0, 50.0, 12.5).unwrap();
        let mut eval = DriftEvaluator::new(&model, rho, 20_000);
        let x0 = 3.0_f64;
        let point = DriftPoint { x: vec![x0], mode: Mode::Deadbeat, a_hat: inputs.a.clone(), b_hat: inputs.b.clone() };
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let d = eval.drift(&point, &mut rng).unwrap();
        assert_eq!(d.next_mode, Mode::Deadbeat);

        let (c, s, r) = (0.05, 0.01, 1e-5);
        let v_of = |n: f64| (n.abs().exp() - 1.0).powi(2) + r * n * n / 4.0;
        let v_x = (x0.exp() - 1.0).powi(2) + r * 1.5 * 1.5;
        let gauss = |w: f64| (-0.5 * (w / s).powi(2)).exp() / (s * (2.0 * std::f64::consts::PI).sqrt());
        let mut expectation = 0.0;
        for (v, wv) in simpson(-c, c, 400) {
            for (w, ww) in simpson(-8.0 * s, 8.0 * s, 800) {
                expectation += wv / (2.0 * c) * ww * gauss(w) * v_of(v + w);
            }
        }
        let exact = expectation - v_x;
        assert!((d.v_x - v_x).abs() <= 1e-12 * v_x, "V(x) = {} vs {v_x}", d.v_x);
        // σ(n) = n² + |n|³ + O(n⁴): E V(g) ≈ C²/3 + s² + E|n|³ ≈ 9.3e-4 + 3e-5 + 1e-5.
        assert!(expectation > 9.3e-4 && expectation < 1.0e-3, "{expectation}");
        assert!((d.mean - exact).abs() < 4.0 * d.stderr, "MC {} ± {} vs quadrature {exact}", d.mean, d.stderr);
        assert!(d.stderr < 1e-2 * expectation, "stderr {}", d.stderr);

        // The bound there, and the verdict the exact value implies.
        let ew = estimate_ew(&model.lifted, c, &inputs.noise, &EwSettings { samples: 100_000, seed: 1 }).unwrap();
        let bound = DriftBound {
            ell1: k.condition_iss_lhs(ew.ew_bar),
            k: k.q3_max * k.q * k.gamma,
            m2_sq: k.m2_sq,
            ew: ew.ew_bar,
        };
        let (b, mu) = bound.at(lbmpc_mpc::sigma(&[x0]));
        assert!(bound.ell1 < 0.0 && mu > 0.0 && mu <= bound.mu_max());
        assert!(exact < b, "the exact drift {exact} is below the bound {b}");
    }

    #[test]
    fn the_bound_is_the_infimum_over_admissible_mu() {
        let bound = DriftBound { ell1: -0.25, k: 8.0, m2_sq: 1.0 / 34.0, ew: 0.03 };
        for sigma in [0.0, 1e-6, 1.0, 400.0, 1e6] {
            let (b, mu) = bound.at(sigma);
            let rhs = |m: f64| {
                let e2: f64 = 0.03 * 0.03;
                -0.25 * sigma + 8.0 * e2 + 8.0 * m * 8.0 / 34.0 * sigma + 8.0 * (e2 * e2 + e2) / m
            };
            assert!((rhs(mu) - b).abs() <= 1e-12 * b.abs().max(1.0), "{sigma}");
            for f in [0.5, 0.9, 0.99] {
                assert!(rhs(mu * f) >= b - 1e-12 * b.abs().max(1.0), "σ = {sigma}: μ·{f} gives less");
            }
            assert!(mu <= bound.mu_max());
        }
    }

    #[test]
    fn rho_is_continuous_convex_with_the_stated_slopes() {
        let (gamma, q2) = (1.1, 8.8);
        let rho = Rho::new(gamma, q2, 100.0, 50.0, 10.0).unwrap();
        let (a, b) = (60.0, 90.0);
        let h = 1e-6;
        let slope = |s: f64| (rho.value(s + h) - rho.value(s - h)) / (2.0 * h);
        assert!((slope(30.0) - 0.5 / gamma).abs() < 1e-6);
        assert!((slope(200.0) - q2).abs() < 1e-6);
        assert!((slope(75.0) - (0.5 / gamma + 0.5 * (q2 - 0.5 / gamma))).abs() < 1e-6);
        for s in [a, b] {
            assert!((rho.value(s + 1e-9) - rho.value(s - 1e-9)).abs() < 1e-7, "jump at {s}");
        }
        assert_eq!(rho.value(0.0).to_bits(), 0.0_f64.to_bits());
        // T-3: with c₄ = c₃/4 (c_MPC = 2c₃ = 100, γ ≈ 1, q₂ = 8γ) ρ misses eq:lemma2_2 at
        // b = 87.5: ρ(b) = 0.5·62.5 + (0.5 + 8)·25/2 = 137.5 < 2γb = 175; c₄ = c₃/16 meets it.
        let g1 = 1.0 + 1e-5;
        let quarter = Rho::new(g1, 8.0 * g1, 100.0, 50.0, 12.5).unwrap();
        assert!((quarter.value(87.5) - (0.5 / g1 * 62.5 + (0.5 / g1 + 8.0 * g1) * 12.5)).abs() < 1e-9);
        assert!(quarter.lemma2_2_gap(g1) < -37.0, "{}", quarter.lemma2_2_gap(g1));
        assert!(Rho::new(g1, 8.0 * g1, 100.0, 50.0, 50.0 / 16.0).unwrap().lemma2_2_gap(g1) > 18.0);
        // The printed premise c₃/2 < c₄ makes the pieces overlap: refused, with the reason.
        let e = Rho::new(gamma, q2, 100.0, 50.0, 30.0).unwrap_err().to_string();
        assert!(e.contains("slya1.c4 = 30 is invalid: must be in (0, c3/2) = (0, 25)"), "{e}");
    }

    #[test]
    fn point_times_are_dense_early_and_cover_the_episode() {
        assert_eq!(point_times(101, 5), vec![0, 6, 25, 56, 100]);
        assert_eq!(point_times(3, 8), vec![0, 1, 2]);
        assert_eq!(point_times(10, 1), vec![0]);
        assert!(point_times(0, 4).is_empty());
    }
}
