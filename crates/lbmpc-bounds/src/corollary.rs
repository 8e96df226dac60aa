//! Corollary `corollarysufficientcondition`: sufficient conditions on u_max,
//! λ_max(R) and N for condition `condition_ISS`.
//!
//! Read in the paper at the corollary's statement (eqs.
//! `eq:umax-sufficient-new`, `eq:R-sufficient-new`, `eq:N-lb-new`, after
//! Theorem `stabilitytheorem`) and checked against its proof in the appendix
//! ("Proof of Corollary"): from the three bounds and $c_{\mathrm{MPC}} = 2c_3$
//! the proof derives $\gamma \le 1+\xi$, $q_2 = q_3^{\max} = 8\gamma$,
//! $q_3^{\min} = 1/(2\gamma)$ and concludes condition `condition_ISS`
//! **as stated** (without $\bar E_w$). Two facts of that proof worth knowing:
//! the cap $(\sqrt2-1)/2$ is exactly where $1/(16(1+\xi)^2) - \xi^2$ turns
//! zero, and the bound $\xi < 1/(1+\bar E_w)^2$ is never used in it; nor does
//! the corollary imply the "with $\bar E_w$" variant of `ineq:1`.

use serde::Serialize;

use crate::constants::{Constants, smallest_integer_above};
use crate::error::{BoundsError, Result};
use crate::ew::EwEstimate;
use crate::inputs::{TheoremInputs, XI_CAP};

/// $\xi_{\max} = \min\{1/(1+\bar E_w)^2,\ (\sqrt2-1)/2\}$, from
/// $\ln(1+\bar E_w)$ (so a huge $\bar E_w$ gives a tiny, not a NaN, bound).
/// $+\infty$ for `ln_one_plus_ew` gives 0 (no admissible ξ).
pub fn xi_max(ln_one_plus_ew: f64) -> f64 {
    (-2.0 * ln_one_plus_ew).exp().min(XI_CAP)
}

/// $u_{\max}^{\min} = C + \ln(2(1+\xi)/\xi)/(2\sigma_{\min}(\mathcal{R}_*))$
/// (eq. `eq:umax-sufficient-new`); it makes $p^2 \le \xi/(2(1+\xi))$.
pub fn u_max_min(c: f64, sigma_min: f64, xi: f64) -> f64 {
    c + (2.0 * (1.0 + xi) / xi).ln() / (2.0 * sigma_min)
}

/// $\lambda_{\max}(R)^{\max} = \xi Q/(2\|\mathcal{R}_*^\dagger A^\kappa\|^2)$
/// (eq. `eq:R-sufficient-new`); $+\infty$ if the gain is zero ($A^\kappa = 0$).
pub fn lambda_max_r_max(q: f64, gain_norm: f64, xi: f64) -> f64 {
    xi * q / (2.0 * gain_norm * gain_norm)
}

/// The horizon bound $\max\{2,\ 1 + (1+\xi)^3/(1/(16(1+\xi)^2) - \xi^2)\}$
/// of eq. `eq:N-lb-new` (N must exceed it), or `None` when the denominator
/// is ≤ 0 (ξ ≥ (√2−1)/2): then no N satisfies the bound.
pub fn horizon_bound(xi: f64) -> Option<f64> {
    let s = 1.0 + xi;
    let denom = 1.0 / (16.0 * s * s) - xi * xi;
    if denom.is_nan() || denom <= 0.0 {
        return None;
    }
    Some((1.0 + s * s * s / denom).max(2.0))
}

/// What Corollary `corollarysufficientcondition` asks of the configuration,
/// and whether it gets it.
///
/// `None` (JSON `null`) means "does not exist": no admissible ξ (the noise
/// has no exponential moment, so $\bar E_w = \infty$ and $\xi_{\max} = 0$),
/// no N for `horizon_min`, or, for `lambda_max_r_max` only, no bound at all
/// ($\|\mathcal{R}_*^\dagger A^\kappa\| = 0$).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CorollaryReport {
    /// The ξ used (the caller's, else $\xi_{\max}/2$).
    pub xi: Option<f64>,
    /// $\xi_{\max} = \min\{1/(1+\bar E_w)^2, (\sqrt2-1)/2\}$ with the Monte Carlo $\bar E_w$.
    pub xi_max: f64,
    /// [`u_max_min`] at ξ.
    pub u_max_min: Option<f64>,
    /// [`lambda_max_r_max`] at ξ.
    pub lambda_max_r_max: Option<f64>,
    /// The smallest integer N above [`horizon_bound`] at ξ.
    pub horizon_min: Option<u64>,
    /// $u_{\max} \ge$ `u_max_min`.
    pub u_max_ok: bool,
    /// $\lambda_{\max}(R) \le$ `lambda_max_r_max`.
    pub lambda_max_r_ok: bool,
    /// $N \ge$ `horizon_min`.
    pub horizon_ok: bool,
    /// The corollary's premise $c_{\mathrm{MPC}} = 2c_3$ (relative tolerance
    /// 1e-12). Its proof only needs $c_{\mathrm{MPC}} \le 2c_3$ (then still
    /// $q_3^{\min}/q_3^{\max} \ge 1/(16\gamma^2)$); the literal premise is reported.
    pub c_mpc_is_2c3: bool,
    /// All four hold, so condition `condition_ISS` (as stated) holds.
    pub holds: bool,
}

