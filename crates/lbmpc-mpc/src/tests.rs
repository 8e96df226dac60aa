//! Solver correctness: paper values, the sandwich Qσ ≤ Y_MPC ≤ Y_DB,
//! first-order optimality, agreement with Clarabel, large states, bad input.

use faer::Mat;
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::isa::Isa;
use crate::{ClarabelSettings, ClarabelSolver, FastSolver, MpcCost, MpcError, MpcProblem, MpcSolver, SolveStatus};

pub(crate) fn paper_problem(horizon: usize) -> MpcProblem {
    let c = std::f64::consts::FRAC_1_SQRT_2;
    let a = Mat::from_fn(2, 2, |i, j| [[c, c], [-c, c]][i][j]);
    let b = Mat::from_fn(2, 2, |i, j| [[1.0, 0.2], [-0.3, 1.0]][i][j]);
    let r = Mat::from_fn(2, 2, |i, j| if i == j { 0.1 } else { 0.0 });
    MpcProblem::new(a.as_ref(), b.as_ref(), 1, MpcCost::builder(r).q(1.0).horizon(horizon).bound(3.0).build().unwrap())
        .unwrap()
}

/// ∇J scaled by e^{−2h}, written independently of the solver: states from
/// the condensed formula, ∂J/∂û_j = 2Rû_j + Σ_{i>j} (Ā^{i−1−j}R̄)ᵀ Q∇σ(x̂_i).
fn scaled_gradient(problem: &MpcProblem, x0: &[f64], u: &[f64], h: f64) -> Vec<f64> {
    let (n, p, nh) = (problem.n(), problem.input_dim(), problem.horizon());
    let a = Mat::from_fn(n, n, |i, j| problem.a_bar[i * n + j]);
    let rb = Mat::from_fn(n, p, |i, j| problem.r_bar[i * p + j]);
    let r = Mat::from_fn(p, p, |i, j| problem.r_w[i * p + j]);
    let col = |v: &[f64]| Mat::from_fn(v.len(), 1, |i, _| v[i]);
    let mut xs = vec![col(x0)];
    for i in 0..nh {
        let next = &a * &xs[i] + &rb * col(&u[i * p..(i + 1) * p]);
        xs.push(next);
    }
    let mut g = vec![0.0; nh * p];
    let q = problem.cost().q();
    for j in 0..nh {
        let uj = col(&u[j * p..(j + 1) * p]);
        let mut gj = (&r * &uj) * (2.0 * (-2.0 * h).exp());
        let mut m = rb.clone(); // Ā^{i−1−j} R̄ for i = j + 1
        for i in j + 1..=nh {
            let x = &xs[i];
            let rr = x.norm_l2();
            // e^{−2h}·Q·2(e^r − 1)e^r/r, with (e^r − 1)/r → 1 at r = 0.
            let ratio = if rr < 1e-12 { 1.0 } else { rr.exp_m1() / rr };
            let coef = q * 2.0 * ratio * (rr - h).exp() * (-h).exp();
            gj += m.transpose() * x * coef;
            m = &a * &m;
        }
        for k in 0..p {
            g[j * p + k] = gj[(k, 0)];
        }
    }
    g
}

/// Largest violation of the first-order conditions for the box, relative to
/// the size of the gradient's terms.
fn kkt_violation(problem: &MpcProblem, x0: &[f64], u: &[f64]) -> f64 {
    let b = problem.cost().bound();
    let h = {
        let mut xs = vec![0.0; (problem.horizon() + 1) * problem.n()];
        problem.rollout(problem.dims(), x0, u, &mut xs)
    };
    let g = scaled_gradient(problem, x0, u, h);
    let scale = 1.0 + g.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let mut worst = 0.0_f64;
    for (uj, gj) in u.iter().zip(&g) {
        let v = if *uj >= b {
            gj.max(0.0)
        } else if *uj <= -b {
            (-gj).max(0.0)
        } else {
            gj.abs()
        };
        worst = worst.max(v / scale);
    }
    worst
}

fn random_problem(rng: &mut ChaCha8Rng, n: usize, m: usize, kappa: usize, horizon: usize) -> MpcProblem {
    // ‖A‖₂ ≤ 1 as in Assumption 2, then perturbed like an estimate.
    let a0 = Mat::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
    let s = lbmpc_plant::matrix::spectral_norm(a0.as_ref()).max(1e-9);
    let scale = rng.random_range(0.5..1.0) / s;
    let a = Mat::from_fn(n, n, |i, j| a0[(i, j)] * scale + rng.random_range(-0.05..0.05));
    let b = Mat::from_fn(n, m, |_, _| rng.random_range(-1.0..1.0));
    let p = kappa * m;
    let l = Mat::from_fn(p, p, |i, j| if j <= i { rng.random_range(-0.3..0.3) } else { 0.0 });
    let r = &l * l.transpose() + Mat::<f64>::identity(p, p) * rng.random_range(0.05..0.5);
    let r = Mat::from_fn(p, p, |i, j| 0.5 * (r[(i, j)] + r[(j, i)]));
    let bound = rng.random_range(0.5..4.0);
    MpcProblem::new(
        a.as_ref(),
        b.as_ref(),
        kappa,
        MpcCost::builder(r).q(rng.random_range(0.5..2.0)).horizon(horizon).bound(bound).build().unwrap(),
    )
    .unwrap()
}

