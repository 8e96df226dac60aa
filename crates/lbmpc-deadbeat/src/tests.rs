use faer::Mat;
use lbmpc_plant::{Lifted, LinearPlant, mat_from_rows, matrix::norm2};
use proptest::prelude::*;

use crate::{DeadbeatError, DeadbeatLaw, pinv, saturate};

fn mat(rows: &[&[f64]]) -> Mat<f64> {
    mat_from_rows("M", &rows.iter().map(|r| r.to_vec()).collect::<Vec<_>>()).unwrap()
}

fn paper() -> (Mat<f64>, Mat<f64>) {
    let c = std::f64::consts::FRAC_1_SQRT_2;
    (mat(&[&[c, c], &[-c, c]]), mat(&[&[1.0, 0.2], &[-0.3, 1.0]]))
}

/// Runs κ single steps of the true plant with the deadbeat inputs, no noise.
fn deadbeat_residual(a: Mat<f64>, b: Mat<f64>, kappa: usize, x0: &[f64]) -> f64 {
    let plant = LinearPlant::new(a, b).unwrap();
    let law = DeadbeatLaw::new(&plant.lift(kappa).unwrap(), 1e9).unwrap();
    let (n, m) = (plant.n(), plant.m());
    let mut u = vec![0.0; kappa * m];
    law.input(x0, &mut u).unwrap();
    let mut x = x0.to_vec();
    let mut next = vec![0.0; n];
    for i in 0..kappa {
        plant.step(&x, &u[i * m..(i + 1) * m], &vec![0.0; n], &mut next).unwrap();
        x.copy_from_slice(&next);
    }
    norm2(&x)
}

#[test]
fn true_model_without_saturation_reaches_zero_in_kappa_steps() {
    let (a, b) = paper();
    assert!(deadbeat_residual(a, b, 1, &[0.7, -0.4]) < 1e-12);
    // κ = 2: a double-integrator chain with one input.
    let a2 = mat(&[&[1.0, 1.0], &[0.0, 1.0]]);
    let b2 = mat(&[&[0.0], &[1.0]]);
    assert!(deadbeat_residual(a2, b2, 2, &[0.5, 0.25]) < 1e-12);
    // κ = 3: a 3-state rotation-like chain with one input.
    let a3 = mat(&[&[0.0, 1.0, 0.0], &[0.0, 0.0, 1.0], &[1.0, 0.0, 0.0]]);
    let b3 = mat(&[&[0.0], &[0.0], &[1.0]]);
    assert!(deadbeat_residual(a3, b3, 3, &[0.3, -0.6, 0.9]) < 1e-12);
}

#[test]
fn paper_gain_matches_spec() {
    let (a, b) = paper();
    let law = DeadbeatLaw::from_model(a.as_ref(), b.as_ref(), 1, 3.0).unwrap();
    let expected = [[0.80, 0.53], [-0.47, 0.87]];
    for i in 0..2 {
        for j in 0..2 {
            let g = law.gain()[(i, j)];
            assert!((g - expected[i][j]).abs() < 0.005, "K[{i},{j}] = {g}");
        }
    }
}

#[test]
fn zero_b_hat_gives_zero_input() {
    let (a, _) = paper();
    let b0 = Mat::<f64>::zeros(2, 2);
    let law = DeadbeatLaw::from_model(a.as_ref(), b0.as_ref(), 1, 3.0).unwrap();
    let mut u = [1.0; 2];
    law.input(&[100.0, -50.0], &mut u).unwrap();
    assert_eq!(u, [0.0, 0.0]);
}

#[test]
fn rank_deficient_estimate_gives_least_norm_solution() {
    // B̂ with two equal columns: rank 1. pinv satisfies the Penrose identities.
    let b = mat(&[&[1.0, 1.0], &[2.0, 2.0]]);
    let p = pinv(b.as_ref());
    let bpb = &b * &p * &b;
    let pbp = &p * &b * &p;
    for i in 0..2 {
        for j in 0..2 {
            assert!((bpb[(i, j)] - b[(i, j)]).abs() < 1e-12);
            assert!((pbp[(i, j)] - p[(i, j)]).abs() < 1e-12);
        }
    }
    assert!((p[(0, 0)] - 0.1).abs() < 1e-12 && (p[(0, 1)] - 0.2).abs() < 1e-12);
}

#[test]
fn bad_radius_and_shapes_are_errors() {
    let (a, b) = paper();
    assert_eq!(DeadbeatLaw::from_model(a.as_ref(), b.as_ref(), 1, 0.0), Err(DeadbeatError::Radius(0.0)));
    assert!(DeadbeatLaw::from_model(a.as_ref(), b.as_ref(), 1, f64::NAN).is_err());
    let e = DeadbeatLaw::from_model(a.as_ref(), b.as_ref(), 0, 1.0).unwrap_err();
    assert!(e.to_string().contains("kappa"), "{e}");
    let b_bad = mat(&[&[1.0, 0.0, 0.0]]);
    assert!(DeadbeatLaw::from_model(a.as_ref(), b_bad.as_ref(), 1, 1.0).is_err());
    let law = DeadbeatLaw::from_model(a.as_ref(), b.as_ref(), 1, 1.0).unwrap();
    let mut u = [0.0; 2];
    assert!(law.input(&[1.0], &mut u).is_err());
    assert!(law.input(&[1.0, f64::NAN], &mut u).is_err());
}