/// Evaluates Corollary `corollarysufficientcondition` for `inputs` (with ξ =
/// `inputs.xi`, default $\xi_{\max}/2$), its `constants` and the $\bar E_w$ estimate.
///
/// Errors if the caller's ξ is not in $(0, \xi_{\max})$.
pub fn corollary(inputs: &TheoremInputs, constants: &Constants, ew: &EwEstimate) -> Result<CorollaryReport> {
    let ln_1pe = if ew.expectation_finite { ew.ln_one_plus_ew_bar } else { f64::INFINITY };
    let xi_max = xi_max(ln_1pe);
    let xi = match inputs.xi {
        Some(xi) if xi.is_finite() && xi > 0.0 && xi < xi_max => Some(xi),
        Some(xi) => {
            let why = if ew.expectation_finite {
                format!("must be in (0, xi_max) = (0, {xi_max}), xi_max = min{{1/(1+E_w)^2, (sqrt(2)-1)/2}}")
            } else {
                "no xi is admissible: E_w = inf for noise without exponential moments, so xi_max = 0".to_owned()
            };
            return Err(BoundsError::invalid("xi", xi, &why));
        }
        None if xi_max > 0.0 => Some(0.5 * xi_max),
        None => None,
    };
    let c_mpc_is_2c3 = (inputs.c_mpc - 2.0 * inputs.c3).abs() <= 1e-12 * inputs.c_mpc.max(2.0 * inputs.c3);
    let Some(xi) = xi else {
        return Ok(CorollaryReport {
            xi: None,
            xi_max,
            u_max_min: None,
            lambda_max_r_max: None,
            horizon_min: None,
            u_max_ok: false,
            lambda_max_r_ok: false,
            horizon_ok: false,
            c_mpc_is_2c3,
            holds: false,
        });
    };
    let u_min = u_max_min(inputs.c, constants.sigma_min, xi);
    let lam_max = lambda_max_r_max(inputs.q, constants.gain_norm, xi);
    let horizon_min = horizon_bound(xi).and_then(smallest_integer_above);
    let u_max_ok = inputs.u_max >= u_min;
    let lambda_max_r_ok = constants.lambda_max_r <= lam_max;
    let horizon_ok = horizon_min.is_some_and(|h| inputs.horizon as u64 >= h);
    Ok(CorollaryReport {
        xi: Some(xi),
        xi_max,
        u_max_min: Some(u_min).filter(|v| v.is_finite()),
        lambda_max_r_max: Some(lam_max).filter(|v| v.is_finite()),
        horizon_min,
        u_max_ok,
        lambda_max_r_ok,
        horizon_ok,
        c_mpc_is_2c3,
        holds: u_max_ok && lambda_max_r_ok && horizon_ok && c_mpc_is_2c3,
    })
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // tests compare exactly representable results exactly
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use crate::constants::{IssTerms, condition_iss_lhs, gamma, l_constant, m2_sq, p, q2, q3_bounds};

    #[test]
    fn formulas_at_a_hand_computed_xi() {
        // ξ = 0.01: ln(2·1.01/0.01) = ln 202 = 5.308267697401205.
        let xi = 0.01;
        let got = u_max_min(3.0, 0.5, xi);
        assert!((got - (3.0 + 5.308267697401205)).abs() < 1e-14, "{got}");
        assert!((lambda_max_r_max(1.0, 2.0, xi) - 0.00125).abs() < 1e-18);
        // 1 + 1.01³/(1/(16·1.01²) − 1e-4) = 17.843652337198687 ⇒ N ≥ 18.
        let hb = horizon_bound(xi).unwrap();
        assert!((hb - 17.843652337198687).abs() < 1e-12, "{hb}");
        assert_eq!(smallest_integer_above(hb), Some(18));
        assert!(lambda_max_r_max(1.0, 0.0, xi).is_infinite());
    }

    #[test]
    fn xi_cap_is_where_the_horizon_denominator_vanishes() {
        // The literal is (√2−1)/2 to 20 digits; the f64 expression has ~1 ulp of round-off.
        assert!((XI_CAP - (2.0_f64.sqrt() - 1.0) / 2.0).abs() <= 2.0 * f64::EPSILON * XI_CAP);
        let s = 1.0 + XI_CAP;
        assert!((1.0 / (16.0 * s * s) - XI_CAP * XI_CAP).abs() < 1e-16);
        assert!(horizon_bound(0.25).is_none(), "denominator < 0: no N works");
        assert!(horizon_bound(XI_CAP * (1.0 - 1e-6)).unwrap() > 1e5, "blows up at the cap");
        // Small ξ: the bound tends to 1 + 16 = 17, and max{2, ·} never binds.
        assert!((horizon_bound(1e-12).unwrap() - 17.0).abs() < 1e-9);
        assert!((xi_max(0.0) - XI_CAP).abs() < 1e-17);
        assert!((xi_max(1.0) - (-2.0_f64).exp()).abs() < 1e-17);
        assert_eq!(xi_max(f64::INFINITY).to_bits(), 0.0_f64.to_bits());
    }

    /// The corollary's claim, checked on random configurations: meeting its three
    /// bounds with c_MPC = 2c_3 makes condition_ISS (as stated) hold.
    #[test]
    fn corollary_bounds_imply_condition_iss_as_stated() {
        let mut rng = ChaCha8Rng::seed_from_u64(2024);
        for _ in 0..2000 {
            let xi = XI_CAP * rng.random::<f64>().max(1e-9) * (1.0 - 1e-9);
            let sigma = 0.01 + 10.0 * rng.random::<f64>();
            let gain = 0.01 + 10.0 * rng.random::<f64>();
            let (q, c, c3) = (0.01 + 100.0 * rng.random::<f64>(), 0.1 + rng.random::<f64>(), 1.0 + rng.random::<f64>());
            let slack = rng.random::<f64>();
            let u_max = u_max_min(c, sigma, xi) + slack;
            let lam = lambda_max_r_max(q, gain, xi) * (1.0 - 0.5 * slack);
            let horizon = smallest_integer_above(horizon_bound(xi).unwrap()).unwrap() as usize;
            let g = gamma(q, l_constant(q, lam, gain), p(sigma, u_max, c));
            assert!(g <= 1.0 + xi + 1e-12, "γ = {g} > 1 + ξ = {}", 1.0 + xi);
            let m2 = m2_sq(g, horizon);
            let (lo, hi) = q3_bounds(g, q2(g, 2.0 * c3, c3));
            let lhs = condition_iss_lhs(&IssTerms { q, gamma: g, m2_sq: m2, q3_min: lo, q3_max: hi, horizon }, 0.0);
            assert!(lhs < 0.0, "ξ = {xi}, γ = {g}, N = {horizon}: lhs = {lhs}");
        }
    }

    /// ... but not the variant with Ē_w (inequality `ineq:1`), even at Ē_w
    /// far below the corollary's cap 1/√ξ − 1.
    #[test]
    fn corollary_bounds_do_not_imply_the_ew_variant() {
        let xi = 0.01;
        let (q, sigma, gain, c) = (1.0, 1.0, 1.0, 1.0);
        let u_max = u_max_min(c, sigma, xi);
        let lam = lambda_max_r_max(q, gain, xi);
        let horizon = smallest_integer_above(horizon_bound(xi).unwrap()).unwrap() as usize;
        let g = gamma(q, l_constant(q, lam, gain), p(sigma, u_max, c));
        let (lo, hi) = q3_bounds(g, q2(g, 2.0, 1.0));
        let m2 = m2_sq(g, horizon);
        assert!(condition_iss_lhs(&IssTerms { q, gamma: g, m2_sq: m2, q3_min: lo, q3_max: hi, horizon }, 0.0) < 0.0);
        // 1/(1+Ē_w)² > ξ ⇔ Ē_w < 9; already Ē_w = 0.5 breaks it.
        assert!(condition_iss_lhs(&IssTerms { q, gamma: g, m2_sq: m2, q3_min: lo, q3_max: hi, horizon }, 0.5) > 0.0);
    }
}
