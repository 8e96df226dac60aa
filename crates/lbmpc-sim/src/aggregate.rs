//! Streaming per-step statistics of an ensemble in bounded memory.
//!
//! Episodes are folded in as they finish, in episode order, so the result
//! does not depend on the thread count, and no episode trace is kept after
//! it has been folded in. What is kept:
//!
//! - **Sums** for the means, per step and quantity (|x_t|, x_{t,i},
//!   ‖θ̂_t − θ*‖₂): the episodes are cut into at most [`MAX_CHUNKS`]
//!   contiguous chunks of [`chunk_size`] episodes; a chunk's sum adds its
//!   episodes in order, and the total adds the chunk sums in order. Shards
//!   ([`crate::shard`]) are whole chunks, so `lbmpc merge` repeats exactly
//!   the additions of an unsharded run and its bytes are identical. With at
//!   most 1024 episodes every chunk is one episode, and the sum is the
//!   plain sum in episode order.
//! - **Counts** per step: the episodes still running (not diverged) and those
//!   in MPC mode (integers, exact in any order).
//! - **Quantile values** on the grid [`quantile_times`]: every value of every
//!   episode at those steps, so the 5/50/95 % quantiles there are exact.
//!
//! Memory: (T+1)·(n+2)·16 bytes of sums, (T+1)·16 bytes of counts and
//! E·G·(n+2)·8 bytes of quantile values (G grid points, capped by
//! [`QUANTILE_VALUES_CAP`]).

use std::io::Write;

use crate::ensemble::{Band, Series, quantile_sorted};
use crate::episode::EpisodeTrace;
use crate::plot::MAX_POINTS;

/// At most this many chunks of episodes (and so at most this many shards).
pub const MAX_CHUNKS: usize = 1024;

/// At most this many values are kept for the quantiles: E · G · (n+2)
/// (128 MiB of f64).
pub const QUANTILE_VALUES_CAP: u128 = 1 << 24;

/// Episodes per chunk: ⌈E / [`MAX_CHUNKS`]⌉.
pub fn chunk_size(episodes: usize) -> usize {
    episodes.div_ceil(MAX_CHUNKS).max(1)
}

/// The number of chunks of `episodes` episodes.
pub fn chunk_count(episodes: usize) -> usize {
    episodes.div_ceil(chunk_size(episodes))
}

/// The steps at which the quantile bands are exact: every t = 0, …, T when
/// E·(T+1)·(n+2) ≤ [`QUANTILE_VALUES_CAP`]; otherwise every s-th step and T,
/// with s the smallest multiple of the figures' stride ⌈(T+1)/1000⌉ that
/// keeps E·G·(n+2) under the cap (and at least t = 0 and T). The figures
/// draw their bands through these points, so a coarse grid only thins the
/// band outline.
pub fn quantile_times(steps: usize, episodes: usize, n: usize) -> Vec<usize> {
    let per_point = episodes as u128 * (n as u128 + 2);
    if per_point * (steps as u128 + 1) <= QUANTILE_VALUES_CAP {
        return (0..=steps).collect();
    }
    let max_points = (QUANTILE_VALUES_CAP / per_point.max(1)).max(2) as usize;
    let stride = (steps + 1).div_ceil(MAX_POINTS).max(1);
    let count = |s: usize| steps / s + 1 + usize::from(steps % s != 0);
    let mut s = stride * (steps / (max_points - 1).max(1)).div_ceil(stride).max(1);
    while s <= steps && count(s) > max_points {
        s += stride;
    }
    if s > steps {
        return vec![0, steps];
    }
    let mut ts: Vec<usize> = (0..=steps).step_by(s).collect();
    if ts.last() != Some(&steps) {
        ts.push(steps);
    }
    ts
}

