//! The comparison runner: episodes in parallel, every controller of an
//! episode on the same random numbers, statistics folded in episode order.

use std::time::Instant;

use lbmpc_plant::{Assumption2Report, PolicyStats, assumption2};
use lbmpc_sim::progress::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;

use super::build::build_policy;
use super::episode::{ControllerEpisode, Record, run_controller, time_grid};
use super::signed::{SignedLog, quantile_sorted_log};
use lbmpc_sim::Experiment;
use lbmpc_sim::compare_config::{CompareSettings, ControllerKind};
use lbmpc_sim::quantile_sorted;
use lbmpc_sim::{Result, SimError};

/// How to run a comparison (none of this changes the results).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CompareOptions {
    /// Worker threads (default: the available parallelism).
    pub threads: Option<usize>,
    /// Show a progress bar on stderr.
    pub progress: bool,
}

/// Mean and 5 / 50 / 95 % quantiles across episodes (type-7 interpolation,
/// as `ensemble.csv`), per recorded time.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Bands {
    /// Mean.
    pub mean: Vec<f64>,
    /// 5 % quantile.
    pub q05: Vec<f64>,
    /// Median.
    pub q50: Vec<f64>,
    /// 95 % quantile.
    pub q95: Vec<f64>,
}

/// The statistics of one number across episodes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    /// Mean.
    pub mean: f64,
    /// 5 % quantile.
    pub q05: f64,
    /// Median.
    pub q50: f64,
    /// 95 % quantile.
    pub q95: f64,
}

impl Spread {
    /// The spread of `values` (reordered in place; NaNs sort last).
    pub fn of(values: &mut [f64]) -> Self {
        let mean = values.iter().sum::<f64>() / values.len() as f64;
        values.sort_by(f64::total_cmp);
        let q = |p| quantile_sorted(values, p);
        Self { mean, q05: q(0.05), q50: q(0.5), q95: q(0.95) }
    }

    /// The spread of values in log form, reported as slog (see
    /// [`SignedLog::slog`]); the mean is the mean of the values, not of the
    /// logarithms.
    pub fn of_log(values: &mut [SignedLog]) -> Self {
        let sum = values.iter().fold(SignedLog::ZERO, |acc, v| acc + *v);
        let mean = sum.scale(1.0 / values.len() as f64).slog();
        values.sort_by(SignedLog::total_cmp);
        let q = |p| quantile_sorted_log(values, p).slog();
        Self { mean, q05: q(0.05), q50: q(0.5), q95: q(0.95) }
    }
}

impl Bands {
    fn push(&mut self, s: Spread) {
        self.mean.push(s.mean);
        self.q05.push(s.q05);
        self.q50.push(s.q50);
        self.q95.push(s.q95);
    }
}

/// The time series of one controller on the grid.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CompareSeries {
    /// |x_t|.
    pub x_norm: Bands,
    /// ‖θ̂_t − θ*‖₂ (all NaN for the oracles).
    pub est_err: Bands,
    /// Cumulative quadratic cost Σ_{s<t} c_s.
    pub cost: Bands,
    /// Regret R_t = Σ_{s<t} (c_s − c_s^oracle).
    pub regret: Bands,
    /// slog of the cumulative paper cost Σ_{s<t} ℓ_s.
    pub ell_slog: Bands,
    /// slog of the regret in ℓ, Σ_{s<t} (ℓ_s − ℓ_s^oracle).
    pub regret_ell_slog: Bands,
}

