//! The comparison figures: regret against t, |x_t| bands overlaid, and the
//! estimation error on log–log axes with the fitted slopes.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::config::ControllerKind;
use super::run::{Bands, Comparison, ControllerReport};
use crate::error::Result;
use crate::experiment::Experiment;
use crate::plot::{Res, err, render};

/// One color per controller kind (in `ControllerKind::ALL` order).
const COLORS: [RGBColor; 7] = [
    RGBColor(214, 39, 40),   // algorithm1
    RGBColor(0, 0, 0),       // oracle
    RGBColor(127, 127, 127), // oracle_mpc
    RGBColor(31, 119, 180),  // ce_mpc
    RGBColor(44, 160, 44),   // deadbeat_only
    RGBColor(255, 127, 14),  // ce_lqr
    RGBColor(148, 103, 189), // ce_lqr_decaying
];

/// The color of a controller in every comparison figure.
pub(super) fn kind_color(kind: ControllerKind) -> RGBColor {
    COLORS[kind as usize % COLORS.len()]
}

fn color(r: &ControllerReport) -> RGBColor {
    kind_color(r.kind)
}

fn finite_range<'a>(values: impl Iterator<Item = &'a f64>) -> (f64, f64) {
    let (lo, hi) =
        values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| (l.min(v), h.max(v)));
    if lo > hi {
        return (-1.0, 1.0);
    }
    let pad = 0.05 * (hi - lo).max(1e-12);
    (lo - pad, hi + pad)
}

fn positive_range<'a>(values: impl Iterator<Item = &'a f64>) -> (f64, f64) {
    let (lo, hi) =
        values.filter(|v| v.is_finite() && **v > 0.0).fold((f64::INFINITY, 0.0_f64), |(l, h), &v| (l.min(v), h.max(v)));
    if lo > hi { (1e-3, 1.0) } else { (lo / 1.5, hi * 1.5) }
}

struct Ctx<'a> {
    cmp: &'a Comparison,
    t_max: f64,
}

/// Finite points of a band's line (values beyond f64 are not drawn).
fn line(grid: &[usize], v: &[f64], clamp_lo: Option<f64>) -> Vec<(f64, f64)> {
    grid.iter()
        .zip(v)
        .filter(|(_, y)| y.is_finite())
        .map(|(&t, &y)| (t as f64, clamp_lo.map_or(y, |lo| y.max(lo))))
        .collect()
}

fn polygon(grid: &[usize], b: &Bands, clamp_lo: Option<f64>) -> Vec<(f64, f64)> {
    let mut pts = line(grid, &b.q95, clamp_lo);
    let mut low = line(grid, &b.q05, clamp_lo);
    low.reverse();
    pts.extend(low);
    pts
}

