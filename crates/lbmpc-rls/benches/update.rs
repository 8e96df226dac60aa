//! Time of one `Rls::update_unchecked` (amortized over the periodic
//! refactorization) for a grid of (n, m), and of one refactorization with
//! faer's in-place `llt` (`Rls::refactor`) against the hand Cholesky kernel
//! it replaced (docs/performance.md, "faer for the non-hot decompositions").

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

/// The hand-written Cholesky kernel that `Rls::refactor` used before it
/// moved to faer's `llt`, kept here as the comparison: the same
/// work as `refactor` — sum the compensated halves, factor (column-major
/// lower triangle), d + n single-column solves, symmetrize P.
struct HandRefactor {
    d: usize,
    n: usize,
    chol: Vec<f64>,
    g: Vec<f64>,
    p: Vec<f64>,
    theta: Vec<f64>,
}

impl HandRefactor {
    fn new(d: usize, n: usize) -> Self {
        Self { d, n, chol: vec![0.0; d * d], g: vec![0.0; d], p: vec![0.0; d * d], theta: vec![0.0; n * d] }
    }

    /// `gram`/`gram_lo` (d×d) and `sxz`/`sxz_lo` (n×d) row-major, as `Rls` holds them.
    fn refactor(&mut self, gram: &[f64], gram_lo: &[f64], sxz: &[f64], sxz_lo: &[f64]) -> bool {
        let (d, n) = (self.d, self.n);
        for ((l, &hi), &lo) in self.chol.iter_mut().zip(gram).zip(gram_lo) {
            *l = hi + lo;
        }
        if !factor_in_place(&mut self.chol, d) {
            return false;
        }
        for (c, row) in self.p.chunks_exact_mut(d).enumerate() {
            self.g.fill(0.0);
            self.g[c] = 1.0;
            solve_in_place(&self.chol, d, &mut self.g);
            row.copy_from_slice(&self.g);
        }
        for j in 0..d {
            for i in j + 1..d {
                let v = 0.5 * (self.p[j * d + i] + self.p[i * d + j]);
                self.p[j * d + i] = v;
                self.p[i * d + j] = v;
            }
        }
        for i in 0..n {
            for (j, gj) in self.g.iter_mut().enumerate() {
                *gj = sxz[i * d + j] + sxz_lo[i * d + j];
            }
            solve_in_place(&self.chol, d, &mut self.g);
            self.theta[i * d..(i + 1) * d].copy_from_slice(&self.g);
        }
        true
    }
}

/// A = L Lᵀ in the lower triangle of the column-major d×d `l`; `false` on a
/// pivot that is not positive and finite.
fn factor_in_place(l: &mut [f64], d: usize) -> bool {
    for j in 0..d {
        let mut pivot = l[j * d + j];
        for k in 0..j {
            pivot -= l[k * d + j] * l[k * d + j];
        }
        if !(pivot.is_finite() && pivot > 0.0) {
            return false;
        }
        let ljj = pivot.sqrt();
        l[j * d + j] = ljj;
        for i in j + 1..d {
            let mut s = l[j * d + i];
            for k in 0..j {
                s -= l[k * d + i] * l[k * d + j];
            }
            l[j * d + i] = s / ljj;
        }
    }
    true
}

/// Solves L Lᵀ y = b in place (`y` holds b on entry).
fn solve_in_place(l: &[f64], d: usize, y: &mut [f64]) {
    for j in 0..d {
        let wj = y[j] / l[j * d + j];
        y[j] = wj;
        for i in j + 1..d {
            y[i] -= l[j * d + i] * wj;
        }
    }
    for j in (0..d).rev() {
        let mut s = y[j];
        for i in j + 1..d {
            s -= l[j * d + i] * y[i];
        }
        y[j] = s / l[j * d + j];
    }
}

/// One refactorization, `Rls::refactor` (faer's `llt` with a `MemStack`)
/// against the previous hand kernel ([`HandRefactor`]), on the same sums, in
/// the same run.
/// The sizes the controller uses: d = n + m = 4 (the paper) and 12 (n = 8, m = 4).
fn bench_refactor(c: &mut Criterion) {
    let mut group = c.benchmark_group("rls_refactor");
    for (n, m) in [(2, 2), (4, 2), (8, 4)] {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let d = n + m;
        let settings = RlsSettings { refactor_every: usize::MAX, ..RlsSettings::default() };
        let theta0 = Mat::from_fn(n, d, |i, j| if i == j { 1.0 } else { 0.0 });
        let mut rls = Rls::new(n, m, theta0, settings).expect("valid estimator");
        // The sums S_zz = ψI + Σ z zᵀ and S_xz = Σ x zᵀ, accumulated alongside.
        let mut gram = vec![0.0; d * d];
        for i in 0..d {
            gram[i * d + i] = settings.psi;
        }
        let mut sxz = vec![0.0; n * d];
        let mut x: Vec<f64> = (0..n).map(|_| rng.random_range(-10.0..10.0)).collect();
        for _ in 0..RING {
            let u: Vec<f64> = (0..m).map(|_| rng.random_range(-6.0..6.0)).collect();
            let x_next: Vec<f64> = (0..n).map(|_| rng.random_range(-10.0..10.0)).collect();
            rls.update_unchecked(&x, &u, &x_next);
            let z: Vec<f64> = x.iter().chain(&u).copied().collect();
            for i in 0..d {
                for j in 0..d {
                    gram[i * d + j] += z[i] * z[j];
                }
            }
            for i in 0..n {
                for j in 0..d {
                    sxz[i * d + j] += x_next[i] * z[j];
                }
            }
            x = x_next;
        }
        let (gram_lo, sxz_lo) = (vec![0.0; d * d], vec![0.0; n * d]);
        let mut hand = HandRefactor::new(d, n);
        // Both variants solve the same normal equations: the estimates agree.
        assert!(rls.refactor() && hand.refactor(&gram, &gram_lo, &sxz, &sxz_lo));
        let scale = rls.theta().norm_max().max(1.0);
        let diff = (0..n)
            .flat_map(|i| (0..d).map(move |j| (i, j)))
            .map(|(i, j)| (rls.theta()[(i, j)] - hand.theta[i * d + j]).abs())
            .fold(0.0, f64::max);
        assert!(diff <= 1e-9 * scale, "hand and faer refactorizations differ by {diff:e}");

        let size = format!("n{n}_m{m}");
        group.bench_function(BenchmarkId::new("faer_llt", &size), |b| b.iter(|| black_box(rls.refactor())));
        group.bench_function(BenchmarkId::new("hand", &size), |b| {
            b.iter(|| black_box(hand.refactor(black_box(&gram), &gram_lo, &sxz, &sxz_lo)))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_update, bench_refactor);
criterion_main!(benches);
