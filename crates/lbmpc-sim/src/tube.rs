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

use crate::ensemble::quantile_sorted;
use crate::episode::{EpisodeTrace, run_episode};
use crate::error::{Result, SimError};
use crate::experiment::Experiment;
use crate::output::fmt_number;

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
    let (pool, _) = crate::ensemble::thread_pool(options.threads)?;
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

/// Points drawn per curve of `tube.svg` (every k-th t, and the last).
#[cfg(feature = "plot")]
const MAX_POINTS: usize = 2000;

#[cfg(feature = "plot")]
impl Tube {
    /// `tube.svg`: the quantile (line), its band (shaded) and the mean of
    /// |x_t| (dashed grey) over t, on a log axis; `path` only names the
    /// file in errors. (Feature `plot`.)
    pub fn svg(&self, name: &str, path: &std::path::Path) -> Result<String> {
        use crate::plot;
        use plotters::prelude::*;
        let stride = (self.quantile.len()).div_ceil(MAX_POINTS).max(1);
        let mut ts: Vec<usize> = (0..self.quantile.len()).step_by(stride).collect();
        if ts.last() != Some(&self.steps) {
            ts.push(self.steps);
        }
        let positive = |v: f64| v.is_finite() && v > 0.0;
        let all = self.lower.iter().chain(&self.upper).chain(&self.mean).copied().filter(|v| positive(*v));
        let (lo, hi) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
        let (lo, hi) = if lo < hi { (lo / 1.5, hi * 1.5) } else { (1e-3, 1.0) };
        let clamp = |v: f64| v.max(lo);
        let title = format!("{name} — {:.0}% quantile of |x_t| across {} episodes", 100.0 * self.level, self.episodes);
        let caption = format!(
            "shaded: {:.0}% distribution-free band (order statistics {}–{}); dashed: mean |x_t|",
            100.0 * self.coverage,
            self.band_order_statistics.0,
            self.band_order_statistics.1
        );
        plot::render(path, (1000, 560), &title, |area| {
            let e = plot::err;
            let mut chart = plot::panel(area, &caption, 15, (36, 64))
                .build_cartesian_2d(0.0..self.steps.max(1) as f64, (lo..hi).log_scale())
                .map_err(e)?;
            plot::time_mesh(&mut chart, "|x_t|", true)?;
            let blue = RGBColor(31, 119, 180);
            let band: Vec<(f64, f64)> = ts
                .iter()
                .map(|&t| (t as f64, clamp(self.upper[t])))
                .chain(ts.iter().rev().map(|&t| (t as f64, clamp(self.lower[t]))))
                .collect();
            plot::band(&mut chart, band, blue.mix(0.2).filled())?;
            let line = |v: &[f64]| ts.iter().map(|&t| (t as f64, clamp(v[t]))).collect::<Vec<_>>();
            chart.draw_series(LineSeries::new(line(&self.quantile), blue.stroke_width(2))).map_err(e)?;
            chart
                .draw_series(DashedLineSeries::new(line(&self.mean), 6, 4, RGBColor(90, 90, 90).stroke_width(1)))
                .map_err(e)?;
            Ok(())
        })
    }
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
