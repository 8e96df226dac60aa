//! Unit tests: the DARE solver against closed forms and its own residual,
//! its refusals, and the input bound of every controller under garbage
//! estimates.

use faer::Mat;
use lbmpc_plant::Policy;
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::*;

fn scalar(v: f64) -> Mat<f64> {
    Mat::from_fn(1, 1, |_, _| v)
}

fn rel_residual(a: &Mat<f64>, b: &Mat<f64>, q: &Mat<f64>, r: &Mat<f64>, p: &Mat<f64>) -> f64 {
    // Recomputed here from the definition, independently of the solver's own residual.
    let s = r + b.transpose() * p * b;
    let k = s.partial_piv_lu().solve(b.transpose() * p * a);
    let atpa = a.transpose() * p * a;
    let res = &atpa - p - a.transpose() * p * b * &k + q;
    res.norm_l2() / (atpa.norm_l2() + p.norm_l2() + q.norm_l2())
}

use faer::linalg::solvers::Solve;

#[test]
fn the_scalar_dare_matches_its_closed_form() {
    // x⁺ = a x + b u, weights q, r: b²P² − (a²r − r + b²q)P − qr = 0 (divided by r), positive root.
    for &(a, b, q, r) in &[(1.2, 0.5, 1.0, 1.0), (0.5, 1.0, 2.0, 0.1), (-3.0, 0.2, 1.0, 5.0), (1.0, 1.0, 1.0, 1.0)] {
        let sol = solve_dare(scalar(a).as_ref(), scalar(b).as_ref(), scalar(q).as_ref(), scalar(r).as_ref()).unwrap();
        let (bb, s) = (b * b, a * a * r - r + b * b * q);
        let p = (s + (s * s + 4.0 * bb * q * r).sqrt()) / (2.0 * bb);
        let k = a * b * p / (r + bb * p);
        assert!(
            (sol.p[(0, 0)] - p).abs() <= 1e-12 * p,
            "(a, b, q, r) = {:?}: P = {} vs {p}",
            (a, b, q, r),
            sol.p[(0, 0)]
        );
        assert!((sol.k[(0, 0)] - k).abs() <= 1e-12 * k.abs().max(1.0), "K = {} vs {k}", sol.k[(0, 0)]);
        assert!((a - b * k).abs() < 1.0);
    }
}

#[test]
fn the_riccati_residual_is_tiny_on_random_stabilizable_systems() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (mut worst, mut solved) = (0.0_f64, 0);
    for case in 0..300 {
        let n = rng.random_range(1..=5usize);
        let m = rng.random_range(1..=n);
        // Entries up to ±1.5/√n: spectral radii up to ~1.5, many open-loop unstable.
        let scale = 1.5 / (n as f64).sqrt();
        let a = Mat::from_fn(n, n, |_, _| scale * (2.0 * rng.random::<f64>() - 1.0));
        // A random pair (A, B) is controllable with probability 1.
        let b = Mat::from_fn(n, m, |_, _| 2.0 * rng.random::<f64>() - 1.0);
        let lq = Mat::from_fn(n, n, |_, _| rng.random::<f64>() - 0.5);
        let q = &lq * lq.transpose() + Mat::<f64>::identity(n, n) * 0.1;
        let lr = Mat::from_fn(m, m, |_, _| rng.random::<f64>() - 0.5);
        let r = &lr * lr.transpose() + Mat::<f64>::identity(m, m) * 0.1;
        match solve_dare(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref()) {
            Ok(sol) => {
                let res = rel_residual(&a, &b, &q, &r, &sol.p);
                assert!(res < 1e-10, "case {case} (n = {n}, m = {m}): relative residual {res:e}");
                assert!(spectral_radius((&a - &b * &sol.k).as_ref()) < 1.0, "case {case}");
                worst = worst.max(res);
                solved += 1;
            }
            Err(e) => panic!("case {case} (n = {n}, m = {m}): {e}"),
        }
    }
    assert_eq!(solved, 300);
    eprintln!("DARE: {solved}/300 solved, worst relative residual {worst:e}");
}

