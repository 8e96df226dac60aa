//! Time of one `Rls::update_unchecked` (amortized over the periodic
//! refactorization) for a grid of (n, m), and of one refactorization with
//! the hand Cholesky kernel against faer's in-place `llt` (docs/performance.md,
//! "faer for the non-hot decompositions").

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt;
use faer::{Mat, Par};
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

/// The refactorization of `Rls::refactor` (Cholesky of S_zz, then P = S_zz⁻¹
/// and θ̂ from S_xz) done with faer's in-place `llt` and a caller-owned
/// `MemStack`: the alternative issue 12 asks to measure against the hand
/// kernel of `chol.rs`. Same work as `refactor`: sum the compensated halves,
/// factor, d + n solves, symmetrize P.
struct FaerRefactor {
    l: Mat<f64>,
    p: Mat<f64>,
    theta_t: Mat<f64>,
    buf: MemBuffer,
}

impl FaerRefactor {
    fn new(d: usize, n: usize) -> Self {
        let req = llt::factor::cholesky_in_place_scratch::<f64>(d, Par::Seq, Default::default())
            .or(llt::solve::solve_in_place_scratch::<f64>(d, d, Par::Seq));
        Self { l: Mat::zeros(d, d), p: Mat::zeros(d, d), theta_t: Mat::zeros(d, n), buf: MemBuffer::new(req) }
    }

    /// `gram`/`gram_lo` (d×d) and `sxz`/`sxz_lo` (n×d) row-major, as `Rls` holds them.
    fn refactor(&mut self, gram: &[f64], gram_lo: &[f64], sxz: &[f64], sxz_lo: &[f64]) -> bool {
        let d = self.l.nrows();
        let n = self.theta_t.ncols();
        for j in 0..d {
            for i in 0..d {
                self.l[(i, j)] = gram[i * d + j] + gram_lo[i * d + j];
            }
        }
        let stack = MemStack::new(&mut self.buf);
        if llt::factor::cholesky_in_place(self.l.as_mut(), Default::default(), Par::Seq, stack, Default::default())
            .is_err()
        {
            return false;
        }
        for j in 0..d {
            for i in 0..d {
                self.p[(i, j)] = if i == j { 1.0 } else { 0.0 };
            }
        }
        llt::solve::solve_in_place(self.l.as_ref(), self.p.as_mut(), Par::Seq, MemStack::new(&mut self.buf));
        for j in 0..d {
            for i in j + 1..d {
                let v = 0.5 * (self.p[(i, j)] + self.p[(j, i)]);
                self.p[(i, j)] = v;
                self.p[(j, i)] = v;
            }
        }
        for i in 0..n {
            for j in 0..d {
                self.theta_t[(j, i)] = sxz[i * d + j] + sxz_lo[i * d + j];
            }
        }
        llt::solve::solve_in_place(self.l.as_ref(), self.theta_t.as_mut(), Par::Seq, MemStack::new(&mut self.buf));
        true
    }
}

/// One refactorization, hand kernel (`Rls::refactor`) against faer's `llt`
/// with a `MemStack` ([`FaerRefactor`]), on the same sums, in the same run.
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
        let mut faer_variant = FaerRefactor::new(d, n);
        // Both variants solve the same normal equations: the estimates agree.
        assert!(rls.refactor() && faer_variant.refactor(&gram, &gram_lo, &sxz, &sxz_lo));
        let scale = rls.theta().norm_max().max(1.0);
        let diff = (0..n)
            .flat_map(|i| (0..d).map(move |j| (i, j)))
            .map(|(i, j)| (rls.theta()[(i, j)] - faer_variant.theta_t[(j, i)]).abs())
            .fold(0.0, f64::max);
        assert!(diff <= 1e-9 * scale, "hand and faer refactorizations differ by {diff:e}");

        let size = format!("n{n}_m{m}");
        group.bench_function(BenchmarkId::new("hand", &size), |b| b.iter(|| black_box(rls.refactor())));
        group.bench_function(BenchmarkId::new("faer_llt", &size), |b| {
            b.iter(|| black_box(faer_variant.refactor(black_box(&gram), &gram_lo, &sxz, &sxz_lo)))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_update, bench_refactor);
criterion_main!(benches);