fn random_state(rng: &mut ChaCha8Rng, n: usize, radius: f64) -> Vec<f64> {
    let v: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt().max(1e-12);
    v.iter().map(|x| x * radius / norm).collect()
}

/// Checks every property a fast solution must have; returns its value.
fn check_fast(problem: &MpcProblem, solver: &mut FastSolver, x: &[f64], what: &str) -> f64 {
    check_fast_info(problem, solver, x, what).value()
}

/// [`check_fast`] returning the whole report.
fn check_fast_info(problem: &MpcProblem, solver: &mut FastSolver, x: &[f64], what: &str) -> crate::MpcInfo {
    let info = solver.solve(problem, x).unwrap();
    assert!(info.status.is_ok(), "{what}: {info:?}");
    let u = solver.inputs().to_vec();
    let b = problem.cost().bound();
    assert!(u.iter().all(|v| v.abs() <= b), "{what}: box violated");
    let lower = problem.lower_bound(x).unwrap().log_value;
    let y_db = problem.deadbeat_cost(x).unwrap().log_value;
    let tol = 1e-12 * info.log_value.abs().max(1.0);
    assert!(lower <= info.log_value + tol, "{what}: Qσ(x) > Y_MPC");
    assert!(info.log_value <= y_db + tol, "{what}: Y_MPC > Y_DB");
    let kkt = kkt_violation(problem, x, &u);
    assert!(kkt < 1e-7, "{what}: first-order violation {kkt:e}");
    info
}

#[test]
fn paper_values_match_spec() {
    let problem = paper_problem(5);
    let mut fast = FastSolver::default();
    let info = fast.solve(&problem, &[0.5, -0.3]).unwrap();
    assert_eq!(info.status, SolveStatus::Solved);
    assert!((info.value() - 0.654535412).abs() < 1e-9, "{}", info.value());
    assert!((fast.inputs()[0] + 0.225499).abs() < 1e-6 && (fast.inputs()[1] - 0.457146).abs() < 1e-6);

    let info = fast.solve(&problem, &[20.0, -20.0]).unwrap();
    assert_eq!(info.status, SolveStatus::Solved);
    assert!((info.value() / 3.69514163e24 - 1.0).abs() < 1e-8, "{}", info.value());
    assert_eq!(&fast.inputs()[..2], &[-3.0, 3.0]);
    assert!(kkt_violation(&problem, &[20.0, -20.0], fast.inputs()) < 1e-9);
}

/// A grid of shapes and states: n ∈ {1,2,3}, m ∈ {1,2}, κ ∈ {1,2,3}, N ∈ {2,5,20},
/// |x| from 0.01 to 5, perturbed estimates; agreement with Clarabel where it
/// solves (value 1e-6 relative, inputs 1e-5).
#[test]
fn fast_agrees_with_clarabel_on_random_systems() {
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let mut compared = 0;
    let mut compared_u = 0;
    let mut cases = 0;
    let (mut worst_u, mut worst_y) = (0.0_f64, 0.0_f64);
    for n in 1..=3 {
        for m in 1..=2 {
            for kappa in 1..=3 {
                for horizon in [2, 5, 20] {
                    let problem = random_problem(&mut rng, n, m, kappa, horizon);
                    let mut fast = FastSolver::default();
                    let mut clarabel = ClarabelSolver::new(ClarabelSettings::default()).unwrap();
                    for radius in [0.01, 0.3, 1.0, 2.5, 5.0] {
                        let x = random_state(&mut rng, n, radius);
                        let what = format!("n={n} m={m} κ={kappa} N={horizon} |x|={radius}");
                        let y_fast = check_fast(&problem, &mut fast, &x, &what);
                        cases += 1;
                        let ci = clarabel.solve(&problem, &x).unwrap();
                        if ci.status != SolveStatus::Solved {
                            continue;
                        }
                        compared += 1;
                        let y_cl = ci.value();
                        assert!((y_fast - y_cl).abs() <= 1e-6 * y_cl, "{what}: fast {y_fast} vs clarabel {y_cl}");
                        // The fast answer is never worse than the reference beyond round-off.
                        assert!(y_fast <= y_cl * (1.0 + 1e-12), "{what}: fast {y_fast} > clarabel {y_cl}");
                        worst_y = worst_y.max((y_fast - y_cl).abs() / y_cl);
                        // Inputs only where the reference itself pins them down: a
                        // 1e-8 duality gap leaves û uncertain by up to
                        // √(2·1e-8·J/λ_min(2R)), more than 1e-5 when J ≫ 1.
                        if clarabel.last_tolerance().is_some_and(|t| t > 1e-10) {
                            continue;
                        }
                        compared_u += 1;
                        worst_u = worst_u.max(
                            fast.inputs().iter().zip(clarabel.inputs()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max),
                        );
                        for (a, b) in fast.inputs().iter().zip(clarabel.inputs()) {
                            assert!((a - b).abs() <= 1e-5, "{what}: u {a} vs {b}");
                        }
                    }
                }
            }
        }
    }
    eprintln!(
        "values compared {compared}/{cases}, inputs {compared_u}/{cases}: worst |Δu| = {worst_u:e}, worst relative ΔY = {worst_y:e}"
    );
    // Clarabel solves the vast majority of these moderate problems; if it
    // stopped doing so the comparison above would be vacuous.
    assert!(compared * 10 >= cases * 8, "only {compared} of {cases} values compared");
    assert!(compared_u * 10 >= cases * 7, "only {compared_u} of {cases} inputs compared");
}