#[test]
fn an_unstabilizable_estimate_is_refused_not_given_a_wrong_gain() {
    // The unstable mode λ = 2 is not reachable from B = e₂.
    let a = Mat::from_fn(2, 2, |i, j| if i == j { [2.0, 0.5][i] } else { 0.0 });
    let b = Mat::from_fn(2, 1, |i, _| if i == 1 { 1.0 } else { 0.0 });
    let q = Mat::<f64>::identity(2, 2);
    let r = scalar(1.0);
    let err = solve_dare(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref()).unwrap_err();
    assert!(matches!(err, DareError::NotStabilizable { .. }), "{err}");
    // The paper's initial estimate Â₀ = I, B̂₀ = 0: modes on the unit circle, no input.
    let err = solve_dare(
        Mat::<f64>::identity(2, 2).as_ref(),
        Mat::<f64>::zeros(2, 2).as_ref(),
        q.as_ref(),
        (Mat::<f64>::identity(2, 2) * 0.1).as_ref(),
    )
    .unwrap_err();
    assert!(err.to_string().contains("did not converge"), "{err}");
    // Bad weights are input errors, not refusals.
    let err = solve_dare(a.as_ref(), b.as_ref(), q.as_ref(), scalar(-1.0).as_ref()).unwrap_err();
    assert!(matches!(err, DareError::Matrix { what: "R", .. }), "{err}");
    assert_eq!(err.to_string(), "R: must be positive definite");
    // A wrong shape is the shared input error, with its message.
    let err = solve_dare(a.as_ref(), b.as_ref(), q.as_ref(), Mat::<f64>::identity(2, 2).as_ref()).unwrap_err();
    assert!(matches!(&err, DareError::Input(lbmpc_plant::InputError::Shape { what, .. }) if what == "R"), "{err}");
    assert_eq!(err.to_string(), "R has shape 2×2, expected 1×1");
}

#[test]
fn decaying_exploration_follows_t_to_the_minus_one_third() {
    let e = Exploration::Decaying { t0: 100 };
    assert_eq!(e.half_width(3.0, 0).to_bits(), 3.0_f64.to_bits());
    assert_eq!(e.half_width(3.0, 100).to_bits(), 3.0_f64.to_bits());
    assert!((e.half_width(3.0, 800) - 1.5).abs() < 1e-12);
    assert_eq!(Exploration::Constant.half_width(3.0, 10_000).to_bits(), 3.0_f64.to_bits());
}

fn paper_truth() -> (Mat<f64>, Mat<f64>) {
    let c = std::f64::consts::FRAC_1_SQRT_2;
    (Mat::from_fn(2, 2, |i, j| [[c, c], [-c, c]][i][j]), Mat::from_fn(2, 2, |i, j| [[1.0, 0.2], [-0.3, 1.0]][i][j]))
}

/// All ten baselines for these settings (`every` is the period of the
/// DARE, of the Thompson samples and, as `gpc_explore`, of GPC's
/// exploration).
fn all(settings: &BaselineSettings, a: &Mat<f64>, b: &Mat<f64>, every: usize) -> Vec<Box<dyn Policy>> {
    let (n, m) = (settings.n(), settings.m());
    let lqr = LqrSettings { every, ..LqrSettings::identity(n, m) };
    let decaying = LqrSettings { exploration: Exploration::Decaying { t0: 10 }, ..lqr.clone() };
    let ts = TsSettings { every, ..TsSettings::default() };
    let gpc = GpcSettings { explore: every, h: 3, ..GpcSettings::default() };
    let gpc_lqr = GpcSettings { gain: GpcGain::CeLqr, ..gpc };
    vec![
        Box::new(BlockController::oracle(settings, a.as_ref(), b.as_ref()).unwrap()),
        Box::new(BlockController::oracle_mpc(settings, a.as_ref(), b.as_ref()).unwrap()),
        Box::new(BlockController::ce_mpc(settings).unwrap()),
        Box::new(BlockController::deadbeat_only(settings).unwrap()),
        Box::new(CeLqr::new(settings, lqr.clone()).unwrap()),
        Box::new(CeLqr::new(settings, decaying).unwrap()),
        Box::new(OracleLqr::new(settings, &lqr, a.as_ref(), b.as_ref()).unwrap()),
        Box::new(BlockController::ce_mpc_decaying(settings, 5, DEFAULT_DECAY_ALPHA).unwrap()),
        Box::new(TsLqr::new(settings, &lqr, ts).unwrap()),
        Box::new(Gpc::new(settings, &lqr, gpc).unwrap()),
        Box::new(Gpc::new(settings, &lqr, gpc_lqr).unwrap()),
    ]
}

