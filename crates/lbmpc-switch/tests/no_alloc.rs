//! After its first step, one step of Algorithm 1 — the decision (model
//! refresh, Y_DB, the switch), the MPC solve, the excitation, the RLS
//! update — allocates nothing: counted with an instrumented global
//! allocator over hundreds of closed-loop steps, for κ = 1 (the paper's
//! system, deadbeat gain by the closed form) and κ = 3 (a 3-state rotation
//! driven by one input, gain by the SVD).
//!
//! This file is a test binary of its own because the allocator is global,
//! and it runs without the libtest harness (`harness = false` in
//! Cargo.toml): the counters are process-wide, and under the harness the
//! test runs on a thread of its own while the main thread waits for its
//! result on a channel, whose first wait allocates — at a moment that races
//! with the counted window (seen as a flaky "2 allocations" with
//! `--test-threads=1`). Here `main` is the only thread, so whatever is counted
//! is the controller's.

use std::alloc::System;

use faer::Mat;
use lbmpc_plant::{LinearPlant, Noise, NoiseModel, mat_from_rows};
use lbmpc_switch::{Controller, ControllerConfig};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use stats_alloc::{INSTRUMENTED_SYSTEM, Region, StatsAlloc};

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

/// Runs `warmup` steps, then counts the allocations of `steps` more; returns
/// (allocations + reallocations, the controller) for the caller's checks.
fn count_allocations(
    mut controller: Controller,
    plant: &LinearPlant,
    noise: &NoiseModel,
    x0: &[f64],
    warmup: usize,
    steps: usize,
) -> (usize, Controller) {
    let (n, m) = (plant.n(), plant.m());
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (mut x, mut x_next, mut u, mut w) = (x0.to_vec(), vec![0.0; n], vec![0.0; m], vec![0.0; n]);
    let mut step = |controller: &mut Controller, x: &mut Vec<f64>| {
        controller.input(x, &mut rng, &mut u).unwrap();
        noise.sample(&mut rng, &mut w);
        plant.step(x, &u, &w, &mut x_next).unwrap();
        controller.observe(&x_next).unwrap();
        std::mem::swap(x, &mut x_next);
    };
    for _ in 0..warmup {
        step(&mut controller, &mut x);
    }
    let region = Region::new(GLOBAL);
    for _ in 0..steps {
        step(&mut controller, &mut x);
    }
    let change = region.change();
    (change.allocations + change.reallocations, controller)
}

/// Both cases, one after the other; a failed check panics, which exits
/// non-zero and fails `cargo test`. The last line has libtest's form, so
/// `cargo xtask test` counts this binary like the others.
fn main() {
    kappa_1();
    kappa_3();
    println!("test result: ok. 1 passed; 0 failed; 0 ignored (a_closed_loop_step_allocates_nothing: κ = 1 and κ = 3)");
}

/// The paper's system (n = m = 2, κ = 1: the deadbeat gain by the closed form).
fn kappa_1() {
    let c = std::f64::consts::FRAC_1_SQRT_2;
    let a = mat_from_rows("A", &[vec![c, c], vec![-c, c]]).unwrap();
    let b = mat_from_rows("B", &[vec![1.0, 0.2], vec![-0.3, 1.0]]).unwrap();
    let plant = LinearPlant::new(a, b).unwrap();
    let noise = NoiseModel::gaussian(vec![1.0, 1.0]).unwrap();
    let controller = Controller::new(ControllerConfig::paper()).unwrap();
    let (allocations, controller) = count_allocations(controller, &plant, &noise, &[20.0, -20.0], 1, 600);
    let stats = controller.stats();
    // The window must exercise every part of a step: decisions in both
    // modes, solves, and at least one exact RLS refactorization (every 256).
    assert!(stats.solves > 50 && stats.mpc_decisions > 50, "{stats:?}");
    assert!(stats.decisions - stats.mpc_decisions > 50, "{stats:?}");
    assert!(controller.rls().samples() > 256);
    assert_eq!(allocations, 0, "κ = 1: {allocations} allocations in 600 steps ({stats:?})");
}

/// A 3-state rotation driven by one input (κ = 3: the deadbeat gain by the SVD).
fn kappa_3() {
    // x⁺ = P x + e₃ u with P the cyclic permutation: reachable in κ = 3.
    let a = mat_from_rows("A", &[vec![0.0, 0.0, 1.0], vec![1.0, 0.0, 0.0], vec![0.0, 1.0, 0.0]]).unwrap();
    let b = mat_from_rows("B", &[vec![0.0], vec![0.0], vec![1.0]]).unwrap();
    let plant = LinearPlant::new(a.clone(), b.clone()).unwrap();
    let noise = NoiseModel::gaussian(vec![0.3; 3]).unwrap();
    let config = ControllerConfig {
        kappa: 3,
        r: Mat::from_fn(3, 3, |i, j| if i == j { 0.1 } else { 0.0 }),
        a0: Mat::identity(3, 3),
        b0: Mat::zeros(3, 1),
        ..ControllerConfig::paper()
    };
    let controller = Controller::new(config).unwrap();
    let (allocations, controller) = count_allocations(controller, &plant, &noise, &[2.0, -2.0, 1.0], 1, 900);
    let stats = controller.stats();
    assert!(stats.solves > 20 && stats.mpc_decisions > 20, "{stats:?}");
    assert!(stats.decisions - stats.mpc_decisions > 20, "{stats:?}");
    assert!(controller.rls().samples() > 256);
    assert_eq!(allocations, 0, "κ = 3: {allocations} allocations in 900 steps ({stats:?})");
}
