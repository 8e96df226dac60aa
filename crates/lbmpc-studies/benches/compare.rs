//! `lbmpc compare` of the default seven controllers on the paper's
//! experiment (configs/paper.toml: 20 episodes × 8000 steps from
//! x₀ = [20, −20]) on all cores, of all eleven
//! (configs/compare/learners_paper.toml), and one episode of each
//! controller alone on one thread.
//!
//! Run: `cargo bench -p lbmpc-studies --bench compare`. Target: the
//! whole comparison in ≤ 3 s on the 2-core reference machine; see
//! docs/performance.md.

use std::hint::black_box;
use std::path::Path;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use lbmpc_sim::{Experiment, Overrides};
use lbmpc_studies::compare::{CompareOptions, ControllerKind, build_policy, run_compare, run_controller, time_grid};

fn paper(steps: Option<usize>) -> Experiment {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/paper.toml");
    let mut exp = Experiment::load(&path).expect("configs/paper.toml loads");
    exp.apply(&Overrides { steps, ..Default::default() }).expect("steps ≥ 1");
    exp
}

fn whole_comparison(c: &mut Criterion) {
    let exp = paper(None);
    let settings = exp.compare_settings().expect("default [compare]");
    let mut group = c.benchmark_group("compare_paper");
    group.sample_size(10);
    group.throughput(Throughput::Elements((7 * exp.run.episodes * exp.run.steps) as u64));
    group.bench_function(BenchmarkId::new("all_seven", "20x8000"), |b| {
        b.iter(|| black_box(run_compare(&exp, &settings, &CompareOptions::default()).expect("runs").wall_s));
    });
    group.finish();
}

fn per_controller(c: &mut Criterion) {
    let exp = paper(Some(8000));
    let settings = exp.compare_settings().expect("default [compare]");
    let grid = time_grid(exp.run.steps, settings.points);
    let mut group = c.benchmark_group("compare_episode");
    group.sample_size(10);
    group.throughput(Throughput::Elements(exp.run.steps as u64));
    for kind in ControllerKind::ALL {
        group.bench_function(BenchmarkId::new(kind.name(), exp.run.steps), |b| {
            b.iter(|| {
                let mut policy = build_policy(&exp, &settings, kind).expect("builds");
                black_box(run_controller(&exp, &settings, kind, policy.as_mut(), 0, &grid).expect("runs").summary)
            });
        });
    }
    group.finish();
}

/// All eleven controllers (configs/compare/learners_paper.toml: the paper's
/// experiment with the literature's learners). Target: ≤ 5 s.
fn all_eleven(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/compare/learners_paper.toml");
    let exp = Experiment::load(&path).expect("configs/compare/learners_paper.toml loads");
    let settings = exp.compare_settings().expect("its [compare]");
    let mut group = c.benchmark_group("compare_paper");
    group.sample_size(10);
    group.throughput(Throughput::Elements((11 * exp.run.episodes * exp.run.steps) as u64));
    group.bench_function(BenchmarkId::new("all_eleven", "20x8000"), |b| {
        b.iter(|| black_box(run_compare(&exp, &settings, &CompareOptions::default()).expect("runs").wall_s));
    });
    group.finish();
}

criterion_group!(benches, whole_comparison, all_eleven, per_controller);
criterion_main!(benches);
