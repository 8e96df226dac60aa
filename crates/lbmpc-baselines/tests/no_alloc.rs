//! The steps of the learners of the literature between two gain updates
//! allocate nothing: `oracle_lqr` (its gain is computed once), `ts_lqr`
//! between two samples, `gpc` after its exploration (the disturbance
//! history, the forward and backward pass and the OGD step run in buffers
//! of its constructor). `ce_mpc_decaying` allocates exactly what `ce_mpc`
//! allocates (the decaying excitation adds nothing); the block controllers
//! on an estimate are not allocation-free (4 allocations per decision on
//! this system, measured here), unlike Algorithm 1. Counted with an
//! instrumented global allocator over hundreds of closed-loop steps on the
//! paper's system.
//!
//! A test binary of its own, without the libtest harness (`harness = false`
//! in Cargo.toml), for the reason given in lbmpc-switch's `no_alloc` test:
//! the allocator counters are process-wide, so `main` must be the only thread.

use std::alloc::System;

use lbmpc_baselines::{
    BaselineSettings, BlockController, Gpc, GpcGain, GpcSettings, LqrSettings, OracleLqr, TsLqr, TsSettings,
};
use lbmpc_plant::{LinearPlant, Noise, NoiseModel, Policy, mat_from_rows};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use stats_alloc::{INSTRUMENTED_SYSTEM, Region, StatsAlloc};

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

/// Runs `warmup` steps, then returns the allocations and reallocations of
/// `steps` more.
fn count(policy: &mut dyn Policy, plant: &LinearPlant, warmup: usize, steps: usize) -> usize {
    let noise = NoiseModel::gaussian(vec![1.0, 1.0]).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (mut x, mut x_next, mut u, mut w) = (vec![2.0, -2.0], vec![0.0; 2], vec![0.0; 2], vec![0.0; 2]);
    let mut step = |policy: &mut dyn Policy, x: &mut Vec<f64>| {
        policy.input(x, &mut rng, &mut u).unwrap();
        noise.sample(&mut rng, &mut w);
        plant.step(x, &u, &w, &mut x_next).unwrap();
        policy.observe(&x_next).unwrap();
        std::mem::swap(x, &mut x_next);
    };
    for _ in 0..warmup {
        step(policy, &mut x);
    }
    let region = Region::new(GLOBAL);
    for _ in 0..steps {
        step(policy, &mut x);
    }
    let change = region.change();
    change.allocations + change.reallocations
}

fn main() {
    let c = std::f64::consts::FRAC_1_SQRT_2;
    let a = mat_from_rows("A", &[vec![c, c], vec![-c, c]]).unwrap();
    let b = mat_from_rows("B", &[vec![1.0, 0.2], vec![-0.3, 1.0]]).unwrap();
    let plant = LinearPlant::new(a.clone(), b.clone()).unwrap();
    let settings = BaselineSettings::default();
    let lqr = LqrSettings::identity(2, 2);
    let mut cases: Vec<(Box<dyn Policy>, usize, usize)> = vec![
        (Box::new(OracleLqr::new(&settings, &lqr, a.as_ref(), b.as_ref()).unwrap()), 1, 500),
        // Samples at t = 1000, 2000: the window 1001..1999 has none.
        (
            Box::new(TsLqr::new(&settings, &lqr, TsSettings { every: 1000, ..TsSettings::default() }).unwrap()),
            1001,
            998,
        ),
        (Box::new(Gpc::new(&settings, &lqr, GpcSettings { explore: 50, ..GpcSettings::default() }).unwrap()), 60, 500),
        (
            Box::new(
                Gpc::new(
                    &settings,
                    &lqr,
                    GpcSettings { explore: 50, h: 8, gain: GpcGain::CeLqr, ..GpcSettings::default() },
                )
                .unwrap(),
            ),
            60,
            500,
        ),
    ];
    for (policy, warmup, steps) in &mut cases {
        let allocations = count(policy.as_mut(), &plant, *warmup, *steps);
        assert_eq!(allocations, 0, "{}: {allocations} allocations in {steps} steps after {warmup}", policy.name());
    }
    let mut ce_mpc = BlockController::ce_mpc(&settings).unwrap();
    let mut decaying = BlockController::ce_mpc_decaying(&settings, 10, 0.25).unwrap();
    let (ce, dec) = (count(&mut ce_mpc, &plant, 20, 500), count(&mut decaying, &plant, 20, 500));
    assert_eq!(dec, ce, "ce_mpc_decaying allocates {dec} times in 500 steps, ce_mpc {ce}");
    eprintln!("ce_mpc and ce_mpc_decaying: {ce} allocations in 500 steps");
    println!(
        "test result: ok. 1 passed; 0 failed; 0 ignored (the learners' steps allocate nothing: oracle_lqr, ts_lqr, gpc ×2; ce_mpc_decaying as ce_mpc)"
    );
}
