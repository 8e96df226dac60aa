//! Tests of the recursive estimator against the batch formula and of every
//! error path.

use faer::{Mat, MatRef};
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::{Rls, RlsError, RlsSettings, batch_estimate};

/// ‖a − b‖_F / ‖b‖_F.
fn rel_frob(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> f64 {
    assert_eq!((a.nrows(), a.ncols()), (b.nrows(), b.ncols()));
    let (mut num, mut den) = (0.0, 0.0);
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            num += (a[(i, j)] - b[(i, j)]).powi(2);
            den += b[(i, j)].powi(2);
        }
    }
    (num / den).sqrt()
}

fn bits(m: MatRef<'_, f64>) -> Vec<u64> {
    (0..m.ncols()).flat_map(|j| (0..m.nrows()).map(move |i| m[(i, j)].to_bits())).collect()
}

/// The paper's θ* = [A B], with docs/spec.md §8's literal entries (cos and sin of π/4
/// as rounded there; one of them is an ulp below `FRAC_1_SQRT_2`).
#[allow(clippy::approx_constant)]
fn paper_theta() -> Mat<f64> {
    let a = [[0.7071067811865476, 0.7071067811865475], [-0.7071067811865475, 0.7071067811865476]];
    let b = [[1.0, 0.2], [-0.3, 1.0]];
    Mat::from_fn(2, 4, |i, j| if j < 2 { a[i][j] } else { b[i][j - 2] })
}

/// Data of the paper's system: u uniform in [−6, 6]², w ~ N(0, I); whenever
/// |x| exceeds 10³ the state restarts at 0, so |x| sweeps [0, 10³] about 25
/// times in 10⁶ steps. Returns Z (T×4, rows z_{s−1}ᵀ) and X (T×2, rows x_sᵀ).
fn paper_data(steps: usize, seed: u64) -> (Mat<f64>, Mat<f64>, f64) {
    let theta = paper_theta();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut z = Mat::<f64>::zeros(steps, 4);
    let mut x_next = Mat::<f64>::zeros(steps, 2);
    let mut x = [0.0f64; 2];
    let mut max_norm = 0.0f64;
    for t in 0..steps {
        let zt = [x[0], x[1], rng.random_range(-6.0..6.0), rng.random_range(-6.0..6.0)];
        for i in 0..2 {
            let w: f64 = StandardNormal.sample(&mut rng);
            x[i] = (0..4).map(|j| theta[(i, j)] * zt[j]).sum::<f64>() + w;
            x_next[(t, i)] = x[i];
        }
        for j in 0..4 {
            z[(t, j)] = zt[j];
        }
        let norm = x[0].hypot(x[1]);
        max_norm = max_norm.max(norm);
        if norm > 1e3 {
            x = [0.0, 0.0];
        }
    }
    (z, x_next, max_norm)
}

fn row(m: MatRef<'_, f64>, t: usize) -> Vec<f64> {
    (0..m.ncols()).map(|j| m[(t, j)]).collect()
}

fn paper_rls(settings: RlsSettings) -> Rls {
    Rls::from_ab(Mat::identity(2, 2).as_ref(), Mat::zeros(2, 2).as_ref(), settings).unwrap()
}

/// docs/spec.md §2: after 10⁶ steps (|x| up to 10³) the recursion equals the batch
/// formula to 1e-8 relative — checked also 255 Sherman–Morrison steps after
/// the last refactorization, where drift would be largest.
#[test]
fn million_steps_of_the_paper_system_match_batch() {
    const STEPS: usize = 1_000_000;
    let start = std::time::Instant::now();
    let (z, x_next, max_norm) = paper_data(STEPS, 42);
    assert!(max_norm > 1e3 && max_norm < 1.1e3, "data must sweep |x| up to 1e3, got {max_norm}");
    let settings = RlsSettings::default();
    assert_eq!(settings.refactor_every, 256, "checkpoints below assume the default");
    let checkpoints = [1, 2, 255, 256, 257, 10_000, 500_000, 3906 * 256 - 1, STEPS];
    let mut rls = paper_rls(settings);
    let mut next = 0;
    let mut worst = 0.0f64;
    for t in 0..STEPS {
        let zt = row(z.as_ref(), t);
        rls.update_unchecked(&zt[..2], &zt[2..], &row(x_next.as_ref(), t));
        if t + 1 == checkpoints[next] {
            let batch =
                batch_estimate(z.as_ref().subrows(0, t + 1), x_next.as_ref().subrows(0, t + 1), settings.psi).unwrap();
            let err = rel_frob(rls.theta(), batch.as_ref());
            assert!(err <= 1e-8, "t = {}: relative error {err:e}", t + 1);
            worst = worst.max(err);
            next += 1;
        }
    }
    assert_eq!(next, checkpoints.len());
    assert_eq!(rls.samples(), STEPS);
    assert_eq!(rls.refactor_failures(), 0);
    // With this much excitation θ̂ must also be close to θ* (sanity of the data).
    assert!(rel_frob(rls.theta(), paper_theta().as_ref()) < 1e-2);
    eprintln!("10⁶ steps: worst relative error {worst:e}, {:?}", start.elapsed());
}

