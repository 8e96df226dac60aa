//! Closed-loop steps per second: one episode of the paper's experiment
//! (configs/paper.toml from x₀ = [20, −20]) on one thread, with the fast
//! solver and with Clarabel in the same run, over episode lengths T.
//!
//! Run: `cargo bench -p lbmpc-sim --bench closed_loop`. The whole-ensemble
//! wall time (20 × 8000 steps on all cores) is measured with `lbmpc run`;
//! see docs/performance.md.

use std::hint::black_box;
use std::path::Path;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use lbmpc_mpc::SolverKind;
use lbmpc_sim::{Experiment, Overrides, run_episode};

fn paper(solver: SolverKind, steps: usize) -> Experiment {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/paper.toml");
    let mut exp = Experiment::load(&path).expect("configs/paper.toml loads");
    exp.controller.solver.kind = solver;
    exp.apply(&Overrides { steps: Some(steps), ..Default::default() }).expect("steps ≥ 1");
    exp
}

fn closed_loop(c: &mut Criterion) {
    let mut group = c.benchmark_group("paper_episode");
    group.sample_size(10);
    for steps in [1000, 8000] {
        group.throughput(Throughput::Elements(steps as u64));
        for (name, solver) in [("fast", SolverKind::Fast), ("clarabel", SolverKind::Clarabel)] {
            if solver == SolverKind::Clarabel && steps > 1000 {
                continue; // ~0.5 ms per step: 8000 steps × 10 samples would take minutes
            }
            let exp = paper(solver, steps);
            group.bench_with_input(BenchmarkId::new(name, steps), &exp, |b, exp| {
                b.iter(|| black_box(run_episode(exp, 0, &|_| {}).expect("episode runs").summary));
            });
        }
    }
    group.finish();
}

criterion_group!(benches, closed_loop);
criterion_main!(benches);