/// Where the completed chunk sums go: added to the total (a whole run), or
/// written out in order (a shard, see [`crate::shard`]).
pub(crate) enum ChunkSink<'a> {
    /// Add each chunk to the totals.
    Fold,
    /// Write each chunk's sums as little-endian f64.
    Write(&'a mut dyn Write),
}

/// The running statistics of a block of consecutive episodes.
pub(crate) struct Aggregator {
    pub(crate) n: usize,
    pub(crate) steps: usize,
    /// Episodes in this block (all of them for a whole run).
    pub(crate) local_episodes: usize,
    /// Global index of the block's first episode.
    pub(crate) first_episode: usize,
    pub(crate) chunk_size: usize,
    /// The quantile grid.
    pub(crate) times: Vec<usize>,
    /// Totals: per step, [|x|, x_1…x_n, est_err] ((T+1)·(n+2)).
    pub(crate) total: Vec<f64>,
    chunk: Vec<f64>,
    chunk_filled: bool,
    /// Episodes running at t.
    pub(crate) running: Vec<u64>,
    /// Episodes in MPC mode at t.
    pub(crate) in_mpc: Vec<u64>,
    /// Quantile values, [grid point][quantity][local episode].
    pub(crate) qvals: Vec<f64>,
    /// Episodes folded in so far.
    pub(crate) folded: usize,
}

impl Aggregator {
    /// An empty aggregator for episodes `first .. first + count` of a run of
    /// `total_episodes` × `steps` steps with n states.
    pub(crate) fn new(n: usize, steps: usize, total_episodes: usize, first: usize, count: usize) -> Self {
        let q = n + 2;
        let times = quantile_times(steps, total_episodes, n);
        let len = (steps + 1) * q;
        Self {
            n,
            steps,
            local_episodes: count,
            first_episode: first,
            chunk_size: chunk_size(total_episodes),
            qvals: vec![f64::NAN; times.len() * q * count],
            times,
            total: vec![-0.0; len],
            chunk: vec![-0.0; len],
            chunk_filled: false,
            running: vec![0; steps + 1],
            in_mpc: vec![0; steps + 1],
            folded: 0,
        }
    }

    fn quantities(&self) -> usize {
        self.n + 2
    }

    /// Folds in the next episode (episode `first + folded`).
    pub(crate) fn fold(&mut self, trace: &EpisodeTrace, sink: &mut ChunkSink<'_>) -> std::io::Result<()> {
        let (n, q) = (self.n, self.quantities());
        let recorded = trace.x_norm.len();
        for t in 0..recorded {
            let row = &mut self.chunk[t * q..(t + 1) * q];
            row[0] += trace.x_norm[t];
            for i in 0..n {
                row[1 + i] += trace.x[t * n + i];
            }
            row[n + 1] += trace.est_err[t];
            self.running[t] += 1;
            self.in_mpc[t] += u64::from(trace.mpc[t]);
        }
        self.chunk_filled = true;
        let local = self.folded;
        for (g, &t) in self.times.iter().enumerate() {
            if t >= recorded {
                break;
            }
            let base = g * q * self.local_episodes;
            self.qvals[base + local] = trace.x_norm[t];
            for i in 0..n {
                self.qvals[base + (1 + i) * self.local_episodes + local] = trace.x[t * n + i];
            }
            self.qvals[base + (n + 1) * self.local_episodes + local] = trace.est_err[t];
        }
        self.folded += 1;
        let global = self.first_episode + self.folded;
        if global % self.chunk_size == 0 || self.folded == self.local_episodes {
            self.close_chunk(sink)?;
        }
        Ok(())
    }

    fn close_chunk(&mut self, sink: &mut ChunkSink<'_>) -> std::io::Result<()> {
        if !self.chunk_filled {
            return Ok(());
        }
        match sink {
            ChunkSink::Fold => add_chunk(&mut self.total, &self.chunk),
            ChunkSink::Write(w) => write_f64s(*w, &self.chunk)?,
        }
        self.chunk.fill(-0.0);
        self.chunk_filled = false;
        Ok(())
    }

