//! The constants of Theorem `stabilitytheorem` (eqs. `eq:Ew`–`eq:p`,
//! `condition_ISS`) and the horizon condition of Lemmas `lem:lyasat` and
//! `MPCwithoutterminal`.
//!
//! The scalar formulas are free functions of already-validated numbers (they
//! never panic; garbage in, garbage out); [`Constants::new`] validates a
//! [`TheoremInputs`] and evaluates them all.

use lbmpc_deadbeat::pinv;
use lbmpc_plant::matrix::{sigma_min, spectral_norm};
use lbmpc_plant::{Assumption2Report, Lifted, assumption2};
use serde::Serialize;

use crate::error::{BoundsError, Result, check_computed};
use crate::inputs::{TheoremInputs, lambda_max_spd};

/// $\|\mathcal{R}_*^\dagger A^\kappa\|_2$, the gain norm of the unsaturated
/// deadbeat law (appears in $L$, eq. `eq:gamma`, and eq. `eq:R-sufficient-new`).
/// The pseudo-inverse is [`lbmpc_deadbeat::pinv`] (docs/spec.md §3 rank tolerance).
pub fn deadbeat_gain_norm(lifted: &Lifted) -> f64 {
    spectral_norm((pinv(lifted.r_b()) * lifted.a_pow()).as_ref())
}

/// $L = Q + \lambda_{\max}(R)\,\|\mathcal{R}_*^\dagger A^\kappa\|_2^2$, the
/// growth constant of the deadbeat stage cost (eq. `eq:piDBbound`, the
/// numerator of $\gamma$ in eq. `eq:gamma`).
pub fn l_constant(q: f64, lambda_max_r: f64, gain_norm: f64) -> f64 {
    q + lambda_max_r * gain_norm * gain_norm
}

/// $p = \exp(-\sigma_{\min}(\mathcal{R}_*)(u_{\max} - C))$ (eq. `eq:p`), the
/// contraction factor of $e^{|x|}-1$ under the saturated deadbeat law (eq. `temp2`).
pub fn p(sigma_min: f64, u_max: f64, c: f64) -> f64 {
    (-sigma_min * (u_max - c)).exp()
}

/// $\gamma = L/(Q(1-p^2))$ (eq. `eq:gamma`), so that
/// $Y_{\mathrm{DB}}(x) \le \gamma Q \sigma(x)$ (eq. `eq:sandboundVsat`).
/// $1-p^2$ is evaluated as $-\mathrm{expm1}(2\ln p)$ to keep digits for $p \to 1$.
pub fn gamma(q: f64, l: f64, p: f64) -> f64 {
    let one_minus_p2 = -(2.0 * p.ln()).exp_m1();
    l / (q * one_minus_p2)
}

/// $m_2^2 = \gamma^2/(N-1) + \gamma - 1$ (eq. `eq:m2`).
pub fn m2_sq(gamma: f64, horizon: usize) -> f64 {
    gamma * gamma / (horizon as f64 - 1.0) + gamma - 1.0
}

/// $q_2 = \max\{4\gamma c_{\mathrm{MPC}}/c_3,\ 1/(2\gamma),\ 2\gamma\}$
/// (Theorem `stabilitytheorem`, the line above eq. `eq:p`).
pub fn q2(gamma: f64, c_mpc: f64, c3: f64) -> f64 {
    (4.0 * gamma * c_mpc / c3).max(1.0 / (2.0 * gamma)).max(2.0 * gamma)
}

/// $(q_3^{\min}, q_3^{\max})$ = min and max of
/// $\{1 + 1/(4\gamma),\ q_2,\ 1/(2\gamma),\ 1\}$ (Theorem `stabilitytheorem`, eq. `eq:p`).
pub fn q3_bounds(gamma: f64, q2: f64) -> (f64, f64) {
    let set = [1.0 + 1.0 / (4.0 * gamma), q2, 1.0 / (2.0 * gamma), 1.0];
    (set.iter().copied().fold(f64::INFINITY, f64::min), set.iter().copied().fold(f64::NEG_INFINITY, f64::max))
}

