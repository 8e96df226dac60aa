//! The memory and disk a run needs, estimated before it starts, and the
//! refusal when that exceeds what the machine has (naming the flag that
//! lowers the need).
//!
//! The estimate follows the layout of [`crate::aggregate`]: per-step
//! moments (sums, counts, second moments) and counts, the quantile values on the grid, one episode trace per
//! worker in flight, the finished series, and the per-episode numbers.

use std::path::Path;

use crate::aggregate::{chunk_count, chunk_size, quantile_times};
use crate::error::{Result, SimError};
use crate::experiment::Experiment;

/// Memory the program needs besides the run's data (code, pools, figures).
pub const BASE_BYTES: u64 = 64 << 20;
/// Bytes per episode of `summary.json` and of the in-memory summaries.
const EPISODE_BYTES: u64 = 400;
/// Bytes per CSV cell, generously (17 significant digits and a comma).
const CSV_CELL_BYTES: u64 = 24;
/// The share of the available memory / disk a run may plan to use.
const USABLE: f64 = 0.9;

/// What a run (or one shard of it) needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Estimate {
    /// Peak memory, bytes.
    pub memory: u64,
    /// Of which: the episode traces in flight (one per worker).
    pub in_flight: u64,
    /// Of which: the quantile values on the grid.
    pub quantiles: u64,
    /// Disk for the outputs, bytes.
    pub disk: u64,
}

/// The estimate for episodes `episodes` (all of them, or a shard's count)
/// of `exp` on `threads` workers; `shard` says whether partial sums are
/// written instead of the final outputs; `traces` whether full traces are
/// streamed to disk.
pub fn estimate(exp: &Experiment, local_episodes: usize, threads: usize, shard: bool, traces: bool) -> Estimate {
    ensemble_estimate(
        &Size { n: exp.n(), steps: exp.run.steps, episodes: exp.run.episodes },
        local_episodes,
        threads,
        shard,
        traces,
    )
}

/// The sizes of one ensemble that its memory and disk depend on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Size {
    /// State dimension n.
    pub n: usize,
    /// Steps per episode T.
    pub steps: usize,
    /// Episodes E of the whole run.
    pub episodes: usize,
}

impl Size {
    /// The sizes of `exp`.
    pub fn of(exp: &Experiment) -> Self {
        Self { n: exp.n(), steps: exp.run.steps, episodes: exp.run.episodes }
    }

    /// Bytes of one episode's trace in memory ([`crate::EpisodeTrace`]:
    /// x, |x|, the estimation error, the mode; T + 1 steps).
    pub fn trace_bytes(&self) -> u64 {
        (self.steps as u64 + 1).saturating_mul(8 * self.n as u64 + 17)
    }
}

/// [`estimate`] from the sizes alone.
pub fn ensemble_estimate(size: &Size, local_episodes: usize, threads: usize, shard: bool, traces: bool) -> Estimate {
    let (n, t1, e_total) = (size.n as u64, size.steps as u64 + 1, size.episodes as u64);
    let q = n + 2;
    let e = local_episodes as u64;
    let grid = quantile_grid_len(size.steps, size.episodes, size.n);
    let trace_bytes = size.trace_bytes();
    let in_flight = (threads as u64).saturating_mul(trace_bytes);
    let quantiles = grid.saturating_mul(q * e * 8);
    // Moments (count, sum, M2) of the totals and, with chunks of several
    // episodes or in a shard, of the open chunk; the MPC counts.
    let buffers = if shard || chunk_size(size.episodes) > 1 { 2 } else { 1 };
    let moments = (buffers * (2 * q * 8 + 8) + 8).saturating_mul(t1);
    // Per quantity mean, variance and three quantiles; MPC fraction and running counts.
    let series = if shard { 0 } else { (5 * q * 8 + 16).saturating_mul(t1) };
    let memory = BASE_BYTES
        .saturating_add(in_flight)
        .saturating_add(quantiles)
        .saturating_add(moments)
        .saturating_add(series)
        .saturating_add(e.saturating_mul(EPISODE_BYTES));
    let chunks = (local_episodes.div_ceil(chunk_size(size.episodes))).min(chunk_count(size.episodes)) as u64;
    let outputs = if shard {
        (chunks * (2 * q + 1) * 8 + 8)
            .saturating_mul(t1)
            .saturating_add(quantiles)
            .saturating_add(e.saturating_mul(EPISODE_BYTES))
    } else {
        ((2 * q + 9) * CSV_CELL_BYTES)
            .saturating_mul(t1)
            .saturating_add(e_total.saturating_mul(EPISODE_BYTES))
            .saturating_add(4 << 20)
    };
    let disk = outputs.saturating_add(if traces { e.saturating_mul(trace_bytes) } else { 0 });
    Estimate { memory, in_flight, quantiles, disk }
}