#[test]
fn oracles_draw_no_excitation_and_learners_reproduce_from_the_seed() {
    let (a, b) = paper_truth();
    let settings = BaselineSettings::default();
    let run = |p: &mut Box<dyn Policy>, seed: u64| -> Vec<u64> {
        p.reset();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (mut x, mut u, mut out) = (vec![20.0, -20.0], vec![0.0; 2], Vec::new());
        for _ in 0..100 {
            p.input(&x, &mut rng, &mut u).unwrap();
            out.extend(u.iter().map(|v| v.to_bits()));
            x = vec![0.7 * x[0] + 0.7 * x[1] + u[0] + 0.2 * u[1], -0.7 * x[0] + 0.7 * x[1] - 0.3 * u[0] + u[1]];
            p.observe(&x).unwrap();
        }
        out
    };
    for mut p in all(&settings, &a, &b, 10) {
        let first = run(&mut p, 1);
        assert_eq!(first, run(&mut p, 1), "{}: same seed, same inputs after reset", p.name());
        let oracle = p.theta_hat().is_none();
        assert_eq!(oracle, first == run(&mut p, 2), "{}: only the oracles ignore the rng", p.name());
    }
}

#[test]
fn ce_lqr_counts_refusals_and_then_learns_a_stabilizing_gain() {
    let (a, b) = paper_truth();
    let settings = BaselineSettings::default();
    let mut lqr = CeLqr::new(&settings, LqrSettings { every: 1, ..LqrSettings::identity(2, 2) }).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (mut x, mut u) = (vec![1.0, -1.0], vec![0.0; 2]);
    for _ in 0..300 {
        lqr.input(&x, &mut rng, &mut u).unwrap();
        let mut next = vec![0.0; 2];
        for i in 0..2 {
            next[i] =
                (0..2).map(|j| a[(i, j)] * x[j] + b[(i, j)] * u[j]).sum::<f64>() + 0.1 * (rng.random::<f64>() - 0.5);
        }
        lqr.observe(&next).unwrap();
        x = next;
    }
    let stats = lqr.stats();
    assert_eq!(stats.gain_updates, 300);
    assert!(stats.gain_failures >= 1, "θ̂₀ = [I 0] has no stabilizing DARE solution");
    assert!(stats.gain_failures < 300);
    let closed = &a - &b * lqr.gain();
    assert!(spectral_radius(closed.as_ref()) < 1.0, "the learned gain stabilizes the true plant");
}

fn garbage() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1e6..1e6_f64,
        (-300i32..300).prop_map(|e| 10f64.powi(e)),
        (-300i32..300).prop_map(|e| -(10f64.powi(e))),
        Just(0.0),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Whatever the initial estimate and the data the estimators see, every
    /// baseline returns ‖u‖∞ ≤ u_max (or a typed error for data so extreme
    /// that the estimator sums would overflow — never an input out of bounds).
    #[test]
    fn every_baseline_keeps_the_input_bound_under_garbage_estimates(
        a0 in proptest::collection::vec(garbage(), 4),
        b0 in proptest::collection::vec(garbage(), 4),
        xs in proptest::collection::vec(proptest::collection::vec(garbage(), 2), 12),
        seed in 0u64..1000,
    ) {
        let (a, b) = paper_truth();
        let settings = BaselineSettings {
            a0: Mat::from_fn(2, 2, |i, j| a0[2 * i + j]),
            b0: Mat::from_fn(2, 2, |i, j| b0[2 * i + j]),
            ..BaselineSettings::default()
        };
        for mut p in all(&settings, &a, &b, 1) {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut u = vec![0.0; 2];
            for w in xs.windows(2) {
                if p.input(&w[0], &mut rng, &mut u).is_err() {
                    break;
                }
                prop_assert!(u.iter().all(|v| v.abs() <= settings.u_max), "{}: u = {u:?}", p.name());
                if p.observe(&w[1]).is_err() {
                    break;
                }
            }
        }
    }
}

