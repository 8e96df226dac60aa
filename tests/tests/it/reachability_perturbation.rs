//! Lemma `perturbationReachabilityMatrix` (appendix, proof of Lemma
//! `localxlipschitzMPC`) states, "according to Weyl's inequality",
//! |σ_min(R_N(A,B)) − σ_min(R_N(Â,B̂))| ≤ ‖[A B] − [Â B̂]‖. Weyl's inequality
//! bounds the change by ‖R_N(A,B) − R_N(Â,B̂)‖ instead, which can be larger
//! than ‖Δθ‖ by a factor growing with N (docs/errata.md, V-5). The
//! lemma's conclusion (σ_min stays positive for small enough perturbations)
//! is still true; this pins the counterexample and the correct inequality.

use lbmpc_plant::Lifted;
use lbmpc_plant::mat_from_rows;
use lbmpc_plant::matrix::{sigma_min, spectral_norm};

#[test]
fn weyl_step_counterexample_and_the_true_inequality() {
    // n = m = 1, A = B = 1, N = 3: R_3 = [1, 1, 1], σ_min = √3.
    // Â = 1.1: R̂_3 = [1.21, 1.1, 1], σ_min = √3.6741 ≈ 1.916802; ‖Δθ‖ = 0.1.
    let one = mat_from_rows("A", &[vec![1.0]]).unwrap();
    let a_hat = mat_from_rows("A", &[vec![1.1]]).unwrap();
    let r = Lifted::new(one.as_ref(), one.as_ref(), 3).unwrap();
    let r_hat = Lifted::new(a_hat.as_ref(), one.as_ref(), 3).unwrap();
    let (s, s_hat) = (sigma_min(r.r_b()), sigma_min(r_hat.r_b()));
    assert!((s - 3f64.sqrt()).abs() < 1e-15);
    assert!((s_hat - 3.6741f64.sqrt()).abs() < 1e-12, "{s_hat}");
    let d_theta = 0.1;
    let change = (s_hat - s).abs();
    assert!((change - 0.184743).abs() < 1e-6, "{change}");
    assert!(change > d_theta, "the printed inequality fails: {change} > {d_theta}");
    // Weyl's inequality proper: |Δσ_min| ≤ ‖R̂ − R‖₂ = ‖[0.21, 0.1, 0]‖ ≈ 0.232594.
    let diff = r_hat.r_b() - r.r_b();
    let bound = spectral_norm(diff.as_ref());
    assert!((bound - (0.21f64.hypot(0.1))).abs() < 1e-15);
    assert!(change <= bound);
}