    /// The per-step series of the folded episodes (all of the run's).
    pub(crate) fn series(&self) -> Series {
        let (n, q, len) = (self.n, self.quantities(), self.steps + 1);
        let mean_of = |k: usize| -> Vec<f64> {
            (0..len)
                .map(|t| if self.running[t] == 0 { f64::NAN } else { self.total[t * q + k] / self.running[t] as f64 })
                .collect()
        };
        let mut scratch = Vec::with_capacity(self.local_episodes);
        let mut band_of = |k: usize| -> Band {
            let (mut q05, mut q50, mut q95) = (vec![f64::NAN; len], vec![f64::NAN; len], vec![f64::NAN; len]);
            for (g, &t) in self.times.iter().enumerate() {
                let base = (g * q + k) * self.local_episodes;
                scratch.clear();
                scratch.extend(self.qvals[base..base + self.local_episodes].iter().filter(|v| !v.is_nan()));
                if scratch.is_empty() {
                    continue;
                }
                scratch.sort_by(f64::total_cmp);
                q05[t] = quantile_sorted(&scratch, 0.05);
                q50[t] = quantile_sorted(&scratch, 0.50);
                q95[t] = quantile_sorted(&scratch, 0.95);
            }
            Band { mean: mean_of(k), q05, q50, q95 }
        };
        let x_norm = band_of(0);
        let x = (0..n).map(|i| band_of(1 + i)).collect();
        let est_err = band_of(n + 1);
        let mpc_fraction = (0..len)
            .map(|t| if self.running[t] == 0 { f64::NAN } else { self.in_mpc[t] as f64 / self.running[t] as f64 })
            .collect();
        Series { x_norm, x, est_err, mpc_fraction, running: self.running.clone(), quantile_times: self.times.clone() }
    }
}

/// total += chunk, entry by entry (the one addition order of every run).
pub(crate) fn add_chunk(total: &mut [f64], chunk: &[f64]) {
    for (s, c) in total.iter_mut().zip(chunk) {
        *s += c;
    }
}

/// Writes `values` as little-endian f64.
pub(crate) fn write_f64s(w: &mut dyn Write, values: &[f64]) -> std::io::Result<()> {
    let mut buf = Vec::with_capacity(8 * 4096);
    for block in values.chunks(4096) {
        buf.clear();
        for v in block {
            buf.extend_from_slice(&v.to_le_bytes());
        }
        w.write_all(&buf)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_is_every_step_for_short_runs_and_capped_for_long_ones() {
        assert_eq!(quantile_times(8000, 20, 2).len(), 8001);
        for (steps, episodes) in [(10_000, 10_000), (1_000_000, 100), (99, 10_000_000), (7, 1 << 30)] {
            let ts = quantile_times(steps, episodes, 2);
            assert_eq!((ts[0], *ts.last().unwrap()), (0, steps), "{steps}×{episodes}");
            assert!(ts.windows(2).all(|w| w[0] < w[1]));
            let kept = ts.len() as u128 * episodes as u128 * 4;
            assert!(kept <= QUANTILE_VALUES_CAP || ts.len() == 2, "{steps}×{episodes}: {kept}");
            // The figures' sample times include every grid point.
            let stride = (steps + 1).div_ceil(MAX_POINTS).max(1);
            assert!(ts.iter().all(|&t| t % stride == 0 || t == steps), "{steps}×{episodes}");
        }
    }

    #[test]
    fn chunks_are_single_episodes_up_to_1024() {
        assert_eq!((chunk_size(20), chunk_count(20)), (1, 20));
        assert_eq!((chunk_size(1024), chunk_count(1024)), (1, 1024));
        assert_eq!((chunk_size(1025), chunk_count(1025)), (2, 513));
        assert_eq!((chunk_size(10_000), chunk_count(10_000)), (10, 1000));
    }
}
