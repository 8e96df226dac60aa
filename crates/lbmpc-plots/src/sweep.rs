//! SVG figures of a finished sweep.
//!
//! - One swept parameter: `sweep.svg`, every [`Metric`] against the
//!   parameter — the ensemble mean (line and markers) and the 5–95 % band
//!   of the episodes' values (shaded, with whiskers at the grid points).
//!   A numeric parameter is drawn on a log axis when its values are
//!   positive and span two decades or more; other values (strings, arrays)
//!   are drawn as categories in the order written.
//! - Two swept parameters: `heatmap_<metric>.svg`, the ensemble mean of one
//!   metric (`--metric`) on the grid — the first parameter (in grid order)
//!   on the vertical axis, the second on the horizontal — with the value in
//!   each cell, a bold border where condition `condition_ISS` (as stated)
//!   holds and "✓ cor." where the corollary's premises hold. The colour
//!   scale is logarithmic when the values are positive and span two decades.
//! - Three or more parameters: no figure (`sweep.csv` has everything).

use std::path::Path;

use plotters::coord::Shift;
use plotters::coord::ranged1d::SegmentValue;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use lbmpc_sim::Result;
use lbmpc_studies::sweep::record::{CombinationResult, Manifest, ManifestParameter, Metric, Stats};

use crate::chart::{self, Res, err, render};

const BLUE: RGBColor = RGBColor(31, 119, 180);

/// The figures of a complete sweep as (file name, SVG text); `dir` is only
/// used in messages.
pub fn figures(
    manifest: &Manifest,
    results: &[CombinationResult],
    metric: Metric,
    dir: &Path,
) -> Result<Vec<(String, String)>> {
    Ok(match manifest.parameters.as_slice() {
        [p] => {
            let name = "sweep.svg";
            vec![(name.to_owned(), line_figure(manifest, p, results, &dir.join(name))?)]
        }
        [rows, cols] => {
            let name = format!("heatmap_{metric}.svg");
            let svg = heatmap(manifest, rows, cols, results, metric, &dir.join(&name))?;
            vec![(name, svg)]
        }
        _ => Vec::new(),
    })
}

/// A number for a tick label or a cell: up to 3 significant digits.
pub(crate) fn short(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || !v.is_finite() {
        format!("{v}")
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.2e}").replace(".00e", "e").replace("0e", "e")
    } else {
        let digits = (2 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.digits$}");
        if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_owned() } else { s }
    }
}

/// Where a parameter's values go on an axis.
struct Axis {
    /// The coordinate of each value.
    positions: Vec<f64>,
    labels: Vec<String>,
    range: (f64, f64),
    log: bool,
    categorical: bool,
}

impl Axis {
    fn of(p: &ManifestParameter) -> Self {
        let numbers: Option<Vec<f64>> =
            p.values.iter().map(|v| v.as_f64().filter(|x| x.is_finite() && !v.is_boolean())).collect();
        let Some(numbers) = numbers else {
            let k = p.values.len();
            return Self {
                positions: (0..k).map(|i| i as f64).collect(),
                labels: p.labels.clone(),
                range: (-0.5, k as f64 - 0.5),
                log: false,
                categorical: true,
            };
        };
        let (lo, hi) = numbers.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| (l.min(x), h.max(x)));
        let log = lo > 0.0 && hi / lo >= 100.0;
        let positions: Vec<f64> = if log { numbers.iter().map(|x| x.log10()).collect() } else { numbers };
        let (lo, hi) = if log { (lo.log10(), hi.log10()) } else { (lo, hi) };
        let pad = if hi > lo { 0.05 * (hi - lo) } else { 0.5 * lo.abs().max(1.0) };
        Self { positions, labels: p.labels.clone(), range: (lo - pad, hi + pad), log, categorical: false }
    }

    fn tick(&self, v: f64) -> String {
        if self.categorical {
            let i = v.round();
            if (v - i).abs() < 1e-6 && i >= 0.0 {
                return self.labels.get(i as usize).cloned().unwrap_or_default();
            }
            return String::new();
        }
        short(if self.log { 10f64.powf(v) } else { v })
    }
}

fn y_range(stats: &[Stats]) -> (f64, f64) {
    let (lo, hi) = stats
        .iter()
        .flat_map(|s| [s.q05, s.q95, s.mean])
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
    if lo > hi {
        return (0.0, 1.0);
    }
    let pad = if hi > lo { 0.08 * (hi - lo) } else { 0.5 * lo.abs().max(1e-3) };
    (lo - pad, hi + pad)
}

