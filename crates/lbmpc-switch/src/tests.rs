//! Closed-loop behaviour of the switching controller: the hard input bound
//! under any estimate, eq. `eq:switch` decision by decision (checked against
//! independently recomputed Y_DB / Y_MPC), configuration errors, κ > 1
//! blocks, the paper experiment and reproducibility.

use faer::Mat;
use lbmpc_mpc::{FastSolver, MpcCost, MpcProblem, MpcSolver, SolverKind, SolverSettings};
use lbmpc_plant::InputError;
use lbmpc_plant::matrix::{norm_inf, norm2};
use lbmpc_plant::{LinearPlant, Noise, NoiseModel, mat_from_rows};
use lbmpc_rls::RlsSettings;
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::{Controller, ControllerConfig, ControllerStats, Decision, Mode, SwitchError, SwitchSettings};

const U_MAX: f64 = 6.0;

/// The paper's plant with the docs/spec.md's literal entries (cos π/4 and sin π/4
/// rounded separately, so they differ in the last bit).
#[allow(clippy::approx_constant)]
fn paper_plant() -> LinearPlant {
    let a = mat_from_rows(
        "A",
        &[vec![0.7071067811865476, 0.7071067811865475], vec![-0.7071067811865475, 0.7071067811865476]],
    );
    let b = mat_from_rows("B", &[vec![1.0, 0.2], vec![-0.3, 1.0]]);
    LinearPlant::new(a.unwrap(), b.unwrap()).unwrap()
}

fn diag(p: usize, v: f64) -> Mat<f64> {
    Mat::from_fn(p, p, |i, j| if i == j { v } else { 0.0 })
}

/// 0.99·[[1, 1], [0, 1]] with B = [0; 1]: reachable in κ = 2 steps.
fn double_integrator() -> LinearPlant {
    let a = mat_from_rows("A", &[vec![0.99, 0.99], vec![0.0, 0.99]]).unwrap();
    LinearPlant::new(a, mat_from_rows("B", &[vec![0.0], vec![1.0]]).unwrap()).unwrap()
}

/// The paper's settings for a plant with κ, starting from Â_0 = I, B̂_0 = 0.
fn config_for(plant: &LinearPlant, kappa: usize) -> ControllerConfig {
    let (n, m) = (plant.n(), plant.m());
    ControllerConfig {
        kappa,
        r: diag(kappa * m, 0.1),
        a0: Mat::identity(n, n),
        b0: Mat::zeros(n, m),
        ..ControllerConfig::paper()
    }
}

/// What happened at one step of a closed loop.
#[derive(Debug, Clone)]
struct StepRecord {
    x: Vec<f64>,
    u: Vec<f64>,
    /// s before the step's input() (s_τ at decision steps).
    prev_mode: Mode,
    /// θ̂_t used by the decision at this step.
    theta: Mat<f64>,
    /// The decision made at this step (decision steps only).
    decision: Option<Decision>,
    /// ū of the current block after input().
    u_bar: Vec<f64>,
}

/// Runs `steps` steps of `plant` with N(0, std²I) noise under `ctrl`, one rng
/// for excitation and noise. Returns the records and the final state.
fn run(
    ctrl: &mut Controller,
    plant: &LinearPlant,
    std: f64,
    x0: &[f64],
    steps: usize,
    rng: &mut ChaCha8Rng,
) -> (Vec<StepRecord>, Vec<f64>) {
    let noise = NoiseModel::gaussian(vec![std; plant.n()]).unwrap();
    let (n, m) = (plant.n(), plant.m());
    let mut x = x0.to_vec();
    let (mut u, mut w, mut x_next) = (vec![0.0; m], vec![0.0; n], vec![0.0; n]);
    let mut records = Vec::with_capacity(steps);
    for t in 0..steps {
        let prev_mode = ctrl.mode();
        let theta = ctrl.theta_hat().to_owned();
        let decisions_before = ctrl.stats().decisions;
        ctrl.input(&x, rng, &mut u).unwrap();
        let decided = ctrl.stats().decisions > decisions_before;
        assert_eq!(decided, t % ctrl.kappa() == 0, "decisions happen exactly at t = κτ (t = {t})");
        let decision = decided.then(|| *ctrl.last_decision().unwrap());
        if let Some(d) = decision {
            assert_eq!(d.tau, t / ctrl.kappa());
        }
        records.push(StepRecord {
            x: x.clone(),
            u: u.clone(),
            prev_mode,
            theta,
            decision,
            u_bar: ctrl.lifted_input().to_vec(),
        });
        noise.sample(rng, &mut w);
        plant.step(&x, &u, &w, &mut x_next).unwrap();
        ctrl.observe(&x_next).unwrap();
        std::mem::swap(&mut x, &mut x_next);
    }
    (records, x)
}

fn assert_in_box(records: &[StepRecord], u_max: f64) {
    for (t, r) in records.iter().enumerate() {
        assert!(r.u.iter().all(|v| v.is_finite()) && norm_inf(&r.u) <= u_max, "t = {t}: u = {:?}", r.u);
    }
}

