//! Streaming per-step statistics of an ensemble in bounded memory.
//!
//! Episodes are folded in as they finish, in episode order, so the result
//! does not depend on the thread count, and no episode trace is kept after
//! it has been folded in. What is kept:
//!
//! - **Moments** per step and quantity (|x_t|, x_{t,i}, ‖θ̂_t − θ*‖₂): the
//!   count k_t of the episodes recorded at t, the sum S_t = Σ x and the sum
//!   of squared deviations M2_t = Σ (x − S_t/k_t)² (`Moments`). The
//!   episodes are cut into at most [`MAX_CHUNKS`] contiguous chunks of
//!   [`chunk_size`] episodes. Within a chunk each episode is added in order
//!   by Welford's update, and the chunks are combined in order by the
//!   pairwise formula of Chan, Golub and LeVeque (1979):
//!
//!   ```text
//!   δ  = S_b/k_b − S_a/k_a
//!   M2 = M2_a + M2_b + δ² · k_a·k_b/(k_a + k_b)
//!   S  = S_a + S_b,   k = k_a + k_b
//!   ```
//!
//!   (an episode added to a chunk is the case k_b = 1, M2_b = 0). Shards
//!   ([`crate::shard`]) are whole chunks, so `lbmpc merge` repeats exactly
//!   the operations of an unsharded run and its bytes are identical. With
//!   at most 1024 episodes every chunk is one episode, the sum is the plain
//!   sum in episode order and M2 is Welford's.
//!
//!   The mean is S_t/k_t; the variance is the sample variance
//!   M2_t/(k_t − 1) over the k_t episodes still running at t (n − 1
//!   denominator, numpy's `var(ddof=1)`), undefined (NaN) for k_t < 2. No
//!   difference of large sums is ever taken (the naive Σx² − (Σx)²/k loses
//!   about 2·log₁₀(|mean|/σ) digits, all of them at |mean|/σ = 10⁸, a case
//!   of the tests): the relative error of M2 is of the order
//!   of ε·(|mean|/σ) (ε = 2⁻⁵²), the conditioning of the data itself, and a
//!   few ε for centred data. (So a quantity equal in every episode, such as
//!   the estimation error at t = 0, can show a variance of order
//!   (ε·mean)² instead of 0: the rounding of S/k.) The MPC fraction p_t, a
//!   mean of 0/1 flags, needs no M2: its variance is p_t(1 − p_t)·k_t/(k_t − 1).
//! - **Counts** per step of the episodes in MPC mode (integers, exact in any
//!   order).
//! - **Quantile values** on the grid [`quantile_times`]: every value of every
//!   episode at those steps, so the 5/50/95 % quantiles there are exact.
//!
//! Memory: (T+1)·((n+2)·16 + 8) bytes of moments for the totals, as much
//! again for the open chunk (only with more than 1024 episodes, or in a
//! shard), (T+1)·8 bytes of MPC counts and E·G·(n+2)·8 bytes of quantile
//! values (G grid points, capped by [`QUANTILE_VALUES_CAP`]).

use std::io::{Read, Write};

use crate::episode::EpisodeTrace;

/// The largest number of time steps a figure draws per line (every k-th t,
/// plus the last; [`quantile_times`]): the steps at which the quantile bands
/// are kept.
pub const MAX_POINTS: usize = 1000;

/// Mean, sample variance and 5 / 50 / 95 % quantiles across episodes, per
/// time step.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Band {
    /// Ensemble mean.
    pub mean: Vec<f64>,
    /// Sample variance (n − 1 denominator) over the episodes running at t;
    /// NaN where fewer than two run ([`crate::aggregate`]).
    pub var: Vec<f64>,
    /// 5 % quantile.
    pub q05: Vec<f64>,
    /// Median.
    pub q50: Vec<f64>,
    /// 95 % quantile.
    pub q95: Vec<f64>,
}