fn line_figure(
    manifest: &Manifest,
    p: &ManifestParameter,
    results: &[CombinationResult],
    path: &Path,
) -> Result<String> {
    let axis = Axis::of(p);
    // One result per value (index = value index); drawn in x order.
    let mut order: Vec<usize> = (0..results.len().min(axis.positions.len())).collect();
    order.sort_by(|&a, &b| axis.positions[a].total_cmp(&axis.positions[b]));
    let title = format!("{} — metrics vs {} (mean, 5–95 % band across episodes)", manifest.name, p.path);
    render(path, (1400, 1250), &title, |area| {
        for (panel, metric) in area.split_evenly((3, 2)).iter().zip(Metric::ALL) {
            let stats: Vec<Stats> = order.iter().map(|&i| results[i].metrics.get(metric)).collect();
            let xs: Vec<f64> = order.iter().map(|&i| axis.positions[i]).collect();
            let (ylo, yhi) = y_range(&stats);
            let caption = format!("{} ({})", metric.label(), metric.name());
            let mut chart = chart::panel(panel, &caption, 18, (40, 64))
                .build_cartesian_2d(axis.range.0..axis.range.1, ylo..yhi)
                .map_err(err)?;
            chart::mesh(&mut chart)
                .x_desc(if axis.log { format!("{} (log scale)", p.path) } else { p.path.clone() })
                .x_label_formatter(&|v| axis.tick(*v))
                .y_label_formatter(&|v| short(*v))
                .draw()
                .map_err(err)?;
            if xs.len() >= 2 {
                let mut band: Vec<(f64, f64)> = xs.iter().zip(&stats).map(|(&x, s)| (x, s.q95)).collect();
                band.extend(xs.iter().zip(&stats).rev().map(|(&x, s)| (x, s.q05)));
                chart::labelled_band(&mut chart, band, BLUE.mix(0.18).filled(), "5–95 % of episodes")?;
            }
            chart
                .draw_series(
                    xs.iter().zip(&stats).map(|(&x, s)| PathElement::new(vec![(x, s.q05), (x, s.q95)], BLUE.mix(0.5))),
                )
                .map_err(err)?;
            let means = xs.iter().zip(&stats).map(|(&x, s)| (x, s.mean)).collect();
            chart::labelled_line(&mut chart, means, BLUE.stroke_width(2), "mean")?;
            chart
                .draw_series(xs.iter().zip(&stats).map(|(&x, s)| Circle::new((x, s.mean), 4, BLUE.filled())))
                .map_err(err)?;
            chart::legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        }
        Ok(())
    })
}

/// Viridis, piecewise linear through 9 of its colours; `t` ∈ [0, 1].
pub(crate) fn viridis(t: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 9] = [
        (68, 1, 84),
        (71, 44, 122),
        (59, 81, 139),
        (44, 113, 142),
        (33, 144, 141),
        (39, 173, 129),
        (92, 200, 99),
        (170, 220, 50),
        (253, 231, 37),
    ];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let x = t * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + f * (f64::from(b) - f64::from(a))).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The colour scale of the heat map: value → t ∈ [0, 1].
pub(crate) struct Scale {
    lo: f64,
    hi: f64,
    log: bool,
}

impl Scale {
    pub(crate) fn of(values: &[f64]) -> Self {
        Self::with_log(values, true)
    }

    /// A linear scale (for values already on a log-like axis).
    pub(crate) fn linear(values: &[f64]) -> Self {
        Self::with_log(values, false)
    }

    fn with_log(values: &[f64], allow_log: bool) -> Self {
        let (lo, hi) = values
            .iter()
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| (l.min(v), h.max(v)));
        if lo > hi {
            return Self { lo: 0.0, hi: 1.0, log: false };
        }
        let log = allow_log && lo > 0.0 && hi / lo >= 100.0;
        let (lo, hi) = if log { (lo.log10(), hi.log10()) } else { (lo, hi) };
        let (lo, hi) = if hi > lo { (lo, hi) } else { (lo - 0.5, hi + 0.5) };
        Self { lo, hi, log }
    }

    fn coord(&self, v: f64) -> f64 {
        if self.log { v.log10() } else { v }
    }

    pub(crate) fn t(&self, v: f64) -> f64 {
        (self.coord(v) - self.lo) / (self.hi - self.lo)
    }
}

