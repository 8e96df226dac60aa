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
//! P(Bin(E, q) ≥ l) ≥ 1 − α/2 and P(Bin(E, q) ≤ u − 1) ≥ 1 − α/2, so it
//! covers the true q-quantile of |x_t| with probability ≥ 1 − α
//! ([`TubeOptions::alpha`], default 0.05), pointwise in t, whatever the
//! distribution.

use rayon::prelude::*;
use serde::Serialize;

use lbmpc_sim::Experiment;
use lbmpc_sim::fmt_number;
use lbmpc_sim::quantile_sorted;
use lbmpc_sim::{EpisodeTrace, run_episode};
use lbmpc_sim::{Result, SimError};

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
    /// The mean of the quantile over the second half (t ≥ T/2).
    pub steady_quantile: f64,
    /// The largest upper band end over the second half.
    pub steady_upper: f64,
    /// The first t from which the quantile stays ≤ `steady_upper` (the
    /// transient is over: the tube has settled into its band).
    pub settling_time: usize,
    /// Whether the quantile over the last quarter stays within the band of
    /// the third quarter (max upper end of the third quarter ≥ max quantile
    /// of the last quarter): the tube does not keep growing.
    pub settled: bool,
    /// Mean over episodes of the mean of |x_t| over t = ⌊T/2⌋, …, T.
    pub mean_state_norm_second_half: f64,
    /// Mean over episodes of ‖θ̂_T − θ*‖₂.
    pub final_estimation_error: f64,
    /// Mean over episodes of the MPC fraction.
    pub mpc_fraction: f64,
}

/// P(Bin(n, q) ≤ k).
fn binomial_cdf(k: usize, n: usize, q: f64) -> f64 {
    let mut pmf = (1.0 - q).powi(n as i32);
    let mut cdf = 0.0;
    for i in 0..=k.min(n) {
        cdf += pmf;
        pmf *= (n - i) as f64 / (i + 1) as f64 * q / (1.0 - q);
    }
    cdf.min(1.0)
}

/// The 1-based order statistics (l, u) of the distribution-free band
/// (module docs); clamped to 1..=n where the sample is too small for the
/// nominal coverage (then the band is the sample range).
pub fn band_order_statistics(n: usize, q: f64, alpha: f64) -> (usize, usize) {
    // Largest l with P(B ≥ l) ≥ 1 − α/2, i.e. P(B ≤ l − 1) ≤ α/2.
    let l = (1..=n).take_while(|&l| binomial_cdf(l - 1, n, q) <= alpha / 2.0).last().unwrap_or(1);
    // Smallest u with P(B ≤ u − 1) ≥ 1 − α/2.
    let u = (1..=n).find(|&u| binomial_cdf(u - 1, n, q) >= 1.0 - alpha / 2.0).unwrap_or(n);
    (l, u)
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
    let (l, u) = band_order_statistics(e, level, options.alpha);
    let (mut quantile, mut lower, mut upper, mut mean) = (vec![], vec![], vec![], vec![]);
    let mut column = vec![0.0; e];
    for t in 0..=steps {
        for (c, tr) in column.iter_mut().zip(traces) {
            *c = tr.x_norm[t];
        }
        mean.push(column.iter().sum::<f64>() / e as f64);
        column.sort_by(f64::total_cmp);
        quantile.push(quantile_sorted(&column, level));
        lower.push(column[l - 1]);
        upper.push(column[u - 1]);
    }
    let half = steps / 2;
    let second = &quantile[half..];
    let steady_quantile = second.iter().sum::<f64>() / second.len() as f64;
    let steady_upper = upper[half..].iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let settling_time = quantile.iter().rposition(|&q| q > steady_upper).map_or(0, |t| t + 1);
    let (q3, q4) = (steps / 2 + 1..=3 * steps / 4, 3 * steps / 4 + 1..=steps);
    let max = |v: &[f64], r: std::ops::RangeInclusive<usize>| r.map(|t| v[t]).fold(f64::NEG_INFINITY, f64::max);
    let settled = steps >= 4 && max(&quantile, q4) <= max(&upper, q3);
    let avg = |f: &dyn Fn(&EpisodeTrace) -> f64| traces.iter().map(f).sum::<f64>() / e as f64;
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
        quantile,
        lower,
        upper,
        mean,
    }
}

impl Tube {
    /// `tube.csv`: `t, quantile, lower, upper, x_norm_mean`, one row per t.
    pub fn csv(&self) -> String {
        let mut s = String::from("t,quantile,lower,upper,x_norm_mean\n");
        for t in 0..self.quantile.len() {
            s.push_str(&format!(
                "{t},{},{},{},{}\n",
                fmt_number(self.quantile[t]),
                fmt_number(self.lower[t]),
                fmt_number(self.upper[t]),
                fmt_number(self.mean[t])
            ));
        }
        s
    }

    /// Two lines for a terminal.
    pub fn text(&self, name: &str) -> String {
        format!(
            "{name}: {} episodes × {} steps; {:.0}% quantile of |x_t| (δ = {}), {:.0}% band = order statistics {}–{}\n\
             steady quantile (t ≥ T/2) = {:.4}, band max = {:.4}, settles at t = {} ({}); \
             mean |x| (2nd half) = {:.4}, mean ‖θ̂_T − θ*‖₂ = {:.4e}, MPC fraction = {:.3}\n",
            self.episodes,
            self.steps,
            100.0 * self.level,
            self.delta,
            100.0 * self.coverage,
            self.band_order_statistics.0,
            self.band_order_statistics.1,
            self.steady_quantile,
            self.steady_upper,
            self.settling_time,
            if self.settled { "no growth in the last quarter" } else { "STILL GROWING in the last quarter" },
            self.mean_state_norm_second_half,
            self.final_estimation_error,
            self.mpc_fraction,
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
mod tests {
    use super::*;

    #[test]
    fn band_order_statistics_match_the_binomial_by_hand() {
        // n = 100, q = 0.85: mean 85, sd 3.57; the 95% band is about 85 ± 7.
        let (l, u) = band_order_statistics(100, 0.85, 0.05);
        assert!(binomial_cdf(l - 1, 100, 0.85) <= 0.025 && binomial_cdf(l, 100, 0.85) > 0.025, "{l}");
        assert!(binomial_cdf(u - 1, 100, 0.85) >= 0.975 && binomial_cdf(u - 2, 100, 0.85) < 0.975, "{u}");
        assert!((77..=79).contains(&l) && (91..=93).contains(&u), "{l} {u}");
        // Too few episodes for 95%: the sample range.
        assert_eq!(band_order_statistics(3, 0.85, 0.05), (1, 3));
        assert!((binomial_cdf(100, 100, 0.3) - 1.0).abs() < 1e-12);
    }
}
