//! The order statistics of the distribution-free band around an empirical
//! quantile, computed in log space.
//!
//! For E samples and the quantile level q = 1 − p (p = 3δ for the tube),
//! the number B of samples at or below the true q-quantile is Bin(E, q). The
//! band [X_(l), X_(u)] is
//!
//! - l = the largest l ∈ 1..=E with P(B ≤ l − 1) ≤ α/2 (1 if there is none),
//! - u = the smallest u ∈ 1..=E with P(B ≥ u) ≤ α/2 (E if there is none),
//!
//! so that it covers the q-quantile with probability ≥ 1 − α whenever neither
//! end was clamped. Both tails are summed from their far end inward as
//! log-sum-exp of ln P(B = k) = ln C(E, k) + k ln q + (E − k) ln p, with
//! ln q = ln_1p(−p): nothing underflows (P(B = 0) = p^E is e^{−E·690} for
//! δ = 1e-300), nothing cancels (a tail is never formed as 1 − the other,
//! so α down to the smallest positive f64 works), and q = 1 − 3δ is never
//! rounded to 1 (it is never formed). The two scans stop at their answer,
//! so the cost is O(E) time and memory (the ln k! table).
//!
//! Each ln P(B = k) is a sum of terms up to ln E! ≈ E ln E and E·|ln p| in
//! size, so it carries an absolute rounding error of a few ε times those
//! (≈ 1e-10 at E = 10⁵ and δ = 0.05, ≈ 1e-8 at δ = 1e-300), which is the
//! relative error of the tail; the streamed sum adds about E·ε. An order
//! statistic can differ from the exact one only where a tail probability
//! lies that close to α/2.

use crate::compare::ln_add_exp;

/// ln k! for k = 0, …, n, by compensated (Neumaier) summation of ln i, so
/// the error stays a few ulps of ln n! instead of growing with n.
fn ln_factorials(n: usize) -> Vec<f64> {
    let mut table = Vec::with_capacity(n + 1);
    let (mut sum, mut carry) = (0.0_f64, 0.0_f64);
    table.push(0.0);
    for i in 1..=n {
        let term = (i as f64).ln();
        let t = sum + term;
        carry += if sum.abs() >= term.abs() { (sum - t) + term } else { (term - t) + sum };
        sum = t;
        table.push(sum + carry);
    }
    table
}

