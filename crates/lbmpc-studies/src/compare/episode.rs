//! One episode of one controller on common random numbers, recorded on the
//! time grid.

use std::time::Instant;

use faer::Mat;
use lbmpc_mpc::ln_sigma;
use lbmpc_plant::matrix::{norm_inf, norm2};
use lbmpc_plant::{Noise, Policy, PolicyStats};
use serde::Serialize;

use super::signed::ln_add_exp;
use lbmpc_sim::Experiment;
use lbmpc_sim::compare_config::{CompareSettings, ControllerKind};
use lbmpc_sim::{ErrorNorm, Stream, episode_rng};
use lbmpc_sim::{Result, SimError};

/// The recorded times: every k-th t with k = ⌈(T+1)/points⌉, and always T.
pub fn time_grid(steps: usize, points: usize) -> Vec<usize> {
    let stride = (steps + 1).div_ceil(points.max(2)).max(1);
    let mut ts: Vec<usize> = (0..=steps).step_by(stride).collect();
    if ts.last() != Some(&steps) {
        ts.push(steps);
    }
    ts
}

/// The per-episode numbers of one controller (`compare.json`, `episodes`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ControllerEpisode {
    /// |x_T| (∞ if the state overflowed).
    pub final_state_norm: f64,
    /// The mean of |x_t| over t = ⌊T/2⌋, …, T (as `lbmpc run`).
    pub mean_state_norm_second_half: f64,
    /// ‖θ̂_T − θ*‖₂ (NaN, i.e. null, for the controllers that know the model).
    pub final_estimation_error: f64,
    /// The fraction of the T inputs computed by an MPC law.
    pub mpc_fraction: f64,
    /// Mode switches.
    pub switches: usize,
    /// max_t ‖u_t‖∞ (≤ u_max).
    pub max_abs_input: f64,
    /// The fraction of steps whose nominal input was cut by the constraint.
    pub saturated_fraction: f64,
    /// Σ_{t<T} x_t'Q_lqr x_t + u_t'R u_t.
    pub total_cost: f64,
    /// ln Σ_{t<T} ℓ(x_t, u_t), ℓ = Qσ(x) + uᵀRu (log form: ℓ overflows f64 for |x| ≳ 354).
    pub ln_total_ell: f64,
    /// The first t with |x_t| above the divergence threshold, if any.
    pub divergence_time: Option<usize>,
    /// The step at which the run had to stop (a non-finite state, or data
    /// the estimator cannot absorb); the rest of the episode counts as
    /// diverged with infinite state and cost.
    pub stopped_at: Option<usize>,
    /// The controller's counters.
    pub stats: PolicyStats,
    /// Wall-clock seconds of this controller's episode.
    pub wall_s: f64,
}

/// One controller's episode: the grid series and the summary numbers.
#[derive(Debug, Clone)]
pub struct Record {
    /// |x_t| on the grid.
    pub x_norm: Vec<f64>,
    /// ‖θ̂_t − θ*‖₂ on the grid (NaN for the oracles).
    pub est_err: Vec<f64>,
    /// Σ_{s<t} c_s on the grid (quadratic stage cost).
    pub cum_cost: Vec<f64>,
    /// ln Σ_{s<t} ℓ_s on the grid (−∞ at t = 0).
    pub ln_cum_ell: Vec<f64>,
    /// The summary numbers.
    pub summary: ControllerEpisode,
}

/// x'Mx for a symmetric n×n M.
fn quad(m: &Mat<f64>, x: &[f64]) -> f64 {
    let mut s = 0.0;
    for (j, &xj) in x.iter().enumerate() {
        for (i, &xi) in x.iter().enumerate() {
            s += xi * m[(i, j)] * xj;
        }
    }
    s
}