#[test]
fn large_states_give_finite_correct_answers() {
    let problem = paper_problem(5);
    let mut fast = FastSolver::default();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for radius in [10.0, 28.0, 50.0, 100.0, 200.0, 300.0] {
        for _ in 0..5 {
            let x = random_state(&mut rng, 2, radius);
            let y = check_fast(&problem, &mut fast, &x, &format!("|x| = {radius}"));
            assert!(y.is_finite() && y > 0.0);
        }
    }
    // Beyond |x| ≈ 354 f64 cannot hold Y: a status says so, the log is exact.
    let x = [300.0, -300.0];
    let info = fast.solve(&problem, &x).unwrap();
    assert_eq!(info.status, SolveStatus::ValueOverflow);
    assert!(info.value().is_infinite() && info.log_value.is_finite());
    assert!(info.log_value >= problem.lower_bound(&x).unwrap().log_value);
    assert!(info.log_value <= problem.deadbeat_cost(&x).unwrap().log_value);
    assert!(fast.inputs().iter().all(|v| v.abs() <= 3.0));
}

#[test]
fn clarabel_failure_at_large_states_is_a_status() {
    let problem = paper_problem(5);
    let mut clarabel = ClarabelSolver::new(ClarabelSettings::default()).unwrap();
    let info = clarabel.solve(&problem, &[20.0, -20.0]).unwrap();
    // Clarabel's scaling breaks down at σ ≈ 10²⁴; whatever it reports, the
    // inputs are feasible, the value is not NaN, and it is never below Y_MPC.
    assert!(!info.log_value.is_nan());
    assert!(clarabel.inputs().iter().all(|v| v.abs() <= 3.0));
    let mut fast = FastSolver::default();
    let best = fast.solve(&problem, &[20.0, -20.0]).unwrap();
    assert!(info.log_value >= best.log_value - 1e-12 * best.log_value);
    if info.status != SolveStatus::Solved {
        assert!(!info.status.is_ok(), "{info:?}");
    }
}

#[test]
fn origin_and_tiny_states() {
    let problem = paper_problem(5);
    let mut fast = FastSolver::default();
    let info = fast.solve(&problem, &[0.0, 0.0]).unwrap();
    assert_eq!(info.status, SolveStatus::Solved);
    assert_eq!(info.value(), 0.0);
    assert!(fast.inputs().iter().all(|v| *v == 0.0));
    check_fast(&problem, &mut fast, &[1e-9, -2e-9], "tiny");
}

#[test]
fn warm_start_reproduces_the_cold_answer() {
    let problem = paper_problem(10);
    let mut warm = FastSolver::default();
    let mut x = vec![1.5, -0.8];
    for _ in 0..20 {
        let info = warm.solve(&problem, &x).unwrap();
        let mut cold = FastSolver::default();
        let ci = cold.solve(&problem, &x).unwrap();
        assert!((info.log_value - ci.log_value).abs() <= 1e-12 * ci.log_value.abs().max(1.0));
        for (a, b) in warm.inputs().iter().zip(cold.inputs()) {
            assert!((a - b).abs() < 1e-7);
        }
        // Apply the first input to the model, plus a small disturbance.
        let mut next = vec![0.0; 2];
        lbmpc_plant::matrix::mat_vec(&problem.a_bar, 2, 2, &x, &mut next);
        lbmpc_plant::matrix::mat_vec_add(&problem.r_bar, 2, 2, &warm.inputs()[..2], &mut next);
        x = vec![next[0] + 0.05, next[1] - 0.03];
    }
}

/// The sensitivity warm start (shifted solution + the last Newton step's
/// gains) under the bench's closed loop: N(0, 0.5²) noise, the box active
/// in places, and the estimate changing every 25 steps (stale gains). Every
/// warm solution passes `check_fast` and matches a cold solve; the warm
/// start saves Newton iterations.
#[test]
fn sensitivity_warm_start_is_correct_and_saves_iterations() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut problem = paper_problem(5);
    let c = std::f64::consts::FRAC_1_SQRT_2;
    let mut warm = FastSolver::default();
    let (mut warm_iters, mut cold_iters) = (0, 0);
    let mut x = vec![2.0, -1.0];
    for step in 0..400 {
        if step % 25 == 24 {
            // A new estimate: the true system perturbed by up to 5 %.
            let mut p = |v: f64| v * (1.0 + rng.random_range(-0.05..0.05));
            let a = Mat::from_fn(2, 2, |i, j| p([[c, c], [-c, c]][i][j]));
            let b = Mat::from_fn(2, 2, |i, j| p([[1.0, 0.2], [-0.3, 1.0]][i][j]));
            problem.set_model(a.as_ref(), b.as_ref()).unwrap();
        }
        let info = check_fast_info(&problem, &mut warm, &x, &format!("warm step {step}"));
        let y = info.value();
        warm_iters += info.iterations;
        let mut cold = FastSolver::default();
        let ci = cold.solve(&problem, &x).unwrap();
        cold_iters += ci.iterations;
        assert!((y - ci.value()).abs() <= 1e-10 * ci.value(), "step {step}: warm {y} vs cold {}", ci.value());
        for (a, b) in warm.inputs().iter().zip(cold.inputs()) {
            assert!((a - b).abs() < 1e-6, "step {step}: inputs {a} vs {b}");
        }
        let mut next = vec![0.0; 2];
        lbmpc_plant::matrix::mat_vec(&problem.a_bar, 2, 2, &x, &mut next);
        lbmpc_plant::matrix::mat_vec_add(&problem.r_bar, 2, 2, &warm.inputs()[..2], &mut next);
        for v in &mut next {
            let w: f64 = StandardNormal.sample(&mut rng);
            *v += 0.5 * w;
        }
        x = if next[0].hypot(next[1]) > 2.7 {
            vec![rng.random_range(-1.5..1.5), rng.random_range(-1.5..1.5)]
        } else {
            next
        };
    }
    // Measured: 2.0 against 3.0 iterations per solve (815 vs 1210).
    assert!(4 * warm_iters < 3 * cold_iters, "warm {warm_iters} vs cold {cold_iters} iterations");
}

