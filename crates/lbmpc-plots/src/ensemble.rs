//! The figures of a run (`figure.svg`, `states.svg`, `estimation_error.svg`).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::chart::{Res, band, err, labelled_band, labelled_line, legend, panel, render, time_mesh};
use lbmpc_sim::aggregate::MAX_POINTS;
use lbmpc_sim::{Band, Ensemble, Experiment, Result};

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// The time steps drawn: every k-th, and always the last.
fn sample_times(steps: usize) -> Vec<usize> {
    let stride = (steps + 1).div_ceil(MAX_POINTS).max(1);
    let mut ts: Vec<usize> = (0..=steps).step_by(stride).collect();
    if ts.last() != Some(&steps) {
        ts.push(steps);
    }
    ts
}

struct Ctx<'a> {
    ens: &'a Ensemble,
    ts: Vec<usize>,
    t_max: f64,
}

/// The centered moving average over `window` entries (shorter at the ends).
fn moving_average(v: &[f64], window: usize) -> Vec<f64> {
    let half = window / 2;
    let mut prefix = Vec::with_capacity(v.len() + 1);
    prefix.push(0.0);
    for x in v {
        prefix.push(prefix.last().copied().unwrap_or(0.0) + x);
    }
    (0..v.len())
        .map(|i| {
            let (lo, hi) = (i.saturating_sub(half), (i + half + 1).min(v.len()));
            (prefix[hi] - prefix[lo]) / (hi - lo) as f64
        })
        .collect()
}

fn range_of<'a>(values: impl Iterator<Item = &'a f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    if lo > hi {
        return (0.0, 1.0);
    }
    let pad = 0.05 * (hi - lo).max(1e-12);
    (lo - pad, hi + pad)
}

impl Ctx<'_> {
    /// The points (t, v_t) at the sampled times, skipping NaN (quantiles
    /// off their grid, steps after every episode diverged).
    fn line(&self, v: &[f64]) -> Vec<(f64, f64)> {
        self.ts.iter().filter(|&&t| !v[t].is_nan()).map(|&t| (t as f64, v[t])).collect()
    }

    fn band_polygon(&self, band: &Band) -> Vec<(f64, f64)> {
        let mut pts = self.line(&band.q95);
        pts.extend(self.ts.iter().rev().filter(|&&t| !band.q05[t].is_nan()).map(|&t| (t as f64, band.q05[t])));
        pts
    }

    fn states<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Res {
        let bands = &self.ens.series.x;
        let (lo, hi) = range_of(bands.iter().flat_map(|b| b.q05.iter().chain(&b.q95)));
        let mut chart = panel(area, "state components x_i: mean and 5–95 % band", 18, (36, 56))
            .build_cartesian_2d(0.0..self.t_max, lo..hi)
            .map_err(err)?;
        time_mesh(&mut chart, "x_i", false)?;
        for (i, b) in bands.iter().enumerate() {
            let color = COLORS[i % COLORS.len()];
            band(&mut chart, self.band_polygon(b), color.mix(0.18).filled())?;
            labelled_line(&mut chart, self.line(&b.mean), color.stroke_width(2), format!("x{} mean", i + 1))?;
        }
        legend(&mut chart, SeriesLabelPosition::UpperRight)
    }

    fn norm_panel<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Res {
        let b = &self.ens.series.x_norm;
        let (_, hi) = range_of(b.q95.iter());
        let mut chart = panel(area, "|x_t|: mean, median and 5–95 % band", 18, (36, 56))
            .build_cartesian_2d(0.0..self.t_max, 0.0..hi.max(1e-12))
            .map_err(err)?;
        time_mesh(&mut chart, "|x_t|", false)?;
        self.band_with_lines(&mut chart, b, COLORS[0])?;
        legend(&mut chart, SeriesLabelPosition::UpperRight)
    }

    /// The 5–95 % band, the mean and the median (a darker shade) of `b`.
    fn band_with_lines<'a, DB, CT>(&self, chart: &mut ChartContext<'a, DB, CT>, b: &Band, color: RGBColor) -> Res
    where
        DB: DrawingBackend + 'a,
        CT: CoordTranslate<From = (f64, f64)>,
    {
        labelled_band(chart, self.band_polygon(b), color.mix(0.2).filled(), "5–95 % band")?;
        labelled_line(chart, self.line(&b.mean), color.stroke_width(2), "mean")?;
        let dark = RGBColor(color.0 / 2, color.1 / 2, color.2 / 2);
        labelled_line(chart, self.line(&b.q50), dark.stroke_width(1), "median")
    }

    fn error_panel<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Res {
        let b = &self.ens.series.est_err;
        let positive = |v: &&f64| **v > 0.0 && v.is_finite();
        let lo = b.q05.iter().filter(positive).fold(f64::INFINITY, |a, &b| a.min(b));
        let hi = b.q95.iter().chain(&b.mean).filter(positive).fold(0.0_f64, |a, &b| a.max(b));
        let (lo, hi) = if lo.is_finite() && hi > 0.0 { (lo / 1.5, hi * 1.5) } else { (1e-3, 1.0) };
        // Zeros (impossible for a finite ψ, but cheap to guard) are drawn at the bottom.
        let clamp = |b: &Band| Band {
            mean: b.mean.iter().map(|v| v.max(lo)).collect(),
            q05: b.q05.iter().map(|v| v.max(lo)).collect(),
            q50: b.q50.iter().map(|v| v.max(lo)).collect(),
            q95: b.q95.iter().map(|v| v.max(lo)).collect(),
            var: Vec::new(), // not drawn
        };
        let mut chart = panel(area, "estimation error ‖θ̂_t − θ*‖₂ (log scale)", 18, (36, 64))
            .build_cartesian_2d(0.0..self.t_max, (lo..hi).log_scale())
            .map_err(err)?;
        time_mesh(&mut chart, "‖θ̂_t − θ*‖₂", true)?;
        self.band_with_lines(&mut chart, &clamp(b), COLORS[3])?;
        legend(&mut chart, SeriesLabelPosition::UpperRight)
    }

    fn mpc_panel<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Res {
        let mut chart = panel(area, "fraction of episodes in MPC mode", 18, (36, 56))
            .build_cartesian_2d(0.0..self.t_max, 0.0..1.05)
            .map_err(err)?;
        time_mesh(&mut chart, "MPC fraction", false)?;
        let raw = &self.ens.series.mpc_fraction;
        let window = (raw.len() / 100).max(1);
        labelled_line(&mut chart, self.line(raw), COLORS[2].mix(0.35).stroke_width(1), "per step")?;
        let average = self.line(&moving_average(raw, window));
        labelled_line(&mut chart, average, COLORS[2].stroke_width(2), format!("moving average over {window} steps"))?;
        legend(&mut chart, SeriesLabelPosition::UpperRight)
    }
}