fn heatmap(
    manifest: &Manifest,
    rows: &ManifestParameter,
    cols: &ManifestParameter,
    results: &[CombinationResult],
    metric: Metric,
    path: &Path,
) -> Result<String> {
    let (nr, nc) = (rows.values.len(), cols.values.len());
    let at = |r: usize, c: usize| results.get(r * nc + c);
    let values: Vec<f64> = results.iter().map(|r| r.metrics.get(metric).mean).collect();
    let scale = Scale::of(&values);
    let title = format!("{} — mean of {} over the episodes", manifest.name, metric.name());
    let width = (260 + 110 * nc as u32).clamp(900, 2400);
    let height = (200 + 70 * nr as u32).clamp(600, 2000);
    render(path, (width, height), &title, |area| {
        let (main, bar) = area.split_horizontally(width - 150);
        let caption = "bold border: condition_ISS (as stated) holds; ✓ cor.: the corollary's premises hold";
        let mut chart = chart::panel(&main, caption, 16, (48, 110))
            // An i32 range a..b is segmented into b − a + 1 cells: 0..k−1 gives k.
            .build_cartesian_2d((0..nc as i32 - 1).into_segmented(), (0..nr as i32 - 1).into_segmented())
            .map_err(err)?;
        let label = |labels: &[String], v: &SegmentValue<i32>| match v {
            SegmentValue::CenterOf(i) | SegmentValue::Exact(i) => {
                usize::try_from(*i).ok().and_then(|i| labels.get(i)).cloned().unwrap_or_default()
            }
            SegmentValue::Last => String::new(),
        };
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(nc + 1)
            .y_labels(nr + 1)
            .x_desc(cols.path.as_str())
            .y_desc(rows.path.as_str())
            .x_label_formatter(&|v| label(&cols.labels, v))
            .y_label_formatter(&|v| label(&rows.labels, v))
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 16))
            .draw()
            .map_err(err)?;
        let cell = |r: usize, c: usize| {
            let (r, c) = (r as i32, c as i32);
            [(SegmentValue::Exact(c), SegmentValue::Exact(r)), (SegmentValue::Exact(c + 1), SegmentValue::Exact(r + 1))]
        };
        let cells: Vec<(usize, usize)> = (0..nr).flat_map(|r| (0..nc).map(move |c| (r, c))).collect();
        chart
            .draw_series(cells.iter().filter_map(|&(r, c)| {
                let v = at(r, c)?.metrics.get(metric).mean;
                let color = if v.is_finite() { viridis(scale.t(v)) } else { RGBColor(200, 200, 200) };
                Some(Rectangle::new(cell(r, c), color.filled()))
            }))
            .map_err(err)?;
        // A closed path, not an unfilled Rectangle: plotters' SVG backend
        // drops the stroke width of unfilled rectangles.
        let outline = |r: usize, c: usize| {
            let (r, c) = (r as i32, c as i32);
            let corner = |dc: i32, dr: i32| (SegmentValue::Exact(c + dc), SegmentValue::Exact(r + dr));
            vec![corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1), corner(0, 0)]
        };
        chart
            .draw_series(cells.iter().filter_map(|&(r, c)| {
                at(r, c)
                    .filter(|res| res.verdicts.condition_iss)
                    .map(|_| PathElement::new(outline(r, c), BLACK.stroke_width(4)))
            }))
            .map_err(err)?;
        for &(r, c) in &cells {
            let Some(res) = at(r, c) else { continue };
            let v = res.metrics.get(metric).mean;
            let light = !v.is_finite() || scale.t(v) > 0.6;
            let color = if light { BLACK } else { WHITE };
            let text = if res.verdicts.corollary { format!("{} ✓ cor.", short(v)) } else { short(v) };
            let style = ("sans-serif", 15).into_font().color(&color).pos(Pos::new(HPos::Center, VPos::Center));
            let (ri, ci) = (r as i32, c as i32);
            chart
                .draw_series(std::iter::once(Text::new(
                    text,
                    (SegmentValue::CenterOf(ci), SegmentValue::CenterOf(ri)),
                    style,
                )))
                .map_err(err)?;
        }
        colour_bar(&bar, &scale)
    })
}

pub(crate) fn colour_bar<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, scale: &Scale) -> Res {
    let mut chart = ChartBuilder::on(area)
        .margin_top(60)
        .margin_bottom(60)
        .margin_right(12)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..1.0, scale.lo..scale.hi)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_label_formatter(&|v| short(if scale.log { 10f64.powf(*v) } else { *v }))
        .label_style(("sans-serif", 14))
        .y_desc(if scale.log { "log scale" } else { "" })
        .draw()
        .map_err(err)?;
    let strips = 64;
    let step = (scale.hi - scale.lo) / f64::from(strips);
    chart
        .draw_series((0..strips).map(|k| {
            let y0 = scale.lo + step * f64::from(k);
            let color = viridis((f64::from(k) + 0.5) / f64::from(strips));
            Rectangle::new([(0.0, y0), (1.0, y0 + step)], color.filled())
        }))
        .map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_numbers_keep_three_significant_digits() {
        assert_eq!(short(0.0), "0");
        assert_eq!(short(1.23456), "1.23");
        assert_eq!(short(123.456), "123");
        assert_eq!(short(20.0), "20");
        assert_eq!(short(0.05), "0.05");
        assert_eq!(short(1e-5), "1e-5");
        assert_eq!(short(2.5e-5), "2.5e-5");
        assert_eq!(short(3e6), "3e6");
    }

    #[test]
    fn viridis_runs_from_purple_to_yellow() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
    }
}