/// Algorithm 1 (`lbmpc-switch`) and the baselines refuse an out-of-order
/// call with one and the same [`lbmpc_plant::InputError::Order`] and message,
/// typed and through [`Policy`].
#[test]
fn an_out_of_order_call_is_the_same_plant_error_in_switch_and_baselines() {
    use lbmpc_plant::InputError;
    use lbmpc_switch::{Controller, ControllerConfig, SwitchError};
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let (x, mut u) = ([1.0, 1.0], [0.0; 2]);
    let mut algorithm1 = Controller::new(ControllerConfig::paper()).unwrap();
    // The alternation every baseline runs its calls through.
    let mut baseline = crate::step::Alternation::new(2, 2);

    let switch = algorithm1.observe(&x).unwrap_err();
    let base = baseline.observe(&x, None).unwrap_err();
    let expected = InputError::order("observe", "input() must come first");
    assert_eq!(switch, SwitchError::Input(expected.clone()));
    assert_eq!(base, BaselineError::Input(expected));
    assert_eq!(switch.to_string(), base.to_string());
    assert_eq!(base.to_string(), "observe() called out of order: input() must come first");

    algorithm1.input(&x, &mut rng, &mut u).unwrap();
    baseline.check_input(&x, &u).unwrap();
    baseline.applied(&x, &u);
    let switch = algorithm1.input(&x, &mut rng, &mut u).unwrap_err();
    let base = baseline.check_input(&x, &u).unwrap_err();
    let expected = InputError::order("input", "observe() must report x_{t+1} first");
    assert_eq!(switch, SwitchError::Input(expected.clone()));
    assert_eq!(base, BaselineError::Input(expected));
    assert_eq!(switch.to_string(), base.to_string());
    assert_eq!(base.to_string(), "input() called out of order: observe() must report x_{t+1} first");

    // Through `Policy` only the policy's name differs.
    let (a, b) = paper_truth();
    let mut policies = all(&BaselineSettings::default(), &a, &b, 10);
    policies.push(Box::new(Controller::new(ControllerConfig::paper()).unwrap()));
    for p in &mut policies {
        let e = p.observe(&x).unwrap_err();
        assert_eq!(e.message, "observe() called out of order: input() must come first", "{}", p.name());
    }
}

/// A baseline's out-of-range setting and wrong LQR weight shape are the
/// shared [`lbmpc_plant::InputError`] variants naming the setting.
#[test]
fn bad_settings_are_plant_errors_naming_the_setting() {
    use lbmpc_plant::InputError;
    let bad_c = BaselineSettings { c: 7.0, ..BaselineSettings::default() };
    let e = BlockController::deadbeat_only(&bad_c).unwrap_err();
    assert!(
        matches!(&e, BaselineError::Input(InputError::Invalid { what, value, .. }) if what == "c" && value.to_bits() == 7.0_f64.to_bits()),
        "{e}"
    );
    assert_eq!(e.to_string(), "c = 7 is invalid: must satisfy 0 < C < u_max = 6");
    let lqr = LqrSettings { q: Mat::identity(3, 3), ..LqrSettings::identity(2, 2) };
    let e = CeLqr::new(&BaselineSettings::default(), lqr).unwrap_err();
    assert!(matches!(&e, BaselineError::Input(InputError::Shape { what, .. }) if what == "lqr_q"), "{e}");
    assert_eq!(e.to_string(), "lqr_q has shape 3×3, expected 2×2");
}

/// One closed-loop step of x⁺ = Ax + Bu + w with w ~ N(0, σ²I).
fn plant_step(a: &Mat<f64>, b: &Mat<f64>, x: &[f64], u: &[f64], sigma: f64, rng: &mut ChaCha8Rng) -> Vec<f64> {
    use rand_distr::{Distribution, StandardNormal};
    (0..x.len())
        .map(|i| {
            let w: f64 = StandardNormal.sample(rng);
            (0..x.len()).map(|j| a[(i, j)] * x[j]).sum::<f64>()
                + (0..u.len()).map(|j| b[(i, j)] * u[j]).sum::<f64>()
                + sigma * w
        })
        .collect()
}

