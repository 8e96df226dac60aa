//! One episode of one controller on common random numbers, recorded on the
//! time grid.

use std::time::Instant;

use faer::{Mat, MatRef};
use lbmpc_mpc::ln_sigma;
use lbmpc_plant::matrix::{norm_inf, norm2};
use lbmpc_plant::{Policy, PolicyStats};
use serde::Serialize;

use super::signed::ln_add_exp;
use lbmpc_sim::ErrorNorm;
use lbmpc_sim::Experiment;
use lbmpc_sim::closed_loop::{Ended, Flow, Recorder, drive};
use lbmpc_sim::compare_config::{CompareSettings, ControllerKind};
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

/// Runs `policy` (fresh or reset) for episode `episode` of `exp` in the
/// closed loop ([`lbmpc_sim::closed_loop`]): the plant noise from the
/// episode's [`Stream::Noise`](lbmpc_sim::Stream::Noise) and the excitation
/// from its [`Stream::Excitation`](lbmpc_sim::Stream::Excitation), each a
/// fresh stream, so every controller of the episode sees the same w_t and
/// the same excitation draws.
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
    let theta = exp.plant.theta();
    let g = grid.len();
    let mut recorder = CompareRecorder {
        settings,
        grid,
        steps,
        theta: theta.as_ref(),
        err_norm: ErrorNorm::new(n, n + m),
        ln_q: exp.controller.q.ln(),
        cum_cost: 0.0,
        ln_cum_ell: f64::NEG_INFINITY,
        second_half: 0.0,
        next: 0,
        rec: Record {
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
        },
    };
    let ended = drive(&exp.episode_setup(episode), policy, &mut recorder, &|_| {}).map_err(|e| SimError::Run {
        file: exp.file.clone(),
        episode,
        message: e.to_string(),
    })?;
    let mut rec = recorder.rec;
    if let Ended::BrokeDown(t) | Ended::Stopped(t) = ended {
        // The rest of the episode counts as diverged, with infinite state
        // and cost.
        rec.summary.stopped_at = Some(t);
        rec.summary.divergence_time.get_or_insert(t);
        for series in [&mut rec.x_norm, &mut rec.cum_cost, &mut rec.ln_cum_ell] {
            series.resize(g, f64::INFINITY);
        }
        rec.est_err.resize(g, f64::NAN);
    }
    let s = &mut rec.summary;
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

/// What `lbmpc compare` records of one controller's episode: |x_t|,
/// ‖θ̂_t − θ*‖₂ and the cumulative costs on the time grid, and the summary
/// numbers; it never stops the episode (divergence is only noted).
struct CompareRecorder<'a> {
    settings: &'a CompareSettings,
    grid: &'a [usize],
    steps: usize,
    theta: MatRef<'a, f64>,
    err_norm: ErrorNorm,
    /// ln Q of the paper's stage cost.
    ln_q: f64,
    /// Σ_{s<t} c_s.
    cum_cost: f64,
    /// ln Σ_{s<t} ℓ_s.
    ln_cum_ell: f64,
    /// Σ |x_t| over the second half.
    second_half: f64,
    /// The next grid index to record.
    next: usize,
    rec: Record,
}

impl Recorder<dyn Policy + '_> for CompareRecorder<'_> {
    fn state(&mut self, t: usize, x: &[f64], policy: &(dyn Policy + '_)) -> Flow {
        let (grid, steps, g) = (self.grid, self.steps, self.grid.len());
        let x_norm = norm2(x);
        if t >= steps / 2 {
            self.second_half += x_norm;
        }
        let s = &mut self.rec.summary;
        // A NaN norm (impossible for finite states) counts as diverged.
        if s.divergence_time.is_none() && (x_norm.is_nan() || x_norm > self.settings.divergence) {
            s.divergence_time = Some(t);
        }
        let on_grid = self.next < g && grid[self.next] == t;
        let err = match policy.theta_hat() {
            Some(theta_hat) if on_grid || t == steps => self.err_norm.of(theta_hat, self.theta),
            _ => f64::NAN,
        };
        if on_grid {
            self.rec.x_norm.push(x_norm);
            self.rec.est_err.push(err);
            self.rec.cum_cost.push(self.cum_cost);
            self.rec.ln_cum_ell.push(self.ln_cum_ell);
            self.next += 1;
        }
        if t == steps {
            let s = &mut self.rec.summary;
            s.final_state_norm = x_norm;
            s.final_estimation_error = err;
            s.mean_state_norm_second_half = self.second_half / (steps - steps / 2 + 1) as f64;
            s.total_cost = self.cum_cost;
            s.ln_total_ell = self.ln_cum_ell;
        }
        Flow::Continue
    }

    fn input(&mut self, _t: usize, x: &[f64], u: &[f64], _policy: &(dyn Policy + '_)) {
        let s = &mut self.rec.summary;
        s.max_abs_input = s.max_abs_input.max(norm_inf(u));
        let uru = quad(&self.settings.lqr.r, u);
        self.cum_cost += quad(&self.settings.lqr.q, x) + uru;
        self.ln_cum_ell = ln_add_exp(self.ln_cum_ell, ln_add_exp(self.ln_q + ln_sigma(x), uru.ln()));
    }
}
