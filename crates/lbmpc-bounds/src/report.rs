//! The report of all theorem constants, shaped for direct JSON serialization
//! (the keys of the `lbmpc bounds` command).

use lbmpc_plant::Assumption2Report;
use serde::Serialize;

use crate::constants::{ConditionIss, Constants, HorizonLemma};
use crate::corollary::{CorollaryReport, corollary};
use crate::error::Result;
use crate::ew::{EwEstimate, EwSettings, estimate_ew};
use crate::inputs::TheoremInputs;

/// Condition `condition_ISS` with the noise factor of inequality `ineq:1`,
/// i.e. $(Q\gamma(1+\bar E_w)^2 - Q)$ in place of $(Q\gamma - Q)$ (docs/spec.md §7),
/// at the Monte Carlo estimate of $\bar E_w$.
///
/// Non-finite numbers are `None` (JSON `null`). For noise without
/// exponential moments (`ew_expectation_finite == false`, Student-t) the true
/// $\bar E_w$ is $+\infty$: `ew_bar` is then only the finite sample number,
/// `lhs` is `None` (= +∞) and `holds` is false.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConditionIssWithEw {
    /// Monte Carlo $\bar E_w$ (`None` if it overflows f64).
    pub ew_bar: Option<f64>,
    /// Its delta-method standard error.
    pub ew_bar_stderr: Option<f64>,
    /// $\ln(1+\bar E_w)$ (always finite).
    pub ln_one_plus_ew_bar: f64,
    /// Draws per expectation.
    pub ew_samples: usize,
    /// RNG seed.
    pub ew_seed: u64,
    /// Whether the noise model is sub-Gaussian.
    pub noise_sub_gaussian: bool,
    /// Whether $\mathbb{E}e^{|R_\kappa(A,I)\bar w|} < \infty$.
    pub ew_expectation_finite: bool,
    /// The left side ([`Constants::condition_iss_lhs`] at $\bar E_w$).
    pub lhs: Option<f64>,
    /// `lhs < 0`.
    pub holds: bool,
}

impl ConditionIssWithEw {
    /// The condition for `constants` at the estimate `ew`.
    pub fn new(constants: &Constants, ew: &EwEstimate) -> Self {
        let lhs = if ew.expectation_finite { constants.condition_iss_lhs(ew.ew_bar) } else { f64::INFINITY };
        let finite = |v: f64| Some(v).filter(|v| v.is_finite());
        Self {
            ew_bar: finite(ew.ew_bar),
            ew_bar_stderr: finite(ew.stderr),
            ln_one_plus_ew_bar: ew.ln_one_plus_ew_bar,
            ew_samples: ew.samples,
            ew_seed: ew.seed,
            noise_sub_gaussian: ew.noise_sub_gaussian,
            ew_expectation_finite: ew.expectation_finite,
            lhs: finite(lhs),
            holds: lhs < 0.0,
        }
    }
}

/// Every constant of Theorem `stabilitytheorem` and Corollary
/// `corollarysufficientcondition` for one configuration. Field names are the
/// JSON keys of `lbmpc bounds` (docs/spec.md §9): rename nothing.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TheoremReport {
    /// $\sigma_{\min}(\mathcal{R}_*)$.
    pub sigma_min: f64,
    /// $\|\mathcal{R}_*^\dagger A^\kappa\|_2$.
    pub gain_norm: f64,
    /// $\lambda_{\max}(R)$.
    pub lambda_max_r: f64,
    /// $L = Q + \lambda_{\max}(R)\|\mathcal{R}_*^\dagger A^\kappa\|^2$.
    pub l: f64,
    /// $p$ (eq. `eq:p`).
    pub p: f64,
    /// $\gamma$ (eq. `eq:gamma`).
    pub gamma: f64,
    /// $m_2^2$ (eq. `eq:m2`).
    pub m2_sq: f64,
    /// $q_2$.
    pub q2: f64,
    /// $q_3^{\min}$.
    pub q3_min: f64,
    /// $q_3^{\max}$.
    pub q3_max: f64,
    /// $N > 1 + \gamma^2$ (Lemmas `lem:lyasat`, `MPCwithoutterminal`).
    pub horizon_lemma: HorizonLemma,
    /// Condition `condition_ISS` as stated.
    pub condition_iss: ConditionIss,
    /// Condition `condition_ISS` with $\bar E_w$ (inequality `ineq:1`).
    pub condition_iss_with_ew: ConditionIssWithEw,
    /// Corollary `corollarysufficientcondition`.
    pub corollary: CorollaryReport,
    /// Assumption 2 (‖A‖₂ ≤ 1, rank R_κ(A,B) = n).
    pub assumptions: Assumption2Report,
    /// $c_{\mathrm{MPC}} - c_3 \ge c_{\mathrm{DB}}$ (eq. `eq:hyswitchlevelsetconstants`).
    pub thresholds_ok: bool,
}

/// Computes the full [`TheoremReport`]: validates `inputs`, evaluates the
/// [`Constants`], estimates $\bar E_w$ with `ew` ([`estimate_ew`]) and
/// evaluates the corollary at `inputs.xi` (default $\xi_{\max}/2$).
///
/// # Example
/// ```
/// use lbmpc_bounds::{EwSettings, TheoremInputs, theorem_report};
/// use lbmpc_plant::{NoiseModel, mat_from_rows};
/// let c = std::f64::consts::FRAC_1_SQRT_2;
/// let inputs = TheoremInputs {
///     a: mat_from_rows("A", &[vec![c, c], vec![-c, c]]).unwrap(),
///     b: mat_from_rows("B", &[vec![1.0, 0.2], vec![-0.3, 1.0]]).unwrap(),
///     kappa: 1, u_max: 6.0, c: 3.0, q: 1.0,
///     r: faer::Mat::from_fn(2, 2, |i, j| if i == j { 0.1 } else { 0.0 }),
///     horizon: 5, c_mpc: 200.0, c_db: 100.0, c3: 50.0,
///     noise: NoiseModel::gaussian(vec![1.0, 1.0]).unwrap(), xi: None,
/// };
/// let report = theorem_report(&inputs, &EwSettings { samples: 10_000, seed: 1 }).unwrap();
/// assert!((report.gamma - 1.107038).abs() < 1e-5);
/// assert!(!report.condition_iss.holds); // the paper's own example violates it
/// ```
pub fn theorem_report(inputs: &TheoremInputs, ew: &EwSettings) -> Result<TheoremReport> {
    let (c, assumptions) = Constants::with_assumption2(inputs)?;
    let estimate = estimate_ew(&inputs.lifted()?, inputs.c, &inputs.noise, ew)?;
    let corollary = corollary(inputs, &c, &estimate)?;
    Ok(TheoremReport {
        sigma_min: c.sigma_min,
        gain_norm: c.gain_norm,
        lambda_max_r: c.lambda_max_r,
        l: c.l,
        p: c.p,
        gamma: c.gamma,
        m2_sq: c.m2_sq,
        q2: c.q2,
        q3_min: c.q3_min,
        q3_max: c.q3_max,
        horizon_lemma: c.horizon_lemma(),
        condition_iss: c.condition_iss(),
        condition_iss_with_ew: ConditionIssWithEw::new(&c, &estimate),
        corollary,
        assumptions,
        thresholds_ok: inputs.thresholds_ok(),
    })
}
