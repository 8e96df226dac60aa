//! The qualitative conclusion of Theorem `stabilitytheorem`
//! (eq. `eq:per_step_state_bound`: P(|x_t| ≤ η̃(t) + c̃) ≥ 1 − 3δ for
//! t ≥ t₁), measured: the empirical (1 − 3δ)-quantile of |x_t| across the
//! episodes of an ensemble at every t, with a distribution-free confidence
//! band, and whether it stays bounded and settles (`lbmpc tube`).
//!
//! η̃, c̃ and t₁ are not explicit in the paper (their forms come from an
//! external reference and from constants the proofs never compute), so
//! nothing here compares with them; what is measured is the shape the
//! theorem predicts: a quantile that decays from x₀ and then stays in a
//! band.
//!
//! **Confidence band.** For E episodes and q = 1 − 3δ the band at t is
//! [X_(l), X_(u)], order statistics of |x_t| with
//! P(Bin(E, q) ≤ l − 1) ≤ α/2 and P(Bin(E, q) ≥ u) ≤ α/2, so it covers the
//! true q-quantile of |x_t| with probability ≥ 1 − α
//! ([`TubeOptions::alpha`], default 0.05), pointwise in t, whatever the
//! distribution. l and u are computed in log space from p = 3δ
//! ([`order_statistic_band`]): right for any E and any δ, in O(E).
//!
//! **Diverged episodes.** An episode that diverged at step t_d (|x_t| above
//! `run.divergence_threshold`, or a non-finite state) counts as |x_t| = +∞
//! for t ≥ t_d in the quantile and the band, which stay distribution-free;
//! a quantile or band end beyond every finite sample is +∞ (`inf` in
//! `tube.csv`, `"+∞ (diverged)"` in `tube.json`). The mean column and the
//! closed-loop means are over the episodes still running (as in
//! `ensemble.csv`); where none is, the mean is undefined: an empty cell in
//! `tube.csv`, `"undefined"` in `tube.json`.

use rayon::prelude::*;
use serde::Serialize;

use lbmpc_sim::Experiment;
use lbmpc_sim::fmt_number;
use lbmpc_sim::quantile_sorted;
use lbmpc_sim::{EpisodeTrace, run_episode};
use lbmpc_sim::{Result, SimError};

use crate::marked;

mod band;
pub use band::order_statistic_band;

/// What to measure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TubeOptions {
    /// δ of the theorem, in (0, 1/3): the quantile is 1 − 3δ.
    pub delta: f64,
    /// 1 − coverage of the confidence band, in (0, 1).
    pub alpha: f64,
    /// Worker threads (default: the available parallelism); does not change
    /// the result.
    pub threads: Option<usize>,
}

impl Default for TubeOptions {
    fn default() -> Self {
        Self { delta: 0.05, alpha: 0.05, threads: None }
    }
}