/// Where the clip never acts, `oracle_lqr` is the optimal LQR controller,
/// and its long-run average cost is J* = tr(P*W): checked against the mean
/// of 200 independent episodes within 3 standard errors, and J* itself
/// against the stationary covariance of the closed loop (Lyapunov
/// iteration), which does not use P*.
#[test]
fn oracle_lqr_averages_the_optimal_cost_tr_pw() {
    let (a, b) = paper_truth();
    // u_max = 1000: the clip never acts for |x| of the order of the noise.
    let settings = BaselineSettings { u_max: 1000.0, c: 1.0, ..BaselineSettings::default() };
    let lqr = LqrSettings::identity(2, 2);
    let mut oracle = OracleLqr::new(&settings, &lqr, a.as_ref(), b.as_ref()).unwrap();
    let sigma = 1.0;
    let w = Mat::<f64>::identity(2, 2) * (sigma * sigma);
    let j_star = oracle.average_cost(w.as_ref()).unwrap();

    // Independent of P*: Σ = LΣLᵀ + W with L = A − BK*, J = tr((Q + K*ᵀRK*)Σ).
    let k = oracle.gain().to_owned();
    let l = &a - &b * &k;
    let mut cov = w.clone();
    for _ in 0..2000 {
        cov = &l * &cov * l.transpose() + &w;
    }
    let weight = &lqr.q + k.transpose() * &lqr.r * &k;
    let j_lyap: f64 = (0..2).map(|i| (&weight * &cov)[(i, i)]).sum();
    assert!((j_star - j_lyap).abs() <= 1e-10 * j_star, "tr(P*W) = {j_star} vs Lyapunov {j_lyap}");

    let (episodes, burn_in, steps) = (200, 50, 2000);
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let mut means = Vec::with_capacity(episodes);
    for _ in 0..episodes {
        oracle.reset();
        let (mut x, mut u, mut sum) = (vec![0.0; 2], vec![0.0; 2], 0.0);
        for t in 0..burn_in + steps {
            oracle.input(&x, &mut rng, &mut u).unwrap();
            if t >= burn_in {
                let xq: f64 = (0..2).map(|i| (0..2).map(|j| x[i] * lqr.q[(i, j)] * x[j]).sum::<f64>()).sum();
                let ur: f64 = (0..2).map(|i| (0..2).map(|j| u[i] * lqr.r[(i, j)] * u[j]).sum::<f64>()).sum();
                sum += xq + ur;
            }
            x = plant_step(&a, &b, &x, &u, sigma, &mut rng);
            oracle.observe(&x).unwrap();
        }
        assert_eq!(oracle.stats().saturated_steps, 0, "the bound never binds");
        means.push(sum / steps as f64);
    }
    let mean = means.iter().sum::<f64>() / episodes as f64;
    let var = means.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / (episodes - 1) as f64;
    let se = (var / episodes as f64).sqrt();
    eprintln!("oracle_lqr: J* = tr(P*W) = {j_star:.5}, Monte Carlo {mean:.5} ± {se:.5} (1 s.e.)");
    assert!((mean - j_star).abs() <= 3.0 * se, "J* = {j_star}, Monte Carlo {mean} ± {se}");
    assert!(se < 0.01 * j_star, "the check resolves 1 % of J*: s.e. {se}");
}