/// Bytes of `episodes` traces held in memory rather than streamed to disk
/// (Python's `run(..., traces=True)`): what `--traces` writes for them
/// ([`estimate`]'s disk share) plus the inputs u_t (T·m doubles per
/// episode).
pub fn held_traces(exp: &Experiment, episodes: usize) -> u64 {
    let inputs = (exp.run.steps as u64).saturating_mul(exp.m() as u64 * 8);
    (episodes as u64).saturating_mul(Size::of(exp).trace_bytes().saturating_add(inputs))
}

/// Bytes of one controller's MPC workspace for state dimension `n`,
/// lifted input dimension `p` = κm and horizon `horizon`: the fast
/// solver's documented size (`lbmpc_mpc::FastSolver`: Nκm(2n + 7) +
/// (N+1)(n² + 5n + 9) + 3n² + 6n + 3nκm + 2(κm)² + 2κm doubles, Nκm bytes
/// and κm indices), plus the lifted model and weights (n² + np + p²
/// doubles). The Python blocks check it before they allocate.
pub fn mpc_workspace(n: usize, p: usize, horizon: usize) -> u64 {
    let (n, p, h) = (n as u64, p as u64, horizon as u64);
    let doubles =
        h * p * (2 * n + 7) + (h + 1) * (n * n + 5 * n + 9) + 3 * n * n + 6 * n + 3 * n * p + 2 * p * p + 2 * p;
    let model = n * n + n * p + p * p;
    (doubles + model) * 8 + h * p + p * 8
}

/// Refuses `bytes` of memory for `what` when they exceed 90 % of the
/// machine's available memory (unknown: accepted).
///
/// # Errors
/// [`SimError::Usage`] naming `option`, the need and what is available.
pub fn check_workspace_memory(option: &str, what: &str, bytes: u64) -> Result<()> {
    match available_memory() {
        Some(avail) if bytes as f64 > USABLE * avail as f64 => Err(SimError::Usage {
            option: option.into(),
            reason: format!("{what} needs about {} of memory, the machine has {} available", gib(bytes), gib(avail)),
        }),
        _ => Ok(()),
    }
}

/// The number of steps on the quantile grid ([`quantile_times`]), without
/// building it when every step is on it.
fn quantile_grid_len(steps: usize, episodes: usize, n: usize) -> u64 {
    let per_point = episodes as u128 * (n as u128 + 2);
    if per_point * (steps as u128 + 1) <= crate::aggregate::QUANTILE_VALUES_CAP {
        steps as u64 + 1
    } else {
        quantile_times(steps, episodes, n).len() as u64
    }
}

/// One flag that sizes a command: its value now, the values it may take,
/// and the memory the command needs at each of them (all other flags as
/// they are). The need must be monotone in the value.
pub struct Knob<'a> {
    /// The flag, e.g. `--steps`.
    pub flag: &'static str,
    /// Its value now.
    pub value: u64,
    /// The value that needs the least memory (1 for `--steps`; the largest
    /// shard count for `--shard`).
    pub best: u64,
    /// The memory needed with the flag at a value.
    pub need: &'a dyn Fn(u64) -> u64,
}

impl Knob<'_> {
    /// The value closest to the current one at which the need fits in
    /// `limit`, if any.
    fn fitting(&self, limit: u64) -> Option<u64> {
        if (self.need)(self.best) > limit || self.best == self.value {
            return None;
        }
        // Binary search between `best` (fits) and `value` (does not).
        let (mut fits, mut too_big) = (self.best, self.value);
        while fits.abs_diff(too_big) > 1 {
            let mid = if fits < too_big { fits + (too_big - fits) / 2 } else { too_big + (fits - too_big) / 2 };
            if (self.need)(mid) <= limit {
                fits = mid;
            } else {
                too_big = mid;
            }
        }
        Some(fits)
    }

    fn describe(&self, value: u64) -> String {
        match self.flag {
            "--shard" => format!("--shard i/K with K ≥ {value}"),
            flag => format!("{flag} ≤ {value}"),
        }
    }
}

