//! Random systems satisfying Assumption 2 with N > 1 + γ², shared by the
//! property tests of the paper's lemmas.
#![allow(dead_code)] // each test file uses a different part

use faer::Mat;
use lbmpc_bounds::{Constants, TheoremInputs};
use lbmpc_deadbeat::DeadbeatLaw;
use lbmpc_mpc::{MpcCost, MpcProblem};
use lbmpc_plant::matrix::norm2;
use lbmpc_plant::{Lifted, NoiseModel, reachability_index};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The relative round-off allowance of the checks (the same as
/// `lbmpc_bounds::ROUND_OFF_RTOL`).
pub const RTOL: f64 = 1e-9;

/// A random system and the objects the lemmas talk about (true model).
pub struct Case {
    pub inputs: TheoremInputs,
    pub constants: Constants,
    pub lifted: Lifted,
    pub law: DeadbeatLaw,
    pub problem: MpcProblem,
    pub seed: u64,
}

fn gaussian(rng: &mut ChaCha8Rng, rows: usize, cols: usize) -> Mat<f64> {
    Mat::from_fn(rows, cols, |_, _| StandardNormal.sample(rng))
}

/// A random orthogonal n×n matrix (the U factor of a Gaussian matrix).
fn orthogonal(rng: &mut ChaCha8Rng, n: usize) -> Mat<f64> {
    let g = gaussian(rng, n, n);
    g.thin_svd().expect("svd of a finite matrix").U().to_owned()
}

/// A random system with ‖A‖₂ ≤ 1 (singular values uniform in [0, 1], one of
/// them pinned to 1 or to 0 a quarter of the time each), B Gaussian, κ the
/// reachability index, Q ∈ [e⁻¹, e], R = W diag(d) Wᵀ with d ∈ [1e-3, 1],
/// u_max − C chosen so that p ∈ [1e-3, 0.8] (log-uniform), and N = ⌊1 + γ²⌋ + 1 + `extra`.
///
/// `None` if (A, B) is not controllable or N would exceed 40.
pub fn random_case(seed: u64, n: usize, m: usize, extra: usize) -> Option<Case> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (u, v) = (orthogonal(&mut rng, n), orthogonal(&mut rng, n));
    let mut s: Vec<f64> = (0..n).map(|_| rng.random::<f64>()).collect();
    match rng.random_range(0..4) {
        0 => s[0] = 1.0,
        1 => s[n - 1] = 0.0,
        _ => {}
    }
    let a = Mat::from_fn(n, n, |i, j| (0..n).map(|k| u[(i, k)] * s[k] * v[(j, k)]).sum());
    let b = gaussian(&mut rng, n, m);
    let kappa = reachability_index(a.as_ref(), b.as_ref()).ok()??;
    let km = kappa * m;
    let w = orthogonal(&mut rng, km);
    let d: Vec<f64> = (0..km).map(|_| (rng.random::<f64>() * 1e-3f64.ln()).exp()).collect();
    let r = Mat::from_fn(km, km, |i, j| {
        let v: f64 = (0..km).map(|k| w[(i, k)] * d[k] * w[(j, k)]).sum();
        if i <= j { v } else { (0..km).map(|k| w[(j, k)] * d[k] * w[(i, k)]).sum() }
    });
    let q = (2.0 * rng.random::<f64>() - 1.0).exp();
    let c = 0.5 + 2.5 * rng.random::<f64>();
    let lifted = Lifted::new(a.as_ref(), b.as_ref(), kappa).ok()?;
    let sigma_min = lbmpc_plant::matrix::sigma_min(lifted.r_b());
    let p_target = (rng.random::<f64>() * (0.8f64.ln() - 1e-3f64.ln()) + 1e-3f64.ln()).exp();
    let radius = -p_target.ln() / sigma_min;
    let mut inputs = TheoremInputs {
        a,
        b,
        kappa,
        u_max: c + radius,
        c,
        q,
        r,
        horizon: 2,
        c_mpc: 200.0,
        c_db: 100.0,
        c3: 50.0,
        noise: NoiseModel::gaussian(vec![1.0; n]).ok()?,
        xi: None,
    };
    let gamma = Constants::new(&inputs).ok()?.gamma;
    // In f64 first: γ can be huge (a nearly uncontrollable B), and the cast
    // would saturate and overflow the sum.
    let horizon = (1.0 + gamma * gamma).floor() + 1.0 + extra as f64;
    if horizon.is_nan() || horizon > 40.0 {
        return None;
    }
    let horizon = horizon as usize;
    inputs.horizon = horizon.max(2);
    let constants = Constants::new(&inputs).ok()?;
    assert!(constants.horizon_lemma().holds, "N = {horizon}, gamma = {gamma}");
    let law = DeadbeatLaw::new(&lifted, inputs.u_max - inputs.c).ok()?;
    let cost = MpcCost::builder(inputs.r.clone())
        .q(inputs.q)
        .horizon(inputs.horizon)
        .bound(inputs.u_max - inputs.c)
        .build()
        .ok()?;
    let problem = MpcProblem::from_lifted(&lifted, cost).ok()?;
    Some(Case { inputs, constants, lifted, law, problem, seed })
}

/// A state of norm `scale` in a random direction drawn from `seed`.
pub fn state(seed: u64, n: usize, scale: f64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5DEE_CE66);
    let v: Vec<f64> = (0..n).map(|_| StandardNormal.sample(&mut rng)).collect();
    let norm = norm2(&v);
    v.into_iter().map(|x| x * scale / norm).collect()
}

/// The scales of the property tests, |x| ≪ 1 to |x| ≫ 1 (σ overflows f64 beyond ≈ 354).
pub const SCALES: [f64; 8] = [0.01, 0.1, 1.0, 3.0, 10.0, 30.0, 100.0, 1000.0];

impl Case {
    pub fn n(&self) -> usize {
        self.inputs.n()
    }

    pub fn input_dim(&self) -> usize {
        self.inputs.kappa * self.inputs.m()
    }

    /// One noiseless lifted step A^κ x + R* u.
    pub fn step(&self, x: &[f64], u: &[f64]) -> Vec<f64> {
        let mut next = vec![0.0; self.n()];
        let w = vec![0.0; self.inputs.kappa * self.n()];
        self.lifted.step_unchecked(x, u, &w, &mut next);
        next
    }

    /// g_sat(x) = A^κ x + R* π_DB(x, θ*).
    pub fn g_sat(&self, x: &[f64]) -> Vec<f64> {
        let mut u = vec![0.0; self.input_dim()];
        self.law.input_unchecked(x, &mut u);
        self.step(x, &u)
    }

    /// −1 + γ²/(N − 1), the decrease bound in units of Qσ(x).
    pub fn decrease_bound(&self) -> f64 {
        let g = self.constants.gamma;
        -1.0 + g * g / (self.inputs.horizon as f64 - 1.0)
    }

    pub fn describe(&self) -> String {
        format!(
            "seed {} n {} m {} kappa {} N {} gamma {:.6} p {:.6} A {:?} B {:?}",
            self.seed,
            self.n(),
            self.inputs.m(),
            self.inputs.kappa,
            self.inputs.horizon,
            self.constants.gamma,
            self.constants.p,
            lbmpc_plant::mat_to_rows(self.inputs.a.as_ref()),
            lbmpc_plant::mat_to_rows(self.inputs.b.as_ref())
        )
    }
}

/// ln(e^r − 1), −∞ at r = 0, no overflow.
pub fn ln_expm1(r: f64) -> f64 {
    if r > 30.0 { r + (-(-r).exp()).ln_1p() } else { r.exp_m1().ln() }
}
