//! The sweep over the excitation level C (`[compare] c_sweep`): one full
//! comparison per C, summarized in `c_sweep.csv`, `c_sweep.md` and
//! `c_sweep.svg` — the trade-off between identification and regret.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

#[cfg(feature = "plot")]
use plotters::prelude::*;

use super::config::{CompareSettings, ControllerKind};
use super::output::summary_metrics;
use super::run::{CompareOptions, Comparison, run_compare};
use crate::error::Result;
use crate::experiment::Experiment;
#[cfg(feature = "plot")]
use crate::plot::{self as chart, Res, err, render};
use crate::{fmt_number, write_atomic};

/// One C of the sweep.
#[derive(Debug, Clone)]
pub struct SweepPoint {
    /// The excitation level.
    pub c: f64,
    /// Its comparison.
    pub comparison: Comparison,
}

/// The experiment with controller.c = `c` (validated by the caller: 0 < C < u_max).
fn with_c(exp: &Experiment, c: f64) -> Experiment {
    let mut e = exp.clone();
    e.controller.switch.c = c;
    e.config.controller.c = c;
    e
}

/// Runs one comparison per C of `settings.c_sweep` (nothing if absent).
pub fn run_c_sweep(exp: &Experiment, settings: &CompareSettings, options: &CompareOptions) -> Result<Vec<SweepPoint>> {
    let Some(cs) = &settings.c_sweep else { return Ok(Vec::new()) };
    cs.iter()
        .map(|&c| {
            let e = with_c(exp, c);
            let s = CompareSettings::new(&e)?;
            Ok(SweepPoint { c, comparison: run_compare(&e, &s, options)? })
        })
        .collect()
}

const COLUMNS: [&str; 5] =
    ["regret", "regret_ell_slog", "final_estimation_error", "mean_state_norm_second_half", "saturated_fraction"];

/// `c_sweep.csv`: one row per (C, controller): mean, 5 % and 95 % of the
/// final regrets, the final estimation error, mean |x| over the second half,
/// the saturated fraction, and the divergent episodes.
pub fn c_sweep_csv(points: &[SweepPoint]) -> String {
    let mut out = String::from("c,controller");
    for c in COLUMNS {
        let _ = write!(out, ",{c}_mean,{c}_q05,{c}_q95");
    }
    out.push_str(",est_err_slope,diverged\n");
    for p in points {
        for r in &p.comparison.controllers {
            let m = summary_metrics(r);
            let _ = write!(out, "{},{}", fmt_number(p.c), r.kind.name());
            for c in COLUMNS {
                let s = m[c];
                for v in [s.mean, s.q05, s.q95] {
                    out.push(',');
                    out.push_str(&fmt_number(v));
                }
            }
            let _ = writeln!(out, ",{},{}", r.est_err_slope.map_or(String::new(), fmt_number), r.diverged);
        }
    }
    out
}

/// `c_sweep.md`: final regret (mean) and final estimation error per C and controller.
pub fn c_sweep_md(exp: &Experiment, points: &[SweepPoint]) -> String {
    let kinds: Vec<ControllerKind> =
        points.first().map(|p| p.comparison.controllers.iter().map(|r| r.kind).collect()).unwrap_or_default();
    let mut out = format!(
        "# {}: sweep over the excitation level C\n\nMean final regret R_T (quadratic cost) / mean final ‖θ̂_T − θ*‖₂:\n\n| C |",
        exp.name
    );
    for k in &kinds {
        let _ = write!(out, " {} |", k.name());
    }
    out.push_str("\n|---|");
    out.push_str(&"---|".repeat(kinds.len()));
    out.push('\n');
    for p in points {
        let _ = write!(out, "| {} |", p.c);
        for r in &p.comparison.controllers {
            let m = summary_metrics(r);
            let (reg, est) = (m["regret"].mean, m["final_estimation_error"].mean);
            if est.is_nan() {
                let _ = write!(out, " {reg:.3e} / — |");
            } else {
                let _ = write!(out, " {reg:.3e} / {est:.2e} |");
            }
        }
        out.push('\n');
    }
    out
}

