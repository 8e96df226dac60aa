//! Numerical verification of the paper's lemmas and propositions with the
//! true model (docs/errata.md, "Findings of the numerical verification").
//!
//! | item `name` | paper label | statement checked |
//! |---|---|---|
//! | `temp2` | `temp2` | $e^{\lvert g^{\mathrm{sat}}(x)\rvert} - 1 \le p\,(e^{\lvert x\rvert} - 1)$ |
//! | `sandwich` | `eq:sandboundVsat`, `eq:sandboundVMPC` | $Q\sigma(x) \le Y_{\mathrm{MPC}}(x) \le Y_{\mathrm{DB}}(x) \le \gamma Q\sigma(x)$ |
//! | `decrease_db` | `lem:lyasat` (eq. `eq:onestepdecrease_sat`) | $Y_{\mathrm{DB}}(g^{\mathrm{sat}}(x)) - Y_{\mathrm{DB}}(x) \le -Q\sigma(x) + \frac{\gamma^2 Q\sigma(x)}{N-1}$ |
//! | `decrease_mpc` | `MPCwithoutterminal` (eq. `Y1decreasetrueparam`) | $Y_{\mathrm{MPC}}(g^{\mathrm{MPC}}(x)) - Y_{\mathrm{MPC}}(x) \le -Q\sigma(x) + \frac{\gamma^2 Q\sigma(x)}{N-1}$ |
//! | `lipschitz_db` | `lem:loballipschitzDB` | empirical $D_{\mathrm{DB}}$; existence (global in x) |
//! | `lipschitz_mpc` | `localxlipschitzMPC` | empirical $D_{\mathrm{MPC}}(\bar x_s)$ |
//! | `bmsb` | `lemma_BMSB` | $\hat p_{\mathrm{PE}}$ for a given (or chosen) $c_{\mathrm{PE}}$ |
//! | `non_asymp_bound` | `non-asymp bound` | fraction of episodes with $\|\hat\theta_t-\theta^*\|_2 \le \epsilon_t\ \forall t \ge T_{\text{burn-in}}$ is $\ge 1-\delta$ |
//! | `slya1` | `SLya1` (`ineq:1`) | $\mathbb{E}V(g(\bar x), s_{\tau+1}) - V(\bar x, s_\tau) \le$ the proof's bound, at closed-loop points ([`Slya1Settings`]) |
//!
//! Here $g^{\mathrm{sat}}(x) = A^\kappa x + \mathcal{R}_*\mathrm{sat}_{u_{\max}-C}(-\mathcal{R}_*^\dagger A^\kappa x)$
//! and $g^{\mathrm{MPC}}(x) = A^\kappa x + \mathcal{R}_*\pi_{\mathrm{MPC}}(x,\theta^*)$ are the
//! noiseless lifted (κ-step) closed loops of the proofs, and $Y_{\mathrm{DB}}$,
//! $Y_{\mathrm{MPC}}$ are evaluated with the true model (eqs.
//! `eq:optimalcostsat`, `eq:OptimalCost`).
//!
//! States are drawn with uniform directions at each norm of
//! [`CheckSettings::scales`] (default 0.01 … 1000, so σ(x) overflows f64 for
//! the largest; every comparison is done on logarithms or on ratios to
//! $Q\sigma(x)$). Each inequality is accepted up to the relative round-off
//! allowance [`ROUND_OFF_RTOL`] = 1e-9 and nothing more.
//!
//! Items `non_asymp_bound` and `slya1` look at closed-loop episodes of
//! Algorithm 1, which this crate does not run: [`run_checks`] takes them as
//! an [`Episodes`] (lbmpc-studies runs them through the workspace's closed
//! loop, so the check's episode e is `lbmpc run`'s episode e). Everything
//! else here samples states and noise with no closed loop.
//!
//! Verdicts: `holds` (no sample contradicts it), `violated` (the worst case
//! is reported and reproducible from `seed` and its `sample`/`sample_seed`),
//! `not_applicable` (a premise fails, e.g. N ≤ 1 + γ², or — for the two
//! Lipschitz constants — the paper states no value to verify; the observed
//! numbers are reported regardless).

mod bmsb;
mod contraction;
mod ensemble;
mod episodes;
mod lipschitz;
mod lyapunov;
mod model;
mod report;
mod sampling;
mod settings;
mod slya1;

