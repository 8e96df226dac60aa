//! `c_sweep.svg`: the comparison's metrics against the excitation level C
//! (`[compare] c_sweep`).

use std::path::Path;

use lbmpc_sim::{Experiment, Result};
use lbmpc_studies::compare::{ControllerKind, SweepPoint, summary_metrics};
use plotters::prelude::*;

use crate::chart::{self, Res, err, render};

/// `c_sweep.svg`: the mean final regret and the mean final estimation
/// error against C, one line per controller.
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
fn lines<'a, DB, CT>(chart: &mut ChartContext<'a, DB, CT>, data: &[(ControllerKind, Vec<(f64, f64)>)]) -> Res
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate<From = (f64, f64)>,
{
    for (k, pts) in data {
        let c = crate::compare::kind_color(*k);
        chart::labelled_line(chart, pts.clone(), c.stroke_width(2), k.name())?;
        chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled()))).map_err(err)?;
    }
    chart::legend(chart, SeriesLabelPosition::UpperRight)
}