/// Left side of condition `condition_ISS` with the noise factor of
/// inequality `ineq:1` (Proposition `SLya1`, docs/spec.md §7):
///
/// $q_3^{\max}(Q\gamma(1+\bar E_w)^2 - Q)\,m_2^2 - q_3^{\min}Q + q_3^{\max}Q\gamma^2/(N-1)$.
///
/// With $\bar E_w = 0$ this is the condition *as stated* in the theorem,
/// $q_3^{\max}(Q\gamma - Q)m_2^2 - q_3^{\min}Q + q_3^{\max}Q\gamma^2/(N-1)$.
/// The condition holds iff the value is $< 0$. ($N \ge 2$, so `ineq:1`'s
/// $\max(N-1, 1)$ is $N-1$.) $\bar E_w = \infty$ gives $+\infty$.
///
/// # Example
/// ```
/// use lbmpc_bounds::{IssTerms, condition_iss_lhs, m2_sq, q3_bounds};
/// let (q, gamma, horizon) = (1.0, 1.2, 20);
/// let (q3_min, q3_max) = q3_bounds(gamma, 2.0 * gamma);
/// let terms = IssTerms { q, gamma, m2_sq: m2_sq(gamma, horizon), q3_min, q3_max, horizon };
/// assert!(condition_iss_lhs(&terms, 0.0) < condition_iss_lhs(&terms, 0.5));
/// ```
pub fn condition_iss_lhs(terms: &IssTerms, ew_bar: f64) -> f64 {
    let IssTerms { q, gamma, m2_sq, q3_min, q3_max, horizon } = *terms;
    let noise = (1.0 + ew_bar) * (1.0 + ew_bar);
    q3_max * (q * gamma * noise - q) * m2_sq - q3_min * q + q3_max * q * gamma * gamma / (horizon as f64 - 1.0)
}

/// The constants [`condition_iss_lhs`] is stated in (all but $\bar E_w$);
/// [`Constants::iss_terms`] gives them for a configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IssTerms {
    /// State weight $Q$.
    pub q: f64,
    /// $\gamma$ (eq. `eq:gamma`).
    pub gamma: f64,
    /// $m_2^2$ (eq. `eq:m2`).
    pub m2_sq: f64,
    /// $q_3^{\min}$.
    pub q3_min: f64,
    /// $q_3^{\max}$.
    pub q3_max: f64,
    /// Prediction horizon $N \ge 2$.
    pub horizon: usize,
}

/// The smallest non-negative integer strictly greater than `x`, or `None` if that
/// integer is not exactly representable (x ≥ 2⁵³) or `x` is not finite.
pub fn smallest_integer_above(x: f64) -> Option<u64> {
    const EXACT: f64 = 9_007_199_254_740_992.0; // 2^53
    if !x.is_finite() || x >= EXACT {
        return None;
    }
    if x < 0.0 {
        return Some(0);
    }
    Some(x.floor() as u64 + 1)
}

/// The horizon condition $N > 1 + \gamma^2$ of Lemmas `lem:lyasat` and
/// `MPCwithoutterminal` (the premise of eq. `eq:onestepdecrease_sat`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HorizonLemma {
    /// The bound $1 + \gamma^2$.
    pub bound: f64,
    /// The smallest integer $N > 1 + \gamma^2$ (`None` if ≥ 2⁵³).
    pub n_min: Option<u64>,
    /// Whether the configured $N$ satisfies $N > 1 + \gamma^2$.
    pub holds: bool,
}

/// Condition `condition_ISS` of Theorem `stabilitytheorem` as stated
/// (no $\bar E_w$).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConditionIss {
    /// Its left side ([`condition_iss_lhs`] with $\bar E_w = 0$).
    pub lhs: f64,
    /// `lhs < 0`.
    pub holds: bool,
}