/// `c_sweep.svg`: the mean final regret and the mean final estimation
/// error against C, one line per controller.
#[cfg(feature = "plot")]
pub fn c_sweep_svg(exp: &Experiment, points: &[SweepPoint], dir: &Path) -> Result<String> {
    let cs: Vec<f64> = points.iter().map(|p| p.c).collect();
    let (c_lo, c_hi) = (cs.iter().copied().fold(f64::INFINITY, f64::min), cs.iter().copied().fold(0.0, f64::max));
    let pad = 0.05 * (c_hi - c_lo).max(0.1);
    let series = |metric: &'static str| -> Vec<(ControllerKind, Vec<(f64, f64)>)> {
        let kinds: Vec<ControllerKind> =
            points.first().map(|p| p.comparison.controllers.iter().map(|r| r.kind).collect()).unwrap_or_default();
        kinds
            .into_iter()
            .map(|k| {
                let pts = points
                    .iter()
                    .filter_map(|p| {
                        let r = p.comparison.controllers.iter().find(|r| r.kind == k)?;
                        let v = summary_metrics(r)[metric].mean;
                        v.is_finite().then_some((p.c, v))
                    })
                    .collect();
                (k, pts)
            })
            .collect()
    };
    render(
        &dir.join("c_sweep.svg"),
        (1400, 560),
        &format!("Sweep over the excitation level C — {}", exp.name),
        |area| {
            let panels = area.split_evenly((1, 2));
            for (panel, metric, caption, log) in [
                (&panels[0], "regret", "mean final regret R_T (quadratic cost)", false),
                (&panels[1], "final_estimation_error", "mean final ‖θ̂_T − θ*‖₂ (log scale)", true),
            ] {
                let data: Vec<_> = series(metric).into_iter().filter(|(_, p)| !p.is_empty()).collect();
                let ys = || data.iter().flat_map(|(_, p)| p.iter().map(|&(_, y)| y));
                let (lo, hi) = ys().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), y| (l.min(y), h.max(y)));
                let (lo, hi) = if lo > hi { (0.0, 1.0) } else { (lo, hi) };
                let builder = || chart::panel(panel, caption, 18, (36, 70));
                let x = (c_lo - pad)..(c_hi + pad);
                if log {
                    let lo = if lo > 0.0 { lo / 1.5 } else { 1e-4 };
                    let mut chart = builder().build_cartesian_2d(x, (lo..hi.max(lo) * 1.5).log_scale()).map_err(err)?;
                    chart.configure_mesh().x_desc("C").y_desc(metric).draw().map_err(err)?;
                    lines(&mut chart, &data)?;
                } else {
                    let p = 0.05 * (hi - lo).max(1e-12);
                    let mut chart = builder().build_cartesian_2d(x, (lo - p)..(hi + p)).map_err(err)?;
                    chart.configure_mesh().x_desc("C").y_desc(metric).draw().map_err(err)?;
                    lines(&mut chart, &data)?;
                }
            }
            Ok(())
        },
    )
}

/// One line with markers per controller, labelled, and the legend.
#[cfg(feature = "plot")]
fn lines<'a, DB, CT>(chart: &mut ChartContext<'a, DB, CT>, data: &[(ControllerKind, Vec<(f64, f64)>)]) -> Res
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate<From = (f64, f64)>,
{
    for (k, pts) in data {
        let c = super::plot::kind_color(*k);
        chart::labelled_line(chart, pts.clone(), c.stroke_width(2), k.name())?;
        chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled()))).map_err(err)?;
    }
    chart::legend(chart, SeriesLabelPosition::UpperRight)
}

/// Writes `c_sweep.csv`, `c_sweep.svg` (with the `plot` feature) and
/// `c_sweep.md` into `dir`.
pub fn write_c_sweep(exp: &Experiment, points: &[SweepPoint], dir: &Path) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    let mut outputs = vec![("c_sweep.csv", c_sweep_csv(points))];
    #[cfg(feature = "plot")]
    outputs.push(("c_sweep.svg", c_sweep_svg(exp, points, dir)?));
    outputs.push(("c_sweep.md", c_sweep_md(exp, points)));
    for (name, text) in outputs {
        let path = dir.join(name);
        write_atomic(&path, text.as_bytes())?;
        files.push(path);
    }
    Ok(files)
}