/// The figures of a run as (file name, SVG text): `figure.svg` (all four
/// panels), `states.svg` (x_i and |x_t|) and `estimation_error.svg` (the
/// estimation error and the MPC fraction). `dir` is only used in messages.
pub fn figures(exp: &Experiment, ens: &Ensemble, dir: &Path) -> Result<Vec<(&'static str, String)>> {
    let ctx = Ctx { ens, ts: sample_times(ens.steps), t_max: ens.steps.max(1) as f64 };
    let title = format!("States and estimation errors ensemble — {} ({} episodes)", exp.name, ens.episodes.len());
    let figure = render(&dir.join("figure.svg"), (1400, 1000), &title, |area| {
        let panels = area.split_evenly((2, 2));
        ctx.states(&panels[0])?;
        ctx.norm_panel(&panels[1])?;
        ctx.error_panel(&panels[2])?;
        ctx.mpc_panel(&panels[3])
    })?;
    let states = render(&dir.join("states.svg"), (1400, 520), &format!("States — {}", exp.name), |area| {
        let panels = area.split_evenly((1, 2));
        ctx.states(&panels[0])?;
        ctx.norm_panel(&panels[1])
    })?;
    let error =
        render(&dir.join("estimation_error.svg"), (1400, 520), &format!("Estimation error — {}", exp.name), |area| {
            let panels = area.split_evenly((1, 2));
            ctx.error_panel(&panels[0])?;
            ctx.mpc_panel(&panels[1])
        })?;
    Ok(vec![("figure.svg", figure), ("states.svg", states), ("estimation_error.svg", error)])
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // exact values compared exactly
mod tests {
    use super::*;

    #[test]
    fn sampled_times_cover_both_ends_and_stay_few() {
        for steps in [1, 10, 1499, 1500, 8000, 100_000] {
            let ts = sample_times(steps);
            assert_eq!((ts[0], *ts.last().unwrap()), (0, steps));
            assert!(ts.len() <= MAX_POINTS + 1, "{steps}: {}", ts.len());
            assert!(ts.windows(2).all(|w| w[0] < w[1]));
        }
    }

    #[test]
    fn the_moving_average_is_centered_and_exact_on_constants() {
        let avg = moving_average(&[1.0, 1.0, 1.0, 4.0], 3);
        assert!((avg[0] - 1.0).abs() < 1e-15 && (avg[2] - 2.0).abs() < 1e-15 && (avg[3] - 2.5).abs() < 1e-15);
        assert_eq!(moving_average(&[0.5, 0.25], 1), vec![0.5, 0.25]);
    }
}