/// Everything reported about one controller.
#[derive(Debug, Clone)]
pub struct ControllerReport {
    /// Which controller.
    pub kind: ControllerKind,
    /// Per-episode numbers, in episode order.
    pub episodes: Vec<ControllerEpisode>,
    /// Final regret R_T per episode (quadratic cost).
    pub regret: Vec<f64>,
    /// Final regret in ℓ per episode, in log form.
    pub regret_ell: Vec<SignedLog>,
    /// The grid series.
    pub series: CompareSeries,
    /// Counters summed over episodes.
    pub stats: PolicyStats,
    /// Episodes in which |x_t| exceeded the divergence threshold.
    pub diverged: usize,
    /// Slope of ln(mean ‖θ̂_t − θ*‖) against ln t over t ≥ T/10 (learners only).
    pub est_err_slope: Option<f64>,
    /// Wall-clock seconds of this controller summed over episodes.
    pub wall_s: f64,
}

/// A finished comparison.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// The recorded times.
    pub grid: Vec<usize>,
    /// The reported controllers, in report order.
    pub controllers: Vec<ControllerReport>,
    /// Assumption 2 for the true (A, B, κ).
    pub assumption2: Assumption2Report,
    /// Steps per episode T.
    pub steps: usize,
    /// Episodes.
    pub episodes: usize,
    /// Wall-clock seconds of all episodes.
    pub wall_s: f64,
    /// Threads used.
    pub threads: usize,
}

/// Per-controller accumulators, filled in episode order.
struct Acc {
    kind: ControllerKind,
    /// Per grid time, one value per episode so far.
    x_norm: Vec<Vec<f64>>,
    est_err: Vec<Vec<f64>>,
    cost: Vec<Vec<f64>>,
    regret: Vec<Vec<f64>>,
    ell: Vec<Vec<SignedLog>>,
    regret_ell: Vec<Vec<SignedLog>>,
    episodes: Vec<ControllerEpisode>,
}

impl Acc {
    fn new(kind: ControllerKind, g: usize) -> Self {
        let v = || vec![Vec::new(); g];
        Self {
            kind,
            x_norm: v(),
            est_err: v(),
            cost: v(),
            regret: v(),
            ell: vec![Vec::new(); g],
            regret_ell: vec![Vec::new(); g],
            episodes: Vec::new(),
        }
    }

    /// Adds one episode of this controller, with the oracle's record of the
    /// same episode for the regrets.
    fn push(&mut self, rec: &Record, oracle: &Record) {
        for i in 0..rec.x_norm.len() {
            self.x_norm[i].push(rec.x_norm[i]);
            self.est_err[i].push(rec.est_err[i]);
            self.cost[i].push(rec.cum_cost[i]);
            self.regret[i].push(rec.cum_cost[i] - oracle.cum_cost[i]);
            let ell = SignedLog::from_ln(rec.ln_cum_ell[i]);
            self.ell[i].push(ell);
            self.regret_ell[i].push(ell - SignedLog::from_ln(oracle.ln_cum_ell[i]));
        }
        self.episodes.push(rec.summary);
    }

    fn finish(mut self, grid: &[usize], steps: usize) -> ControllerReport {
        // The final values per episode, in episode order, before the sorts below.
        let last = grid.len() - 1;
        let regret = self.regret[last].clone();
        let regret_ell = self.regret_ell[last].clone();
        let mut series = CompareSeries::default();
        for i in 0..grid.len() {
            series.x_norm.push(Spread::of(&mut self.x_norm[i]));
            series.est_err.push(Spread::of(&mut self.est_err[i]));
            series.cost.push(Spread::of(&mut self.cost[i]));
            series.regret.push(Spread::of(&mut self.regret[i]));
            series.ell_slog.push(Spread::of_log(&mut self.ell[i]));
            series.regret_ell_slog.push(Spread::of_log(&mut self.regret_ell[i]));
        }
        let stats = self.episodes.iter().fold(PolicyStats::default(), |mut a, e| {
            a += &e.stats;
            a
        });
        let diverged = self.episodes.iter().filter(|e| e.divergence_time.is_some()).count();
        let est_err_slope = if self.kind.knows_model() { None } else { fit_slope(grid, &series.est_err.mean, steps) };
        ControllerReport {
            kind: self.kind,
            wall_s: self.episodes.iter().map(|e| e.wall_s).sum(),
            regret,
            regret_ell,
            episodes: self.episodes,
            series,
            stats,
            diverged,
            est_err_slope,
        }
    }
}

