//! Corollary `corollarysufficientcondition` assigns c_MPC = 2c₃. Its proof
//! uses that premise only through q₂ = max{4γc_MPC/c₃, 1/(2γ), 2γ} ≤ 8γ, and
//! the left side of condition_ISS is increasing in q₃^max, so c_MPC ≤ 2c₃
//! suffices (docs/errata.md, C-5). With the paper's c_MPC = 4c₃ the
//! three bounds of the corollary no longer imply the condition.

use lbmpc_bounds::{
    IssTerms, XI_CAP, condition_iss_lhs, gamma, horizon_bound, l_constant, lambda_max_r_max, m2_sq, p, q2, q3_bounds,
    smallest_integer_above, u_max_min,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// condition_ISS (as stated) for a configuration that meets the corollary's
/// three bounds at ξ exactly, with c_MPC = ratio·c₃.
fn lhs_at_the_corollary_bounds(xi: f64, sigma: f64, gain: f64, q: f64, c: f64, c3: f64, ratio: f64) -> f64 {
    let u_max = u_max_min(c, sigma, xi);
    let lam = lambda_max_r_max(q, gain, xi);
    let horizon = smallest_integer_above(horizon_bound(xi).unwrap()).unwrap() as usize;
    let g = gamma(q, l_constant(q, lam, gain), p(sigma, u_max, c));
    let (lo, hi) = q3_bounds(g, q2(g, ratio * c3, c3));
    condition_iss_lhs(&IssTerms { q, gamma: g, m2_sq: m2_sq(g, horizon), q3_min: lo, q3_max: hi, horizon }, 0.0)
}

#[test]
fn c_mpc_at_most_2c3_suffices() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for _ in 0..2000 {
        let xi = XI_CAP * rng.random::<f64>().max(1e-9) * (1.0 - 1e-9);
        let (sigma, gain) = (0.01 + 10.0 * rng.random::<f64>(), 0.01 + 10.0 * rng.random::<f64>());
        let (q, c, c3) = (0.01 + 100.0 * rng.random::<f64>(), 0.1 + rng.random::<f64>(), 1.0 + rng.random::<f64>());
        let ratio = 2.0 * rng.random::<f64>().max(1e-6); // c_MPC ∈ (0, 2c₃]
        let lhs = lhs_at_the_corollary_bounds(xi, sigma, gain, q, c, c3, ratio);
        assert!(lhs < 0.0, "xi = {xi}, c_MPC/c3 = {ratio}: lhs = {lhs}");
    }
}

#[test]
fn the_papers_c_mpc_4c3_breaks_the_corollary() {
    // ξ = 0.01 (N ≥ 18), σ_min = gain = Q = C = c₃ = 1: with c_MPC = 2c₃ the
    // condition holds, with c_MPC = 4c₃ (the paper's 200 = 4·50) it does not.
    assert!(lhs_at_the_corollary_bounds(0.01, 1.0, 1.0, 1.0, 1.0, 1.0, 2.0) < 0.0);
    let lhs = lhs_at_the_corollary_bounds(0.01, 1.0, 1.0, 1.0, 1.0, 1.0, 4.0);
    assert!(lhs > 0.0, "{lhs}");
}