/// The excitation-and-noise floor of the lifted loop: whatever the law,
/// x̄_{τ+1} = (Â^κ x̄_τ + R_κ π) + (R_κ(A,B) v̄_τ + R_κ(A,I) w̄_τ) with the
/// second part zero-mean and independent of the first, so
/// E|x̄_{τ+1}|² ≥ (C²/3)‖R_κ(A,B)‖_F² + σ_w²‖R_κ(A,I)‖_F² =: floor²,
/// with equality for the unsaturated deadbeat law of the true model.
fn rms_floor(plant: &LinearPlant, kappa: usize, c: f64, std: f64) -> f64 {
    let lifted = plant.lift(kappa).unwrap();
    let fro2 = |m: faer::MatRef<'_, f64>| m.norm_l2().powi(2);
    (c * c / 3.0 * fro2(lifted.r_b()) + std * std * fro2(lifted.r_i())).sqrt()
}

/// √(mean |x̄_τ|²) over the decision times t ≥ `from`.
fn rms_at_decisions(records: &[StepRecord], kappa: usize, from: usize) -> f64 {
    let xs: Vec<f64> = records[from..].iter().filter(|r| r.decision.is_some()).map(|r| norm2(&r.x).powi(2)).collect();
    assert_eq!(from % kappa, 0);
    (xs.iter().sum::<f64>() / xs.len() as f64).sqrt()
}

/// An MPC problem built from scratch for θ̂ (independent of the controller's).
fn fresh_problem(config: &ControllerConfig, theta: &Mat<f64>) -> MpcProblem {
    let n = config.n();
    let a = theta.as_ref().submatrix(0, 0, n, n);
    let b = theta.as_ref().submatrix(0, n, n, config.m());
    let cost = MpcCost::builder(config.r.clone())
        .q(config.q)
        .horizon(config.horizon)
        .bound(config.switch.nominal_bound())
        .build()
        .unwrap();
    MpcProblem::new(a, b, config.kappa, cost).unwrap()
}

/// How often each line of the decision logic was taken.
#[derive(Debug, Default)]
struct BranchCounts {
    y_db_small: usize,
    db_stays: usize,
    shortcut: usize,
    band_solve_db: usize,
    band_solve_mpc: usize,
    fallbacks: usize,
}

/// Checks every decision of a closed loop against eq. `eq:switch` with Y_DB,
/// Qσ and Y_MPC recomputed from the recorded θ̂ by a fresh problem and a
/// cold solver, and checks that ū = π_{s_{τ+1}} + v̄ with ‖v̄‖∞ ≤ C.
fn check_decisions(config: &ControllerConfig, records: &[StepRecord]) -> BranchCounts {
    let s = config.switch;
    let mut counts = BranchCounts::default();
    for (t, r) in records.iter().enumerate() {
        let Some(d) = r.decision else { continue };
        let problem = fresh_problem(config, &r.theta);
        let y_db = problem.deadbeat_cost(&r.x).unwrap();
        assert_eq!(d.y_db.log_value.to_bits(), y_db.log_value.to_bits(), "t = {t}: Y_DB recomputes bitwise");
        let lower = problem.lower_bound(&r.x).unwrap();
        let mut pi = vec![0.0; problem.input_dim()];
        if d.fallback {
            counts.fallbacks += 1;
            assert_eq!(d.mode, Mode::Deadbeat);
            assert!(d.solve.is_some(), "t = {t}: a fallback follows a solve");
        } else if y_db.lt(s.c_db) {
            counts.y_db_small += 1;
            assert_eq!(d.mode, Mode::Mpc, "t = {t}: Y_DB < c_DB must give MPC");
            assert!(d.solve.is_some() && !d.shortcut);
        } else if r.prev_mode == Mode::Deadbeat {
            counts.db_stays += 1;
            assert_eq!(d.mode, Mode::Deadbeat, "t = {t}: s_τ = DB, Y_DB ≥ c_DB must stay DB");
            assert!(d.solve.is_none() && d.y_mpc.is_none() && !d.shortcut, "t = {t}: no solve needed");
        } else if lower.ge(s.c_mpc) {
            counts.shortcut += 1;
            assert!(d.shortcut && d.solve.is_none(), "t = {t}: Qσ ≥ c_MPC decides without a solve");
            assert_eq!(d.mode, Mode::Deadbeat);
        } else {
            assert!(!d.shortcut);
            let y_mpc = d.y_mpc.expect("a solve decides in the band");
            let expected = if y_mpc.ge(s.c_mpc) { Mode::Deadbeat } else { Mode::Mpc };
            assert_eq!(d.mode, expected, "t = {t}: Y_MPC = {} vs c_MPC", y_mpc.value());
            // A cold solve of the fresh problem agrees on the value and, away
            // from the threshold, on the decision.
            let mut cold = FastSolver::default();
            let info = cold.solve(&problem, &r.x).unwrap();
            assert!(info.status.is_ok());
            assert!((info.log_value - y_mpc.log_value).abs() < 1e-6, "t = {t}: warm vs cold Y_MPC");
            if (y_mpc.log_value - s.c_mpc.ln()).abs() > 1e-4 {
                assert_eq!(info.cost().ge(s.c_mpc), y_mpc.ge(s.c_mpc));
            }
            match d.mode {
                Mode::Deadbeat => counts.band_solve_db += 1,
                Mode::Mpc => counts.band_solve_mpc += 1,
            }
        }
        // ū − π_{s_{τ+1}}(x̄) is the excitation v̄ ∈ [−C, C]^{κm}.
        let slack = match d.mode {
            Mode::Deadbeat => {
                problem.deadbeat().input(&r.x, &mut pi).unwrap();
                1e-12
            }
            Mode::Mpc => {
                let mut cold = FastSolver::default();
                cold.solve(&problem, &r.x).unwrap();
                pi.copy_from_slice(cold.first_input(&problem));
                1e-5 // two converged solves of a strongly convex problem
            }
        };
        for (ub, p) in r.u_bar.iter().zip(&pi) {
            assert!((ub - p).abs() <= s.c + slack, "t = {t}: ū = {:?}, π = {pi:?}", r.u_bar);
        }
    }
    counts
}

