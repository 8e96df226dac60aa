//! Lemma `lem:loballipschitzDB` (cited from Siriya et al. 2023, Lemma 1):
//! "there exist ε̄₂, D_DB > 0 with |π_DB(x, θ̂) − π_DB(x, θ*)| ≤ D_DB‖θ̂ − θ*‖
//! for all x ∈ ℝⁿ and ‖θ̂ − θ*‖ ≤ ε̄₂" — under Assumption 2 alone.
//!
//! It is false when A^κ is singular (allowed by Assumption 2): the regression
//! case below pins the counterexample (docs/errata.md, V-1). What is
//! true, and tested as a property: when A^κ is nonsingular, with
//! K = R^†A^κ, r = u_max − C and ρ = 2r/σ_min(K),
//! |π_DB(x, θ̂) − π_DB(x, θ*)| ≤ ρ‖K̂ − K‖₂ for all x whenever
//! ‖K̂ − K‖₂ ≤ σ_min(K)/2 (so D_DB ≤ ρ·Lip(θ ↦ K(θ)) exists).

use crate::common;
use faer::Mat;
use lbmpc_bounds::{CheckSettings, TheoremInputs, Verdict};
use lbmpc_deadbeat::DeadbeatLaw;
use lbmpc_plant::matrix::{norm2, sigma_min, spectral_norm};
use lbmpc_plant::{NoiseModel, mat_from_rows};
use lbmpc_studies::theorem::run_checks;
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

#[test]
fn singular_a_kappa_counterexample() {
    // A = diag(1, 0) (‖A‖ = 1), B = I, κ = 1: rank R = 2, σ_min(R) = 1, Assumption 2 holds.
    // r = u_max − C = 3. Â = A + ε e₂e₂ᵀ (‖θ̂ − θ*‖₂ = ε), x = (0, 3/ε):
    // π_DB(x, θ*) = sat(−A x) = 0, π_DB(x, θ̂) = sat((0, −3)) = (0, −3).
    let a = mat_from_rows("A", &[vec![1.0, 0.0], vec![0.0, 0.0]]).unwrap();
    let b = mat_from_rows("B", &[vec![1.0, 0.0], vec![0.0, 1.0]]).unwrap();
    let truth = DeadbeatLaw::from_model(a.as_ref(), b.as_ref(), 1, 3.0).unwrap();
    for eps in [1e-1, 1e-3, 1e-6] {
        let a_hat = mat_from_rows("A", &[vec![1.0, 0.0], vec![0.0, eps]]).unwrap();
        let hat = DeadbeatLaw::from_model(a_hat.as_ref(), b.as_ref(), 1, 3.0).unwrap();
        let x = [0.0, 3.0 / eps];
        let (mut u, mut u_hat) = ([0.0; 2], [0.0; 2]);
        truth.input_unchecked(&x, &mut u);
        hat.input_unchecked(&x, &mut u_hat);
        assert!(u.iter().all(|v| v.abs() < 1e-15), "{u:?}");
        assert!((u_hat[0]).abs() < 1e-15 && (u_hat[1] + 3.0).abs() < 1e-12, "{u_hat:?}");
        // |Δπ| / ‖Δθ‖ = 3/ε: no D_DB works for ε < 3/D_DB, whatever ε̄₂ is.
        let ratio = norm2(&[u_hat[0] - u[0], u_hat[1] - u[1]]) / eps;
        assert!((ratio * eps - 3.0).abs() < 1e-12, "{ratio}");
    }

    // The library check finds and reports the same counterexample.
    let inputs = TheoremInputs {
        a,
        b,
        kappa: 1,
        u_max: 6.0,
        c: 3.0,
        q: 1.0,
        r: Mat::from_fn(2, 2, |i, j| if i == j { 0.1 } else { 0.0 }),
        horizon: 5,
        c_mpc: 200.0,
        c_db: 100.0,
        c3: 50.0,
        noise: NoiseModel::gaussian(vec![1.0, 1.0]).unwrap(),
        xi: None,
    };
    let settings = CheckSettings {
        samples: 2,
        scales: vec![1.0],
        perturbations: vec![1e-3],
        bmsb_draws: 8,
        episodes: 1,
        steps: Some(2),
        c_pe: Some(0.5),
        p_pe: Some(0.3),
        ..CheckSettings::default()
    };
    let report = run_checks(&inputs, &settings).unwrap();
    let item = report.item("lipschitz_db").unwrap();
    assert_eq!(item.verdict, Verdict::Violated);
    assert!((item.worst.as_ref().unwrap().value - 3000.0).abs() < 1e-6, "{item:#?}");
}

proptest! {
    // Failures are kept in tests/proptest-regressions/deadbeat_lipschitz.txt: a path
    // relative to the package root, where cargo runs the tests, so it does
    // not depend on where this file lives (tests/tests/it/).
    #![proptest_config(ProptestConfig {
        cases: 256,
        max_global_rejects: 100_000,
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct("proptest-regressions/deadbeat_lipschitz.txt"))),
        ..ProptestConfig::default()
    })]

    #[test]
    fn deadbeat_is_globally_lipschitz_in_k_when_a_kappa_is_nonsingular(
        seed in any::<u64>(), n in 1usize..=3, m in 1usize..=2, log_eps in -6.0f64..-1.0,
    ) {
        let case = common::random_case(seed, n, m, 0);
        prop_assume!(case.is_some());
        let case = case.unwrap();
        let k = case.law.gain();
        let s_k = sigma_min(k);
        prop_assume!(s_k > 1e-6);
        let r = case.inputs.u_max - case.inputs.c;
        let rho = 2.0 * r / s_k;
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xA5A5);
        let eps = 10f64.powf(log_eps) * s_k;
        let g = Mat::from_fn(n, n + m, |_, _| StandardNormal.sample(&mut rng));
        let g = &g * (eps / spectral_norm(g.as_ref()));
        let a_hat = Mat::from_fn(n, n, |i, j| case.inputs.a[(i, j)] + g[(i, j)]);
        let b_hat = Mat::from_fn(n, m, |i, j| case.inputs.b[(i, j)] + g[(i, n + j)]);
        let hat = DeadbeatLaw::from_model(a_hat.as_ref(), b_hat.as_ref(), case.inputs.kappa, r).unwrap();
        let dk = spectral_norm((hat.gain() - k).as_ref());
        prop_assume!(dk <= 0.5 * s_k);
        for (i, &scale) in common::SCALES.iter().enumerate() {
            let x = common::state(seed.wrapping_add(i as u64), n, scale);
            let (mut u, mut u_hat) = (vec![0.0; case.input_dim()], vec![0.0; case.input_dim()]);
            case.law.input_unchecked(&x, &mut u);
            hat.input_unchecked(&x, &mut u_hat);
            let d: Vec<f64> = u.iter().zip(&u_hat).map(|(a, b)| a - b).collect();
            prop_assert!(
                norm2(&d) <= rho * dk * (1.0 + 1e-9) + 1e-12 * r,
                "|dpi| = {} > rho ||dK|| = {} at {x:?}; {}", norm2(&d), rho * dk, case.describe()
            );
        }
    }
}