impl Ctx<'_> {
    fn bands_chart<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        caption: &str,
        y_desc: &str,
        pick: &dyn Fn(&ControllerReport) -> &Bands,
        log_y: bool,
    ) -> Res {
        let reports: Vec<&ControllerReport> = self.cmp.controllers.iter().collect();
        let all = || reports.iter().flat_map(|r| pick(r).q05.iter().chain(&pick(r).q95).chain(&pick(r).mean));
        let grid = &self.cmp.grid;
        macro_rules! draw {
            ($chart:expr, $lo:expr) => {{
                let mut chart = $chart;
                chart
                    .configure_mesh()
                    .bold_line_style(BLACK.mix(0.15))
                    .light_line_style(BLACK.mix(0.04))
                    .x_desc("t")
                    .y_desc(y_desc)
                    .x_label_formatter(&|v| format!("{v:.0}"))
                    .draw()
                    .map_err(err)?;
                for r in &reports {
                    let b = pick(r);
                    let c = color(r);
                    chart
                        .draw_series(std::iter::once(Polygon::new(polygon(grid, b, $lo), c.mix(0.12).filled())))
                        .map_err(err)?;
                    chart
                        .draw_series(LineSeries::new(line(grid, &b.mean, $lo), c.stroke_width(2)))
                        .map_err(err)?
                        .label(r.kind.name())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
                }
                chart
                    .configure_series_labels()
                    .position(SeriesLabelPosition::UpperLeft)
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK)
                    .draw()
                    .map_err(err)
            }};
        }
        let builder = |area| {
            let mut b = ChartBuilder::on(area);
            b.caption(caption, ("sans-serif", 18)).margin(12).x_label_area_size(36).y_label_area_size(70);
            b
        };
        if log_y {
            let (lo, hi) = positive_range(all());
            draw!(builder(area).build_cartesian_2d(0.0..self.t_max, (lo..hi).log_scale()).map_err(err)?, Some(lo))
        } else {
            let (lo, hi) = finite_range(all());
            draw!(builder(area).build_cartesian_2d(0.0..self.t_max, lo..hi).map_err(err)?, None)
        }
    }

    /// ‖θ̂_t − θ*‖ on log–log axes, the mean of each learner with its fitted slope.
    fn estimation<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Res {
        let learners: Vec<&ControllerReport> = self.cmp.controllers.iter().filter(|r| !r.kind.knows_model()).collect();
        let grid = &self.cmp.grid;
        let (lo, hi) = positive_range(learners.iter().flat_map(|r| r.series.est_err.mean.iter()));
        let mut chart = ChartBuilder::on(area)
            .caption("estimation error ‖θ̂_t − θ*‖₂, ensemble mean (log–log)", ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(70)
            .build_cartesian_2d((1.0..self.t_max.max(2.0)).log_scale(), (lo..hi).log_scale())
            .map_err(err)?;
        chart
            .configure_mesh()
            .bold_line_style(BLACK.mix(0.15))
            .light_line_style(BLACK.mix(0.04))
            .x_desc("t")
            .y_desc("‖θ̂_t − θ*‖₂")
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()
            .map_err(err)?;
        for r in learners {
            let c = color(r);
            let pts: Vec<(f64, f64)> = grid
                .iter()
                .zip(&r.series.est_err.mean)
                .filter(|&(&t, &v)| t >= 1 && v.is_finite() && v > 0.0)
                .map(|(&t, &v)| (t as f64, v))
                .collect();
            let label = match r.est_err_slope {
                Some(s) => format!("{} (slope {s:.2})", r.kind.name()),
                None => r.kind.name().to_owned(),
            };
            chart
                .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                .map_err(err)?
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(err)
    }
}

/// The figures as (file name, SVG): `regret.svg` (quadratic regret and the
/// regret in ℓ as slog, mean and 5–95 % band), `states.svg` (|x_t| bands
/// overlaid, log scale), `estimation_error.svg` (log–log with slopes).
pub fn figures(exp: &Experiment, cmp: &Comparison, dir: &Path) -> Result<Vec<(&'static str, String)>> {
    let ctx = Ctx { cmp, t_max: cmp.steps.max(1) as f64 };
    let who = format!("{} ({} episodes, same noise for every controller)", exp.name, cmp.episodes);
    let regret =
        render(&dir.join("regret.svg"), (1400, 560), &format!("Regret against the oracle — {who}"), |area| {
            let panels = area.split_evenly((1, 2));
            ctx.bands_chart(
                &panels[0],
                "R_t = Σ (c_s − c_s^oracle), c = x'Qx + u'Ru",
                "regret",
                &|r| &r.series.regret,
                false,
            )?;
            ctx.bands_chart(
                &panels[1],
                "regret in ℓ = Qσ(x) + u'Ru, slog = sign·ln(1+|·|)",
                "slog regret",
                &|r| &r.series.regret_ell_slog,
                false,
            )
        })?;
    let states = render(&dir.join("states.svg"), (1000, 600), &format!("|x_t| — {who}"), |area| {
        ctx.bands_chart(area, "|x_t|: mean and 5–95 % band (log scale)", "|x_t|", &|r| &r.series.x_norm, true)
    })?;
    let error =
        render(&dir.join("estimation_error.svg"), (1000, 600), &format!("Estimation error — {who}"), |area| {
            ctx.estimation(area)
        })?;
    Ok(vec![("regret.svg", regret), ("states.svg", states), ("estimation_error.svg", error)])
}