proptest! {
    /// |π_DB(x)|₂ ≤ r for every state and every (even wild) estimate.
    #[test]
    fn deadbeat_input_is_within_the_radius(
        entries in proptest::collection::vec(-1e3f64..1e3, 8),
        x in proptest::collection::vec(-1e6f64..1e6, 2),
        r in 1e-3f64..10.0,
        kappa in 1usize..4,
    ) {
        let a = Mat::from_fn(2, 2, |i, j| entries[2 * i + j] * 1e-3);
        let b = Mat::from_fn(2, 2, |i, j| entries[4 + 2 * i + j]);
        let law = DeadbeatLaw::new(&Lifted::new(a.as_ref(), b.as_ref(), kappa).unwrap(), r).unwrap();
        let mut u = vec![0.0; 2 * kappa];
        law.input(&x, &mut u).unwrap();
        prop_assert!(norm2(&u) <= r, "|u| = {} > r = {r}", norm2(&u));
    }

    /// sat_r is the identity inside the ball and radial projection outside.
    #[test]
    fn saturation_is_radial(y in proptest::collection::vec(-100.0f64..100.0, 1..6), r in 0.01f64..50.0) {
        let mut s = y.clone();
        saturate(&mut s, r);
        prop_assert!(norm2(&s) <= r || s == y);
        if norm2(&y) <= r { prop_assert_eq!(&s, &y); }
        else { prop_assert!((norm2(&s) - r).abs() <= 1e-12 * r); }
    }
}

/// The in-place gain of `DeadbeatLaw::new`/`set_model` is bitwise the
/// allocating `pinv(R)·A^κ`, on both routes (closed form for ≤ 2 rows, SVD
/// otherwise) and through rank deficiency; `set_model` equals `new`.
#[test]
fn in_place_gain_is_bitwise_pinv_times_a_pow() {
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let bits = |m: faer::MatRef<'_, f64>| {
        (0..m.nrows())
            .flat_map(|i| (0..m.ncols()).map(move |j| (i, j)))
            .map(|(i, j)| m[(i, j)].to_bits())
            .collect::<Vec<_>>()
    };
    for case in 0..300 {
        let n = 1 + case % 4;
        let m = 1 + (case / 4) % 3;
        let kappa = 1 + (case / 12) % 3;
        let squeeze = [1.0, 1e-3, 0.0][case % 3];
        let a = Mat::from_fn(n, n, |_, _| next());
        let b = Mat::from_fn(n, m, |i, _| if i + 1 == n { squeeze * next() } else { next() });
        let lifted = Lifted::new(a.as_ref(), b.as_ref(), kappa).unwrap();
        let reference = lbmpc_deadbeat_pinv_times(&lifted);
        let law = DeadbeatLaw::new(&lifted, 1.0).unwrap();
        assert_eq!(bits(law.gain()), bits(reference.as_ref()), "case {case}: n={n} m={m} κ={kappa}");
        let other = Lifted::new(Mat::<f64>::identity(n, n).as_ref(), Mat::<f64>::zeros(n, m).as_ref(), kappa).unwrap();
        let mut refreshed = DeadbeatLaw::new(&other, 1.0).unwrap();
        refreshed.set_model(&lifted).unwrap();
        assert_eq!(refreshed, law, "case {case}");
    }
    let wrong = Lifted::new(Mat::<f64>::identity(2, 2).as_ref(), Mat::<f64>::zeros(2, 1).as_ref(), 1).unwrap();
    let mut law = DeadbeatLaw::new(
        &Lifted::new(Mat::<f64>::identity(3, 3).as_ref(), Mat::<f64>::zeros(3, 1).as_ref(), 1).unwrap(),
        1.0,
    )
    .unwrap();
    assert!(law.set_model(&wrong).is_err());
}

fn lbmpc_deadbeat_pinv_times(lifted: &Lifted) -> Mat<f64> {
    crate::pinv(lifted.r_b()) * lifted.a_pow()
}

/// Fuzz findings of `evaluate` (fuzz/regressions/evaluate/): estimates with
/// entries near f64's range made K = R^†Â^κ or −Kx overflow, and the
/// saturation turned ±∞ into NaN. π_DB(x) is now finite and inside the
/// radius for every finite x, and where K is representable it is unchanged.
#[test]
fn extreme_estimates_give_finite_saturated_inputs() {
    let cases: [(f64, f64, f64); 4] = [
        (6.810349668270873e305, 1.2406528371585614e-294, 3.536236542568856e-55), // K = +∞
        (-7.9375, -4.303526360009319e-261, 3.9742602943275466e168),              // K finite, Kx = ∞
        (1e300, 1e-300, 1e-300),                                                 // K = 1e600, Kx = 1e300
        (1e-300, 1e300, 1e300),                                                  // K = 1e-600: tiny input
    ];
    for (a, b, x) in cases {
        let law = DeadbeatLaw::from_model(
            Mat::from_fn(1, 1, |_, _| a).as_ref(),
            Mat::from_fn(1, 1, |_, _| b).as_ref(),
            1,
            3.0,
        )
        .unwrap();
        let mut u = [0.0];
        law.input(&[x], &mut u).unwrap();
        assert!(u[0].is_finite() && u[0].abs() <= 3.0, "a={a} b={b} x={x}: u = {}", u[0]);
        // The sign of −Kx = −(a/b)x, and its size when it is below the radius.
        let exact = -(a / b) * x; // may overflow, but its sign is right
        if exact.abs() > 3.0 {
            assert_eq!(u[0].abs(), 3.0, "a={a} b={b} x={x}");
        }
        assert!(u[0] == 0.0 || u[0].signum() == exact.signum(), "a={a} b={b} x={x}: u = {}", u[0]);
    }
    // 1e300 · 1e-300 · … stays representable: unchanged, unscaled gain.
    let law = DeadbeatLaw::from_model(
        Mat::from_fn(1, 1, |_, _| 2.0).as_ref(),
        Mat::from_fn(1, 1, |_, _| 4.0).as_ref(),
        1,
        3.0,
    )
    .unwrap();
    assert_eq!(law.gain_exponent(), 0);
}
