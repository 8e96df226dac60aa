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
use std::hint::black_box;

mod common;
use common::{closed_loop_states, paper_problem};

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