/// Refuses when `memory` (what `what` needs, e.g. "the sweep") exceeds 90 %
/// of the machine's available memory. The message says which of `knobs`
/// alone would make it fit, and at which value.
pub fn check_memory(what: &str, memory: u64, knobs: &[Knob<'_>]) -> Result<()> {
    match available_memory() {
        Some(avail) => check_memory_against(what, memory, knobs, avail),
        None => Ok(()),
    }
}

/// [`check_memory`] against `available` bytes.
pub fn check_memory_against(what: &str, memory: u64, knobs: &[Knob<'_>], available: u64) -> Result<()> {
    let limit = (USABLE * available as f64) as u64;
    if memory <= limit {
        return Ok(());
    }
    let fits: Vec<(&Knob<'_>, u64)> = knobs.iter().filter_map(|k| Some((k, k.fitting(limit)?))).collect();
    let (option, hint) = match fits.first() {
        Some((first, _)) => {
            let each: Vec<String> = fits.iter().map(|(k, v)| k.describe(*v)).collect();
            (first.flag, format!("it would fit with {}", each.join(", or ")))
        }
        None if knobs.is_empty() => ("memory", "run it on a machine with more memory".to_owned()),
        None => {
            let flags: Vec<&str> = knobs.iter().map(|k| k.flag).collect();
            (flags[0], format!("no single flag makes it fit: lower several of {}", flags.join(", ")))
        }
    };
    Err(SimError::Usage {
        option: option.into(),
        reason: format!(
            "{what} needs about {} of memory, the machine has {} available; {hint}",
            gib(memory),
            gib(available)
        ),
    })
}

/// Refuses when `disk` bytes of outputs exceed 90 % of the free disk at
/// `out`.
pub fn check_disk(disk: u64, out: &Path, extra: &str) -> Result<()> {
    if let Some(free) = available_disk(out) {
        if disk as f64 > USABLE * free as f64 {
            return Err(SimError::Usage {
                option: "--out".into(),
                reason: format!(
                    "the outputs need about {}, {} has {} free: choose an --out with more room ({extra})",
                    gib(disk),
                    out.display(),
                    gib(free)
                ),
            });
        }
    }
    Ok(())
}

/// The memory and disk check of `lbmpc run` (and of one shard of it:
/// `shard`): refuses, naming the flags that would make it fit.
pub fn check_run(
    exp: &Experiment,
    shard: Option<crate::shard::Shard>,
    threads: usize,
    traces: bool,
    out: &Path,
) -> Result<()> {
    let size = Size::of(exp);
    let local = |size: &Size, k: Option<usize>| {
        match k {
            // The largest block of K shards: whole chunks.
            Some(k) => chunk_size(size.episodes) * chunk_count(size.episodes).div_ceil(k.max(1)),
            None => size.episodes,
        }
        .min(size.episodes)
    };
    let count = shard.map(|s| s.count);
    let est = ensemble_estimate(&size, local(&size, count), threads, shard.is_some(), traces);
    let steps = |v: u64| {
        let s = Size { steps: v as usize, ..size };
        ensemble_estimate(&s, local(&s, count), threads, shard.is_some(), traces).memory
    };
    let workers = |v: u64| ensemble_estimate(&size, local(&size, count), v as usize, shard.is_some(), traces).memory;
    let shards = |v: u64| ensemble_estimate(&size, local(&size, Some(v as usize)), threads, true, traces).memory;
    let episodes = |v: u64| {
        let s = Size { episodes: v as usize, ..size };
        ensemble_estimate(&s, local(&s, count), threads, shard.is_some(), traces).memory
    };
    let mut knobs = vec![
        Knob { flag: "--threads", value: threads as u64, best: 1, need: &workers },
        Knob { flag: "--steps", value: size.steps as u64, best: 1, need: &steps },
    ];
    let max_shards = chunk_count(size.episodes) as u64;
    knobs.push(Knob { flag: "--shard", value: count.unwrap_or(1) as u64, best: max_shards, need: &shards });
    knobs.push(Knob { flag: "--episodes", value: size.episodes as u64, best: 1, need: &episodes });
    check_memory("the run", est.memory, &knobs)?;
    check_disk(est.disk, out, "or drop --traces, lower --steps")
}

fn gib(b: u64) -> String {
    format!("{:.2} GiB", b as f64 / (1u64 << 30) as f64)
}

/// Memory available to a new process (Linux `MemAvailable`), if known.
pub fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Free disk space for an unprivileged writer at `dir` (or its nearest
/// existing ancestor), if known.
pub fn available_disk(dir: &Path) -> Option<u64> {
    let mut probe = dir;
    while !probe.exists() {
        probe = probe.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    }
    disk_free(probe)
}

#[cfg(unix)]
fn disk_free(dir: &Path) -> Option<u64> {
    let s = rustix::fs::statvfs(dir).ok()?;
    Some(s.f_bavail.saturating_mul(s.f_frsize))
}

#[cfg(not(unix))]
fn disk_free(_: &Path) -> Option<u64> {
    None
}

/// Refuses when `est` exceeds 90 % of the machine's available memory or of
/// the free disk at `out`. Without the experiment no flag can be sized:
/// prefer [`check_run`], whose message says which flag makes it fit.
pub fn check(est: &Estimate, out: &Path, _threads: usize) -> Result<()> {
    check_memory("the run", est.memory, &[])?;
    check_disk(est.disk, out, "or drop --traces, lower --steps")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::load::parse_config;

    fn exp(episodes: usize, steps: usize) -> Experiment {
        let text = "[system]\na = [[1.0, 0.1], [0.0, 1.0]]\nb = [[0.0], [1.0]]\n";
        let file = Path::new("e.toml");
        let mut e = Experiment::from_config(parse_config(text, file).unwrap(), file).unwrap();
        e.run.episodes = episodes;
        e.run.steps = steps;
        e
    }

    #[test]
    fn the_estimate_is_bounded_for_the_target_runs_and_grows_with_threads() {
        for (e, t) in [(10_000, 10_000), (100, 1_000_000)] {
            let est = estimate(&exp(e, t), e, 2, false, false);
            assert!(est.memory < 500 << 20, "{e}×{t}: {}", est.memory);
        }
        let one = estimate(&exp(100, 1_000_000), 100, 1, false, false);
        let many = estimate(&exp(100, 1_000_000), 100, 64, false, false);
        assert_eq!(many.in_flight, 64 * one.in_flight);
    }

    /// The flags and values a refusal suggests (`FLAG ≤ V` / `K ≥ V`).
    fn suggestions(message: &str) -> Vec<(String, u64)> {
        let Some((_, list)) = message.split_once("it would fit with ") else { return vec![] };
        list.split(", or ")
            .map(|s| {
                let flag = s.split_whitespace().next().unwrap().to_owned();
                let value = s.rsplit(' ').next().unwrap().parse().unwrap();
                (flag, value)
            })
            .collect()
    }

    #[test]
    fn a_refusal_names_each_flag_that_alone_makes_the_run_fit_at_its_boundary() {
        let avail = 16u64 << 30;
        let limit = (USABLE * avail as f64) as u64;
        let size = Size { n: 2, steps: 100_000_000, episodes: 100 };
        let need = |s: &Size, threads: usize| ensemble_estimate(s, s.episodes, threads, false, false).memory;
        let steps = |v: u64| need(&Size { steps: v as usize, ..size }, 8);
        let threads = |v: u64| need(&size, v as usize);
        let knobs = [
            Knob { flag: "--threads", value: 8, best: 1, need: &threads },
            Knob { flag: "--steps", value: size.steps as u64, best: 1, need: &steps },
        ];
        let err = check_memory_against("the run", need(&size, 8), &knobs, avail).unwrap_err().to_string();
        assert!(err.contains("the machine has 16.00 GiB available"), "{err}");
        let found = suggestions(&err);
        // 100 × 10⁸ steps: the per-step moments alone exceed 16 GiB, so
        // fewer threads cannot help; only fewer steps can.
        assert!(threads(1) > limit);
        assert_eq!(found.len(), 1, "{err}");
        let (flag, v) = &found[0];
        assert_eq!(flag, "--steps");
        assert!(err.starts_with("--steps:"), "{err}");
        assert!(steps(*v) <= limit && steps(v + 1) > limit, "{v} is not the largest --steps that fits");
        // Within the limit nothing is refused.
        assert!(check_memory_against("the run", limit, &knobs, avail).is_ok());
    }

    #[test]
    fn threads_are_suggested_only_when_fewer_workers_fit() {
        let avail = 4u64 << 30;
        let limit = (USABLE * avail as f64) as u64;
        // 10⁶ steps per trace (33 MB), 1024 workers: the traces in flight dominate.
        let size = Size { n: 2, steps: 1_000_000, episodes: 2000 };
        let threads = |v: u64| ensemble_estimate(&size, size.episodes, v as usize, false, false).memory;
        let knobs = [Knob { flag: "--threads", value: 1024, best: 1, need: &threads }];
        let err = check_memory_against("the run", threads(1024), &knobs, avail).unwrap_err().to_string();
        let found = suggestions(&err);
        assert_eq!(found.len(), 1, "{err}");
        let v = found[0].1;
        assert!(threads(v) <= limit && threads(v + 1) > limit && v < 1024, "{err}");
        // No flag can help: said so, naming them.
        let none = |_: u64| u64::MAX;
        let knobs = [Knob { flag: "--episodes", value: 9, best: 1, need: &none }];
        let err = check_memory_against("the tube", u64::MAX, &knobs, avail).unwrap_err().to_string();
        assert!(err.contains("no single flag makes it fit") && err.contains("--episodes"), "{err}");
    }

    #[test]
    fn more_shards_are_suggested_as_a_larger_k() {
        let text = "[system]\na = [[1.0, 0.1], [0.0, 1.0]]\nb = [[0.0], [1.0]]\n";
        let file = Path::new("e.toml");
        let mut e = Experiment::from_config(parse_config(text, file).unwrap(), file).unwrap();
        e.run.episodes = 100_000_000;
        e.run.steps = 10;
        let size = Size::of(&e);
        // The per-episode numbers of 10⁸ episodes (40 GB) dominate.
        let shards = |v: u64| {
            let local = chunk_size(size.episodes) * chunk_count(size.episodes).div_ceil(v as usize);
            ensemble_estimate(&size, local, 1, true, false).memory
        };
        let knob = Knob { flag: "--shard", value: 1, best: 1024, need: &shards };
        let limit = 8u64 << 30;
        let k = knob.fitting(limit).unwrap();
        assert!(shards(k) <= limit && shards(k - 1) > limit && k > 1, "K = {k}");
        assert_eq!(knob.describe(k), format!("--shard i/K with K ≥ {k}"));
    }

    #[test]
    fn held_traces_are_the_written_traces_plus_the_inputs() {
        let e = exp(20, 8000);
        let written = estimate(&e, 20, 1, false, true).disk - estimate(&e, 20, 1, false, false).disk;
        // n = 2, m = 1: 8001 · (16 + 17) bytes written per episode, 8000 · 8 of inputs.
        assert_eq!(written, 20 * 8001 * 33);
        assert_eq!(held_traces(&e, 20), written + 20 * 8000 * 8);
    }

    #[test]
    fn the_mpc_workspace_is_the_documented_size() {
        // docs of lbmpc_mpc::FastSolver: 296 doubles for n = κm = 2, N = 5,
        // plus the lifted model and weights (12 doubles), 10 bytes and 2 indices.
        assert_eq!(mpc_workspace(2, 2, 5), (296 + 12) * 8 + 10 + 16);
        let huge = mpc_workspace(64, 64 * 64, 1000);
        assert!(huge > 4 << 30, "{huge}");
        if available_memory().is_some_and(|m| m < 1 << 50) {
            let err = check_workspace_memory("horizon", "the MPC", 1 << 50).unwrap_err().to_string();
            assert!(err.starts_with("horizon: the MPC needs about"), "{err}");
        }
        assert!(check_workspace_memory("horizon", "the MPC", 1).is_ok());
    }
}