proptest! {
    /// On random systems and data the recursion equals the batch formula to
    /// 1e-9 relative, whatever the refactorization period.
    #[test]
    fn recursion_matches_batch_on_random_data(
        n in 1usize..5, m in 1usize..4, steps in 1usize..150,
        log_psi in -2.0f64..1.0, log_scale in -1.0f64..1.0,
        refactor_every in 1usize..60, seed in any::<u64>(),
    ) {
        let d = n + m;
        let psi = 10f64.powf(log_psi);
        let scale = 10f64.powf(log_scale);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let theta = Mat::from_fn(n, d, |_, _| rng.random_range(-1.0..1.0));
        let z = Mat::from_fn(steps, d, |_, _| scale * rng.random_range(-1.0..1.0));
        let x_next = Mat::from_fn(steps, n, |t, i| {
            (0..d).map(|j| theta[(i, j)] * z[(t, j)]).sum::<f64>() + 0.1 * rng.random_range(-1.0..1.0)
        });
        let mut rls = Rls::new(n, m, Mat::from_fn(n, d, |i, j| (i + j) as f64), RlsSettings { psi, refactor_every }).unwrap();
        for t in 0..steps {
            let zt = row(z.as_ref(), t);
            rls.update(&zt[..n], &zt[n..], &row(x_next.as_ref(), t)).unwrap();
        }
        let batch = batch_estimate(z.as_ref(), x_next.as_ref(), psi).unwrap();
        let err = rel_frob(rls.theta(), batch.as_ref());
        prop_assert!(err <= 1e-9, "relative error {err:e}");
    }
}

#[test]
fn theta0_until_the_first_sample_then_regularized_toward_zero() {
    let theta0 = Mat::from_fn(1, 2, |_, j| [1.0, 5.0][j]);
    let mut rls = Rls::new(1, 1, theta0, RlsSettings { psi: 0.5, ..Default::default() }).unwrap();
    assert_eq!(bits(rls.theta()), vec![1f64.to_bits(), 5f64.to_bits()]);
    assert_eq!(bits(rls.theta0()), bits(rls.theta()));
    // One sample z = [1, 0], x = 2: θ̂_1 = x zᵀ/(ψ + |z|²) = [2/1.5, 0]; the
    // unexcited B̂ goes to 0 (the regularizer's pull), not to θ̂_0's 5.
    rls.update(&[1.0], &[0.0], &[2.0]).unwrap();
    assert!((rls.a_hat()[(0, 0)] - 2.0 / 1.5).abs() < 1e-15);
    assert!(rls.b_hat()[(0, 0)].abs() < f64::MIN_POSITIVE, "exactly 0, got {}", rls.b_hat()[(0, 0)]);
    assert_eq!(rls.samples(), 1);
}

#[test]
fn noiseless_data_identifies_the_paper_system() {
    let theta = paper_theta();
    let mut rls = paper_rls(RlsSettings { psi: 1e-6, refactor_every: 100 });
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut x = [20.0, -20.0];
    for _ in 0..500 {
        let u = [rng.random_range(-6.0..6.0), rng.random_range(-6.0..6.0)];
        let z = [x[0], x[1], u[0], u[1]];
        let next: Vec<f64> = (0..2).map(|i| (0..4).map(|j| theta[(i, j)] * z[j]).sum()).collect();
        rls.update(&x, &u, &next).unwrap();
        x = [next[0], next[1]];
    }
    // The only bias is ψ's pull, ψ/λ_min(Σ z zᵀ) ~ 1e-6/1e3.
    assert!(rel_frob(rls.theta(), theta.as_ref()) < 1e-8);
    assert!(rel_frob(rls.a_hat(), theta.as_ref().subcols(0, 2)) < 1e-8);
    assert!(rel_frob(rls.b_hat(), theta.as_ref().subcols(2, 2)) < 1e-8);
}

