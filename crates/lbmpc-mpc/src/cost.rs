//! The stage cost of eq. `MPCProblem` and its safe evaluation.
//!
//! σ(x) = (e^{|x|} − 1)² grows like e^{2|x|} and overflows f64 near
//! |x| ≈ 354. Costs are therefore carried as natural logarithms
//! ([`CostValue::log_value`]); the plain value is `exp(log_value)` and may be
//! +∞ when f64 cannot hold it — comparisons against thresholds go through
//! the logarithm and stay exact.

use faer::{Mat, MatRef};
#[cfg(not(feature = "std"))]
use lbmpc_plant::math::Float as _;
use lbmpc_plant::matrix::check_spd;

use crate::error::{Result, invalid};

/// The bound below which e^r − 1 is computed directly (r < 700): e^{700}
/// ≈ 1.0·10³⁰⁴ is finite with a margin of e^{9.7} below f64::MAX
/// (ln f64::MAX ≈ 709.78), so that products of it with the bounded
/// factors of the cost and its derivatives stay finite; from there on the
/// scaled form e^{r−h} of [`scaled_exp_with`] takes over. The solver's
/// exponential-free test of the deadbeat's cost is usable below the same
/// scale h (2h stays far from the exponent range of f64).
pub(crate) const EXP_DIRECT_LIMIT: f64 = 700.0;

/// The largest ln Y for which Y = e^{ln Y} is finite whatever exp's
/// rounding: e^{709} ≈ 8.2·10³⁰⁷ < f64::MAX ≈ 1.8·10³⁰⁸ (ln f64::MAX ≈
/// 709.78), so [`CostValue::is_representable`] need not compute Y there.
pub(crate) const LN_FINITE_MAX: f64 = 709.0;

/// The r above which ln(e^r − 1) is computed as r + ln(1 − e^{−r}): the
/// direct form overflows from r ≈ 709.78 on, the other cancels as r → 0
/// (1 − e^{−r} → 0); at r = 30 (e^{−30} ≈ 9.4·10⁻¹⁴) both are accurate to
/// a few units in the last place, far from either failure.
const LN_EXPM1_SWITCH: f64 = 30.0;

/// A cost value Y ≥ 0 held as ln Y (−∞ for Y = 0), so that it survives
/// beyond the range of f64.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct CostValue {
    /// ln Y.
    pub log_value: f64,
}

impl CostValue {
    /// Y = 0.
    pub const ZERO: Self = Self { log_value: f64::NEG_INFINITY };

    /// Y = e^{log_value}; +∞ when f64 cannot hold it.
    pub fn value(self) -> f64 {
        self.log_value.exp()
    }

    /// Whether f64 can hold Y (without computing Y when ln Y ≤ 709, where
    /// e^{709} ≈ 8.2·10³⁰⁷ is always finite).
    #[inline]
    pub fn is_representable(self) -> bool {
        self.log_value <= LN_FINITE_MAX || self.value().is_finite()
    }

    /// Y < threshold, exact even when Y overflows f64.
    pub fn lt(self, threshold: f64) -> bool {
        self.log_value < threshold.ln()
    }

    /// Y ≥ threshold, exact even when Y overflows f64.
    pub fn ge(self, threshold: f64) -> bool {
        !self.lt(threshold)
    }
}

/// σ(x) = (e^{|x|} − 1)² (+∞ beyond |x| ≈ 354).
pub fn sigma(x: &[f64]) -> f64 {
    let e = lbmpc_plant::matrix::norm2_unscaled(x).exp_m1();
    e * e
}

/// ln σ(x) = 2 ln(e^{|x|} − 1), finite for every finite nonzero x.
pub fn ln_sigma(x: &[f64]) -> f64 {
    2.0 * ln_expm1(lbmpc_plant::matrix::norm2_unscaled(x))
}

/// ln(e^r − 1) without overflow.
pub(crate) fn ln_expm1(r: f64) -> f64 {
    if r > LN_EXPM1_SWITCH { r + (-(-r).exp()).ln_1p() } else { r.exp_m1().ln() }
}

/// ((e^r − 1)·e^{−h}, e^r·e^{−h}) with `eh` = e^{−h}: the scaled square
/// root of σ and its companion, finite whenever r − h is moderate even if
/// e^r alone overflows. One `exp_m1` per call.
#[inline]
pub(crate) fn scaled_exp(r: f64, h: f64, eh: f64) -> (f64, f64) {
    scaled_exp_with(r, if r < EXP_DIRECT_LIMIT { r.exp_m1() } else { f64::NAN }, h, eh)
}