/// Least-squares slope of ln y against ln t over the grid times t ≥ max(T/10, 1)
/// with finite y > 0; `None` with fewer than 2 such points.
pub fn fit_slope(grid: &[usize], y: &[f64], steps: usize) -> Option<f64> {
    let from = (steps / 10).max(1);
    let pts: Vec<(f64, f64)> = grid
        .iter()
        .zip(y)
        .filter(|&(&t, &v)| t >= from && v.is_finite() && v > 0.0)
        .map(|(&t, &v)| ((t as f64).ln(), v.ln()))
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let k = pts.len() as f64;
    let (mx, my) = pts.iter().fold((0.0, 0.0), |(a, b), (x, y)| (a + x / k, b + y / k));
    let (sxy, sxx) = pts.iter().fold((0.0, 0.0), |(a, b), (x, y)| (a + (x - mx) * (y - my), b + (x - mx) * (x - mx)));
    (sxx > 0.0).then(|| sxy / sxx)
}

/// All controllers of one episode, oracle first (see [`CompareSettings::run_order`]).
pub fn run_episode_all(
    exp: &Experiment,
    settings: &CompareSettings,
    episode: usize,
    grid: &[usize],
) -> Result<Vec<(ControllerKind, Record)>> {
    settings
        .run_order()
        .into_iter()
        .map(|kind| {
            let mut policy = build_policy(exp, settings, kind)?;
            Ok((kind, run_controller(exp, settings, kind, policy.as_mut(), episode, grid)?))
        })
        .collect()
}

fn progress_bar(total: u64, enabled: bool) -> ProgressBar {
    let target = if enabled { ProgressDrawTarget::stderr() } else { ProgressDrawTarget::hidden() };
    let bar = ProgressBar::with_draw_target(Some(total), target);
    if let Ok(style) = ProgressStyle::with_template("{bar:40} {percent:>3}% {pos}/{len} episodes, ETA {eta}") {
        bar.set_style(style);
    }
    bar
}

/// Runs the comparison of `exp` with `settings`.
///
/// Episodes run in parallel in chunks of a few per thread; each chunk's
/// records are folded into the statistics in episode order, so the result is
/// identical for any thread count. Memory: the per-episode values at the
/// recorded times (episodes × controllers × points × 6 numbers), independent
/// of T; no trace is kept.
pub fn run_compare(exp: &Experiment, settings: &CompareSettings, options: &CompareOptions) -> Result<Comparison> {
    let bar = progress_bar(exp.run.episodes as u64, options.progress);
    let cmp = run_compare_reporting(exp, settings, options.threads, &bar);
    bar.finish_and_clear();
    cmp
}

/// [`run_compare`] advancing the caller's `bar` by one per episode done (a
/// study of several comparisons shows one bar for all of them).
pub fn run_compare_reporting(
    exp: &Experiment,
    settings: &CompareSettings,
    threads: Option<usize>,
    bar: &ProgressBar,
) -> Result<Comparison> {
    let (pool, threads) = lbmpc_sim::thread_pool(threads)?;
    let assumption2 = assumption2(exp.plant.a(), exp.plant.b(), exp.controller.kappa)
        .map_err(|e| SimError::config_key(&exp.file, "system", e.to_string()))?;
    let (episodes, steps) = (exp.run.episodes, exp.run.steps);
    let grid = time_grid(steps, settings.points);
    let order = settings.run_order();
    let mut accs: Vec<Acc> = order.iter().map(|&k| Acc::new(k, grid.len())).collect();
    let start = Instant::now();
    let chunk = 4 * threads;
    for first in (0..episodes).step_by(chunk) {
        let ids: Vec<usize> = (first..(first + chunk).min(episodes)).collect();
        let done: Vec<Result<Vec<(ControllerKind, Record)>>> = pool.install(|| {
            ids.par_iter()
                .map(|&e| {
                    let r = run_episode_all(exp, settings, e, &grid);
                    bar.inc(1);
                    r
                })
                .collect()
        });
        for records in done {
            let records = records?;
            let oracle = &records[0].1;
            for (acc, (_, rec)) in accs.iter_mut().zip(&records) {
                acc.push(rec, oracle);
            }
        }
    }
    let wall_s = start.elapsed().as_secs_f64();
    let mut reports: Vec<ControllerReport> =
        accs.into_iter().filter(|a| settings.controllers.contains(&a.kind)).map(|a| a.finish(&grid, steps)).collect();
    reports.sort_by_key(|r| r.kind);
    Ok(Comparison { grid, controllers: reports, assumption2, steps, episodes, wall_s, threads })
}