#[test]
fn workspace_size_is_as_documented() {
    let formula = |n: usize, p: usize, nh: usize| {
        nh * p * (2 * n + 7) + (nh + 1) * (n * n + 5 * n + 9) + 3 * n * n + 6 * n + 3 * n * p + 2 * p * p + 2 * p
    };
    let mut fast = FastSolver::default();
    fast.solve(&paper_problem(5), &[0.5, -0.3]).unwrap();
    assert_eq!(fast.workspace_doubles(), 296);
    assert_eq!(formula(2, 2, 5), 296);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for (n, m, kappa, nh) in [(3, 2, 2, 7), (1, 1, 1, 2), (8, 4, 1, 20)] {
        let problem = random_problem(&mut rng, n, m, kappa, nh);
        fast.solve(&problem, &vec![0.1; n]).unwrap();
        assert_eq!(fast.workspace_doubles(), formula(n, m * kappa, nh), "n {n} m {m} kappa {kappa} N {nh}");
    }
}

#[test]
fn garbage_estimates_never_give_nan_or_infeasible_inputs() {
    let r = Mat::from_fn(2, 2, |i, j| if i == j { 0.1 } else { 0.0 });
    let cost = MpcCost::builder(r).q(1.0).horizon(5).bound(3.0).build().unwrap();
    let huge = Mat::from_fn(2, 2, |i, j| if i == j { 1e3 } else { 0.0 });
    let zero = Mat::<f64>::zeros(2, 2);
    let rank1 = Mat::from_fn(2, 2, |i, _| i as f64 + 1.0);
    for (a, b) in [(&huge, &zero), (&huge, &huge), (&zero, &zero), (&huge, &rank1)] {
        let problem = MpcProblem::new(a.as_ref(), b.as_ref(), 1, cost.clone()).unwrap();
        let mut fast = FastSolver::default();
        for x in [[0.1, 0.2], [5.0, -3.0], [200.0, 1.0]] {
            let info = fast.solve(&problem, &x).unwrap();
            assert!(!info.log_value.is_nan(), "{info:?}");
            assert!(fast.inputs().iter().all(|v| v.abs() <= 3.0));
        }
    }
}

#[test]
fn bad_input_is_a_typed_error() {
    let problem = paper_problem(5);
    let mut fast = FastSolver::default();
    assert!(matches!(fast.solve(&problem, &[1.0]), Err(MpcError::Input(_))));
    let e = fast.solve(&problem, &[1.0, f64::NAN]).unwrap_err();
    assert!(e.to_string().contains("x[1]"), "{e}");
    let r3 = Mat::<f64>::identity(3, 3);
    let a = Mat::<f64>::identity(2, 2);
    let e =
        MpcProblem::new(a.as_ref(), a.as_ref(), 1, MpcCost::builder(r3).q(1.0).horizon(5).bound(1.0).build().unwrap())
            .unwrap_err();
    assert!(e.to_string().starts_with("R has shape 3×3"), "{e}");
    assert!(crate::FastSolver::new(crate::FastSettings { max_iter: 0, ..Default::default() }).is_err());
    assert!(problem.cost_of(&[0.0, 0.0], &[0.0; 3]).is_err());
}

proptest! {
    /// First-order optimality and the sandwich at random states of the paper problem.
    #[test]
    fn fast_solutions_are_stationary(x1 in -6.0f64..6.0, x2 in -6.0f64..6.0, horizon in 2usize..12) {
        let problem = paper_problem(horizon);
        let mut fast = FastSolver::default();
        check_fast(&problem, &mut fast, &[x1, x2], "proptest");
    }
}

