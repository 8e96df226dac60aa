//! Property test of the sandwich bounds (eqs. `eq:sandboundVsat`,
//! `eq:sandboundVMPC`) and of eq. `temp2` they rest on, on random systems
//! satisfying Assumption 2 with N > 1 + γ² (true model, as in Lemmas
//! `lem:lyasat` and `MPCwithoutterminal`):
//!
//!   Qσ(x) ≤ Y_MPC(x) ≤ Y_DB(x) ≤ γQσ(x),   e^{|g_sat(x)|} − 1 ≤ p(e^{|x|} − 1),
//!
//! at |x| from 0.01 to 1000 (σ overflows f64 beyond ≈ 354, so everything is
//! compared as logarithms). Tolerance: 1e-9 relative (round-off and the
//! solver's convergence tolerance), nothing else.

use crate::common::{RTOL, SCALES, ln_expm1, random_case, state};
use lbmpc_mpc::{FastSolver, MpcSolver};
use lbmpc_plant::matrix::norm2;
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;

proptest! {
    // Failures are kept in tests/proptest-regressions/sandwich.txt: a path
    // relative to the package root, where cargo runs the tests, so it does
    // not depend on where this file lives (tests/tests/it/).
    #![proptest_config(ProptestConfig {
        cases: 256,
        max_global_rejects: 100_000,
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct("proptest-regressions/sandwich.txt"))),
        ..ProptestConfig::default()
    })]

    #[test]
    fn sandwich_holds_on_random_assumption2_systems(
        seed in any::<u64>(), n in 1usize..=3, m in 1usize..=2, extra in 0usize..3,
    ) {
        let case = random_case(seed, n, m, extra);
        prop_assume!(case.is_some());
        let case = case.unwrap();
        let ln_gamma = case.constants.gamma.ln();
        let mut solver = FastSolver::default();
        for (k, &scale) in SCALES.iter().enumerate() {
            let x = state(seed.wrapping_add(k as u64), n, scale);
            let ln_qs = case.problem.lower_bound(&x).unwrap().log_value;
            let ln_db = case.problem.deadbeat_cost(&x).unwrap().log_value;
            solver.reset();
            let info = solver.solve(&case.problem, &x).unwrap();
            prop_assert!(info.status.is_ok(), "solver {:?} at x = {x:?}; {}", info.status, case.describe());
            let ln_mpc = info.log_value;
            let tol = RTOL.ln_1p();
            prop_assert!(ln_qs <= ln_mpc + tol, "Q sigma > Y_MPC: {ln_qs} > {ln_mpc} at {x:?}; {}", case.describe());
            prop_assert!(ln_mpc <= ln_db + tol, "Y_MPC > Y_DB: {ln_mpc} > {ln_db} at {x:?}; {}", case.describe());
            prop_assert!(
                ln_db <= ln_gamma + ln_qs + tol,
                "Y_DB > gamma Q sigma: ln {ln_db} > {} at {x:?}; {}", ln_gamma + ln_qs, case.describe()
            );
        }
    }

    #[test]
    fn temp2_holds_on_random_assumption2_systems(
        seed in any::<u64>(), n in 1usize..=3, m in 1usize..=2,
    ) {
        let case = random_case(seed, n, m, 0);
        prop_assume!(case.is_some());
        let case = case.unwrap();
        let ln_p = case.constants.p.ln();
        for (k, &scale) in SCALES.iter().enumerate() {
            let x = state(seed.wrapping_add(k as u64), n, scale);
            let g = case.g_sat(&x);
            let ratio = (ln_expm1(norm2(&g)) - ln_p - ln_expm1(scale)).exp();
            prop_assert!(ratio <= 1.0 + RTOL, "ratio {ratio} at x = {x:?}, g = {g:?}; {}", case.describe());
        }
    }
}

/// Eq. `temp2` is a chain of five inequalities; its third step,
/// max{0, e^{|x|−s} − 1} ≤ e^{|x|−s} − 1 with s = σ_min(R*)(u_max − C), is
/// false whenever |x| < s (the left side is 0, the right side negative). The
/// end result survives because 0 ≤ p(e^{|x|} − 1). Paper system, x = (1, 0):
/// s = 0.980776·3 = 2.94233, the deadbeat input is unsaturated
/// (|R^†Ax| ≈ 1 < 3), g_sat(x) = 0 up to round-off.
#[test]
fn temp2_third_step_is_false_below_the_saturation_level_but_the_result_holds() {
    let c = std::f64::consts::FRAC_1_SQRT_2;
    let inputs = lbmpc_bounds::TheoremInputs {
        a: lbmpc_plant::mat_from_rows("A", &[vec![c, c], vec![-c, c]]).unwrap(),
        b: lbmpc_plant::mat_from_rows("B", &[vec![1.0, 0.2], vec![-0.3, 1.0]]).unwrap(),
        kappa: 1,
        u_max: 6.0,
        c: 3.0,
        q: 1.0,
        r: faer::Mat::from_fn(2, 2, |i, j| if i == j { 0.1 } else { 0.0 }),
        horizon: 5,
        c_mpc: 200.0,
        c_db: 100.0,
        c3: 50.0,
        noise: lbmpc_plant::NoiseModel::gaussian(vec![1.0, 1.0]).unwrap(),
        xi: None,
    };
    let k = lbmpc_bounds::Constants::new(&inputs).unwrap();
    let s = k.sigma_min * 3.0;
    assert!((s - 2.942329).abs() < 1e-6, "{s}");
    let lifted = inputs.lifted().unwrap();
    let law = lbmpc_deadbeat::DeadbeatLaw::new(&lifted, 3.0).unwrap();
    let x = [1.0, 0.0];
    let mut u = [0.0; 2];
    law.input_unchecked(&x, &mut u);
    assert!(norm2(&u) < 3.0, "unsaturated: {u:?}");
    let mut g = [0.0; 2];
    lifted.step_unchecked(&x, &u, &[0.0; 2], &mut g);
    let lhs = norm2(&g).exp_m1(); // e^{|g|} − 1
    let third_right = (1.0 - s).exp_m1(); // e^{|x| − s} − 1
    assert!(lhs.abs() < 1e-15, "{lhs}");
    assert!((third_right - (-0.856630)).abs() < 1e-6, "{third_right}");
    assert!(lhs.max(0.0) > third_right, "the chain's third step fails here");
    assert!(lhs <= k.p * 1f64.exp_m1(), "eq. temp2 itself holds");
}