/// Runs `policy` (fresh or reset) for episode `episode` of `exp`: the plant
/// noise from the episode's [`Stream::Noise`] and the excitation from its
/// [`Stream::Excitation`], each a fresh stream, so every controller of the
/// episode sees the same w_t and the same excitation draws.
pub fn run_controller(
    exp: &Experiment,
    settings: &CompareSettings,
    kind: ControllerKind,
    policy: &mut dyn Policy,
    episode: usize,
    grid: &[usize],
) -> Result<Record> {
    let start = Instant::now();
    let (n, m, steps) = (exp.n(), exp.m(), exp.run.steps);
    let mut noise_rng = episode_rng(exp.run.seed, episode, Stream::Noise);
    let mut excitation_rng = episode_rng(exp.run.seed, episode, Stream::Excitation);
    let theta = exp.plant.theta();
    let mut err_norm = ErrorNorm::new(n, n + m);
    let (q_lqr, r_lqr) = (&settings.lqr.q, &settings.lqr.r);
    let ln_q = exp.controller.q.ln();
    let g = grid.len();
    let mut rec = Record {
        x_norm: Vec::with_capacity(g),
        est_err: Vec::with_capacity(g),
        cum_cost: Vec::with_capacity(g),
        ln_cum_ell: Vec::with_capacity(g),
        summary: ControllerEpisode {
            final_state_norm: f64::INFINITY,
            mean_state_norm_second_half: f64::INFINITY,
            final_estimation_error: f64::NAN,
            mpc_fraction: 0.0,
            switches: 0,
            max_abs_input: 0.0,
            saturated_fraction: 0.0,
            total_cost: f64::INFINITY,
            ln_total_ell: f64::INFINITY,
            divergence_time: None,
            stopped_at: None,
            stats: PolicyStats::default(),
            wall_s: 0.0,
        },
    };
    let fail = |e: lbmpc_plant::PolicyError| SimError::Run { file: exp.file.clone(), episode, message: e.to_string() };
    let mut x = exp.run.x0.clone();
    let (mut x_next, mut u, mut w) = (vec![0.0; n], vec![0.0; m], vec![0.0; n]);
    let (mut cum_cost, mut ln_cum_ell) = (0.0_f64, f64::NEG_INFINITY);
    let mut second_half = 0.0_f64;
    let mut next = 0usize;
    let s = &mut rec.summary;
    for t in 0..=steps {
        let x_norm = norm2(&x);
        if t >= steps / 2 {
            second_half += x_norm;
        }
        // A NaN norm (impossible for finite states) counts as diverged.
        if s.divergence_time.is_none() && (x_norm.is_nan() || x_norm > settings.divergence) {
            s.divergence_time = Some(t);
        }
        let err = match policy.theta_hat() {
            Some(theta_hat) if next < g && grid[next] == t || t == steps => err_norm.of(theta_hat, theta.as_ref()),
            _ => f64::NAN,
        };
        if next < g && grid[next] == t {
            rec.x_norm.push(x_norm);
            rec.est_err.push(err);
            rec.cum_cost.push(cum_cost);
            rec.ln_cum_ell.push(ln_cum_ell);
            next += 1;
        }
        if t == steps {
            s.final_state_norm = x_norm;
            s.final_estimation_error = err;
            s.mean_state_norm_second_half = second_half / (steps - steps / 2 + 1) as f64;
            s.total_cost = cum_cost;
            s.ln_total_ell = ln_cum_ell;
            break;
        }
        policy.input(&x, &mut excitation_rng, &mut u).map_err(fail)?;
        s.max_abs_input = s.max_abs_input.max(norm_inf(&u));
        let uru = quad(r_lqr, &u);
        cum_cost += quad(q_lqr, &x) + uru;
        ln_cum_ell = ln_add_exp(ln_cum_ell, ln_add_exp(ln_q + ln_sigma(&x), uru.ln()));
        exp.noise.sample(&mut noise_rng, &mut w);
        exp.plant.step_unchecked(&x, &u, &w, &mut x_next);
        let absorbed = x_next.iter().all(|v| v.is_finite()) && policy.observe(&x_next).is_ok();
        if !absorbed {
            s.stopped_at = Some(t + 1);
            s.divergence_time.get_or_insert(t + 1);
            for series in [&mut rec.x_norm, &mut rec.cum_cost, &mut rec.ln_cum_ell] {
                series.resize(g, f64::INFINITY);
            }
            rec.est_err.resize(g, f64::NAN);
            break;
        }
        std::mem::swap(&mut x, &mut x_next);
    }
    let stats = policy.stats();
    let done = stats.steps.max(1) as f64;
    s.mpc_fraction = stats.mpc_steps as f64 / steps as f64;
    s.switches = stats.switches;
    s.saturated_fraction = stats.saturated_steps as f64 / done;
    s.stats = stats;
    if kind.knows_model() {
        s.final_estimation_error = f64::NAN;
    }
    s.wall_s = start.elapsed().as_secs_f64();
    Ok(rec)
}
