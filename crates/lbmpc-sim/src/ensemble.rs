//! The ensemble: episodes in parallel (rayon), in batches of one episode
//! per worker, each batch folded into the streaming statistics of
//! [`crate::aggregate`] in episode order, so the result does not depend on
//! the number of threads and memory does not grow with the episode count.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::progress::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use lbmpc_switch::ControllerStats;
use rayon::prelude::*;

use crate::aggregate::{Aggregator, ChunkSink, Series};
use crate::episode::{EpisodeSummary, EpisodeTrace, record_episode};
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

/// The progress bar: hidden until the run has taken a second (short runs
/// print nothing), then drawn on stderr, which indicatif hides when stderr
/// is not a terminal.
pub(crate) struct Progress {
    bar: ProgressBar,
    start: Instant,
    shown: AtomicBool,
    enabled: bool,
}

impl Progress {
    pub(crate) fn new(total: u64, enabled: bool) -> Self {
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::hidden());
        if let Ok(style) = ProgressStyle::with_template("{bar:40} {percent:>3}% {pos}/{len} steps, ETA {eta}") {
            bar.set_style(style);
        }
        Self { bar, start: Instant::now(), shown: AtomicBool::new(false), enabled }
    }

    pub(crate) fn inc(&self, steps: usize) {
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

    pub(crate) fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// The largest accepted worker-thread count (`--threads`, `threads=` in
/// Python): more threads than this only load a shared machine (docs/spec.md).
pub const MAX_THREADS: usize = crate::limits::THREADS.max as usize;

/// A rayon pool of `threads` workers (default: the available parallelism),
/// with the count it uses. The one place every command builds its pool, so
/// the range 1..=[`MAX_THREADS`] is checked the same way everywhere.
///
/// # Errors
/// [`SimError::Usage`] naming `--threads` for 0 or more than
/// [`MAX_THREADS`], or when the threads cannot be started.
pub fn thread_pool(threads: Option<usize>) -> Result<(rayon::ThreadPool, usize)> {
    if let Some(t) = threads
        && !(1..=MAX_THREADS).contains(&t)
    {
        return Err(SimError::Usage {
            option: "--threads".into(),
            reason: format!("= {t}: must be in 1..={MAX_THREADS}"),
        });
    }
    let threads =
        threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())).clamp(1, MAX_THREADS);
    // The workers inherit the caller's interrupt token (crate::interrupt).
    let token = crate::interrupt::current();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .start_handler(move |_| crate::interrupt::set_current(token.clone()))
        .build()
        .map_err(|e| SimError::Usage {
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

/// [`run_ensemble`], streaming every episode's full trace to `.npy` files in
/// `traces_dir` ([`crate::traces`]) as it is folded in.
pub fn run_ensemble_with_traces(
    exp: &Experiment,
    options: &RunOptions,
    traces_dir: &std::path::Path,
) -> Result<Ensemble> {
    let mut writer = crate::traces::TraceWriter::create(traces_dir, exp.run.episodes, exp.run.steps, exp.n())?;
    let ens = run_ensemble_with_each(exp, options, false, &mut |t| writer.append(t))?;
    writer.finish()?;
    Ok(ens)
}

/// [`run_ensemble`], showing every episode's full trace to `on_trace`, in
/// episode order, before it is dropped (at most one trace per worker is in
/// memory at once); with `inputs`, the traces also hold the inputs
/// ([`EpisodeTrace::u`]). The ensemble is the same either way.
pub fn run_ensemble_with_each(
    exp: &Experiment,
    options: &RunOptions,
    inputs: bool,
    on_trace: &mut (dyn FnMut(&EpisodeTrace) -> Result<()> + Send),
) -> Result<Ensemble> {
    let (pool, threads) = thread_pool(options.threads)?;
    let progress = Progress::new((exp.run.episodes * exp.run.steps) as u64, options.progress);
    let report = |k: usize| progress.inc(k);
    let block = pool.install(|| {
        let episodes = Episodes { first: 0, count: exp.run.episodes, inputs };
        run_block(exp, episodes, threads, &report, &mut ChunkSink::Fold, on_trace)
    });
    progress.finish();
    let block = block?;
    Ok(Ensemble {
        series: block.agg.series(),
        episodes: block.episodes,
        stats: block.stats,
        steps: exp.run.steps,
        wall_s: block.wall_s,
        threads,
    })
}

/// The ensemble of `exp` on the current rayon pool (of `threads` workers,
/// recorded in [`Ensemble::threads`]); `report` receives the steps done.
/// Sweeps call this from inside their own pool, so the episodes of several
/// combinations share the workers.
pub fn ensemble_in_current_pool(exp: &Experiment, threads: usize, report: &(dyn Fn(usize) + Sync)) -> Result<Ensemble> {
    let episodes = Episodes { first: 0, count: exp.run.episodes, inputs: false };
    let block = run_block(exp, episodes, threads, report, &mut ChunkSink::Fold, &mut |_| Ok(()))?;
    Ok(Ensemble {
        series: block.agg.series(),
        episodes: block.episodes,
        stats: block.stats,
        steps: exp.run.steps,
        wall_s: block.wall_s,
        threads,
    })
}

/// The episodes `first .. first + count` of `exp`, folded in order.
pub(crate) struct Block {
    /// Their statistics.
    pub(crate) agg: Aggregator,
    /// Their per-episode numbers, in episode order.
    pub(crate) episodes: Vec<EpisodeSummary>,
    /// Their controller counters, summed.
    pub(crate) stats: ControllerStats,
    /// Wall-clock seconds.
    pub(crate) wall_s: f64,
}

/// Which episodes a block runs: `first .. first + count`, with their
/// inputs recorded if `inputs`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Episodes {
    pub(crate) first: usize,
    pub(crate) count: usize,
    pub(crate) inputs: bool,
}

/// Runs episodes `first .. first + count` in batches of `threads` on the
/// current pool and folds each batch in episode order; completed chunk sums
/// go to `sink`, and every trace is shown to `on_trace` (in order) before
/// it is dropped. At most `threads` traces are in memory at once.
pub(crate) fn run_block(
    exp: &Experiment,
    Episodes { first, count, inputs }: Episodes,
    threads: usize,
    report: &(dyn Fn(usize) + Sync),
    sink: &mut ChunkSink<'_>,
    on_trace: &mut dyn FnMut(&EpisodeTrace) -> Result<()>,
) -> Result<Block> {
    // Before the aggregator's buffers are allocated: interrupted work (a
    // sweep's combinations not yet started) unwinds at once.
    crate::interrupt::poll();
    let start = Instant::now();
    let mut agg = Aggregator::new(exp.n(), exp.run.steps, exp.run.episodes, first, count);
    let mut episodes = Vec::with_capacity(count);
    let mut stats = ControllerStats::default();
    let batch = threads.max(1);
    let mut next = first;
    while next < first + count {
        let end = (next + batch).min(first + count);
        let traces: Result<Vec<EpisodeTrace>> =
            (next..end).into_par_iter().map(|e| record_episode(exp, e, report, inputs)).collect();
        for trace in traces? {
            agg.fold(&trace, sink).map_err(|e| SimError::Usage {
                option: "--shard".into(),
                reason: format!("cannot write the shard's partial sums: {e}"),
            })?;
            on_trace(&trace)?;
            stats += &trace.stats;
            episodes.push(trace.summary);
        }
        next = end;
    }
    Ok(Block { agg, episodes, stats, wall_s: start.elapsed().as_secs_f64() })
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // order statistics of exact inputs are exact
mod tests {
    use super::*;
    use crate::aggregate::quantile_sorted;

    #[test]
    fn thread_counts_outside_the_range_are_usage_errors_naming_the_flag() {
        for bad in [0, MAX_THREADS + 1, usize::MAX] {
            let err = thread_pool(Some(bad)).expect_err("refused");
            let text = err.to_string();
            assert!(text.contains("--threads") && text.contains(&format!("1..={MAX_THREADS}")), "{text}");
        }
        let (pool, threads) = thread_pool(Some(1)).unwrap();
        assert_eq!((pool.current_num_threads(), threads), (1, 1));
        assert!((1..=MAX_THREADS).contains(&thread_pool(None).unwrap().1));
    }

    #[test]
    fn recording_the_inputs_changes_no_number_of_the_run() {
        let text = "[system]\na = [[1.0, 0.1], [0.0, 1.0]]\nb = [[0.0], [1.0]]\n[run]\nepisodes = 3\nsteps = 200\n";
        let file = std::path::Path::new("e.toml");
        let exp = Experiment::from_config(crate::load::parse_config(text, file).unwrap(), file).unwrap();
        let options = RunOptions { threads: Some(2), progress: false };
        let plain = run_ensemble(&exp, &options).unwrap();
        let mut seen = Vec::new();
        let with = run_ensemble_with_each(&exp, &options, true, &mut |t| {
            seen.push(t.clone());
            Ok(())
        })
        .unwrap();
        assert_eq!(serde_json::to_string(&plain.episodes).unwrap(), serde_json::to_string(&with.episodes).unwrap());
        assert_eq!(seen.len(), 3);
        for (e, trace) in seen.iter().enumerate() {
            let alone = crate::run_episode(&exp, e, &|_| {}).unwrap();
            assert!(alone.u.is_empty());
            assert_eq!((&alone.x, &alone.est_err, &alone.mpc), (&trace.x, &trace.est_err, &trace.mpc));
            assert_eq!(trace.u.len(), exp.run.steps * exp.m());
            let u_max = exp.controller.switch.u_max;
            assert!(trace.u.iter().all(|u| u.abs() <= u_max), "episode {e}");
            assert!(trace.u.iter().any(|&u| u != 0.0));
        }
    }

    #[test]
    fn quantiles_interpolate_like_numpy() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(quantile_sorted(&v, 0.5), 3.0);
        assert_eq!(quantile_sorted(&v, 0.05), 1.2);
        assert!((quantile_sorted(&v, 0.95) - 4.8).abs() < 1e-15);
        assert_eq!(quantile_sorted(&[7.0], 0.95), 7.0);
        assert!(quantile_sorted(&[], 0.5).is_nan());
    }
}