/// The sizes of a comparison that its memory depends on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CompareSize {
    /// Episodes E.
    pub episodes: usize,
    /// Steps T.
    pub steps: usize,
    /// `[compare] points`.
    pub points: usize,
    /// The controllers run per episode ([`CompareSettings::run_order`]).
    pub controllers: usize,
    /// The values of `[compare] c_sweep` (0 without it).
    pub c_values: usize,
    /// Worker threads.
    pub threads: usize,
}

/// The peak memory of [`run_compare`] and then [`run_c_sweep`](super::run_c_sweep), bytes: the
/// per-episode values at the recorded times while a comparison runs (four
/// numbers and two log values per controller, time and episode, twice
/// for the growth of their vectors), the records of the episodes in
/// flight (4 per thread), and the finished comparisons kept for the
/// outputs (the main one and one per C value).
pub fn compare_memory(s: &CompareSize) -> u64 {
    let g = time_grid(s.steps, s.points).len() as u64;
    let (e, c) = (s.episodes as u64, s.controllers as u64);
    let per_value = 4 * 8 + 2 * std::mem::size_of::<SignedLog>() as u64;
    let episode = std::mem::size_of::<ControllerEpisode>() as u64;
    let accumulators = (2 * per_value * g).saturating_add(episode).saturating_mul(c).saturating_mul(e);
    let in_flight = (4 * s.threads as u64).saturating_mul(c).saturating_mul(4 * 8 * g + episode);
    let finished = (episode + 8 + std::mem::size_of::<SignedLog>() as u64)
        .saturating_mul(e)
        .saturating_add(6 * 4 * 8 * g)
        .saturating_mul(c)
        .saturating_mul(1 + s.c_values as u64);
    lbmpc_sim::resources::BASE_BYTES.saturating_add(accumulators).saturating_add(in_flight).saturating_add(finished)
}

/// Refuses a comparison of `exp` with `settings` on `threads` workers that
/// needs more memory than the machine has, naming the flags (and
/// `compare.points`) that would make it fit.
pub fn check_compare_memory(exp: &Experiment, settings: &CompareSettings, threads: usize) -> Result<()> {
    let size = CompareSize {
        episodes: exp.run.episodes,
        steps: exp.run.steps,
        points: settings.points,
        controllers: settings.run_order().len(),
        c_values: settings.c_sweep.as_ref().map_or(0, Vec::len),
        threads,
    };
    let episodes = |v: u64| compare_memory(&CompareSize { episodes: v as usize, ..size });
    let points = |v: u64| compare_memory(&CompareSize { points: v as usize, ..size });
    let workers = |v: u64| compare_memory(&CompareSize { threads: v as usize, ..size });
    use lbmpc_sim::resources::Knob;
    let knobs = [
        Knob { flag: "--episodes", value: size.episodes as u64, best: 1, need: &episodes },
        Knob { flag: "compare.points", value: size.points as u64, best: 2, need: &points },
        Knob { flag: "--threads", value: threads as u64, best: 1, need: &workers },
    ];
    lbmpc_sim::resources::check_memory("the comparison", compare_memory(&size), &knobs)
}