#[test]
fn mode_sequence_obeys_eq_switch_in_closed_loop() {
    let plant = paper_plant();
    let config = config_for(&plant, 1);
    let mut total = BranchCounts::default();
    for seed in 0..4 {
        let mut ctrl = Controller::new(config.clone()).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (records, _) = run(&mut ctrl, &plant, 1.0, &[20.0, -20.0], 1500, &mut rng);
        assert_in_box(&records, U_MAX);
        let c = check_decisions(&config, &records);
        let stats = ctrl.stats();
        assert_eq!(stats.solves, c.y_db_small + c.band_solve_db + c.band_solve_mpc + c.fallbacks);
        assert_eq!(stats.shortcut_skips, c.shortcut);
        let modes: Vec<Mode> = records.iter().filter_map(|r| r.decision.map(|d| d.mode)).collect();
        let switches = modes.iter().zip(std::iter::once(&Mode::Deadbeat).chain(&modes)).filter(|(a, b)| a != b).count();
        assert_eq!(stats.switches, switches);
        assert_eq!(stats.mpc_decisions, modes.iter().filter(|m| **m == Mode::Mpc).count());
        total.y_db_small += c.y_db_small;
        total.db_stays += c.db_stays;
        total.shortcut += c.shortcut;
        total.band_solve_db += c.band_solve_db;
        total.band_solve_mpc += c.band_solve_mpc;
        total.fallbacks += c.fallbacks;
    }
    // The test exercises every line of eq:switch (or it could not fail).
    assert!(
        total.y_db_small > 0 && total.db_stays > 0 && total.band_solve_db > 0 && total.band_solve_mpc > 0,
        "{total:?}"
    );
    assert!(total.shortcut > 0, "{total:?}");
    assert_eq!(total.fallbacks, 0, "{total:?}");
}