/// The ensemble time series, t = 0, …, T, over the episodes still running
/// at t (all of them unless some diverged). Means and variances are exact
/// (up to rounding) at every step; the quantiles are exact at the steps [`Series::quantile_times`] and NaN
/// at the others (see [`crate::aggregate::quantile_times`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// |x_t|.
    pub x_norm: Band,
    /// The components x_{t,i}, one band per state component.
    pub x: Vec<Band>,
    /// ‖θ̂_t − θ*‖₂.
    pub est_err: Band,
    /// The fraction of running episodes in MPC mode at t.
    pub mpc_fraction: Vec<f64>,
    /// The episodes running (not diverged) at t.
    pub running: Vec<u64>,
    /// The steps at which the quantile bands are given.
    pub quantile_times: Vec<usize>,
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

/// Per-step moments of a set of episodes (see the module docs): for each
/// t the number of episodes recorded at t, and for each quantity their sum
/// and their sum of squared deviations from the mean.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Moments {
    /// Quantities per step (n + 2).
    q: usize,
    /// Episodes recorded at t (T+1).
    pub(crate) count: Vec<u64>,
    /// Σ x per step, [t][quantity] ((T+1)·q).
    pub(crate) sum: Vec<f64>,
    /// Σ (x − mean)² per step, [t][quantity] ((T+1)·q).
    pub(crate) m2: Vec<f64>,
}

impl Moments {
    /// No episodes yet, for `steps` steps and `q` quantities.
    pub(crate) fn new(steps: usize, q: usize) -> Self {
        let len = (steps + 1) * q;
        // −0.0 is the additive identity: an empty sum added anywhere changes no bit.
        Self { q, count: vec![0; steps + 1], sum: vec![-0.0; len], m2: vec![0.0; len] }
    }

    /// Back to no episodes.
    fn clear(&mut self) {
        self.count.fill(0);
        self.sum.fill(-0.0);
        self.m2.fill(0.0);
    }

    /// Adds one episode (Welford's update: the pairwise formula with k_b = 1).
    pub(crate) fn add_episode(&mut self, trace: &EpisodeTrace) {
        let (n, q) = (trace.n, self.q);
        for t in 0..trace.x_norm.len() {
            // [|x_t|, x_{t,1}, …, x_{t,n}, ‖θ̂_t − θ*‖₂]
            let values = std::iter::once(trace.x_norm[t])
                .chain(trace.x[t * n..(t + 1) * n].iter().copied())
                .chain(std::iter::once(trace.est_err[t]));
            let row = t * q..(t + 1) * q;
            let (sum, m2) = (&mut self.sum[row.clone()], &mut self.m2[row]);
            let k = self.count[t];
            if k == 0 {
                for (s, x) in sum.iter_mut().zip(values) {
                    *s += x;
                }
            } else {
                let ka = k as f64;
                let weight = ka / (ka + 1.0);
                for ((s, m), x) in sum.iter_mut().zip(m2.iter_mut()).zip(values) {
                    let delta = x - *s / ka;
                    *s += x;
                    *m += delta * delta * weight;
                }
            }
            self.count[t] = k + 1;
        }
    }

    /// Adds the episodes of `b` (Chan, Golub and LeVeque's pairwise formula).
    pub(crate) fn merge(&mut self, b: &Moments) {
        let q = self.q;
        for t in 0..self.count.len() {
            let (ka, kb) = (self.count[t], b.count[t]);
            let rows = t * q..(t + 1) * q;
            let (sa, m2a) = (&mut self.sum[rows.clone()], &mut self.m2[rows.clone()]);
            let (sb, m2b) = (&b.sum[rows.clone()], &b.m2[rows]);
            if ka > 0 && kb > 0 {
                let (fa, fb) = (ka as f64, kb as f64);
                let weight = fa * fb / (fa + fb);
                for j in 0..q {
                    let delta = sb[j] / fb - sa[j] / fa;
                    m2a[j] = m2a[j] + m2b[j] + delta * delta * weight;
                    sa[j] += sb[j];
                }
            } else {
                for j in 0..q {
                    sa[j] += sb[j];
                    m2a[j] += m2b[j];
                }
            }
            self.count[t] = ka + kb;
        }
    }

    /// The number of 8-byte words of [`Moments::write`].
    pub(crate) fn words(steps: usize, q: usize) -> usize {
        (steps + 1) * (2 * q + 1)
    }