/// The measured tube and the closed-loop numbers of the ensemble.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tube {
    /// The quantile level 1 − 3δ.
    pub level: f64,
    /// δ.
    pub delta: f64,
    /// The band's nominal coverage 1 − α.
    pub coverage: f64,
    /// Episodes E.
    pub episodes: usize,
    /// Steps T.
    pub steps: usize,
    /// The (1-based) order statistics of the band, l and u.
    pub band_order_statistics: (usize, usize),
    /// The empirical quantile of |x_t| at t = 0, …, T.
    #[serde(skip)]
    pub quantile: Vec<f64>,
    /// The band's lower end X_(l) at each t.
    #[serde(skip)]
    pub lower: Vec<f64>,
    /// The band's upper end X_(u) at each t.
    #[serde(skip)]
    pub upper: Vec<f64>,
    /// The ensemble mean of |x_t| at each t.
    #[serde(skip)]
    pub mean: Vec<f64>,
    /// The mean of the quantile over the second half (t ≥ T/2); +∞ when
    /// the quantile is +∞ at some t there (diverged episodes).
    #[serde(serialize_with = "marked::diverged")]
    pub steady_quantile: f64,
    /// The largest upper band end over the second half (+∞ likewise).
    #[serde(serialize_with = "marked::diverged")]
    pub steady_upper: f64,
    /// The first t from which the quantile stays ≤ `steady_upper` (the
    /// transient is over: the tube has settled into its band); `None`
    /// (`"undefined"` in JSON) when `steady_upper` is +∞.
    #[serde(serialize_with = "marked::undefined_if_none")]
    pub settling_time: Option<usize>,
    /// Whether the quantile over the last quarter stays finite and within
    /// the band of the third quarter (max upper end of the third quarter ≥
    /// max quantile of the last quarter): the tube does not keep growing.
    pub settled: bool,
    /// Mean over the episodes that did not diverge of the mean of |x_t|
    /// over t = ⌊T/2⌋, …, T (undefined when all diverged).
    #[serde(serialize_with = "marked::diverged")]
    pub mean_state_norm_second_half: f64,
    /// Mean over the episodes that did not diverge of ‖θ̂_T − θ*‖₂.
    #[serde(serialize_with = "marked::diverged")]
    pub final_estimation_error: f64,
    /// Mean over the episodes that did not diverge of the MPC fraction.
    #[serde(serialize_with = "marked::diverged")]
    pub mpc_fraction: f64,
    /// The episodes that diverged (written to `tube.json` only when some did).
    #[serde(skip_serializing_if = "is_zero")]
    pub diverged_episodes: usize,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// Runs the ensemble of `exp` (the library's [`run_episode`], episodes in
/// parallel, reduced in episode order) and measures the tube.
pub fn measure_tube(exp: &Experiment, options: &TubeOptions) -> Result<Tube> {
    let usage = |option: &str, reason: String| SimError::Usage { option: option.into(), reason };
    if !(options.delta > 0.0 && options.delta < 1.0 / 3.0) {
        return Err(usage("--delta", format!("= {}: must be in (0, 1/3) so that 1 − 3δ > 0", options.delta)));
    }
    if !(options.alpha > 0.0 && options.alpha < 1.0) {
        return Err(usage("--alpha", format!("= {}: must be in (0, 1)", options.alpha)));
    }
    let (pool, _) = lbmpc_sim::thread_pool(options.threads)?;
    let traces: Vec<EpisodeTrace> = pool.install(|| {
        (0..exp.run.episodes).into_par_iter().map(|e| run_episode(exp, e, &|_| {})).collect::<Result<_>>()
    })?;
    Ok(reduce(&traces, exp.run.steps, options))
}

fn reduce(traces: &[EpisodeTrace], steps: usize, options: &TubeOptions) -> Tube {
    let level = 1.0 - 3.0 * options.delta;
    let e = traces.len();
    let (l, u) = order_statistic_band(e, 3.0 * options.delta, options.alpha);
    let (mut quantile, mut lower, mut upper, mut mean) = (vec![], vec![], vec![], vec![]);
    let mut column = vec![0.0; e];
    for t in 0..=steps {
        // A diverged episode has no |x_t| from its divergence on: +∞.
        for (c, tr) in column.iter_mut().zip(traces) {
            *c = tr.x_norm.get(t).copied().unwrap_or(f64::INFINITY);
        }
        mean.push(mean_of(column.iter().copied().filter(|v| v.is_finite())));
        column.sort_by(f64::total_cmp);
        quantile.push(quantile_with_infinity(&column, level));
        lower.push(column[l - 1]);
        upper.push(column[u - 1]);
    }
    let half = steps / 2;
    let second = &quantile[half..];
    let steady_quantile = second.iter().sum::<f64>() / second.len() as f64;
    let steady_upper = upper[half..].iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let settling_time =
        steady_upper.is_finite().then(|| quantile.iter().rposition(|&q| q > steady_upper).map_or(0, |t| t + 1));
    let (q3, q4) = (steps / 2 + 1..=3 * steps / 4, 3 * steps / 4 + 1..=steps);
    let max = |v: &[f64], r: std::ops::RangeInclusive<usize>| r.map(|t| v[t]).fold(f64::NEG_INFINITY, f64::max);
    let last = max(&quantile, q4);
    let settled = steps >= 4 && last.is_finite() && last <= max(&upper, q3);
    let kept = || traces.iter().filter(|tr| tr.summary.diverged_at.is_none());
    let avg = |f: &dyn Fn(&EpisodeTrace) -> f64| mean_of(kept().map(f));
    Tube {
        level,
        delta: options.delta,
        coverage: 1.0 - options.alpha,
        episodes: e,
        steps,
        band_order_statistics: (l, u),
        steady_quantile,
        steady_upper,
        settling_time,
        settled,
        mean_state_norm_second_half: avg(&|t| t.summary.mean_state_norm_second_half),
        final_estimation_error: avg(&|t| t.summary.final_estimation_error),
        mpc_fraction: avg(&|t| t.summary.mpc_fraction),
        diverged_episodes: traces.len() - kept().count(),
        quantile,
        lower,
        upper,
        mean,
    }
}