#[test]
fn mode_sequence_obeys_eq_switch_for_kappa_2() {
    let plant = double_integrator();
    let config = config_for(&plant, 2);
    let mut ctrl = Controller::new(config.clone()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (records, _) = run(&mut ctrl, &plant, 0.3, &[3.0, -1.0], 2000, &mut rng);
    assert_in_box(&records, U_MAX);
    let c = check_decisions(&config, &records);
    assert!(c.y_db_small > 0 && c.db_stays > 0, "{c:?}");
    assert_eq!(c.fallbacks, 0);
}

/// Radii r along a fixed direction where the true-model costs fall into each
/// region of eq. `eq:switch` (first match on a 0.005 grid).
struct Regions {
    small: f64,
    band: f64,
    band_db: Option<f64>,
    large: f64,
}

fn regions(config: &ControllerConfig, theta: &Mat<f64>, dir: &[f64]) -> Regions {
    let s = config.switch;
    let problem = fresh_problem(config, theta);
    let mut solver = FastSolver::default();
    let (mut small, mut band, mut band_db, mut large) = (None, None, None, None);
    for k in 1..1600 {
        let r = 0.005 * k as f64;
        let x: Vec<f64> = dir.iter().map(|d| r * d).collect();
        let y_db = problem.deadbeat_cost(&x).unwrap();
        let lower = problem.lower_bound(&x).unwrap();
        solver.reset();
        let y_mpc = solver.solve(&problem, &x).unwrap().cost();
        if y_db.lt(s.c_db) {
            small.get_or_insert(r);
        } else if lower.ge(s.c_mpc) {
            large.get_or_insert(r);
        } else if y_mpc.lt(s.c_mpc) {
            band.get_or_insert(r);
        } else {
            band_db.get_or_insert(r);
        }
    }
    Regions { small: small.unwrap(), band: band.expect("a hysteresis band exists"), band_db, large: large.unwrap() }
}

#[test]
fn small_y_db_switches_to_mpc_large_state_back_to_db_band_keeps_the_mode() {
    let plant = paper_plant();
    // θ̂_0 = θ*: the first decision of a fresh controller uses the true model.
    let config = ControllerConfig { a0: plant.a().to_owned(), b0: plant.b().to_owned(), ..ControllerConfig::paper() };
    let theta = plant.theta();
    let dir = [0.8, -0.6];
    let reg = regions(&config, &theta, &dir);
    let at = |r: f64| dir.map(|d| r * d);
    let mut ctrl = Controller::new(config.clone()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut u = [0.0; 2];
    let mut decide = |ctrl: &mut Controller, start: Mode, r: f64| -> Decision {
        ctrl.reset();
        ctrl.set_mode(start);
        ctrl.input(&at(r), &mut rng, &mut u).unwrap();
        assert!(norm_inf(&u) <= U_MAX);
        *ctrl.last_decision().unwrap()
    };

    // Y_DB < c_DB: DB → MPC (a solve for π_MPC).
    let d = decide(&mut ctrl, Mode::Deadbeat, reg.small);
    assert!(d.y_db.lt(100.0) && d.mode == Mode::Mpc && d.solve.is_some() && !d.fallback, "{d:?}");
    assert_eq!(ctrl.stats().switches, 1);
    // The plan behind it: N lifted inputs, the first one applied (plus the
    // excitation, |v| ≤ C).
    let plan = ctrl.planned_inputs().expect("an MPC decision has a plan").to_vec();
    assert_eq!(plan.len(), config.horizon * 2);
    let c = config.switch.c;
    assert!(ctrl.lifted_input().iter().zip(&plan).all(|(u, p)| (u - p).abs() <= c), "{plan:?}");
    assert_eq!(ctrl.problem().cost_of(&at(reg.small), &plan).unwrap(), d.y_mpc.unwrap());

    // Qσ(x) ≥ c_MPC: MPC → DB by the lower-bound shortcut, no solve.
    let d = decide(&mut ctrl, Mode::Mpc, reg.large);
    assert!(d.mode == Mode::Deadbeat && d.shortcut && d.solve.is_none(), "{d:?}");
    assert!(ctrl.planned_inputs().is_none());
    assert_eq!((ctrl.stats().shortcut_skips, ctrl.stats().solves), (1, 0));
    // Far beyond σ's f64 range the shortcut is still exact.
    let d = decide(&mut ctrl, Mode::Mpc, 1000.0);
    assert!(d.mode == Mode::Deadbeat && d.shortcut && !d.y_db.is_representable(), "{d:?}");

    // Hysteresis band (Y_DB ≥ c_DB, Y_MPC < c_MPC): the mode is kept.
    let d = decide(&mut ctrl, Mode::Mpc, reg.band);
    assert!(d.y_db.ge(100.0) && d.y_mpc.unwrap().lt(200.0), "{d:?}");
    assert!(d.mode == Mode::Mpc && d.solve.is_some() && ctrl.stats().switches == 0, "{d:?}");
    let d = decide(&mut ctrl, Mode::Deadbeat, reg.band);
    assert!(d.mode == Mode::Deadbeat && d.solve.is_none() && ctrl.stats().solves == 0, "{d:?}");

    // Qσ < c_MPC ≤ Y_MPC: MPC → DB decided by the solve.
    if let Some(r) = reg.band_db {
        let d = decide(&mut ctrl, Mode::Mpc, r);
        assert!(d.mode == Mode::Deadbeat && !d.shortcut && d.y_mpc.unwrap().ge(200.0), "{d:?}");
    }
    assert!(reg.small < reg.band && reg.band < reg.large);
}

#[derive(Debug, Clone, Copy)]
enum AKind {
    Modest,
    Huge,
    Norm1e3,
}

#[derive(Debug, Clone, Copy)]
enum BKind {
    Modest,
    Zero,
    RankOne,
    Huge,
}

fn estimate(a_kind: AKind, b_kind: BKind, e: &[f64; 8]) -> (Mat<f64>, Mat<f64>) {
    let raw_a = Mat::from_fn(2, 2, |i, j| e[2 * i + j]);
    let a = match a_kind {
        AKind::Modest => raw_a,
        AKind::Huge => Mat::from_fn(2, 2, |i, j| 1e6 * e[2 * i + j].signum().max(0.5)),
        AKind::Norm1e3 => {
            let s = lbmpc_plant::matrix::spectral_norm(raw_a.as_ref()).max(1e-3);
            Mat::from_fn(2, 2, |i, j| 1e3 * (raw_a[(i, j)] + 1e-3) / s)
        }
    };
    let b = match b_kind {
        BKind::Modest => Mat::from_fn(2, 2, |i, j| e[4 + 2 * i + j]),
        BKind::Zero => Mat::zeros(2, 2),
        BKind::RankOne => Mat::from_fn(2, 2, |i, j| e[4 + i] * e[6 + j]),
        BKind::Huge => Mat::from_fn(2, 2, |i, j| 1e6 * e[4 + 2 * i + j]),
    };
    (a, b)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    /// ‖u_t‖∞ ≤ u_max at every step, whatever θ̂_0 (huge, zero or
    /// rank-deficient B̂, ‖Â‖ = 1e3), whatever the state (|x| up to 1e3) and
    /// whichever mode the first decision starts from.
    #[test]
    fn inputs_stay_in_the_box_under_garbage_estimates_and_huge_states(
        a_kind in prop_oneof![Just(AKind::Modest), Just(AKind::Huge), Just(AKind::Norm1e3)],
        b_kind in prop_oneof![Just(BKind::Modest), Just(BKind::Zero), Just(BKind::RankOne), Just(BKind::Huge)],
        e in prop::array::uniform8(-2.0..2.0f64),
        log_r in -2.0..3.0f64,
        angle in 0.0..std::f64::consts::TAU,
        start_mpc in any::<bool>(),
        seed in any::<u64>(),
    ) {
        let plant = paper_plant();
        let (a0, b0) = estimate(a_kind, b_kind, &e);
        let mut ctrl = Controller::new(ControllerConfig { a0, b0, ..ControllerConfig::paper() }).unwrap();
        if start_mpc {
            ctrl.set_mode(Mode::Mpc);
        }
        let r = 10f64.powf(log_r);
        let x0 = [r * angle.cos(), r * angle.sin()];
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (records, x) = run(&mut ctrl, &plant, 1.0, &x0, 30, &mut rng);
        for rec in &records {
            prop_assert!(rec.u.iter().all(|v| v.is_finite()) && norm_inf(&rec.u) <= U_MAX, "u = {:?}", rec.u);
            prop_assert!(rec.u_bar.iter().all(|v| v.abs() <= U_MAX));
        }
        prop_assert!(x.iter().all(|v| v.is_finite()));
        prop_assert_eq!(ctrl.stats().decisions, 30);
        // Garbage estimates make the solver fail (e.g. NumericalError for
        // rank-one B̂ with ‖Â‖ ≈ 3): the fallback applies DB; and the
        // solve-free lines of eq:switch hold whatever the estimate.
        for rec in &records {
            let d = rec.decision.unwrap();
            if d.fallback {
                prop_assert!(d.mode == Mode::Deadbeat && d.solve.is_some());
            } else if d.y_db.lt(100.0) {
                prop_assert!(d.mode == Mode::Mpc);
            } else if rec.prev_mode == Mode::Deadbeat {
                prop_assert!(d.mode == Mode::Deadbeat && d.solve.is_none());
            } else if d.shortcut {
                prop_assert!(d.mode == Mode::Deadbeat && d.solve.is_none());
            } else {
                let y_mpc = d.y_mpc.unwrap();
                prop_assert_eq!(d.mode, if y_mpc.ge(200.0) { Mode::Deadbeat } else { Mode::Mpc });
            }
        }
    }
}

/// The rotation by π/4 driven through its first coordinate: ‖A‖ = 1,
/// reachable in κ = 2 steps (Assumption 2 holds).
fn rotation_one_input() -> LinearPlant {
    let c = std::f64::consts::FRAC_1_SQRT_2;
    let a = mat_from_rows("A", &[vec![c, c], vec![-c, c]]).unwrap();
    LinearPlant::new(a, mat_from_rows("B", &[vec![1.0], vec![0.0]]).unwrap()).unwrap()
}

/// The cyclic shift of ℝ³ driven at the first state: orthogonal (‖A‖ = 1),
/// reachable in κ = 3 steps (Assumption 2 holds).
fn cyclic3() -> LinearPlant {
    let a = mat_from_rows("A", &[vec![0.0, 0.0, 1.0], vec![1.0, 0.0, 0.0], vec![0.0, 1.0, 0.0]]).unwrap();
    LinearPlant::new(a, mat_from_rows("B", &[vec![1.0], vec![0.0], vec![0.0]]).unwrap()).unwrap()
}

/// Runs a κ > 1 loop and checks bounds, block order and the decision rule.
/// Returns the stats and the RMS of x̄_τ over the last 1500 steps.
fn kappa_loop(plant: &LinearPlant, kappa: usize, x0: &[f64], std: f64) -> (crate::ControllerStats, f64) {
    let config = config_for(plant, kappa);
    let mut ctrl = Controller::new(config.clone()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let steps = 3000;
    let (records, x) = run(&mut ctrl, plant, std, x0, steps, &mut rng);
    assert!(x.iter().all(|v| v.is_finite()));
    assert_in_box(&records, U_MAX);
    let m = plant.m();
    for (t, r) in records.iter().enumerate() {
        let start = &records[t - t % kappa];
        let i = t % kappa;
        assert_eq!(r.u, start.u_bar[i * m..(i + 1) * m], "κ = {kappa}, t = {t}: block {i} of ū_τ");
        assert_eq!(r.u_bar, start.u_bar, "ū is fixed within a decision period");
    }
    let stats = *ctrl.stats();
    assert_eq!((stats.steps, stats.decisions), (steps, steps / kappa));
    assert_eq!(stats.solver_failures, 0, "κ = {kappa}: {stats:?}");
    let c = check_decisions(&config, &records);
    assert_eq!(c.fallbacks, 0);
    (stats, rms_at_decisions(&records, kappa, steps - 1500))
}

#[test]
fn kappa_2_and_3_closed_loops_apply_the_blocks_in_order() {
    // Assumption 2 holds: RLS identifies the plant and the switching law
    // holds the state at the noise level (N(0, I) noise), using MPC there.
    for (plant, kappa, x0) in [(rotation_one_input(), 2, vec![5.0, -2.0]), (cyclic3(), 3, vec![4.0, -3.0, 2.0])] {
        let (stats, rms) = kappa_loop(&plant, kappa, &x0, 1.0);
        let floor = rms_floor(&plant, kappa, 3.0, 1.0);
        eprintln!("κ = {kappa}: {stats:?}, RMS |x̄| = {rms:.3}, floor {floor:.3}");
        assert!(stats.mpc_decisions > 0 && stats.switches > 0, "κ = {kappa}: {stats:?}");
        // Observed (seed 11): RMS/floor = 1.22 (κ = 2), 1.12 (κ = 3). One
        // input through a weakly conditioned R_κ saturates π_DB more often
        // than in the paper's loop, and π_MPC trades state for input cost.
        assert!(rms < 1.5 * floor && rms > 0.85 * floor, "κ = {kappa}: RMS |x̄| = {rms}, floor {floor}");
    }
    // The double integrator 0.99·[[1, 1], [0, 1]] (‖A‖₂ ≈ 1.6, Assumption 2
    // fails) is *not* regulated: at large |x₁| the 2-norm saturation keeps
    // the push-then-brake direction of the deadbeat pair, which moves x₁ by
    // only ≈ 2(u_max − C)/√2 per period while the excitation (C = u_max − C)
    // random-walks the velocity; |x| wanders in the hundreds. Only the
    // mechanics (bound, blocks, eq:switch) are asserted for it.
    let (stats, rms) = kappa_loop(&double_integrator(), 2, &[5.0, -2.0], 0.2);
    eprintln!("double integrator: {stats:?}, RMS |x̄| = {rms:.3}");
    assert!(rms.is_finite(), "{stats:?}");
}

#[test]
fn paper_closed_loop_from_20_minus_20() {
    let plant = paper_plant();
    let mut ctrl = Controller::new(ControllerConfig::paper()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let steps = 2000;
    let (records, x) = run(&mut ctrl, &plant, 1.0, &[20.0, -20.0], steps, &mut rng);
    assert_in_box(&records, U_MAX);
    let stats = *ctrl.stats();
    let rms = rms_at_decisions(&records, 1, 1000);
    let floor = rms_floor(&plant, 1, 3.0, 1.0);
    let theta_err = (ctrl.theta_hat().to_owned() - plant.theta()).norm_l2();
    eprintln!(
        "paper loop: {stats:?}, RMS |x| (t ≥ 1000) = {rms:.3} (floor {floor:.3}), |x_T| = {:.3}, |θ̂ − θ*|_F = {theta_err:.4}",
        norm2(&x)
    );
    assert_eq!(stats.solver_failures, 0);
    assert!(stats.mpc_decisions > 0 && stats.shortcut_skips > 0);
    // The transient from |x_0| = 28 is over long before t = 1000: |x| = O(1)
    // as in the paper's figure, within 25% of the floor no law can beat.
    assert!(records[1000..].iter().all(|r| norm2(&r.x) < 15.0));
    // Observed (seed 1): RMS = 3.01 against the floor 2.90.
    assert!(rms < 1.25 * floor && rms > 0.85 * floor, "RMS |x| after the transient: {rms}, floor {floor}");
    assert!(theta_err < 0.1, "RLS converges under the excitation: {theta_err}");
}

#[test]
fn reset_reproduces_the_trajectory_bitwise() {
    let plant = paper_plant();
    let mut ctrl = Controller::new(ControllerConfig::paper()).unwrap();
    let go = |ctrl: &mut Controller| {
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        let (records, x) = run(ctrl, &plant, 1.0, &[20.0, -20.0], 600, &mut rng);
        let flat: Vec<u64> =
            records.iter().flat_map(|r| r.x.iter().chain(&r.u)).chain(&x).map(|v| v.to_bits()).collect();
        (flat, *ctrl.stats(), ctrl.theta_hat().to_owned())
    };
    let first = go(&mut ctrl);
    ctrl.reset();
    assert_eq!((ctrl.mode(), ctrl.time(), ctrl.stats().steps), (Mode::Deadbeat, 0, 0));
    assert!(ctrl.last_decision().is_none());
    assert_eq!(ctrl.theta_hat()[(0, 0)], 1.0);
    let second = go(&mut ctrl);
    assert!(first.1.mpc_decisions > 0 && first.1.solves > 0, "the run exercises the MPC path");
    assert_eq!(first.0, second.0);
    assert_eq!(first.1, second.1);
    assert_eq!(first.2, second.2);
}

#[cfg(feature = "clarabel")]
#[test]
fn clarabel_runs_the_same_logic() {
    let plant = paper_plant();
    let solver = SolverSettings { kind: SolverKind::Clarabel, ..SolverSettings::default() };
    let config = ControllerConfig { solver, ..config_for(&plant, 1) };
    let mut ctrl = Controller::new(config.clone()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let (records, _) = run(&mut ctrl, &plant, 1.0, &[20.0, -20.0], 300, &mut rng);
    assert_in_box(&records, U_MAX);
    assert!(ctrl.stats().solves > 0);
    for r in &records {
        let d = r.decision.unwrap();
        if !d.fallback && d.y_db.lt(100.0) {
            assert_eq!(d.mode, Mode::Mpc);
        }
    }
}

fn err_of(config: ControllerConfig) -> SwitchError {
    Controller::new(config).unwrap_err()
}

fn with_switch(f: impl FnOnce(&mut SwitchSettings)) -> ControllerConfig {
    let mut config = ControllerConfig::paper();
    f(&mut config.switch);
    config
}

#[test]
fn invalid_constants_are_errors_naming_the_key() {
    for c in [0.0, -1.0, 6.0, 7.0, f64::NAN] {
        let e = err_of(with_switch(|s| s.c = c));
        assert!(matches!(&e, SwitchError::Input(InputError::Invalid { what, .. }) if what == "c"), "C = {c}: {e}");
        assert!(e.to_string().starts_with(&format!("c = {c}")), "{e}");
    }
    let e = err_of(with_switch(|s| s.c_db = 160.0));
    assert!(
        matches!(&e, SwitchError::Input(InputError::Invalid { what, value, .. }) if what == "c_db" && *value == 160.0),
        "{e}"
    );
    assert!(e.to_string().contains("c_mpc − c3 ≥ c_db"), "{e}");
    // c_MPC − c₃ = c_DB exactly is allowed.
    assert!(Controller::new(with_switch(|s| s.c3 = 100.0)).is_ok());
    for (key, f) in [
        ("u_max", Box::new(|s: &mut SwitchSettings| s.u_max = f64::INFINITY) as Box<dyn Fn(&mut SwitchSettings)>),
        ("u_max", Box::new(|s| s.u_max = 0.0)),
        ("c_mpc", Box::new(|s| s.c_mpc = 0.0)),
        ("c_db", Box::new(|s| s.c_db = -1.0)),
        ("c3", Box::new(|s| s.c3 = 0.0)),
    ] {
        let e = err_of(with_switch(f));
        assert!(matches!(&e, SwitchError::Input(InputError::Invalid { what, .. }) if what == key), "{key}: {e}");
        assert!(e.to_string().starts_with(key), "{e}");
    }
    assert!(SwitchSettings::default().validate().is_ok());
}

#[test]
fn invalid_dimensions_and_weights_are_errors_naming_the_quantity() {
    let paper = ControllerConfig::paper;
    let shape = |e: SwitchError| match e {
        SwitchError::Input(InputError::Shape { what, .. }) => what,
        other => panic!("expected a shape error, got {other}"),
    };
    assert_eq!(shape(err_of(ControllerConfig { a0: Mat::zeros(2, 3), ..paper() })), "a0");
    assert_eq!(shape(err_of(ControllerConfig { b0: Mat::zeros(3, 2), ..paper() })), "b0");
    assert_eq!(shape(err_of(ControllerConfig { b0: Mat::zeros(2, 0), ..paper() })), "b0");
    assert_eq!(shape(err_of(ControllerConfig { r: diag(3, 0.1), ..paper() })), "r");
    assert_eq!(shape(err_of(ControllerConfig { kappa: 2, ..paper() })), "r"); // R must be κm×κm = 4×4
    assert!(Controller::new(ControllerConfig { kappa: 2, r: diag(4, 0.1), ..paper() }).is_ok());
    let mut bad_a = Mat::identity(2, 2);
    bad_a[(1, 0)] = f64::NAN;
    assert!(
        matches!(err_of(ControllerConfig { a0: bad_a, ..paper() }), SwitchError::Input(InputError::NonFinite { what, .. }) if what == "a0")
    );
    let indefinite = Mat::from_fn(2, 2, |i, j| if i == j { 1.0 } else { 2.0 });
    let e = err_of(ControllerConfig { r: indefinite, ..paper() });
    assert!(e.to_string().contains("R is not symmetric positive definite"), "{e}");
    let named = |e: SwitchError| e.to_string();
    assert!(named(err_of(ControllerConfig { horizon: 1, ..paper() })).starts_with("horizon = 1"));
    assert!(named(err_of(ControllerConfig { kappa: 0, ..paper() })).starts_with("kappa = 0"));
    assert!(named(err_of(ControllerConfig { q: 0.0, ..paper() })).starts_with("q = 0"));
    let rls = RlsSettings { psi: 0.0, ..RlsSettings::default() };
    assert!(named(err_of(ControllerConfig { rls, ..paper() })).starts_with("psi = 0"));
    assert!(paper().validate().is_ok());
}

#[test]
fn calls_are_checked() {
    let mut ctrl = Controller::new(ControllerConfig::paper()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut u = [0.0; 2];
    assert!(matches!(ctrl.observe(&[0.0, 0.0]), Err(SwitchError::Input(InputError::Order { call: "observe", .. }))));
    assert!(
        matches!(ctrl.input(&[1.0], &mut rng, &mut u), Err(SwitchError::Input(InputError::Length { what, .. })) if what == "x")
    );
    assert!(
        matches!(ctrl.input(&[1.0, f64::NAN], &mut rng, &mut u), Err(SwitchError::Input(InputError::NonFinite { what, .. })) if what == "x")
    );
    assert!(
        matches!(ctrl.input(&[1.0, 1.0], &mut rng, &mut [0.0; 3]), Err(SwitchError::Input(InputError::Length { what, .. })) if what == "u")
    );
    assert_eq!(ctrl.stats().decisions, 0, "rejected calls change nothing");
    ctrl.input(&[1.0, 1.0], &mut rng, &mut u).unwrap();
    assert!(matches!(
        ctrl.input(&[1.0, 1.0], &mut rng, &mut u),
        Err(SwitchError::Input(InputError::Order { call: "input", .. }))
    ));
    let e = ctrl.observe(&[f64::INFINITY, 0.0]).unwrap_err();
    assert!(e.to_string().contains("x_next"), "{e}");
    ctrl.observe(&[0.5, 0.5]).unwrap();
    assert_eq!((ctrl.time(), ctrl.rls().samples()), (1, 1));
}

#[test]
fn solves_are_usable_only_with_an_ok_status_and_a_sane_value() {
    use crate::controller::usable;
    use lbmpc_mpc::{CostValue, MpcInfo, SolveStatus};
    let info = |status, log_value| MpcInfo { status, iterations: 3, log_value };
    let y_db = CostValue { log_value: 5.0 };
    assert!(usable(&info(SolveStatus::Solved, 4.0), y_db, &[0.1, -0.2]));
    assert!(usable(&info(SolveStatus::Solved, 5.0 + 1e-7), y_db, &[0.0; 2]), "within the slack");
    assert!(!usable(&info(SolveStatus::Solved, 5.1), y_db, &[0.0; 2]), "above Y_DB is wrong");
    assert!(!usable(&info(SolveStatus::Solved, f64::NAN), y_db, &[0.0; 2]));
    assert!(!usable(&info(SolveStatus::Solved, 4.0), y_db, &[f64::NAN, 0.0]));
    assert!(usable(&info(SolveStatus::Solved, f64::NEG_INFINITY), CostValue::ZERO, &[0.0; 2]), "x = 0: Y = 0");
    // A value beyond f64 is fine: only its logarithm is compared.
    assert!(usable(&info(SolveStatus::ValueOverflow, 900.0), CostValue { log_value: 901.0 }, &[0.0; 2]));
    assert!(usable(&info(SolveStatus::Solved, 4.0), CostValue { log_value: f64::NAN }, &[0.0; 2]));
    for status in [
        SolveStatus::AlmostSolved,
        SolveStatus::MaxIterations,
        SolveStatus::Stalled,
        SolveStatus::NumericalError,
        SolveStatus::AlmostInfeasible,
        SolveStatus::SolverFailed,
    ] {
        assert!(!usable(&info(status, 4.0), y_db, &[0.0; 2]), "{status:?}");
    }
}

#[test]
fn a_failed_solve_falls_back_to_deadbeat() {
    // An estimate whose predicted states overflow f64 (Â = 1e300·I): the
    // fast solver must report NumericalError; starting from s = MPC at a
    // moderate state, the band branch has to solve.
    let a0 = mat_from_rows("a0", &[vec![1e300, 0.0], vec![0.0, 1e300]]);
    let b0 = mat_from_rows("b0", &[vec![1.0, 0.0], vec![0.0, 1.0]]);
    let x = [0.5, -0.3];
    let mut ctrl =
        Controller::new(ControllerConfig { a0: a0.unwrap(), b0: b0.unwrap(), ..ControllerConfig::paper() }).unwrap();
    ctrl.set_mode(Mode::Mpc);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut u = [0.0; 2];
    ctrl.input(&x, &mut rng, &mut u).unwrap();
    let d = *ctrl.last_decision().unwrap();
    let info = d.solve.expect("the band branch solves");
    assert!(!info.status.is_ok(), "this estimate no longer makes the solver fail ({info:?}): pick another");
    assert!(d.fallback && d.mode == Mode::Deadbeat && !d.shortcut, "{d:?}");
    assert_eq!((ctrl.stats().solver_failures, ctrl.stats().switches, ctrl.stats().mpc_decisions), (1, 1, 0));
    // The applied law is π_DB of the estimate, plus excitation.
    let mut pi = [0.0; 2];
    ctrl.problem().deadbeat().input(&x, &mut pi).unwrap();
    assert!(ctrl.lifted_input().iter().zip(&pi).all(|(ub, p)| (ub - p).abs() <= 3.0 + 1e-12));
    assert!(norm_inf(&u) <= U_MAX);
}

/// `+=` adds every counter (a missing field would stay 0 here).
#[test]
fn controller_stats_add_every_counter() {
    let s = ControllerStats {
        steps: 1,
        decisions: 2,
        mpc_decisions: 3,
        switches: 4,
        solves: 5,
        solver_iterations: 6,
        solver_failures: 7,
        shortcut_skips: 8,
    };
    let mut total = ControllerStats::default();
    total += &s;
    assert_eq!(total, s);
}

#[test]
fn a_forced_mode_holds_at_every_decision_and_keeps_the_input_bound() {
    let plant = paper_plant();
    let config = config_for(&plant, 1);
    for forced in [Mode::Mpc, Mode::Deadbeat] {
        let mut ctrl = Controller::new(config.clone()).unwrap();
        ctrl.force_mode(Some(forced));
        ctrl.reset();
        assert_eq!(ctrl.forced_mode(), Some(forced), "kept across reset");
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let (records, _) = run(&mut ctrl, &plant, 1.0, &[20.0, -20.0], 600, &mut rng);
        assert_in_box(&records, U_MAX);
        let stats = *ctrl.stats();
        for d in records.iter().filter_map(|r| r.decision) {
            let expected = if d.fallback { Mode::Deadbeat } else { forced };
            assert_eq!(d.mode, expected, "{d:?}");
            assert!(!d.shortcut);
        }
        match forced {
            Mode::Mpc => {
                assert_eq!(stats.solves, 600);
                assert_eq!(stats.mpc_decisions, 600 - stats.solver_failures);
            }
            Mode::Deadbeat => assert_eq!((stats.solves, stats.mpc_decisions), (0, 0)),
        }
    }
    // Released, the controller follows eq:switch again: the same run as a fresh one.
    let mut released = Controller::new(config.clone()).unwrap();
    released.force_mode(Some(Mode::Mpc));
    released.force_mode(None);
    let mut fresh = Controller::new(config).unwrap();
    let (a, _) = run(&mut released, &plant, 1.0, &[20.0, -20.0], 300, &mut ChaCha8Rng::seed_from_u64(6));
    let (b, _) = run(&mut fresh, &plant, 1.0, &[20.0, -20.0], 300, &mut ChaCha8Rng::seed_from_u64(6));
    assert!(a.iter().zip(&b).all(|(p, q)| p.u == q.u));
}
