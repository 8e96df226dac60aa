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
const BASE_BYTES: u64 = 64 << 20;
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
    let (n, t1, e_total) = (exp.n() as u64, exp.run.steps as u64 + 1, exp.run.episodes as u64);
    let q = n + 2;
    let e = local_episodes as u64;
    let grid = quantile_times(exp.run.steps, exp.run.episodes, exp.n()).len() as u64;
    let trace_bytes = trace_bytes(exp);
    let in_flight = threads as u64 * trace_bytes;
    let quantiles = grid * q * e * 8;
    // Moments (count, sum, M2) of the totals and, with chunks of several
    // episodes or in a shard, of the open chunk; the MPC counts.
    let buffers = if shard || chunk_size(exp.run.episodes) > 1 { 2 } else { 1 };
    let moments = buffers * t1 * (2 * q * 8 + 8) + t1 * 8;
    // Per quantity mean, variance and three quantiles; MPC fraction and running counts.
    let series = if shard { 0 } else { t1 * (5 * q * 8 + 16) };
    let memory = BASE_BYTES + in_flight + quantiles + moments + series + e * EPISODE_BYTES;
    let chunks = (local_episodes.div_ceil(chunk_size(exp.run.episodes))).min(chunk_count(exp.run.episodes)) as u64;
    let outputs = if shard {
        chunks * t1 * (2 * q + 1) * 8 + t1 * 8 + quantiles + e * EPISODE_BYTES
    } else {
        t1 * (2 * q + 9) * CSV_CELL_BYTES + e_total * EPISODE_BYTES + (4 << 20)
    };
    let disk = outputs + if traces { e * trace_bytes } else { 0 };
    Estimate { memory, in_flight, quantiles, disk }
}

/// Bytes of one episode's trace as `--traces` writes it ([`crate::traces`]):
/// x_t (n doubles), |x_t| and ‖θ̂_t − θ*‖₂ (a double each) and the mode (a
/// byte) at each of the T + 1 steps.
fn trace_bytes(exp: &Experiment) -> u64 {
    (exp.run.steps as u64 + 1) * (8 * exp.n() as u64 + 17)
}

/// Bytes of `episodes` traces held in memory rather than streamed to disk
/// (Python's `run(..., traces=True)`): what `--traces` writes for them
/// ([`estimate`]'s disk share) plus the inputs u_t (T·m doubles per
/// episode).
pub fn held_traces(exp: &Experiment, episodes: usize) -> u64 {
    let inputs = exp.run.steps as u64 * exp.m() as u64 * 8;
    episodes as u64 * (trace_bytes(exp) + inputs)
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
pub fn check_memory(option: &str, what: &str, bytes: u64) -> Result<()> {
    match available_memory() {
        Some(avail) if bytes as f64 > USABLE * avail as f64 => Err(SimError::Usage {
            option: option.into(),
            reason: format!("{what} needs about {} of memory, the machine has {} available", gib(bytes), gib(avail)),
        }),
        _ => Ok(()),
    }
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
/// the free disk at `out`, naming the flag that lowers the need.
pub fn check(est: &Estimate, out: &Path, threads: usize) -> Result<()> {
    if let Some(avail) = available_memory() {
        if est.memory as f64 > USABLE * avail as f64 {
            let (option, hint) = if est.in_flight >= est.quantiles && threads > 1 {
                ("--threads", format!("each worker holds one episode trace ({})", gib(est.in_flight / threads as u64)))
            } else {
                ("--shard", format!("the quantile values of this block of episodes take {}", gib(est.quantiles)))
            };
            return Err(SimError::Usage {
                option: option.into(),
                reason: format!(
                    "the run needs about {} of memory, the machine has {} available; {hint}: lower {option} (or --steps)",
                    gib(est.memory),
                    gib(avail)
                ),
            });
        }
    }
    if let Some(free) = available_disk(out) {
        if est.disk as f64 > USABLE * free as f64 {
            return Err(SimError::Usage {
                option: "--out".into(),
                reason: format!(
                    "the outputs need about {}, {} has {} free: choose an --out with more room (or drop --traces, lower --steps)",
                    gib(est.disk),
                    out.display(),
                    gib(free)
                ),
            });
        }
    }
    Ok(())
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
            let err = check_memory("horizon", "the MPC", 1 << 50).unwrap_err().to_string();
            assert!(err.starts_with("horizon: the MPC needs about"), "{err}");
        }
        assert!(check_memory("horizon", "the MPC", 1).is_ok());
    }

    #[test]
    fn an_impossible_run_is_refused_with_the_flag_to_lower() {
        let huge = estimate(&exp(100, 1_000_000_000), 100, 512, false, false);
        if available_memory().is_some() {
            let err = check(&huge, Path::new("."), 512).unwrap_err().to_string();
            assert!(err.starts_with("--threads:") && err.contains("available"), "{err}");
        }
    }
}