#[test]
fn gram_is_the_regularized_sum_and_symmetric() {
    let mut rls = Rls::new(1, 2, Mat::zeros(1, 3), RlsSettings { psi: 0.25, refactor_every: 7 }).unwrap();
    let samples = [([1.0], [2.0, -1.0], [0.5]), ([-3.0], [0.5, 4.0], [1.5]), ([0.1], [-2.0, 0.3], [-0.7])];
    let mut expected = Mat::from_fn(3, 3, |i, j| if i == j { 0.25 } else { 0.0 });
    for (x, u, xn) in &samples {
        rls.update(x, u, xn).unwrap();
        let z = [x[0], u[0], u[1]];
        for i in 0..3 {
            for j in 0..3 {
                expected[(i, j)] += z[i] * z[j];
            }
        }
    }
    let gram = rls.gram();
    assert!(rel_frob(gram.as_ref(), expected.as_ref()) < 1e-15);
    assert_eq!(bits(gram.as_ref()), bits(gram.transpose()));
}

#[test]
fn checked_and_unchecked_updates_agree_bitwise_and_reset_restarts() {
    let (z, x_next, _) = paper_data(1000, 9);
    let settings = RlsSettings { psi: 0.1, refactor_every: 64 };
    let mut checked = paper_rls(settings);
    let mut unchecked = paper_rls(settings);
    for t in 0..1000 {
        let (zt, xt) = (row(z.as_ref(), t), row(x_next.as_ref(), t));
        checked.update(&zt[..2], &zt[2..], &xt).unwrap();
        unchecked.update_unchecked(&zt[..2], &zt[2..], &xt);
    }
    assert_eq!(bits(checked.theta()), bits(unchecked.theta()));
    assert_eq!(bits(checked.gram().as_ref()), bits(unchecked.gram().as_ref()));

    checked.reset();
    assert_eq!(checked.samples(), 0);
    assert_eq!(bits(checked.theta()), bits(Mat::<f64>::from_fn(2, 4, |i, j| f64::from(u8::from(i == j))).as_ref()));
    let mut fresh = paper_rls(settings);
    for t in 0..100 {
        let (zt, xt) = (row(z.as_ref(), t), row(x_next.as_ref(), t));
        checked.update(&zt[..2], &zt[2..], &xt).unwrap();
        fresh.update(&zt[..2], &zt[2..], &xt).unwrap();
    }
    assert_eq!(bits(checked.theta()), bits(fresh.theta()));
}

#[test]
fn refactor_recomputes_the_batch_solution() {
    let (z, x_next, _) = paper_data(300, 5);
    let mut rls = paper_rls(RlsSettings { psi: 0.1, refactor_every: usize::MAX });
    for t in 0..300 {
        let zt = row(z.as_ref(), t);
        rls.update(&zt[..2], &zt[2..], &row(x_next.as_ref(), t)).unwrap();
    }
    assert!(rls.refactor());
    let batch = batch_estimate(z.as_ref(), x_next.as_ref(), 0.1).unwrap();
    assert!(rel_frob(rls.theta(), batch.as_ref()) < 1e-12);
}

#[test]
fn settings_validation_names_the_parameter() {
    assert!(RlsSettings::default().validate().is_ok());
    for psi in [-1.0, 0.0, f64::NAN, f64::INFINITY] {
        let err = RlsSettings { psi, ..Default::default() }.validate().unwrap_err();
        assert_eq!(err.to_string(), format!("psi = {psi} is invalid: must be finite and > 0"));
    }
    let err = RlsSettings { refactor_every: 0, ..Default::default() }.validate().unwrap_err();
    assert_eq!(err.to_string(), "refactor_every = 0 is invalid: must be ≥ 1");
    // Constructors validate too.
    let bad = RlsSettings { psi: -1.0, ..Default::default() };
    let err = Rls::new(1, 1, Mat::zeros(1, 2), bad).unwrap_err();
    assert_eq!(err.to_string(), "psi = -1 is invalid: must be finite and > 0");
}