/// [`scaled_exp`] with `em1` = e^r − 1 given (used only for
/// r < [`EXP_DIRECT_LIMIT`]).
#[inline(always)]
pub(crate) fn scaled_exp_with(r: f64, em1: f64, h: f64, eh: f64) -> (f64, f64) {
    if r < EXP_DIRECT_LIMIT {
        (em1 * eh, (em1 + 1.0) * eh)
    } else {
        let e = (r - h).exp();
        (e * -(-r).exp_m1(), e)
    }
}

/// The weights and constraint of the MPC problem P_N (docs/spec.md §4): Q > 0, R
/// (κm × κm, symmetric positive definite), the horizon N ≥ 2 and the box
/// ‖û_i‖∞ ≤ `bound` = u_max − C. Built with [`MpcCost::builder`].
///
/// # Example
/// ```
/// use faer::Mat;
/// use lbmpc_mpc::MpcCost;
/// let r = Mat::from_fn(2, 2, |i, j| if i == j { 0.1 } else { 0.0 });
/// let cost = MpcCost::builder(r).q(1.0).horizon(10).bound(3.0).build()?;
/// assert_eq!((cost.q(), cost.horizon(), cost.bound()), (1.0, 10, 3.0));
/// # Ok::<(), lbmpc_mpc::MpcError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct MpcCost {
    q: f64,
    r: Mat<f64>,
    /// λ_min(R) > 0, from the SPD test (the fast solver's strong-convexity
    /// modulus).
    r_min: f64,
    /// ln Q (the solvers add it to the log of their Q-free scaled cost).
    ln_q: f64,
    horizon: usize,
    bound: f64,
}

/// Builder of [`MpcCost`]: R is required, the rest default to the paper's
/// experiment (Q = 1, N = 5, u_max − C = 3); [`build`](Self::build)
/// validates.
#[derive(Debug, Clone, PartialEq)]
#[must_use = "a builder does nothing until `build` is called"]
pub struct MpcCostBuilder {
    q: f64,
    r: Mat<f64>,
    horizon: usize,
    bound: f64,
}

impl MpcCostBuilder {
    /// State weight Q > 0 (default 1).
    pub fn q(mut self, q: f64) -> Self {
        self.q = q;
        self
    }

    /// Horizon N ≥ 2 (default 5).
    pub fn horizon(mut self, horizon: usize) -> Self {
        self.horizon = horizon;
        self
    }

    /// Input box u_max − C > 0 (default 3).
    pub fn bound(mut self, bound: f64) -> Self {
        self.bound = bound;
        self
    }

    /// Validates and returns the weights: Q finite and > 0, N ≥ 2, the bound
    /// finite and > 0, R square, finite and symmetric positive definite
    /// ([`check_spd`]). The error names the quantity.
    pub fn build(self) -> Result<MpcCost> {
        let Self { q, r, horizon, bound } = self;
        if !q.is_finite() || q <= 0.0 {
            return Err(invalid("Q", q, "must be finite and > 0"));
        }
        if horizon < 2 {
            return Err(invalid("horizon", horizon as f64, "the horizon N must be ≥ 2"));
        }
        if !bound.is_finite() || bound <= 0.0 {
            return Err(invalid("bound", bound, "the input bound u_max − C must be finite and > 0"));
        }
        let r_min = check_spd("R", r.as_ref())?.min;
        Ok(MpcCost { q, r, r_min, ln_q: q.ln(), horizon, bound })
    }
}

impl MpcCost {
    /// A builder with input weight `r` (κm × κm) and the paper's Q = 1,
    /// N = 5, u_max − C = 3.
    pub fn builder(r: Mat<f64>) -> MpcCostBuilder {
        MpcCostBuilder { q: 1.0, r, horizon: 5, bound: 3.0 }
    }

    /// Q.
    pub fn q(&self) -> f64 {
        self.q
    }