/// Moderately wrong estimates (entries in [−2, 2], half of them with a
/// rank-one B̂) at states |x| ≤ 3.5: values reach e^{250}, the Newton
/// systems are nearly singular. Before the Levenberg–Marquardt/Joseph-form
/// safeguard about 7% of these ended in `NumericalError`.
#[test]
fn moderately_wrong_estimates_are_solved() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let r = Mat::from_fn(2, 2, |i, j| if i == j { 0.1 } else { 0.0 });
    let cost = MpcCost::builder(r).q(1.0).horizon(5).bound(3.0).build().unwrap();
    let cases = 400;
    let mut ok = 0;
    let mut worst_kkt = 0.0_f64;
    for _ in 0..cases {
        let a = Mat::from_fn(2, 2, |_, _| rng.random_range(-2.0..2.0));
        let rank1 = rng.random_bool(0.5);
        let c: Vec<f64> = (0..4).map(|_| rng.random_range(-2.0..2.0)).collect();
        let b = Mat::from_fn(2, 2, |i, j| if rank1 { c[i] * c[2 + j] } else { c[2 * i + j] });
        let problem = MpcProblem::new(a.as_ref(), b.as_ref(), 1, cost.clone()).unwrap();
        let x = [rng.random_range(-2.5..2.5), rng.random_range(-2.5..2.5)];
        let mut fast = FastSolver::default();
        let info = fast.solve(&problem, &x).unwrap();
        assert!(!info.log_value.is_nan());
        assert!(fast.inputs().iter().all(|v| v.abs() <= 3.0));
        assert!(info.log_value <= problem.deadbeat_cost(&x).unwrap().log_value + 1e-12 * info.log_value.abs());
        if info.status.is_ok() {
            ok += 1;
            // These problems are nearly singular (rank-one B̂, costs up to
            // e^{250}); observed worst: 1e-5 (vs < 1e-7 for sane models).
            let kkt = kkt_violation(&problem, &x, fast.inputs());
            worst_kkt = worst_kkt.max(kkt);
            assert!(kkt < 1e-4, "{kkt:e} {info:?} {a:?} {b:?} {x:?}");
        }
    }
    eprintln!("{ok} of {cases} solved, worst first-order violation {worst_kkt:e}");
    // Observed: 399 of these 400; the rest end in `MaxIterations`, i.e. a
    // counted fallback in the controller.
    assert!(ok * 100 >= cases * 95, "only {ok} of {cases} solved");
}

/// The damped retries of the Riccati pass (Levenberg–Marquardt with the
/// Joseph-form update) give the bits they gave before the two undamped
/// bodies became one: warm-started solves of nearly singular estimates
/// (rank-one B̂, states up to 400) through compile-time n, κm and N,
/// compile-time n and κm, and run-time sizes, hashed (inputs, values,
/// iteration counts) and compared with the hash recorded before that
/// change; the three monomorphizations must agree, and the retries must
/// have run.
#[test]
fn damped_retries_give_the_recorded_bits() {
    use crate::dense::{Dims, Fixed};
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    let r = Mat::from_fn(2, 2, |i, j| if i == j { 0.1 } else { 0.0 });
    let cost = MpcCost::builder(r).q(1.0).horizon(5).bound(3.0).build().unwrap();
    let before = crate::fast::DAMPED_CALLS.with(std::cell::Cell::get);
    let mut hash: u64 = 0;
    for _ in 0..60 {
        let a = Mat::from_fn(2, 2, |_, _| rng.random_range(-2.0..2.0));
        let c: Vec<f64> = (0..4).map(|_| rng.random_range(-2.0..2.0)).collect();
        let b = Mat::from_fn(2, 2, |i, j| c[i] * c[2 + j]);
        let problem = MpcProblem::new(a.as_ref(), b.as_ref(), 1, cost.clone()).unwrap();
        let dynamic = problem.dims();
        let mut solvers: [FastSolver; 3] = Default::default();
        for k in 0..8 {
            let scale = [0.5, 2.5, 30.0, 400.0][k % 4];
            let x: Vec<f64> = (0..2).map(|_| scale * Distribution::<f64>::sample(&StandardNormal, &mut rng)).collect();
            let [s0, s1, s2] = &mut solvers;
            let infos = [
                s0.solve_as(&problem, &x, Fixed::<2, 2, 5> { horizon: 5 }, Isa::Baseline),
                s1.solve_as(&problem, &x, Fixed::<2, 2, 0> { horizon: 5 }, Isa::Baseline),
                s2.solve_as(&problem, &x, dynamic, Isa::Baseline),
            ];
            let bits = |s: &FastSolver| s.inputs().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            for (info, s) in infos[1..].iter().zip([&*s1, &*s2]) {
                assert_eq!((info.status, info.iterations), (infos[0].status, infos[0].iterations), "x = {x:?}");
                assert_eq!(info.log_value.to_bits(), infos[0].log_value.to_bits(), "x = {x:?}");
                assert_eq!(bits(s), bits(s0), "x = {x:?}");
            }
            hash = hash.rotate_left(5) ^ infos[0].log_value.to_bits() ^ (infos[0].iterations as u64);
            for v in bits(s0) {
                hash = hash.wrapping_mul(0x100_0000_01b3) ^ v;
            }
        }
        assert_eq!(dynamic.n(), 2);
    }
    let damped = crate::fast::DAMPED_CALLS.with(std::cell::Cell::get) - before;
    assert!(damped >= 1000, "only {damped} damped passes");
    assert_eq!(format!("{hash:016x}"), "05734e77d66f020b", "{damped} damped passes");
}

