//! The ensemble: episodes in parallel (rayon), reduced in episode order so
//! the result does not depend on the number of threads.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use lbmpc_switch::ControllerStats;
use rayon::prelude::*;

use crate::episode::{EpisodeSummary, EpisodeTrace, run_episode};
use crate::error::{Result, SimError};
use crate::experiment::Experiment;

/// How to run an ensemble (none of this changes the results).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RunOptions {
    /// Worker threads (default: the available parallelism).
    pub threads: Option<usize>,
    /// Show a progress bar on stderr (only on a terminal, and only once the
    /// run has taken longer than a second).
    pub progress: bool,
}

/// Mean and 5 / 50 / 95 % quantiles across episodes, per time step.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Band {
    /// Ensemble mean.
    pub mean: Vec<f64>,
    /// 5 % quantile.
    pub q05: Vec<f64>,
    /// Median.
    pub q50: Vec<f64>,
    /// 95 % quantile.
    pub q95: Vec<f64>,
}

/// The ensemble time series, t = 0, …, T.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// |x_t|.
    pub x_norm: Band,
    /// The components x_{t,i}, one band per state component.
    pub x: Vec<Band>,
    /// ‖θ̂_t − θ*‖₂.
    pub est_err: Band,
    /// The fraction of episodes in MPC mode at t.
    pub mpc_fraction: Vec<f64>,
}

/// A finished ensemble.
#[derive(Debug, Clone)]
pub struct Ensemble {
    /// Per-episode numbers, in episode order.
    pub episodes: Vec<EpisodeSummary>,
    /// The controller counters summed over episodes.
    pub stats: ControllerStats,
    /// The time series.
    pub series: Series,
    /// Steps per episode T.
    pub steps: usize,
    /// Wall-clock time of the episodes (not of writing the outputs).
    pub wall_s: f64,
    /// Threads used.
    pub threads: usize,
}

/// The q-quantile of sorted values, linear interpolation between order
/// statistics (Hyndman–Fan type 7, numpy's default).
pub fn quantile_sorted(sorted: &[f64], q: f64) -> f64 {
    match sorted.len() {
        0 => f64::NAN,
        1 => sorted[0],
        len => {
            let h = q * (len - 1) as f64;
            let lo = h.floor() as usize;
            let hi = (lo + 1).min(len - 1);
            sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
        }
    }
}

impl Band {
    fn with_capacity(len: usize) -> Self {
        let v = || Vec::with_capacity(len);
        Self { mean: v(), q05: v(), q50: v(), q95: v() }
    }

    /// Appends the statistics of `values` (one per episode, in episode order;
    /// reordered in place).
    fn push(&mut self, values: &mut [f64]) {
        self.mean.push(values.iter().sum::<f64>() / values.len() as f64);
        values.sort_by(f64::total_cmp);
        self.q05.push(quantile_sorted(values, 0.05));
        self.q50.push(quantile_sorted(values, 0.50));
        self.q95.push(quantile_sorted(values, 0.95));
    }
}

fn reduce(traces: &[EpisodeTrace], steps: usize) -> Series {
    let n = traces.first().map_or(0, |t| t.n);
    let len = steps + 1;
    let mut series = Series {
        x_norm: Band::with_capacity(len),
        x: (0..n).map(|_| Band::with_capacity(len)).collect(),
        est_err: Band::with_capacity(len),
        mpc_fraction: Vec::with_capacity(len),
    };
    let mut column = vec![0.0; traces.len()];
    let mut fill = |f: &dyn Fn(&EpisodeTrace) -> f64, band: &mut Band| {
        for (c, trace) in column.iter_mut().zip(traces) {
            *c = f(trace);
        }
        band.push(&mut column);
    };
    for t in 0..len {
        fill(&|tr| tr.x_norm[t], &mut series.x_norm);
        for (i, band) in series.x.iter_mut().enumerate() {
            fill(&|tr| tr.x[t * n + i], band);
        }
        fill(&|tr| tr.est_err[t], &mut series.est_err);
        let in_mpc = traces.iter().filter(|tr| tr.mpc[t]).count();
        series.mpc_fraction.push(in_mpc as f64 / traces.len() as f64);
    }
    series
}