    /// R (κm × κm).
    pub fn r(&self) -> MatRef<'_, f64> {
        self.r.as_ref()
    }

    /// λ_min(R) > 0, the smallest eigenvalue of R: J is 2λ_min(R)-strongly
    /// convex in û.
    pub fn r_min(&self) -> f64 {
        self.r_min
    }

    /// ln Q, computed once.
    pub(crate) fn ln_q(&self) -> f64 {
        self.ln_q
    }

    /// N.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// u_max − C.
    pub fn bound(&self) -> f64 {
        self.bound
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // tests compare exactly representable results exactly
mod tests {
    use super::*;
    use crate::MpcError;

    #[test]
    fn log_domain_sigma_is_exact_where_sigma_is_finite_and_finite_beyond() {
        for r in [1e-8, 0.1, 1.0, 10.0, 100.0, 300.0] {
            let x = [r];
            let rel = (ln_sigma(&x) - sigma(&x).ln()).abs() / sigma(&x).ln().abs().max(1.0);
            assert!(rel < 1e-13, "r = {r}: {rel}");
        }
        assert!(sigma(&[400.0]).is_infinite());
        assert!((ln_sigma(&[400.0]) - 800.0).abs() < 1e-12);
        assert_eq!(ln_sigma(&[0.0]), f64::NEG_INFINITY);
    }

    #[test]
    fn threshold_comparisons_survive_overflow() {
        let big = CostValue { log_value: 2.0 * 400.0 };
        assert!(big.ge(200.0) && !big.lt(1e300) && !big.is_representable());
        assert!(CostValue::ZERO.lt(1e-300));
        assert!(CostValue { log_value: 100f64.ln() }.lt(100.0 + 1e-12));
    }

    /// The short cut at ln Y ≤ 709 answers as e^{ln Y} would, on both sides
    /// of f64's limit ln(f64::MAX) ≈ 709.78 and for the special values.
    #[test]
    fn representable_is_exactly_where_the_value_is_finite() {
        let limit = f64::MAX.ln();
        let short_cut = [LN_FINITE_MAX - 1e-3, LN_FINITE_MAX, LN_FINITE_MAX + 0.5];
        let mut logs = vec![f64::NEG_INFINITY, -745.2, 0.0, limit, 710.0, 1e300];
        logs.extend(short_cut);
        logs.extend([f64::INFINITY, f64::NAN]);
        // The four doubles on either side of the limit, and a grid across it.
        logs.extend((1..=4).flat_map(|k| [limit.to_bits() - k, limit.to_bits() + k]).map(f64::from_bits));
        logs.extend((0..2000).map(|k| LN_FINITE_MAX - 9.0 + 0.01 * k as f64));
        for log_value in logs {
            let y = CostValue { log_value };
            assert_eq!(y.is_representable(), log_value.exp().is_finite(), "ln Y = {log_value:e}");
        }
        assert!(CostValue { log_value: limit - 1e-9 }.is_representable());
        assert!(!CostValue { log_value: 710.0 }.is_representable());
        assert!(!CostValue { log_value: f64::NAN }.is_representable());
    }

    #[test]
    fn weights_are_validated() {
        let r = Mat::from_fn(2, 2, |i, j| if i == j { 0.1 } else { 0.0 });
        let cost = |q: f64, r: &Mat<f64>, horizon: usize, bound: f64| {
            MpcCost::builder(r.clone()).q(q).horizon(horizon).bound(bound).build()
        };
        assert!(cost(1.0, &r, 5, 3.0).is_ok());
        assert_eq!(MpcCost::builder(r.clone()).build().unwrap(), cost(1.0, &r, 5, 3.0).unwrap());
        let e = cost(0.0, &r, 5, 3.0).unwrap_err();
        assert!(e.to_string().starts_with("Q = 0"), "{e}");
        assert!(cost(1.0, &r, 1, 3.0).unwrap_err().to_string().contains("horizon"));
        assert!(cost(1.0, &r, 5, -1.0).unwrap_err().to_string().contains("bound"));
        let indefinite = Mat::from_fn(2, 2, |i, j| if i == j { 1.0 } else { 2.0 });
        assert!(matches!(
            cost(1.0, &indefinite, 5, 3.0),
            Err(MpcError::Input(lbmpc_plant::InputError::NotPositiveDefinite { .. }))
        ));
        let asym = Mat::from_fn(2, 2, |i, j| if i == j { 1.0 } else { i as f64 * 0.1 });
        assert!(cost(1.0, &asym, 5, 3.0).unwrap_err().to_string().contains("R[1,0] = 0.1 but R[0,1] = 0"));
        assert!(cost(1.0, &Mat::zeros(2, 3), 5, 3.0).is_err());
    }
}