/// The constants of Theorem `stabilitytheorem` for one [`TheoremInputs`].
///
/// | field | symbol | formula |
/// |---|---|---|
/// | `sigma_min` | $\sigma_{\min}(\mathcal{R}_*)$ | smallest singular value of $R_\kappa(A,B)$ |
/// | `gain_norm` | $\|\mathcal{R}_*^\dagger A^\kappa\|_2$ | [`deadbeat_gain_norm`] |
/// | `lambda_max_r` | $\lambda_{\max}(R)$ | [`lambda_max_spd`] |
/// | `l` | $L$ | [`l_constant`] |
/// | `p`, `gamma`, `m2_sq`, `q2`, `q3_min`, `q3_max` | | [`p()`], [`gamma()`], [`m2_sq()`], [`q2()`], [`q3_bounds`] |
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Constants {
    /// Lifting horizon κ.
    pub kappa: usize,
    /// State weight Q.
    pub q: f64,
    /// Prediction horizon N.
    pub horizon: usize,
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
}

impl Constants {
    /// Validates `inputs` and computes all constants.
    ///
    /// Errors with [`BoundsError::NotReachable`] if $R_\kappa(A,B)$ is rank
    /// deficient ($p = 1$, $\gamma = \infty$) and with
    /// [`BoundsError::NonFinite`] if a constant overflows.
    pub fn new(inputs: &TheoremInputs) -> Result<Self> {
        Ok(Self::with_assumption2(inputs)?.0)
    }

    /// [`Constants::new`] plus the Assumption 2 report of (A, B, κ).
    pub fn with_assumption2(inputs: &TheoremInputs) -> Result<(Self, Assumption2Report)> {
        inputs.validate()?;
        let lifted = inputs.lifted()?;
        let a2 = assumption2(inputs.a.as_ref(), inputs.b.as_ref(), inputs.kappa)?;
        if !a2.full_rank {
            return Err(BoundsError::NotReachable { kappa: inputs.kappa, sigma_min: a2.sigma_min });
        }
        let sigma_min = sigma_min(lifted.r_b());
        let gain_norm = check_computed("||R*^+ A^kappa||", deadbeat_gain_norm(&lifted))?;
        let lambda_max_r = lambda_max_spd("R", inputs.r.as_ref(), inputs.kappa * inputs.m())?;
        let l = check_computed("L", l_constant(inputs.q, lambda_max_r, gain_norm))?;
        let p = p(sigma_min, inputs.u_max, inputs.c);
        let gamma = check_computed("gamma", gamma(inputs.q, l, p))?;
        let m2_sq = check_computed("m2_sq", m2_sq(gamma, inputs.horizon))?;
        let q2 = check_computed("q2", q2(gamma, inputs.c_mpc, inputs.c3))?;
        let (q3_min, q3_max) = q3_bounds(gamma, q2);
        let c = Self {
            kappa: inputs.kappa,
            q: inputs.q,
            horizon: inputs.horizon,
            sigma_min,
            gain_norm,
            lambda_max_r,
            l,
            p,
            gamma,
            m2_sq,
            q2,
            q3_min,
            q3_max,
        };
        check_computed("condition_iss.lhs", c.condition_iss_lhs(0.0))?;
        Ok((c, a2))
    }

    /// [`condition_iss_lhs`] for these constants and a given $\bar E_w$
    /// (0 for the condition as stated).
    pub fn condition_iss_lhs(&self, ew_bar: f64) -> f64 {
        condition_iss_lhs(&self.iss_terms(), ew_bar)
    }

    /// The terms of [`condition_iss_lhs`] for these constants.
    pub fn iss_terms(&self) -> IssTerms {
        IssTerms {
            q: self.q,
            gamma: self.gamma,
            m2_sq: self.m2_sq,
            q3_min: self.q3_min,
            q3_max: self.q3_max,
            horizon: self.horizon,
        }
    }

    /// Condition `condition_ISS` as stated in Theorem `stabilitytheorem`.
    pub fn condition_iss(&self) -> ConditionIss {
        let lhs = self.condition_iss_lhs(0.0);
        ConditionIss { lhs, holds: lhs < 0.0 }
    }

    /// The horizon condition $N > 1 + \gamma^2$ (Lemmas `lem:lyasat`, `MPCwithoutterminal`).
    pub fn horizon_lemma(&self) -> HorizonLemma {
        let bound = 1.0 + self.gamma * self.gamma;
        HorizonLemma { bound, n_min: smallest_integer_above(bound), holds: self.horizon as f64 > bound }
    }
}