/// docs/errata.md I-1: an estimate ‖θ̂ − θ*‖ ≈ 1 off at |x| ≈ 4.8 used to end
/// in `MaxIterations` (the line search chased round-off after convergence);
/// now the round-off-level Newton decrement certifies the optimum.
#[test]
fn errata_i1_reproducer_is_solved() {
    let r = Mat::from_fn(2, 2, |i, j| if i == j { 0.1 } else { 0.0 });
    let a = [[0.6706495238271961, 0.5579509068515901], [-1.1224062435309057, 1.373810450138478]];
    let b = [[0.28289759675012005, 0.40061171432860254], [-0.02932470914984492, 0.7607060173406304]];
    let a = Mat::from_fn(2, 2, |i, j| a[i][j]);
    let b = Mat::from_fn(2, 2, |i, j| b[i][j]);
    let problem =
        MpcProblem::new(a.as_ref(), b.as_ref(), 1, MpcCost::builder(r).q(1.0).horizon(5).bound(3.0).build().unwrap())
            .unwrap();
    let x = [-3.891327625066465, 2.7279639091589574];
    let mut fast = FastSolver::default();
    let info = fast.solve(&problem, &x).unwrap();
    assert_eq!(info.status, SolveStatus::Solved, "{info:?}");
    assert!((info.log_value - 14.934325219853623).abs() < 1e-9, "{info:?}");
    assert!(kkt_violation(&problem, &x, fast.inputs()) < 1e-7);
}

#[test]
fn slice_constructor_matches_the_faer_one() {
    let c = std::f64::consts::FRAC_1_SQRT_2;
    let r = lbmpc_plant::matrix::mat_from_slice("R", 2, 2, &[0.1, 0.0, 0.0, 0.1]).unwrap();
    let cost = MpcCost::builder(r).q(1.0).horizon(5).bound(3.0).build().unwrap();
    let from_slices = MpcProblem::from_slices(2, &[c, c, -c, c], &[1.0, 0.2, -0.3, 1.0], 1, cost.clone()).unwrap();
    let reference = paper_problem(5);
    assert_eq!(
        (from_slices.a_bar.clone(), from_slices.r_bar.clone()),
        (reference.a_bar.clone(), reference.r_bar.clone())
    );
    assert_eq!(from_slices.r_w, reference.r_w);
    // Wrong lengths name the matrix.
    let e = MpcProblem::from_slices(2, &[c, c, -c], &[1.0, 0.2, -0.3, 1.0], 1, cost.clone()).unwrap_err();
    assert!(e.to_string().starts_with("Â has shape 3 entries"), "{e}");
    let e = MpcProblem::from_slices(2, &[c, c, -c, c], &[1.0, 0.2, -0.3], 1, cost).unwrap_err();
    assert!(e.to_string().starts_with("B̂ has shape 3 entries"), "{e}");
}
/// Found by `fast_solutions_are_stationary` (kept in proptest-regressions
/// too): at |x| ≈ 7.6 the iterates reach the optimum to round-off but pass
/// no convergence test (the Frank–Wolfe gap stays at 1e-11, the steps are
/// not full Newton steps) and ran into the iteration limit; the KKT
/// certificate of a stuck iteration now stops it, solved.
#[test]
fn stuck_at_the_optimum_is_certified() {
    let problem = paper_problem(7);
    let mut fast = FastSolver::default();
    let x = [-5.310169192614718, 5.489413544742515];
    let info = check_fast_info(&problem, &mut fast, &x, "stuck");
    assert_eq!(info.status, SolveStatus::Solved);
    assert!(info.iterations < 20, "{info:?}");
    assert!((info.log_value - 15.275297064370859).abs() < 1e-12, "{info:?}");
}

/// Starting from the kept Y_DB rollout changes nothing: warm-started solve
/// sequences with and without `deadbeat_cost_kept` before each solve give
/// the same inputs, values and iteration counts bit for bit, Y_DB equals
/// `deadbeat_cost`, the kept inputs start with π_DB(x), and a new model
/// (or another state) is never served the old rollout.
#[test]
fn the_kept_deadbeat_rollout_changes_no_bit_of_a_solve() {
    let mut kept = paper_problem(5);
    let plain = paper_problem(5);
    let (mut with, mut without) = (FastSolver::default(), FastSolver::default());
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    for k in 0..400 {
        let scale = [0.3, 2.0, 30.0, 400.0][k % 4];
        let x: Vec<f64> = (0..2).map(|_| scale * Distribution::<f64>::sample(&StandardNormal, &mut rng)).collect();
        let y_db = kept.deadbeat_cost_kept(&x).unwrap();
        assert_eq!(y_db.log_value.to_bits(), plain.deadbeat_cost(&x).unwrap().log_value.to_bits());
        let mut pi = vec![0.0; 2];
        kept.deadbeat().input_unchecked(&x, &mut pi);
        assert_eq!(&kept.kept_deadbeat_inputs(&x).unwrap()[..2], &pi[..]);
        assert!(kept.kept_deadbeat_inputs(&[x[0], x[1] + 1.0]).is_none());
        let (a, b) = (with.solve(&kept, &x).unwrap(), without.solve(&plain, &x).unwrap());
        assert_eq!((a.status, a.iterations), (b.status, b.iterations), "x = {x:?}");
        assert_eq!(a.log_value.to_bits(), b.log_value.to_bits(), "x = {x:?}");
        let bits = |s: &FastSolver| s.inputs().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&with), bits(&without), "x = {x:?}");
    }
    // A new model drops the kept rollout.
    let a = kept.lifted().a_pow().to_owned();
    let b = Mat::from_fn(2, 2, |i, j| if i == j { 2.0 } else { 0.1 });
    let x = [0.4, -0.2];
    kept.deadbeat_cost_kept(&x).unwrap();
    kept.set_model(a.as_ref(), b.as_ref()).unwrap();
    assert!(kept.kept_deadbeat_inputs(&x).is_none());
}