/// The 1-based order statistics (l, u) of the band (module docs) for `n`
/// samples, the quantile level 1 − `p` and the miss probability `alpha`;
/// `p` and `alpha` in (0, 1), n ≥ 1.
pub fn order_statistic_band(n: usize, p: f64, alpha: f64) -> (usize, usize) {
    debug_assert!(n >= 1 && p > 0.0 && p < 1.0 && alpha > 0.0 && alpha < 1.0);
    let ln_fact = ln_factorials(n);
    let (ln_q, ln_p) = ((-p).ln_1p(), p.ln());
    // ln P(B = k).
    let ln_pmf = |k: usize| ln_fact[n] - ln_fact[k] - ln_fact[n - k] + k as f64 * ln_q + (n - k) as f64 * ln_p;
    let ln_half_alpha = (0.5 * alpha).ln();
    // Lower tail ln P(B ≤ k), k = 0, 1, …: l − 1 is the last k where it is ≤ α/2.
    let mut tail = f64::NEG_INFINITY;
    let mut l = 1;
    for k in 0..n {
        tail = ln_add_exp(tail, ln_pmf(k));
        if tail > ln_half_alpha {
            break;
        }
        l = k + 1;
    }
    // Upper tail ln P(B ≥ k), k = n, n − 1, …: u is the last k where it is ≤ α/2.
    let mut tail = f64::NEG_INFINITY;
    let mut u = n;
    for k in (1..=n).rev() {
        tail = ln_add_exp(tail, ln_pmf(k));
        if tail > ln_half_alpha {
            break;
        }
        u = k;
    }
    (l, u)
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // exact values compared exactly
mod tests {
    use super::*;

    /// ln P(B = k) from scratch: ln C(n, k) as the sum of ln((n − k + j)/j),
    /// ln q and ln p from q and p given separately (not the table, not the
    /// streaming sums of the code under test).
    fn ln_pmf_reference(n: usize, k: usize, q: f64, p: f64) -> f64 {
        let ln_choose: f64 = (1..=k).map(|j| ((n - k + j) as f64 / j as f64).ln()).sum();
        ln_choose + k as f64 * q.ln() + (n - k) as f64 * p.ln()
    }

    /// ln Σ_{k ∈ ks} P(B = k) by one shifted sum (max first, then Σ e^{x − max}).
    fn ln_tail_reference(n: usize, ks: impl Iterator<Item = usize>, q: f64, p: f64) -> f64 {
        let terms: Vec<f64> = ks.map(|k| ln_pmf_reference(n, k, q, p)).collect();
        let max = terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        max + terms.iter().map(|t| (t - max).exp()).sum::<f64>().ln()
    }

    /// The band by its definition, every candidate tested against the
    /// reference tails: O(n²).
    fn band_reference(n: usize, q: f64, p: f64, alpha: f64) -> (usize, usize) {
        let ln_half = (alpha / 2.0).ln();
        let l = (1..=n).filter(|&l| ln_tail_reference(n, 0..l, q, p) <= ln_half).max().unwrap_or(1);
        let u = (1..=n).filter(|&u| ln_tail_reference(n, u..=n, q, p) <= ln_half).min().unwrap_or(n);
        (l, u)
    }

    #[test]
    fn five_hundred_episodes_give_the_exact_band() {
        // 409–441 is the band computed with exact rational arithmetic
        // (binomial coefficients and powers of the f64 values 0.15 and 0.85
        // as fractions); the f64 code that formed (1 − q)^E underflowed and
        // answered 500–500.
        assert_eq!(order_statistic_band(500, 3.0 * 0.05, 0.05), (409, 441));
        assert_eq!(band_reference(500, 0.85, 0.15, 0.05), (409, 441));
        // Both ends are tight: one step further in either direction breaks the tail bound.
        let ln_half = 0.025_f64.ln();
        assert!(ln_tail_reference(500, 0..409, 0.85, 0.15) <= ln_half); // P(B ≤ 408)
        assert!(ln_tail_reference(500, 0..410, 0.85, 0.15) > ln_half); // P(B ≤ 409)
        assert!(ln_tail_reference(500, 441..=500, 0.85, 0.15) <= ln_half); // P(B ≥ 441)
        assert!(ln_tail_reference(500, 440..=500, 0.85, 0.15) > ln_half); // P(B ≥ 440)
    }

    #[test]
    fn large_and_tiny_arguments_stay_finite_and_ordered() {
        // δ = 1e-300: q rounds to 1 in f64, p = 3e-300 does not. P(B ≤ E − 1)
        // ≈ E·p ≤ α/2, so l = E; P(B ≥ E) = q^E ≈ 1 > α/2, so u is clamped to E.
        assert_eq!(order_statistic_band(20, 3e-300, 0.05), (20, 20));
        assert_eq!(order_statistic_band(100_000, 3e-300, 0.05), (100_000, 100_000));
        // α at the bottom of f64: the band widens to the sample range, no NaN.
        assert_eq!(order_statistic_band(50, 0.15, f64::MIN_POSITIVE), (1, 50));
        // p near 1: a low quantile.
        let (l, u) = order_statistic_band(1000, 0.99, 0.05);
        assert!(l <= 10 && (10..30).contains(&u), "{l} {u}");
        // 10⁵ episodes at the default δ, α: 84 778–85 222, as the same sums
        // in 60-digit decimal arithmetic give (near the normal approximation
        // 85 000 ± 1.96·√(E·q·p) ≈ 85 000 ± 221).
        assert_eq!(order_statistic_band(100_000, 3.0 * 0.05, 0.05), (84_778, 85_222));
    }

    #[test]
    fn the_ln_factorial_table_is_accurate() {
        let t = ln_factorials(170);
        let exact_170: f64 = (1..=170).map(|i| i as f64).product::<f64>().ln();
        assert!((t[170] - exact_170).abs() <= 1e-12 * exact_170, "{} vs {exact_170}", t[170]);
        assert_eq!(t[0], 0.0);
        assert_eq!(t[1], 0.0);
    }

    proptest::proptest! {
        #[test]
        fn matches_the_definition_for_small_samples(
            n in 1usize..=120,
            delta in 1e-6f64..0.333,
            alpha in 1e-9f64..0.999,
        ) {
            let p = 3.0 * delta;
            proptest::prop_assert_eq!(order_statistic_band(n, p, alpha), band_reference(n, 1.0 - p, p, alpha));
        }
    }
}