/// [`quantile_sorted`] of `sorted`, which may end in +∞ (diverged
/// episodes): +∞ where the interpolation reaches into an infinite sample,
/// instead of the NaN of ∞ − ∞ or 0·∞.
fn quantile_with_infinity(sorted: &[f64], q: f64) -> f64 {
    let v = quantile_sorted(sorted, q);
    if !v.is_nan() {
        return v;
    }
    let h = q * (sorted.len() - 1) as f64;
    let lo = h.floor() as usize;
    // h ≥ ⌊h⌋, so `<=` is h = ⌊h⌋: the quantile is a sample, no interpolation.
    if h <= lo as f64 { sorted[lo] } else { f64::INFINITY }
}

/// The mean of `values` summed in order; NaN (undefined) for none.
fn mean_of(values: impl Iterator<Item = f64>) -> f64 {
    let (sum, count) = values.fold((0.0, 0usize), |(s, c), v| (s + v, c + 1));
    if count == 0 { f64::NAN } else { sum / count as f64 }
}

impl Tube {
    /// `tube.csv`: `t, quantile, lower, upper, x_norm_mean`, one row per t;
    /// `inf` where diverged episodes put a value beyond every sample, an
    /// empty mean where no episode is running (module docs).
    pub fn csv(&self) -> String {
        let cell = |v: f64| if v.is_nan() { String::new() } else { fmt_number(v) };
        let mut s = String::from("t,quantile,lower,upper,x_norm_mean\n");
        for t in 0..self.quantile.len() {
            s.push_str(&format!(
                "{t},{},{},{},{}\n",
                cell(self.quantile[t]),
                cell(self.lower[t]),
                cell(self.upper[t]),
                cell(self.mean[t])
            ));
        }
        s
    }

    /// Two lines for a terminal.
    pub fn text(&self, name: &str) -> String {
        format!(
            "{name}: {} episodes × {} steps; {:.0}% quantile of |x_t| (δ = {}), {:.0}% band = order statistics {}–{}\n\
             steady quantile (t ≥ T/2) = {}, band max = {}, settles at t = {} ({}); \
             mean |x| (2nd half) = {}, mean ‖θ̂_T − θ*‖₂ = {}, MPC fraction = {}{}\n",
            self.episodes,
            self.steps,
            100.0 * self.level,
            self.delta,
            100.0 * self.coverage,
            self.band_order_statistics.0,
            self.band_order_statistics.1,
            marked::text(self.steady_quantile, marked::DIVERGED, |v| format!("{v:.4}")),
            marked::text(self.steady_upper, marked::DIVERGED, |v| format!("{v:.4}")),
            self.settling_time.map_or_else(|| marked::UNDEFINED.to_owned(), |t| t.to_string()),
            if self.settled { "no growth in the last quarter" } else { "STILL GROWING in the last quarter" },
            marked::text(self.mean_state_norm_second_half, marked::DIVERGED, |v| format!("{v:.4}")),
            marked::text(self.final_estimation_error, marked::DIVERGED, |v| format!("{v:.4e}")),
            marked::text(self.mpc_fraction, marked::DIVERGED, |v| format!("{v:.3}")),
            match self.diverged_episodes {
                0 => String::new(),
                k => format!("; {k} of {} episodes diverged (counted as |x_t| = +∞ from then on)", self.episodes),
            },
        )
    }
}