pub use bmsb::{PeConstants, PeSource};
pub use episodes::{EpisodeState, Episodes};
pub use report::{CheckItem, CheckReport, ROUND_OFF_RTOL, Verdict, Worst};
pub use sampling::sample_seed;
pub use settings::{CheckSettings, Slya1Settings};
pub use slya1::DRIFT_Z;

use crate::error::Result;
use crate::inputs::TheoremInputs;
use model::TrueModel;

/// Runs every check of the table of [`check`](crate::check) on `inputs` (the
/// true model and the controller's parameters) with `settings`; items
/// `non_asymp_bound` and `slya1` see the closed-loop episodes of
/// `episodes` (lbmpc-studies' `theorem::run_checks` supplies Algorithm 1
/// through the workspace's closed loop).
///
/// Errors on invalid `inputs` or `settings` (a typed [`BoundsError`](crate::BoundsError)
/// naming the quantity), or when `episodes` errs; a failing statement is a
/// verdict, not an error. The estimation-bound item uses c_PE, p_PE from
/// `settings` when given, else the estimate of item `bmsb` (its `premise`
/// says which).
///
/// # Example
/// The closed loop here is a stand-in that never leaves x_0 = 0 with θ̂ = θ*
/// (lbmpc-studies runs Algorithm 1 instead).
/// ```
/// use lbmpc_bounds::{CheckSettings, EpisodeState, Episodes, TheoremInputs, Verdict, run_checks};
/// use lbmpc_plant::{NoiseModel, mat_from_rows};
///
/// struct AtRest(faer::Mat<f64>);
/// impl Episodes for AtRest {
///     fn run(&mut self, _e: usize, steps: u64, visit: &mut dyn FnMut(&EpisodeState<'_>))
///         -> lbmpc_bounds::Result<Option<u64>> {
///         for t in 0..=steps {
///             visit(&EpisodeState { t, x: &[0.0, 0.0], mpc: false, theta_hat: self.0.as_ref() });
///         }
///         Ok(None)
///     }
/// }
/// let c = std::f64::consts::FRAC_1_SQRT_2;
/// let inputs = TheoremInputs {
///     a: mat_from_rows("A", &[vec![c, c], vec![-c, c]]).unwrap(),
///     b: mat_from_rows("B", &[vec![1.0, 0.2], vec![-0.3, 1.0]]).unwrap(),
///     kappa: 1, u_max: 6.0, c: 3.0, q: 1.0,
///     r: faer::Mat::from_fn(2, 2, |i, j| if i == j { 0.1 } else { 0.0 }),
///     horizon: 5, c_mpc: 200.0, c_db: 100.0, c3: 50.0,
///     noise: NoiseModel::gaussian(vec![1.0, 1.0]).unwrap(), xi: None,
/// };
/// let theta = mat_from_rows("theta", &[vec![c, c, 1.0, 0.2], vec![-c, c, -0.3, 1.0]]).unwrap();
/// let settings = CheckSettings {
///     samples: 2, scales: vec![0.1, 10.0], bmsb_draws: 16, episodes: 1, steps: Some(50),
///     c_pe: Some(0.5), p_pe: Some(0.3), ..CheckSettings::default()
/// };
/// let report = run_checks(&inputs, &settings, &mut AtRest(theta)).unwrap();
/// assert_eq!(report.item("temp2").unwrap().verdict, Verdict::Holds);
/// println!("{}", serde_json::to_string_pretty(&report).unwrap());
/// ```
pub fn run_checks(
    inputs: &TheoremInputs,
    settings: &CheckSettings,
    episodes: &mut dyn Episodes,
) -> Result<CheckReport> {
    settings.validate()?;
    let model = TrueModel::new(inputs)?;
    settings.theta0(inputs)?;
    settings.initial_state(inputs)?;
    slya1::rho_for(&model, settings)?;
    let mut items = vec![contraction::check_temp2(&model, settings)];
    items.extend(lyapunov::check_lyapunov(&model, settings)?);
    items.push(lipschitz::check_lipschitz_db(&model, settings)?);
    items.push(lipschitz::check_lipschitz_mpc(&model, settings)?);
    let (bmsb_item, pe) = bmsb::check_bmsb(&model, settings)?;
    items.push(bmsb_item);
    items.push(ensemble::check_estimation_bound(&model, settings, pe, episodes)?);
    items.push(slya1::check_slya1(&model, settings, episodes)?);
    Ok(CheckReport { seed: settings.seed, round_off_rtol: ROUND_OFF_RTOL, items })
}
