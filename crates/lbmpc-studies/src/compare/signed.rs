//! Real numbers in log form, for sums of the paper's stage cost
//! ℓ = Qσ(x) + uᵀRu, which overflow f64 once |x| ≳ 354.
//!
//! [`SignedLog`] holds s·e^λ (s ∈ {−1, 0, +1}); sums and differences are
//! computed with log-sum-exp, so a regret Σℓ − Σℓ^oracle between two costs
//! beyond f64 is exact to rounding in λ. Reports use the *slog* transform
//! slog(v) = sign(v)·ln(1 + |v|), which is monotone, finite for every value
//! held here, and equal to ln(1 + v) for v ≥ 0.

use std::cmp::Ordering;
use std::ops::{Add, Sub};

/// s·e^λ with s ∈ {−1, 0, +1} (λ = −∞ when s = 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SignedLog {
    /// −1, 0 or +1.
    pub sign: i8,
    /// ln |v| (−∞ for v = 0).
    pub ln_abs: f64,
}

/// ln(e^a + e^b) without overflow (a, b may be −∞).
pub fn ln_add_exp(a: f64, b: f64) -> f64 {
    let (hi, lo) = if a >= b { (a, b) } else { (b, a) };
    if hi == f64::NEG_INFINITY {
        return hi;
    }
    hi + (lo - hi).exp().ln_1p()
}

impl SignedLog {
    /// Zero.
    pub const ZERO: Self = Self { sign: 0, ln_abs: f64::NEG_INFINITY };

    /// The value e^λ ≥ 0 given by its logarithm λ.
    pub fn from_ln(ln: f64) -> Self {
        if ln == f64::NEG_INFINITY { Self::ZERO } else { Self { sign: 1, ln_abs: ln } }
    }

    /// The value v.
    pub fn from_f64(v: f64) -> Self {
        if v == 0.0 { Self::ZERO } else { Self { sign: if v > 0.0 { 1 } else { -1 }, ln_abs: v.abs().ln() } }
    }

    /// The value as f64 (±∞ beyond its range).
    pub fn value(self) -> f64 {
        if self.sign == 0 { 0.0 } else { f64::from(self.sign) * self.ln_abs.exp() }
    }

    /// slog(v) = sign(v)·ln(1 + |v|), finite for every value held here.
    pub fn slog(self) -> f64 {
        if self.sign == 0 { 0.0 } else { f64::from(self.sign) * ln_add_exp(0.0, self.ln_abs) }
    }

    /// self·k for a finite k ≥ 0.
    pub fn scale(self, k: f64) -> Self {
        if k == 0.0 || self.sign == 0 { Self::ZERO } else { Self { sign: self.sign, ln_abs: self.ln_abs + k.ln() } }
    }

    /// The total order of the values.
    pub fn total_cmp(&self, other: &Self) -> Ordering {
        match self.sign.cmp(&other.sign) {
            Ordering::Equal if self.sign > 0 => self.ln_abs.total_cmp(&other.ln_abs),
            Ordering::Equal if self.sign < 0 => other.ln_abs.total_cmp(&self.ln_abs),
            o => o,
        }
    }
}

impl Add for SignedLog {
    type Output = Self;

    fn add(self, other: Self) -> Self {
        if self.sign == 0 {
            return other;
        }
        if other.sign == 0 {
            return self;
        }
        if self.sign == other.sign {
            return Self { sign: self.sign, ln_abs: ln_add_exp(self.ln_abs, other.ln_abs) };
        }
        // Opposite signs: the larger magnitude wins; ln(e^a − e^b) = a + ln(1 − e^{b−a}).
        let (big, small) = if self.ln_abs >= other.ln_abs { (self, other) } else { (other, self) };
        let d = small.ln_abs - big.ln_abs;
        if d == 0.0 {
            return Self::ZERO;
        }
        Self { sign: big.sign, ln_abs: big.ln_abs + (-d.exp_m1()).ln() }
    }
}

impl Sub for SignedLog {
    type Output = Self;

    fn sub(self, other: Self) -> Self {
        self + Self { sign: -other.sign, ..other }
    }
}

/// The q-quantile of sorted values, linear interpolation between order
/// statistics (the rule of [`lbmpc_sim::quantile_sorted`], in log form).
pub fn quantile_sorted_log(sorted: &[SignedLog], q: f64) -> SignedLog {
    match sorted.len() {
        0 => SignedLog { sign: 0, ln_abs: f64::NAN },
        1 => sorted[0],
        len => {
            let h = q * (len - 1) as f64;
            let lo = h.floor() as usize;
            let hi = (lo + 1).min(len - 1);
            let frac = h - lo as f64;
            sorted[lo].scale(1.0 - frac) + sorted[hi].scale(frac)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_form_arithmetic_matches_f64_where_f64_holds_the_values() {
        let vals = [-7.5, -1.0, -1e-3, 0.0, 2e-5, 0.5, 3.0, 1e10];
        for &a in &vals {
            for &b in &vals {
                let (x, y) = (SignedLog::from_f64(a), SignedLog::from_f64(b));
                for (got, want) in [((x + y).value(), a + b), ((x - y).value(), a - b)] {
                    assert!((got - want).abs() <= 1e-12 * (a.abs() + b.abs()), "{a} ± {b}: {got} vs {want}");
                }
                assert_eq!(x.total_cmp(&y), a.partial_cmp(&b).unwrap(), "{a} vs {b}");
            }
        }
        let q = quantile_sorted_log(&[-2.0, 1.0, 3.0, 5.0, 9.0].map(SignedLog::from_f64), 0.05).value();
        assert!((q - lbmpc_sim::quantile_sorted(&[-2.0, 1.0, 3.0, 5.0, 9.0], 0.05)).abs() < 1e-12);
    }

    #[test]
    fn differences_of_costs_beyond_f64_stay_exact_in_log_form() {
        // e^1000 − e^999 = e^999 (e − 1).
        let d = SignedLog::from_ln(1000.0) - SignedLog::from_ln(999.0);
        assert!(d.sign > 0 && (d.ln_abs - (999.0 + (1f64.exp() - 1.0).ln())).abs() < 1e-12);
        assert!(d.value().is_infinite());
        assert!((d.slog() - d.ln_abs).abs() < 1e-12, "slog ≈ ln|v| for huge v");
        let same = SignedLog::from_ln(1000.0) - SignedLog::from_ln(1000.0);
        assert_eq!(same, SignedLog::ZERO);
        assert!((SignedLog::from_f64(-3.0).slog() + 4f64.ln()).abs() < 1e-15);
    }
}