/// The compile-time sizes change no bit: for every shape the solver is
/// monomorphized for (the one list `dense::fixed_shapes`), warm-started
/// sequences of solves through that compile-time shape, through
/// compile-time (n, κm) with the run-time horizon (for the shapes with a
/// compile-time horizon) and with run-time dimensions give the same inputs,
/// values, statuses and iteration counts, bit for bit, from small states to
/// states where the box binds and J overflows — on random problems of the
/// shape (every split κm = κ·m, several horizons), the paper problem at
/// N = 5 and 7, and a three-state one; and so do the baseline and the AVX2
/// code (`crate::isa`) where this CPU runs both. Small shapes the list
/// leaves out (it keeps only those a bench or a shipped config uses) run on
/// the run-time path: `runtime_same_bits` checks that path for them.
#[test]
fn every_monomorphization_gives_the_same_bits() {
    let a3 = Mat::from_fn(3, 3, |i, j| {
        if i == j {
            1.01
        } else if i.abs_diff(j) == 1 {
            0.01
        } else {
            0.0
        }
    });
    let b3 = Mat::from_fn(3, 3, |i, j| if i == j { 1.0 } else { 0.1 * (i as f64 - j as f64) });
    let r3 = Mat::from_fn(3, 3, |i, j| if i == j { 0.1 } else { 0.0 });
    let three =
        MpcProblem::new(a3.as_ref(), b3.as_ref(), 1, MpcCost::builder(r3).horizon(5).bound(3.0).build().unwrap())
            .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let mut checked = Vec::new();
    macro_rules! every_shape {
        ([$(($hn:literal, $hp:literal, $hh:literal)),*], [$(($fn:literal, $fp:literal)),*]) => {
            $({
                let mut problems = shape_problems(&mut rng, $hn, $hp, &[$hh]);
                problems.extend([paper_problem(5), paper_problem(7), three.clone()].into_iter().filter(|q| {
                    (q.n(), q.input_dim(), q.horizon()) == ($hn, $hp, $hh)
                }));
                same_bits::<$hn, $hp, $hh>(&problems);
                checked.push(($hn, $hp, $hh));
            })*
            $({
                let mut problems = shape_problems(&mut rng, $fn, $fp, &[2, 5, 7]);
                problems.extend([paper_problem(7)].into_iter().filter(|q| (q.n(), q.input_dim()) == ($fn, $fp)));
                same_bits::<$fn, $fp, 0>(&problems);
                checked.push(($fn, $fp, 0));
            })*
        };
    }
    crate::dense::fixed_shapes!(every_shape!());
    assert_eq!(checked.len(), 7, "{checked:?}");
    // Shapes that were monomorphized before the list kept only the used
    // ones, at the horizons where they now run on the run-time path.
    for (n, p) in [(1, 1), (1, 2), (2, 4), (3, 1), (3, 2)] {
        assert!(!checked.contains(&(n, p, 0)), "({n}, {p}) is listed");
        let horizons: Vec<usize> = [2, 5, 7].into_iter().filter(|&h| !checked.contains(&(n, p, h))).collect();
        runtime_same_bits(&shape_problems(&mut rng, n, p, &horizons));
    }
}

/// For a shape `dense::fixed_shapes` does not list: the public
/// `FastSolver::solve` (its dispatch, on this CPU's instruction set) and
/// the run-time dimensions on every instruction set this CPU runs give the
/// same bits on warm-started sequences of solves of each problem.
fn runtime_same_bits(problems: &[MpcProblem]) {
    let isas = Isa::available();
    let mut rng = ChaCha8Rng::seed_from_u64(37);
    let bits = |s: &FastSolver| s.inputs().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    let states = 300 / problems.len();
    for problem in problems {
        let dynamic = problem.dims();
        let mut public = FastSolver::default();
        let mut solvers: Vec<FastSolver> = isas.iter().map(|_| FastSolver::default()).collect();
        for k in 0..states {
            let scale = [0.3, 1.0, 2.5, 30.0, 400.0][k % 5];
            let x: Vec<f64> =
                (0..problem.n()).map(|_| scale * Distribution::<f64>::sample(&StandardNormal, &mut rng)).collect();
            let a = public.solve(problem, &x).unwrap();
            let shape = (problem.n(), problem.input_dim(), problem.horizon());
            for (&isa, s) in isas.iter().zip(&mut solvers) {
                let b = s.solve_as(problem, &x, dynamic, isa);
                assert_eq!((a.status, a.iterations), (b.status, b.iterations), "{shape:?} {isa:?}, x = {x:?}");
                assert_eq!(a.log_value.to_bits(), b.log_value.to_bits(), "{shape:?} {isa:?}, x = {x:?}");
                assert_eq!(bits(&public), bits(s), "{shape:?} {isa:?}, x = {x:?}");
            }
        }
    }
}

/// Random problems with n states and κm = `p` lifted inputs, one for every
/// split p = κ·m and horizon.
fn shape_problems(rng: &mut ChaCha8Rng, n: usize, p: usize, horizons: &[usize]) -> Vec<MpcProblem> {
    let mut problems = Vec::new();
    for &horizon in horizons {
        for kappa in (1..=p).filter(|k| p % k == 0) {
            problems.push(random_problem(rng, n, p / kappa, kappa, horizon));
        }
    }
    problems
}

