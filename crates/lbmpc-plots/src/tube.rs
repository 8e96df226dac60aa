//! `tube.svg` of `lbmpc tube`.

use std::path::Path;

use lbmpc_sim::Result;
use lbmpc_studies::tube::Tube;
use plotters::prelude::*;

use crate::chart as plot;

/// Points drawn per curve of `tube.svg` (every k-th t, and the last).
const MAX_POINTS: usize = 2000;

/// `tube.svg`: the quantile (line), its band (shaded) and the mean of
/// |x_t| (dashed grey) over t, on a log axis; `path` only names the file in
/// errors.
pub fn tube_svg(tube: &Tube, name: &str, path: &Path) -> Result<String> {
    let stride = (tube.quantile.len()).div_ceil(MAX_POINTS).max(1);
    let mut ts: Vec<usize> = (0..tube.quantile.len()).step_by(stride).collect();
    if ts.last() != Some(&tube.steps) {
        ts.push(tube.steps);
    }
    let positive = |v: f64| v.is_finite() && v > 0.0;
    let all = tube.lower.iter().chain(&tube.upper).chain(&tube.mean).copied().filter(|v| positive(*v));
    let (lo, hi) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    let (lo, hi) = if lo < hi { (lo / 1.5, hi * 1.5) } else { (1e-3, 1.0) };
    // Into the drawn range: a +∞ of diverged episodes is drawn at the top,
    // an undefined mean (no episode running) at the bottom; finite values
    // are already within it.
    let clamp = |v: f64| if v.is_nan() { lo } else { v.clamp(lo, hi) };
    let title = format!("{name} — {:.0}% quantile of |x_t| across {} episodes", 100.0 * tube.level, tube.episodes);
    let caption = format!(
        "shaded: {:.0}% distribution-free band (order statistics {}–{}); dashed: mean |x_t|",
        100.0 * tube.coverage,
        tube.band_order_statistics.0,
        tube.band_order_statistics.1
    );
    plot::render(path, (1000, 560), &title, |area| {
        let e = plot::err;
        let mut chart = plot::panel(area, &caption, 15, (36, 64))
            .build_cartesian_2d(0.0..tube.steps.max(1) as f64, (lo..hi).log_scale())
            .map_err(e)?;
        plot::time_mesh(&mut chart, "|x_t|", true)?;
        let blue = RGBColor(31, 119, 180);
        let band: Vec<(f64, f64)> = ts
            .iter()
            .map(|&t| (t as f64, clamp(tube.upper[t])))
            .chain(ts.iter().rev().map(|&t| (t as f64, clamp(tube.lower[t]))))
            .collect();
        plot::band(&mut chart, band, blue.mix(0.2).filled())?;
        let line = |v: &[f64]| ts.iter().map(|&t| (t as f64, clamp(v[t]))).collect::<Vec<_>>();
        chart.draw_series(LineSeries::new(line(&tube.quantile), blue.stroke_width(2))).map_err(e)?;
        chart
            .draw_series(DashedLineSeries::new(line(&tube.mean), 6, 4, RGBColor(90, 90, 90).stroke_width(1)))
            .map_err(e)?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tube(quantile: Vec<f64>, mean: Vec<f64>) -> Tube {
        Tube {
            level: 0.85,
            delta: 0.05,
            coverage: 0.95,
            episodes: 3,
            steps: quantile.len() - 1,
            band_order_statistics: (1, 3),
            lower: quantile.iter().map(|q| q / 2.0).collect(),
            upper: quantile.iter().map(|q| q * 2.0).collect(),
            quantile,
            mean,
            steady_quantile: 1.0,
            steady_upper: 2.0,
            settling_time: Some(0),
            settled: true,
            mean_state_norm_second_half: 1.0,
            final_estimation_error: 0.1,
            mpc_fraction: 0.5,
            diverged_episodes: 0,
        }
    }

    #[test]
    fn the_tube_figure_is_well_formed_for_any_name_and_infinite_values() {
        let t = tube(vec![4.0, 2.0, f64::INFINITY, f64::INFINITY], vec![3.0, 1.5, 1.0, f64::NAN]);
        let svg = tube_svg(&t, "x\u{1}<&\"'>\u{8}", Path::new("tube.svg")).unwrap();
        crate::chart::tests::well_formed(&svg).unwrap();
        assert!(svg.contains("x\u{fffd}&lt;&amp;&quot;&apos;&gt;\u{fffd}"));
        assert!(!svg.contains("inf") && !svg.contains("NaN"), "{svg}");
    }
}