    /// Writes the counts (u64), the sums and the M2 (f64), little-endian.
    pub(crate) fn write(&self, w: &mut dyn Write) -> std::io::Result<()> {
        let mut buf = Vec::with_capacity(8 * self.count.len());
        for c in &self.count {
            buf.extend_from_slice(&c.to_le_bytes());
        }
        w.write_all(&buf)?;
        write_f64s(w, &self.sum)?;
        write_f64s(w, &self.m2)
    }

    /// Reads what [`Moments::write`] wrote.
    pub(crate) fn read(&mut self, r: &mut dyn Read) -> std::io::Result<()> {
        let mut buf = vec![0u8; 8 * 4096];
        for block in self.count.chunks_mut(4096) {
            let bytes = &mut buf[..8 * block.len()];
            r.read_exact(bytes)?;
            for (v, b) in block.iter_mut().zip(bytes.chunks_exact(8)) {
                *v = u64::from_le_bytes(b.try_into().unwrap_or([0; 8]));
            }
        }
        read_f64s(r, &mut self.sum)?;
        read_f64s(r, &mut self.m2)
    }
}

/// Where the completed chunks go: combined into the total (a whole run), or
/// written out in order (a shard, see [`crate::shard`]).
pub(crate) enum ChunkSink<'a> {
    /// Combine each chunk into the totals.
    Fold,
    /// Write each chunk's moments ([`Moments::write`]).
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
    /// Totals: per step, [|x|, x_1…x_n, est_err] ((T+1)·(n+2)); their
    /// counts are the episodes running at t. Only [`ChunkSink::Fold`] and
    /// the merge of shards fill them.
    pub(crate) total: Moments,
    /// The open chunk; not allocated while every chunk is one episode
    /// folded straight into the totals (bit for bit the same result).
    chunk: Option<Moments>,
    chunk_filled: bool,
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
        Self {
            n,
            steps,
            local_episodes: count,
            first_episode: first,
            chunk_size: chunk_size(total_episodes),
            qvals: vec![f64::NAN; times.len() * q * count],
            times,
            total: Moments::new(steps, q),
            chunk: None,
            chunk_filled: false,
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
        if self.chunk_size == 1 && matches!(sink, ChunkSink::Fold) {
            // A chunk of one episode combined into the totals is Welford's
            // update of the totals: the same operations, without the buffer.
            self.total.add_episode(trace);
        } else {
            let (steps, q) = (self.steps, q);
            self.chunk.get_or_insert_with(|| Moments::new(steps, q)).add_episode(trace);
            self.chunk_filled = true;
        }
        for t in 0..recorded {
            self.in_mpc[t] += u64::from(trace.mpc[t]);
        }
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
        let Some(chunk) = self.chunk.as_mut().filter(|_| self.chunk_filled) else {
            return Ok(());
        };
        match sink {
            ChunkSink::Fold => self.total.merge(chunk),
            ChunkSink::Write(w) => chunk.write(*w)?,
        }
        chunk.clear();
        self.chunk_filled = false;
        Ok(())
    }

    /// The per-step series of the folded episodes (all of the run's).
    pub(crate) fn series(&self) -> Series {
        let (n, q, len) = (self.n, self.quantities(), self.steps + 1);
        let running = &self.total.count;
        let mean_of = |k: usize| -> Vec<f64> {
            (0..len)
                .map(|t| if running[t] == 0 { f64::NAN } else { self.total.sum[t * q + k] / running[t] as f64 })
                .collect()
        };
        let var_of = |k: usize| -> Vec<f64> {
            (0..len)
                .map(|t| if running[t] < 2 { f64::NAN } else { self.total.m2[t * q + k] / (running[t] - 1) as f64 })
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
            Band { mean: mean_of(k), var: var_of(k), q05, q50, q95 }
        };
        let x_norm = band_of(0);
        let x = (0..n).map(|i| band_of(1 + i)).collect();
        let est_err = band_of(n + 1);
        let mpc_fraction = (0..len)
            .map(|t| if running[t] == 0 { f64::NAN } else { self.in_mpc[t] as f64 / running[t] as f64 })
            .collect();
        Series { x_norm, x, est_err, mpc_fraction, running: running.clone(), quantile_times: self.times.clone() }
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

/// Fills `out` with little-endian f64 read from `r`.
pub(crate) fn read_f64s(r: &mut dyn Read, out: &mut [f64]) -> std::io::Result<()> {
    let mut buf = vec![0u8; 8 * 4096];
    for block in out.chunks_mut(4096) {
        let bytes = &mut buf[..8 * block.len()];
        r.read_exact(bytes)?;
        for (v, b) in block.iter_mut().zip(bytes.chunks_exact(8)) {
            *v = f64::from_le_bytes(b.try_into().unwrap_or([0; 8]));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::episode::EpisodeSummary;
    use lbmpc_switch::ControllerStats;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Relative error allowed against the two-pass reference, in units of
    /// ε·(1 + |mean|/σ): the rounding of the running means S/k (≈ ε·|mean|
    /// each) enters M2 through first-order terms of random sign, ≈ ε·|mean|/σ
    /// relative; 64 leaves room for the constant.
    const TOL_ULPS: f64 = 64.0;

    /// A Neumaier-compensated sum (the reference is accurate to a few ε).
    fn compensated_sum(values: impl Iterator<Item = f64>) -> f64 {
        let (mut sum, mut c) = (0.0_f64, 0.0_f64);
        for v in values {
            let t = sum + v;
            c += if sum.abs() >= v.abs() { (sum - t) + v } else { (v - t) + sum };
            sum = t;
        }
        sum + c
    }

    /// `episodes` random traces of `steps` steps with n = 2: quantity j at
    /// step t is offset_j + scale_j·N(0, 1); every 7th episode stops
    /// (diverges) at a random step, so the counts differ between steps.
    fn traces(episodes: usize, steps: usize, offset: f64, seed: u64) -> Vec<EpisodeTrace> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut normal = move || {
            let (u, v): (f64, f64) = (rng.random(), rng.random());
            (-2.0 * (1.0 - u).ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        };
        let (offsets, scales) = ([offset, -offset, 0.5 * offset, 2.0 * offset], [1.0, 3.0, 0.5, 1e-3]);
        (0..episodes)
            .map(|e| {
                let recorded = if e % 7 == 3 { 1 + e % steps } else { steps + 1 };
                let mut value = |j: usize| offsets[j] + scales[j] * normal();
                let mut trace = EpisodeTrace {
                    n: 2,
                    x: Vec::new(),
                    x_norm: Vec::new(),
                    est_err: Vec::new(),
                    mpc: Vec::new(),
                    u: Vec::new(),
                    summary: EpisodeSummary {
                        final_state_norm: 0.0,
                        mean_state_norm_second_half: 0.0,
                        final_estimation_error: 0.0,
                        mpc_fraction: 0.0,
                        switches: 0,
                        max_abs_input: 0.0,
                        diverged_at: (recorded <= steps).then_some(recorded),
                    },
                    stats: ControllerStats::default(),
                };
                for t in 0..recorded {
                    trace.x_norm.push(value(0));
                    trace.x.extend([value(1), value(2)]);
                    trace.est_err.push(value(3));
                    trace.mpc.push((e + t) % 3 == 0);
                }
                trace
            })
            .collect()
    }

    fn fold_all(traces: &[EpisodeTrace], steps: usize) -> Aggregator {
        let mut agg = Aggregator::new(2, steps, traces.len(), 0, traces.len());
        for trace in traces {
            agg.fold(trace, &mut ChunkSink::Fold).unwrap();
        }
        agg
    }

    /// The values of quantity j at step t over the episodes recorded there.
    fn column(traces: &[EpisodeTrace], t: usize, j: usize) -> Vec<f64> {
        let pick = |tr: &EpisodeTrace| match j {
            0 => tr.x_norm[t],
            1 | 2 => tr.x[2 * t + j - 1],
            _ => tr.est_err[t],
        };
        traces.iter().filter(|tr| tr.x_norm.len() > t).map(pick).collect()
    }

    #[test]
    fn variances_match_a_two_pass_reference_where_the_naive_formula_fails() {
        let steps = 4;
        // 500 episodes: chunks of one; 3000: chunks of three (Welford inside, Chan across).
        for (episodes, offset, seed) in [(500, 0.0, 1), (3000, 0.0, 2), (500, 1e8, 3), (3000, 1e8, 4)] {
            let data = traces(episodes, steps, offset, seed);
            let series = fold_all(&data, steps).series();
            let bands = [&series.x_norm, &series.x[0], &series.x[1], &series.est_err];
            let mut worst_naive = 0.0_f64;
            for t in 0..=steps {
                for (j, band) in bands.iter().enumerate() {
                    let v = column(&data, t, j);
                    let k = v.len() as f64;
                    assert_eq!(series.running[t], v.len() as u64);
                    let mean = compensated_sum(v.iter().copied()) / k;
                    let m2 = compensated_sum(v.iter().map(|x| (x - mean).powi(2)));
                    let reference = m2 / (k - 1.0);
                    let sigma = reference.sqrt();
                    let tol = TOL_ULPS * f64::EPSILON * (1.0 + mean.abs() / sigma);
                    let err = (band.var[t] - reference).abs() / reference;
                    assert!(err <= tol, "E = {episodes}, offset {offset}, t = {t}, quantity {j}: {err:e} > {tol:e}");
                    assert!((band.mean[t] - mean).abs() <= 1e-13 * (mean.abs() + sigma), "mean at t = {t}");
                    let (s, s2) = (v.iter().sum::<f64>(), v.iter().map(|x| x * x).sum::<f64>());
                    let naive = (s2 - s * s / k) / (k - 1.0);
                    worst_naive = worst_naive.max((naive - reference).abs() / reference);
                }
            }
            if offset > 0.0 {
                // The case is a real test: the textbook one-pass formula is useless on it.
                assert!(worst_naive > 0.5, "E = {episodes}: naive error only {worst_naive:e}");
            }
        }
    }

    #[test]
    fn a_variance_needs_two_episodes() {
        let data = traces(8, 3, 0.0, 5);
        let series = fold_all(&data[..1], 3).series();
        assert!(series.x_norm.var.iter().all(|v| v.is_nan()) && series.x_norm.mean.iter().all(|v| v.is_finite()));
        let series = fold_all(&data[..2], 3).series();
        let (a, b) = (data[0].x_norm[0], data[1].x_norm[0]);
        assert!((series.x_norm.var[0] - (a - b).powi(2) / 2.0).abs() <= 1e-15 * (a - b).powi(2));
    }

    #[test]
    fn moments_written_in_blocks_and_merged_are_the_whole_runs_bit_for_bit() {
        let steps = 5;
        for episodes in [300, 2500] {
            let data = traces(episodes, steps, 1e3, 6);
            let whole = fold_all(&data, steps);
            let q = 4;
            let mut merged = Moments::new(steps, q);
            let mut chunk = Moments::new(steps, q);
            let size = chunk_size(episodes);
            // Three blocks of whole chunks, as `--shard i/3` cuts them.
            let chunks = chunk_count(episodes);
            for i in 0..3 {
                let (c0, c1) = (i * chunks / 3, (i + 1) * chunks / 3);
                let range = c0 * size..(c1 * size).min(episodes);
                let mut bytes = Vec::new();
                let mut agg = Aggregator::new(2, steps, episodes, range.start, range.len());
                for trace in &data[range.clone()] {
                    agg.fold(trace, &mut ChunkSink::Write(&mut bytes)).unwrap();
                }
                assert_eq!(bytes.len(), 8 * (c1 - c0) * Moments::words(steps, q));
                let mut r = &bytes[..];
                for _ in c0..c1 {
                    chunk.read(&mut r).unwrap();
                    merged.merge(&chunk);
                }
                assert!(r.is_empty());
            }
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(merged.count, whole.total.count);
            assert_eq!(bits(&merged.sum), bits(&whole.total.sum), "sums, E = {episodes}");
            assert_eq!(bits(&merged.m2), bits(&whole.total.m2), "M2, E = {episodes}");
        }
    }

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