/// Compares, on every instruction set this CPU runs (`Isa::available`: the
/// baseline, and AVX2 where the CPU has it), the monomorphizations of the
/// shape (n, κm, N) = (`N`, `P`, `H`) — `H` = 0: the run-time horizon —
/// with the compile-time one on the baseline, on warm-started sequences of
/// solves of each problem.
fn same_bits<const N: usize, const P: usize, const H: usize>(problems: &[MpcProblem]) {
    use crate::dense::{Dims, Fixed};
    let isas = Isa::available();
    let mut rng = ChaCha8Rng::seed_from_u64(29 + (100 * N + 10 * P + H) as u64);
    let bits = |s: &FastSolver| s.inputs().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    let states = 600 / problems.len();
    for problem in problems {
        let dynamic = problem.dims();
        assert_eq!((dynamic.n(), dynamic.p()), (N, P));
        assert!(H == 0 || dynamic.horizon() == H);
        let horizon = dynamic.horizon();
        // Per instruction set: compile-time n, p, N (if H > 0); compile-time
        // n, p; run-time.
        let mut solvers: Vec<[FastSolver; 3]> = isas.iter().map(|_| Default::default()).collect();
        for k in 0..states {
            let scale = [0.3, 1.0, 2.5, 30.0, 400.0][k % 5];
            let x: Vec<f64> = (0..N).map(|_| scale * Distribution::<f64>::sample(&StandardNormal, &mut rng)).collect();
            let mut results = Vec::new();
            for (&isa, [s0, s1, s2]) in isas.iter().zip(&mut solvers) {
                if H > 0 {
                    let info = s0.solve_as(problem, &x, Fixed::<N, P, H> { horizon }, isa);
                    results.push((info, bits(s0), (isa, "compile-time n, p, N")));
                }
                let info = s1.solve_as(problem, &x, Fixed::<N, P, 0> { horizon }, isa);
                results.push((info, bits(s1), (isa, "compile-time n, p")));
                results.push((s2.solve_as(problem, &x, dynamic, isa), bits(s2), (isa, "run-time")));
            }
            let (a, a_bits, _) = &results[0];
            let shape = (N, P, horizon);
            for (other, other_bits, name) in &results[1..] {
                assert_eq!((a.status, a.iterations), (other.status, other.iterations), "{shape:?} {name:?}, x = {x:?}");
                assert_eq!(a.log_value.to_bits(), other.log_value.to_bits(), "{shape:?} {name:?}, x = {x:?}");
                assert_eq!(a_bits, other_bits, "{shape:?} {name:?}, x = {x:?}");
            }
        }
    }
}

/// The deadbeat rollout of Y_DB gives the same bits on every instruction set
/// this CPU runs (see `same_bits`), through each kind of monomorphization:
/// the paper problem at N = 5 (compile-time n, κm, N), at N = 7
/// (compile-time n, κm) and a five-state one (run-time sizes).
#[test]
fn deadbeat_rollout_gives_the_same_bits_on_every_instruction_set() {
    let a5 = Mat::from_fn(5, 5, |i, j| if i == j { 1.01 } else { 0.01 * (i as f64 - j as f64) });
    let b5 = Mat::from_fn(5, 5, |i, j| if i == j { 1.0 } else { 0.1 * (i as f64 - j as f64) });
    let r5 = Mat::from_fn(5, 5, |i, j| if i == j { 0.1 } else { 0.0 });
    let five =
        MpcProblem::new(a5.as_ref(), b5.as_ref(), 1, MpcCost::builder(r5).horizon(5).bound(3.0).build().unwrap())
            .unwrap();
    for problem in [paper_problem(5), paper_problem(7), five] {
        rollouts_same_bits(&problem);
    }
}

fn rollouts_same_bits(problem: &MpcProblem) {
    use crate::problem::DeadbeatRollout;
    let isas = Isa::available();
    let mut rng = ChaCha8Rng::seed_from_u64(29);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let cache_bits =
        |c: &[crate::problem::StageCache]| bits(&c.iter().flat_map(|s| [s.r, s.em1, s.exp]).collect::<Vec<_>>());
    for k in 0..600 {
        let scale = [0.3, 1.0, 2.5, 30.0, 400.0][k % 5];
        let x: Vec<f64> =
            (0..problem.n()).map(|_| scale * Distribution::<f64>::sample(&StandardNormal, &mut rng)).collect();
        let rollouts: Vec<DeadbeatRollout> = isas
            .iter()
            .map(|&isa| {
                let mut out = DeadbeatRollout::default();
                problem.deadbeat_into_on(&x, &mut out, isa);
                out
            })
            .collect();
        let a = &rollouts[0];
        for (b, isa) in rollouts.iter().zip(&isas).skip(1) {
            assert_eq!(
                (bits(&a.u), bits(&a.xs), cache_bits(&a.sc)),
                (bits(&b.u), bits(&b.xs), cache_bits(&b.sc)),
                "{isa:?}, x = {x:?}"
            );
            assert_eq!((a.h.to_bits(), a.jt.to_bits()), (b.h.to_bits(), b.jt.to_bits()), "{isa:?}, x = {x:?}");
        }
    }
}
