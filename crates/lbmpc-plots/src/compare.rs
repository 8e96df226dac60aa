//! The comparison figures: regret against t, |x_t| bands overlaid, and the
//! estimation error on log–log axes with the fitted slopes.

use std::path::Path;

use plotters::coord::Shift;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use lbmpc_sim::{Experiment, Result};
use lbmpc_studies::compare::{Bands, Comparison, ControllerKind, ControllerReport};

use crate::chart::{Res, band, err, labelled_line, legend, panel, render, time_mesh};

/// One color per controller kind (in `ControllerKind::ALL` order).
const COLORS: [RGBColor; 11] = [
    RGBColor(214, 39, 40),   // algorithm1
    RGBColor(0, 0, 0),       // oracle
    RGBColor(127, 127, 127), // oracle_mpc
    RGBColor(31, 119, 180),  // ce_mpc
    RGBColor(44, 160, 44),   // deadbeat_only
    RGBColor(255, 127, 14),  // ce_lqr
    RGBColor(148, 103, 189), // ce_lqr_decaying
    RGBColor(140, 86, 75),   // oracle_lqr
    RGBColor(23, 190, 207),  // ce_mpc_decaying
    RGBColor(227, 119, 194), // ts_lqr
    RGBColor(188, 189, 34),  // gpc
];

/// The color of a controller in every comparison figure.
pub(crate) fn kind_color(kind: ControllerKind) -> RGBColor {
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
    /// Every controller's band of `pick` (5–95 %, shaded) and mean (labelled
    /// line) over t, on a linear or (`log_y`) a log y axis.
    fn bands_chart<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        caption: &str,
        y_desc: &str,
        pick: &dyn Fn(&ControllerReport) -> &Bands,
        log_y: bool,
    ) -> Res {
        let all =
            || self.cmp.controllers.iter().flat_map(|r| pick(r).q05.iter().chain(&pick(r).q95).chain(&pick(r).mean));
        let builder = || panel(area, caption, 18, (36, 70));
        if log_y {
            let (lo, hi) = positive_range(all());
            let mut chart = builder().build_cartesian_2d(0.0..self.t_max, (lo..hi).log_scale()).map_err(err)?;
            self.overlay(&mut chart, y_desc, pick, Some(lo))
        } else {
            let (lo, hi) = finite_range(all());
            let mut chart = builder().build_cartesian_2d(0.0..self.t_max, lo..hi).map_err(err)?;
            self.overlay(&mut chart, y_desc, pick, None)
        }
    }

    /// The body of [`Ctx::bands_chart`] on its axes; values below `clamp_lo`
    /// (the bottom of a log axis) are drawn at it.
    fn overlay<'a, DB, Y>(
        &self,
        chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, Y>>,
        y_desc: &str,
        pick: &dyn Fn(&ControllerReport) -> &Bands,
        clamp_lo: Option<f64>,
    ) -> Res
    where
        DB: DrawingBackend + 'a,
        Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
    {
        time_mesh(chart, y_desc, false)?;
        let grid = &self.cmp.grid;
        for r in &self.cmp.controllers {
            let (b, c) = (pick(r), color(r));
            band(chart, polygon(grid, b, clamp_lo), c.mix(0.12).filled())?;
            labelled_line(chart, line(grid, &b.mean, clamp_lo), c.stroke_width(2), r.kind.name())?;
        }
        legend(chart, SeriesLabelPosition::UpperLeft)
    }

    /// ‖θ̂_t − θ*‖ on log–log axes, the mean of each learner with its fitted slope.
    fn estimation<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Res {
        let learners: Vec<&ControllerReport> = self.cmp.controllers.iter().filter(|r| !r.kind.knows_model()).collect();
        let grid = &self.cmp.grid;
        let (lo, hi) = positive_range(learners.iter().flat_map(|r| r.series.est_err.mean.iter()));
        let mut chart = panel(area, "estimation error ‖θ̂_t − θ*‖₂, ensemble mean (log–log)", 18, (36, 70))
            .build_cartesian_2d((1.0..self.t_max.max(2.0)).log_scale(), (lo..hi).log_scale())
            .map_err(err)?;
        time_mesh(&mut chart, "‖θ̂_t − θ*‖₂", true)?;
        for r in learners {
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
            labelled_line(&mut chart, pts, color(r).stroke_width(2), label)?;
        }
        legend(&mut chart, SeriesLabelPosition::LowerLeft)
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