#[test]
fn constructor_errors_name_the_quantity() {
    let s = RlsSettings::default();
    let msg = |r: crate::Result<Rls>| r.unwrap_err().to_string();
    assert_eq!(msg(Rls::new(0, 1, Mat::zeros(0, 1), s)), "n = 0 is invalid: the state dimension must be ≥ 1");
    assert_eq!(msg(Rls::new(2, 0, Mat::zeros(2, 2), s)), "m = 0 is invalid: the input dimension must be ≥ 1");
    assert_eq!(msg(Rls::new(2, 1, Mat::zeros(2, 2), s)), "theta0 has shape 2×2, expected 2×3");
    let mut theta0 = Mat::zeros(2, 3);
    theta0[(1, 2)] = f64::NAN;
    assert_eq!(msg(Rls::new(2, 1, theta0, s)), "theta0[1,2] = NaN is not finite");
    let (a, b) = (Mat::<f64>::identity(2, 2), Mat::<f64>::zeros(2, 1));
    assert_eq!(msg(Rls::from_ab(Mat::zeros(2, 3).as_ref(), b.as_ref(), s)), "A0 has shape 2×3, expected 2×2");
    assert_eq!(msg(Rls::from_ab(a.as_ref(), Mat::zeros(3, 1).as_ref(), s)), "B0 has shape 3×1, expected 2×m");
    let mut b_inf = b.clone();
    b_inf[(0, 0)] = f64::INFINITY;
    assert_eq!(msg(Rls::from_ab(a.as_ref(), b_inf.as_ref(), s)), "B0[0,0] = inf is not finite");
    let rls = Rls::from_ab(a.as_ref(), b.as_ref(), s).unwrap();
    assert_eq!((rls.n(), rls.m(), rls.settings()), (2, 1, &s));
}

#[test]
fn bad_samples_are_errors_and_leave_the_state_unchanged() {
    let mut rls = paper_rls(RlsSettings::default());
    rls.update(&[1.0, 2.0], &[0.5, -0.5], &[2.0, 1.0]).unwrap();
    let (theta, gram) = (bits(rls.theta()), bits(rls.gram().as_ref()));
    type Case<'a> = (&'a [f64], &'a [f64], &'a [f64], &'a str);
    let cases: [Case<'_>; 7] = [
        (&[1.0], &[0.0, 0.0], &[0.0, 0.0], "x_prev has length 1, expected 2"),
        (&[0.0, 0.0], &[0.0, 0.0, 0.0], &[0.0, 0.0], "u_prev has length 3, expected 2"),
        (&[0.0, 0.0], &[0.0, 0.0], &[0.0, 0.0, 0.0], "x_next has length 3, expected 2"),
        (&[f64::NAN, 0.0], &[0.0, 0.0], &[0.0, 0.0], "x_prev[0] = NaN is not finite"),
        (&[0.0, 0.0], &[0.0, f64::NAN], &[0.0, 0.0], "u_prev[1] = NaN is not finite"),
        (&[0.0, 0.0], &[0.0, 0.0], &[0.0, f64::NEG_INFINITY], "x_next[1] = -inf is not finite"),
        (
            &[1e200, 0.0],
            &[0.0, 0.0],
            &[0.0, 0.0],
            "the sample makes the Gram matrix Σ z zᵀ + ψI non-finite (overflow); the estimator state was left unchanged",
        ),
    ];
    for (x, u, xn, expected) in cases {
        let err = rls.update(x, u, xn).unwrap_err();
        assert_eq!(err.to_string(), expected);
        assert_eq!(rls.samples(), 1);
        assert_eq!(bits(rls.theta()), theta);
        assert_eq!(bits(rls.gram().as_ref()), gram);
    }
    assert!(matches!(rls.update(&[1e200, 0.0], &[0.0, 0.0], &[0.0, 0.0]), Err(RlsError::Overflow { .. })));
}

/// A Gram matrix that is not numerically positive definite is a counted
/// status, not an error: the recursive estimate is kept.
#[test]
fn failed_refactorization_is_counted_and_keeps_the_recursive_estimate() {
    // ψ = 1e-20 vanishes next to z zᵀ = [[1, 1], [1, 1]]: S_zz is singular in f64.
    let mut rls = Rls::new(1, 1, Mat::zeros(1, 2), RlsSettings { psi: 1e-20, refactor_every: 1 }).unwrap();
    rls.update(&[1.0], &[1.0], &[2.0]).unwrap();
    assert_eq!(rls.refactor_failures(), 1);
    // Sherman–Morrison gives x zᵀ/(ψ + |z|²) = [1, 1].
    assert!((rls.theta()[(0, 0)] - 1.0).abs() < 1e-12 && (rls.theta()[(0, 1)] - 1.0).abs() < 1e-12);
}
