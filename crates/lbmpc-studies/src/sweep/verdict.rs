//! The theorem verdicts of one combination (crate lbmpc-bounds): condition
//! `condition_ISS` (as stated and with Ē_w), the horizon condition
//! N > 1 + γ² and Corollary `corollarysufficientcondition`.

use lbmpc_bounds::{EwSettings, TheoremReport, theorem_report};
use serde::{Deserialize, Serialize};

use crate::theorem::theorem_inputs;
use lbmpc_sim::Experiment;

/// Monte Carlo draws for Ē_w when `[bounds] ew_samples` is not given: enough
/// for a stable verdict, cheap enough to evaluate for every combination
/// before the first run (`lbmpc bounds` defaults to more draws, so its Ē_w
/// can differ from the sweep's in the last digits).
pub const DEFAULT_EW_SAMPLES: usize = 20_000;

/// The seed of the Ē_w estimate when `[bounds] seed` is not given.
pub const DEFAULT_EW_SEED: u64 = 1;

/// The verdicts written to `sweep.csv`. `None` is an empty CSV field
/// ("does not exist", as in lbmpc-bounds' reports).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Verdicts {
    /// The Monte Carlo Ē_w (eq. `eq:Ew`).
    pub ew_bar: Option<f64>,
    /// The left side of condition `condition_ISS` as stated.
    pub condition_iss_lhs: Option<f64>,
    /// Condition `condition_ISS` as stated holds (lhs < 0).
    pub condition_iss: bool,
    /// Condition `condition_ISS` with (1 + Ē_w)² (inequality `ineq:1`) holds.
    pub condition_iss_with_ew: bool,
    /// The smallest integer N > 1 + γ².
    pub horizon_n_min: Option<u64>,
    /// N > 1 + γ² (Lemmas `lem:lyasat`, `MPCwithoutterminal`).
    pub horizon_lemma: bool,
    /// The corollary's ξ (`[bounds] xi`, else ξ_max/2).
    pub corollary_xi: Option<f64>,
    /// The corollary's lower bound on u_max at ξ.
    pub corollary_u_max_min: Option<f64>,
    /// The corollary's upper bound on λ_max(R) at ξ.
    pub corollary_lambda_max_r_max: Option<f64>,
    /// The corollary's smallest horizon N at ξ.
    pub corollary_horizon_min: Option<u64>,
    /// The corollary's premise c_MPC = 2c₃.
    pub corollary_c_mpc_is_2c3: bool,
    /// All premises of the corollary hold.
    pub corollary: bool,
}

impl Verdicts {
    /// The verdicts of a full report.
    pub fn of(report: &TheoremReport) -> Self {
        let c = &report.corollary;
        Self {
            ew_bar: report.condition_iss_with_ew.ew_bar,
            condition_iss_lhs: Some(report.condition_iss.lhs).filter(|v| v.is_finite()),
            condition_iss: report.condition_iss.holds,
            condition_iss_with_ew: report.condition_iss_with_ew.holds,
            horizon_n_min: report.horizon_lemma.n_min,
            horizon_lemma: report.horizon_lemma.holds,
            corollary_xi: c.xi,
            corollary_u_max_min: c.u_max_min,
            corollary_lambda_max_r_max: c.lambda_max_r_max,
            corollary_horizon_min: c.horizon_min,
            corollary_c_mpc_is_2c3: c.c_mpc_is_2c3,
            corollary: c.holds,
        }
    }
}

/// The Ē_w settings of a sweep combination: `[bounds] ew_samples` and
/// `[bounds] seed`, else [`DEFAULT_EW_SAMPLES`] and [`DEFAULT_EW_SEED`].
pub fn ew_settings(exp: &Experiment) -> EwSettings {
    let bounds = exp.config.bounds.as_ref();
    EwSettings {
        samples: bounds
            .and_then(|b| b.ew_samples)
            .map_or(DEFAULT_EW_SAMPLES, |s| usize::try_from(s).unwrap_or(usize::MAX)),
        seed: bounds.and_then(|b| b.seed).unwrap_or(DEFAULT_EW_SEED),
    }
}

/// The full theorem report of `exp` ([`theorem_inputs`], [`ew_settings`]),
/// or lbmpc-bounds' message.
pub fn theorem(exp: &Experiment) -> std::result::Result<TheoremReport, String> {
    theorem_report(&theorem_inputs(exp), &ew_settings(exp)).map_err(|e| format!("theorem constants: {e}"))
}
