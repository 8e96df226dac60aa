//! Property test of the one-step decrease of Lemma `lem:lyasat` (Y_DB,
//! eq. `eq:onestepdecrease_sat`) and Lemma `MPCwithoutterminal` (Y_MPC,
//! eq. `Y1decreasetrueparam`) on random systems satisfying Assumption 2 with
//! N > 1 + γ², true model, noiseless lifted loops:
//!
//!   Y(g(x)) − Y(x) ≤ −Qσ(x) + γ²Qσ(x)/(N − 1),
//!
//! with g = g_sat (deadbeat) or g_MPC (x ↦ A^κx + R*π_MPC(x)). Checked as
//! (Y(g(x)) − Y(x))/(Qσ(x)), computed from logarithms so |x| = 1000 works;
//! tolerance 1e-9 relative to the terms compared.
//!
//! For Y_DB the sharper bound that the shift identity gives is asserted too
//! (docs/errata.md, V-3): the deadbeat rollout from g_sat(x) is
//! the tail of the one from x, so
//! Y_DB(g(x)) − Y_DB(x) = u_Nᵀ R u_N + Qσ(x_{N+1}) − ℓ(x, u_0)
//!   ≤ −Qσ(x) + ((L − Q) p^{2N} + Q p^{2N+2}) σ(x),
//! which needs no horizon premise.

use crate::common::{RTOL, SCALES, random_case, state};
use lbmpc_mpc::{FastSolver, MpcSolver};
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;

proptest! {
    // Failures are kept in tests/proptest-regressions/lyapunov_decrease.txt: a path
    // relative to the package root, where cargo runs the tests, so it does
    // not depend on where this file lives (tests/tests/it/).
    #![proptest_config(ProptestConfig {
        cases: 256,
        max_global_rejects: 100_000,
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct("proptest-regressions/lyapunov_decrease.txt"))),
        ..ProptestConfig::default()
    })]

    #[test]
    fn deadbeat_and_mpc_costs_decrease_as_the_lemmas_state(
        seed in any::<u64>(), n in 1usize..=3, m in 1usize..=2, extra in 0usize..3,
    ) {
        let case = random_case(seed, n, m, extra);
        prop_assume!(case.is_some());
        let case = case.unwrap();
        let bound = case.decrease_bound();
        prop_assert!(bound < 0.0, "premise N > 1 + gamma^2 means a true decrease");
        let (l, q, p) = (case.constants.l, case.inputs.q, case.constants.p);
        let p2n = p.powi(2 * case.inputs.horizon as i32);
        let mut solver = FastSolver::default();
        for (k, &scale) in SCALES.iter().enumerate() {
            let x = state(seed.wrapping_add(k as u64), n, scale);
            let ln_qs = case.problem.lower_bound(&x).unwrap().log_value;
            let ratio_of = |ln_y: f64| (ln_y - ln_qs).exp();

            // Lemma lem:lyasat.
            let y0 = ratio_of(case.problem.deadbeat_cost(&x).unwrap().log_value);
            let gx = case.g_sat(&x);
            let y1 = ratio_of(case.problem.deadbeat_cost(&gx).unwrap().log_value);
            prop_assert!(
                y1 - y0 - bound <= RTOL * (y0 + y1 + 1.0 + bound.abs()),
                "Y_DB: (Y(g) - Y)/(Q sigma) = {} > {bound} at x = {x:?}; {}", y1 - y0, case.describe()
            );
            let sharp = -1.0 + (l - q) / q * p2n + p2n * p * p;
            prop_assert!(
                y1 - y0 - sharp <= RTOL * (y0 + y1 + 1.0),
                "Y_DB: (Y(g) - Y)/(Q sigma) = {} > sharp bound {sharp} at x = {x:?}; {}", y1 - y0, case.describe()
            );

            // Lemma MPCwithoutterminal.
            solver.reset();
            let info0 = solver.solve(&case.problem, &x).unwrap();
            let gx = case.step(&x, solver.first_input(&case.problem));
            let info1 = solver.solve(&case.problem, &gx).unwrap();
            prop_assert!(info0.status.is_ok() && info1.status.is_ok(), "solver {:?} {:?}; {}", info0.status, info1.status, case.describe());
            let (y0, y1) = (ratio_of(info0.log_value), ratio_of(info1.log_value));
            prop_assert!(
                y1 - y0 - bound <= RTOL * (y0 + y1 + 1.0 + bound.abs()),
                "Y_MPC: (Y(g) - Y)/(Q sigma) = {} > {bound} at x = {x:?}; {}", y1 - y0, case.describe()
            );
        }
    }
}
