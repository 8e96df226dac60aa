//! MPC solve times.
//!
//! `paper_closed_loop`: the paper problem (n = m = 2, κ = 1, N = 5, box 3)
//! at states with |x| ≤ 2.7 (where the MPC mode is active), visited in
//! closed-loop order so the fast solver is warm-started as in Algorithm 1;
//! the same states through Clarabel in the same run.
//!
//! `scaling`: cold solves over N ∈ {5, 10, 20, 50} and n ∈ {2, 4, 8}; the
//! Newton iterations of each are printed to stderr (time per iteration).
//!
//! Run: `cargo bench -p lbmpc-mpc --bench solve`.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use faer::Mat;
use lbmpc_mpc::{ClarabelSettings, ClarabelSolver, FastSolver, MpcCost, MpcProblem, MpcSolver};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::hint::black_box;

fn paper_problem() -> MpcProblem {
    let c = std::f64::consts::FRAC_1_SQRT_2;
    let a = Mat::from_fn(2, 2, |i, j| [[c, c], [-c, c]][i][j]);
    let b = Mat::from_fn(2, 2, |i, j| [[1.0, 0.2], [-0.3, 1.0]][i][j]);
    let r = Mat::from_fn(2, 2, |i, j| if i == j { 0.1 } else { 0.0 });
    MpcProblem::new(a.as_ref(), b.as_ref(), 1, MpcCost::builder(r).q(1.0).horizon(5).bound(3.0).build().unwrap())
        .unwrap()
}

/// A closed-loop trajectory of the paper system under MPC with N(0, 0.5²)
/// noise, restarted inside the ball whenever it leaves |x| ≤ 2.7.
fn closed_loop_states(problem: &MpcProblem, count: usize) -> Vec<[f64; 2]> {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let c = std::f64::consts::FRAC_1_SQRT_2;
    let (a, b) = ([[c, c], [-c, c]], [[1.0, 0.2], [-0.3, 1.0]]);
    let mut solver = FastSolver::default();
    let mut x = [1.0, -1.0];
    let mut states = Vec::with_capacity(count);
    while states.len() < count {
        states.push(x);
        solver.solve(problem, &x).unwrap();
        let u = solver.first_input(problem).to_vec();
        let mut next = [0.0; 2];
        for i in 0..2 {
            let w: f64 = StandardNormal.sample(&mut rng);
            next[i] = a[i][0] * x[0] + a[i][1] * x[1] + b[i][0] * u[0] + b[i][1] * u[1] + 0.5 * w;
        }
        if next[0].hypot(next[1]) > 2.7 {
            next = [rng.random_range(-1.5..1.5), rng.random_range(-1.5..1.5)];
        }
        x = next;
    }
    states
}

fn paper_closed_loop(c: &mut Criterion) {
    let problem = paper_problem();
    let states = closed_loop_states(&problem, 2000);
    let mut group = c.benchmark_group("paper_closed_loop");
    let mut fast = FastSolver::default();
    let mut k = 0;
    group.bench_function("fast", |bench| {
        bench.iter(|| {
            k = (k + 1) % states.len();
            black_box(fast.solve(&problem, black_box(&states[k])).unwrap())
        })
    });
    // One decision of Algorithm 1 in MPC mode: Y_DB at x, then the solve at
    // the same x (the controller's order; the fast solver starts from Y_DB's
    // rollout where the problem keeps it).
    let mut decision_problem = paper_problem();
    let mut decision = FastSolver::default();
    group.bench_function("y_db_and_solve", |bench| {
        bench.iter(|| {
            k = (k + 1) % states.len();
            let x = black_box(&states[k]);
            let problem = &mut decision_problem;
            let y_db = black_box(problem.deadbeat_cost_kept(x).unwrap());
            black_box((y_db, decision.solve(problem, x).unwrap()))
        })
    });
    let mut clarabel = ClarabelSolver::new(ClarabelSettings::default()).unwrap();
    group.bench_function("clarabel", |bench| {
        bench.iter(|| {
            k = (k + 1) % states.len();
            black_box(clarabel.solve(&problem, black_box(&states[k])).unwrap())
        })
    });
    group.finish();
}

fn random_problem(n: usize, horizon: usize) -> MpcProblem {
    let mut rng = ChaCha8Rng::seed_from_u64(n as u64);
    let m = (n / 2).max(1);
    let a0 = Mat::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
    let s = lbmpc_plant::matrix::spectral_norm(a0.as_ref());
    let a = Mat::from_fn(n, n, |i, j| a0[(i, j)] / s);
    let b = Mat::from_fn(n, m, |_, _| rng.random_range(-1.0..1.0));
    let r = Mat::from_fn(m, m, |i, j| if i == j { 0.1 } else { 0.0 });
    MpcProblem::new(a.as_ref(), b.as_ref(), 1, MpcCost::builder(r).q(1.0).horizon(horizon).bound(2.0).build().unwrap())
        .unwrap()
}

fn scaling(c: &mut Criterion) {
    let mut group = c.benchmark_group("scaling");
    for n in [2, 4, 8] {
        for horizon in [5, 10, 20, 50] {
            let problem = random_problem(n, horizon);
            let x: Vec<f64> = (0..n).map(|i| if i % 2 == 0 { 1.5 } else { -1.0 } / (n as f64).sqrt()).collect();
            let mut fast = FastSolver::default();
            // The solve is deterministic: report its Newton iterations once,
            // so that time per iteration (and per flop) can be derived.
            let info = fast.solve(&problem, &x).unwrap();
            eprintln!("scaling/fast_n{n}/{horizon}: {} Newton iterations, status {:?}", info.iterations, info.status);
            group.bench_with_input(BenchmarkId::new(format!("fast_n{n}"), horizon), &horizon, |bench, _| {
                bench.iter(|| {
                    fast.reset();
                    black_box(fast.solve(&problem, black_box(&x)).unwrap())
                })
            });
        }
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = paper_closed_loop, scaling
}
criterion_main!(benches);