/// Writes `tube.csv`, `tube.svg` (when `figures` draws it,
/// [`StudyFigures::tube`](crate::StudyFigures::tube)) and `tube.json` into
/// `dir`, each atomically, for the config named `name`; returns the paths
/// (CSV, JSON, then the figure).
///
/// # Errors
/// [`SimError::Io`] when `dir` cannot be created or a file written,
/// [`SimError::Render`] when the JSON or the figure cannot be made.
pub fn write_tube(
    tube: &Tube,
    name: &str,
    dir: &std::path::Path,
    figures: &dyn crate::StudyFigures,
) -> Result<Vec<std::path::PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| SimError::io(dir, "cannot create the output directory", e))?;
    let (csv, json, svg) = (dir.join("tube.csv"), dir.join("tube.json"), dir.join("tube.svg"));
    lbmpc_sim::write_atomic(&csv, tube.csv().as_bytes())?;
    let figure = figures.tube(tube, name, &svg)?;
    if let Some(text) = &figure {
        lbmpc_sim::write_atomic(&svg, text.as_bytes())?;
    }
    let text = serde_json::to_string_pretty(tube)
        .map_err(|e| SimError::Render { path: json.clone(), message: e.to_string() })?;
    lbmpc_sim::write_atomic(&json, (text + "\n").as_bytes())?;
    let mut files = vec![csv, json];
    if figure.is_some() {
        files.push(svg);
    }
    Ok(files)
}

/// Bytes per CSV cell of `tube.csv`, generously (17 significant digits and a comma).
const CSV_CELL_BYTES: u64 = 24;

/// The peak memory of [`measure_tube`] and [`write_tube`], bytes: every
/// episode's trace (the quantiles at each t need all of them), the sorted
/// column, the four series and the text of `tube.csv`.
pub fn tube_memory(size: &lbmpc_sim::resources::Size) -> u64 {
    let (e, t1) = (size.episodes as u64, size.steps as u64 + 1);
    let trace = size.trace_bytes().saturating_add(std::mem::size_of::<EpisodeTrace>() as u64);
    lbmpc_sim::resources::BASE_BYTES
        .saturating_add(e.saturating_mul(trace + 8))
        .saturating_add(t1.saturating_mul(4 * 8 + 5 * CSV_CELL_BYTES))
}

