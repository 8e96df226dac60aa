//! Time of one `Rls::update_unchecked` (amortized over the periodic
//! refactorization) for a grid of (n, m).

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use faer::Mat;
use lbmpc_rls::{Rls, RlsSettings};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Pre-drawn samples cycled through by the timed loop (so RNG cost is not timed).
const RING: usize = 1024;

fn bench_update(c: &mut Criterion) {
    let mut group = c.benchmark_group("rls");
    for (n, m) in [(2, 2), (4, 2), (8, 4)] {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let d = n + m;
        let xs: Vec<f64> = (0..(RING + 1) * n).map(|_| rng.random_range(-10.0..10.0)).collect();
        let us: Vec<f64> = (0..RING * m).map(|_| rng.random_range(-6.0..6.0)).collect();
        let theta0 = Mat::from_fn(n, d, |i, j| if i == j { 1.0 } else { 0.0 });
        let mut rls = Rls::new(n, m, theta0, RlsSettings::default()).expect("valid estimator");
        let mut k = 0;
        group.bench_function(BenchmarkId::new("update_unchecked", format!("n{n}_m{m}")), |b| {
            b.iter(|| {
                let x_prev = &xs[k * n..(k + 1) * n];
                let u_prev = &us[k * m..(k + 1) * m];
                let x_next = &xs[(k + 1) * n..(k + 2) * n];
                rls.update_unchecked(black_box(x_prev), black_box(u_prev), black_box(x_next));
                k = (k + 1) % RING;
            });
        });
        black_box(rls.theta()[(0, 0)]);
    }
    group.finish();
}

criterion_group!(benches, bench_update);
criterion_main!(benches);