/// `oracle_lqr` clips to u_max (not u_max − C) and counts the clipped steps.
#[test]
fn oracle_lqr_clips_to_u_max() {
    let (a, b) = paper_truth();
    let settings = BaselineSettings::default();
    let mut oracle = OracleLqr::new(&settings, &LqrSettings::identity(2, 2), a.as_ref(), b.as_ref()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut u = vec![0.0; 2];
    oracle.input(&[100.0, -100.0], &mut rng, &mut u).unwrap();
    assert!(u.iter().any(|v| v.abs().to_bits() == settings.u_max.to_bits()), "u = {u:?}");
    assert_eq!(oracle.stats().saturated_steps, 1);
}

/// `ce_mpc_decaying` is `ce_mpc` bit for bit up to t₀ (same draws, same
/// half-width C) and applies smaller inputs' excitation after it.
#[test]
fn ce_mpc_decaying_is_ce_mpc_until_t0() {
    let (a, b) = paper_truth();
    let settings = BaselineSettings::default();
    let t0 = 30;
    let run = |p: &mut dyn Policy| -> Vec<u64> {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let (mut x, mut u, mut out) = (vec![5.0, -5.0], vec![0.0; 2], Vec::new());
        for _ in 0..60 {
            p.input(&x, &mut rng, &mut u).unwrap();
            out.extend(u.iter().map(|v| v.to_bits()));
            x = plant_step(&a, &b, &x, &u, 0.0, &mut ChaCha8Rng::seed_from_u64(0));
            p.observe(&x).unwrap();
        }
        out
    };
    let ce = run(&mut BlockController::ce_mpc(&settings).unwrap());
    let dec = run(&mut BlockController::ce_mpc_decaying(&settings, t0, 0.25).unwrap());
    let first_difference = ce.iter().zip(&dec).position(|(x, y)| x != y).map(|i| i / 2);
    assert_eq!(first_difference, Some(t0 + 1), "identical through t = t₀, different from t₀ + 1 on");
    let e = Exploration::Power { t0: 100, alpha: 0.25 };
    assert_eq!(e.half_width(3.0, 100).to_bits(), 3.0_f64.to_bits());
    assert!((e.half_width(3.0, 1600) - 1.5).abs() < 1e-12);
}

/// Thompson sampling learns a gain that stabilizes the true plant, and an
/// update whose samples are all unstabilizable keeps the gain and counts a
/// refusal.
#[test]
fn ts_lqr_learns_and_counts_refusals() {
    let (a, b) = paper_truth();
    let settings = BaselineSettings::default();
    let lqr = LqrSettings::identity(2, 2);
    let mut ts = TsLqr::new(&settings, &lqr, TsSettings { every: 50, ..TsSettings::default() }).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let (mut x, mut u) = (vec![1.0, -1.0], vec![0.0; 2]);
    for _ in 0..1000 {
        ts.input(&x, &mut rng, &mut u).unwrap();
        x = plant_step(&a, &b, &x, &u, 1.0, &mut rng);
        ts.observe(&x).unwrap();
    }
    assert_eq!(ts.stats().gain_updates, 19, "at t = 50, 100, …, 950");
    let closed = &a - &b * ts.gain();
    assert!(spectral_radius(closed.as_ref()) < 1.0, "the sampled gain stabilizes the true plant");

    // A spread of 10²⁰⁰: every sample overflows the DARE, which refuses it.
    let mut ts = TsLqr::new(&settings, &lqr, TsSettings { every: 5, beta: 1e200, tries: 3 }).unwrap();
    for _ in 0..6 {
        ts.input(&[1.0, 1.0], &mut rng, &mut u).unwrap();
        ts.observe(&[1.0, 1.0]).unwrap();
    }
    assert_eq!((ts.stats().gain_updates, ts.stats().gain_failures), (1, 1));
    assert!(ts.gain().norm_l2() == 0.0, "the gain stays 0");
}

/// The settings of the new baselines are typed errors naming the setting.
#[test]
fn bad_learner_settings_name_the_setting() {
    use lbmpc_plant::InputError;
    let s = BaselineSettings::default();
    let lqr = LqrSettings::identity(2, 2);
    let named = |e: BaselineError| match e {
        BaselineError::Input(InputError::Invalid { what, .. }) => what.to_string(),
        other => panic!("not an invalid-setting error: {other}"),
    };
    assert_eq!(named(TsLqr::new(&s, &lqr, TsSettings { every: 0, ..TsSettings::default() }).unwrap_err()), "ts_every");
    assert_eq!(named(TsLqr::new(&s, &lqr, TsSettings { beta: -1.0, ..TsSettings::default() }).unwrap_err()), "ts_beta");
    assert_eq!(named(TsLqr::new(&s, &lqr, TsSettings { tries: 0, ..TsSettings::default() }).unwrap_err()), "ts_tries");
    assert_eq!(named(Gpc::new(&s, &lqr, GpcSettings { h: 0, ..GpcSettings::default() }).unwrap_err()), "gpc_h");
    assert_eq!(
        named(Gpc::new(&s, &lqr, GpcSettings { lr: f64::NAN, ..GpcSettings::default() }).unwrap_err()),
        "gpc_lr"
    );
    assert_eq!(
        named(Gpc::new(&s, &lqr, GpcSettings { explore: 0, ..GpcSettings::default() }).unwrap_err()),
        "gpc_explore"
    );
    let e = BlockController::ce_mpc_decaying(&s, 10, 0.0).unwrap_err();
    assert_eq!(e.to_string(), "decay_alpha = 0 is invalid: must be finite and > 0");
    assert_eq!(named(BlockController::ce_mpc_decaying(&s, 0, 0.25).unwrap_err()), "decay_t0");
    // A true model without a stabilizing solution is refused by oracle_lqr.
    let (a, b) = (Mat::<f64>::identity(2, 2) * 2.0, Mat::<f64>::zeros(2, 2));
    assert!(matches!(OracleLqr::new(&s, &lqr, a.as_ref(), b.as_ref()), Err(BaselineError::Dare(_))));
}