/// Refuses a tube of `exp` that needs more memory than the machine has
/// (naming `--episodes` or `--steps` and the value that would fit), or more
/// disk than `out` has.
pub fn check_tube_resources(exp: &Experiment, out: &std::path::Path) -> Result<()> {
    use lbmpc_sim::resources::{Knob, Size, check_disk, check_memory};
    let size = Size::of(exp);
    let episodes = |v: u64| tube_memory(&Size { episodes: v as usize, ..size });
    let steps = |v: u64| tube_memory(&Size { steps: v as usize, ..size });
    let knobs = [
        Knob { flag: "--episodes", value: size.episodes as u64, best: 1, need: &episodes },
        Knob { flag: "--steps", value: size.steps as u64, best: 1, need: &steps },
    ];
    check_memory("the tube", tube_memory(&size), &knobs)?;
    check_disk((size.steps as u64 + 1).saturating_mul(5 * CSV_CELL_BYTES) + (4 << 20), out, "or lower --steps")
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // exact values compared exactly
mod tests {
    use super::*;
    use lbmpc_sim::EpisodeSummary;
    use lbmpc_switch::ControllerStats;

    /// A one-dimensional trace with |x_t| = `x_norm[t]`, diverged at
    /// `x_norm.len()` if that is before `steps + 1`.
    fn trace(x_norm: Vec<f64>, steps: usize) -> EpisodeTrace {
        let recorded = x_norm.len();
        let diverged_at = (recorded <= steps).then_some(recorded);
        let summary = EpisodeSummary {
            final_state_norm: x_norm.last().copied().unwrap_or(f64::NAN),
            mean_state_norm_second_half: 1.0,
            final_estimation_error: 0.5,
            mpc_fraction: 0.25,
            switches: 0,
            max_abs_input: 0.0,
            diverged_at,
        };
        EpisodeTrace {
            n: 1,
            x: x_norm.clone(),
            est_err: vec![0.5; recorded],
            mpc: vec![false; recorded],
            u: Vec::new(),
            x_norm,
            summary,
            stats: ControllerStats::default(),
        }
    }

    #[test]
    fn band_order_statistics_of_100_episodes() {
        // Exact rational arithmetic gives 78–93 for n = 100, q = 0.85, α = 0.05.
        assert_eq!(order_statistic_band(100, 0.15, 0.05), (78, 93));
        // Too few episodes for 95%: the sample range.
        assert_eq!(order_statistic_band(3, 0.15, 0.05), (1, 3));
    }

    #[test]
    fn the_band_holds_the_quantile_at_delta_1e_300() {
        let steps = 8;
        let traces: Vec<_> = (0..20).map(|e| trace((0..=steps).map(|t| (1 + e * t) as f64).collect(), steps)).collect();
        let tube = reduce(&traces, steps, &TubeOptions { delta: 1e-300, ..TubeOptions::default() });
        assert_eq!(tube.band_order_statistics, (20, 20));
        for t in 0..=steps {
            assert!(tube.lower[t] <= tube.quantile[t] && tube.quantile[t] <= tube.upper[t], "t = {t}: {tube:?}");
        }
    }

    #[test]
    fn diverged_episodes_count_as_infinite_and_leave_no_null() {
        let steps = 8;
        let mut traces: Vec<_> = (0..5).map(|e| trace(vec![1.0 + e as f64; steps + 1], steps)).collect();
        traces.push(trace(vec![2.0; 3], steps)); // diverged at t = 3
        let tube = reduce(&traces, steps, &TubeOptions::default());
        assert_eq!(tube.diverged_episodes, 1);
        // The 85% quantile of 6 values interpolates at h = 0.85·5 = 4.25
        // between the 5th and the 6th sorted value: finite while all run,
        // +∞ once one has left.
        assert_eq!(tube.quantile[0], 4.0 + 0.25 * (5.0 - 4.0));
        assert_eq!(tube.quantile[3], f64::INFINITY);
        assert_eq!(tube.upper[3], f64::INFINITY);
        assert_eq!(tube.mean[2], (1.0 + 2.0 + 3.0 + 4.0 + 5.0 + 2.0) / 6.0);
        assert_eq!(tube.mean[3], (1.0 + 2.0 + 3.0 + 4.0 + 5.0) / 5.0);
        assert_eq!(quantile_with_infinity(&[1.0, 2.0, f64::INFINITY], 0.5), 2.0);
        assert_eq!(quantile_with_infinity(&[1.0, 2.0, f64::INFINITY], 0.75), f64::INFINITY);
        assert!(!tube.settled && tube.steady_quantile == f64::INFINITY && tube.settling_time.is_none());
        assert_eq!(tube.mpc_fraction, 0.25);
        let json = serde_json::to_string(&tube).unwrap();
        assert!(!json.contains("null") && !json.contains("NaN"), "{json}");
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert_eq!(v["steady_quantile"], "+∞ (diverged)");
        assert_eq!(v["settling_time"], "undefined");
        assert_eq!(v["diverged_episodes"], 1);
        let csv = tube.csv();
        assert!(!csv.contains("NaN"), "{csv}");
        assert!(csv.lines().nth(5).unwrap().starts_with("4,inf,"), "{csv}");
        assert!(tube.text("x").contains("1 of 6 episodes diverged"), "{}", tube.text("x"));
        // Every episode diverged at t = 0: the means are undefined, marked so.
        let tube = reduce(&[trace(vec![], steps), trace(vec![], steps)], steps, &TubeOptions::default());
        let v: serde_json::Value = serde_json::to_value(&tube).unwrap();
        assert_eq!(v["mean_state_norm_second_half"], "undefined");
        assert!(tube.csv().lines().nth(1).unwrap().ends_with("inf,inf,inf,"), "{}", tube.csv());
    }
}