fn sum_stats(traces: &[EpisodeTrace]) -> ControllerStats {
    traces.iter().fold(ControllerStats::default(), |mut acc, t| {
        let s = &t.stats;
        acc.steps += s.steps;
        acc.decisions += s.decisions;
        acc.mpc_decisions += s.mpc_decisions;
        acc.switches += s.switches;
        acc.solves += s.solves;
        acc.solver_iterations += s.solver_iterations;
        acc.solver_failures += s.solver_failures;
        acc.shortcut_skips += s.shortcut_skips;
        acc
    })
}

/// The progress bar: hidden until the run has taken a second (short runs
/// print nothing), then drawn on stderr, which indicatif hides when stderr
/// is not a terminal.
struct Progress {
    bar: ProgressBar,
    start: Instant,
    shown: AtomicBool,
    enabled: bool,
}

impl Progress {
    fn new(total: u64, enabled: bool) -> Self {
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::hidden());
        if let Ok(style) = ProgressStyle::with_template("{bar:40} {percent:>3}% {pos}/{len} steps, ETA {eta}") {
            bar.set_style(style);
        }
        Self { bar, start: Instant::now(), shown: AtomicBool::new(false), enabled }
    }

    fn inc(&self, steps: usize) {
        if !self.enabled {
            return;
        }
        self.bar.inc(steps as u64);
        if !self.shown.load(Ordering::Relaxed)
            && self.start.elapsed() > Duration::from_secs(1)
            && !self.shown.swap(true, Ordering::Relaxed)
        {
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
        }
    }

    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// A rayon pool of `threads` workers (default: the available parallelism).
pub(crate) fn thread_pool(threads: Option<usize>) -> Result<(rayon::ThreadPool, usize)> {
    let threads = threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())).max(1);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| SimError::Usage {
        option: "--threads".into(),
        reason: format!("cannot start {threads} threads: {e}"),
    })?;
    Ok((pool, threads))
}

/// Runs all episodes of `exp` and reduces them.
pub fn run_ensemble(exp: &Experiment, options: &RunOptions) -> Result<Ensemble> {
    let (pool, threads) = thread_pool(options.threads)?;
    let progress = Progress::new((exp.run.episodes * exp.run.steps) as u64, options.progress);
    let report = |k: usize| progress.inc(k);
    let ens = pool.install(|| ensemble_in_current_pool(exp, threads, &report));
    progress.finish();
    ens
}

/// The ensemble of `exp` on the current rayon pool (of `threads` workers,
/// recorded in [`Ensemble::threads`]); `report` receives the steps done.
/// Sweeps call this from inside their own pool, so the episodes of several
/// combinations share the workers.
pub(crate) fn ensemble_in_current_pool(
    exp: &Experiment,
    threads: usize,
    report: &(dyn Fn(usize) + Sync),
) -> Result<Ensemble> {
    let (episodes, steps) = (exp.run.episodes, exp.run.steps);
    let start = Instant::now();
    let traces: Result<Vec<EpisodeTrace>> =
        (0..episodes).into_par_iter().map(|e| run_episode(exp, e, report)).collect();
    let wall_s = start.elapsed().as_secs_f64();
    let traces = traces?;
    Ok(Ensemble {
        episodes: traces.iter().map(|t| t.summary).collect(),
        stats: sum_stats(&traces),
        series: reduce(&traces, steps),
        steps,
        wall_s,
        threads,
    })
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // order statistics of exact inputs are exact
mod tests {
    use super::*;

    #[test]
    fn quantiles_interpolate_like_numpy() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(quantile_sorted(&v, 0.5), 3.0);
        assert_eq!(quantile_sorted(&v, 0.05), 1.2);
        assert!((quantile_sorted(&v, 0.95) - 4.8).abs() < 1e-15);
        assert_eq!(quantile_sorted(&[7.0], 0.95), 7.0);
        assert!(quantile_sorted(&[], 0.5).is_nan());
    }

    #[test]
    fn a_band_keeps_the_mean_in_episode_order() {
        let mut band = Band::default();
        band.push(&mut [3.0, 1.0, 2.0]);
        assert_eq!((band.mean[0], band.q50[0]), (2.0, 2.0));
    }
}
