//! `regret_heatmap.svg` of a complete suite: the normalized regret (mean
//! R_T over the oracle's mean J_T) of every controller but the reference
//! oracle (columns) on every system (rows), coloured by
//! slog = sign·ln(1 + |·|) so that negative regrets and regrets spanning
//! decades share one scale; each cell shows the value, or "diverged at t"
//! (grey) when an episode diverged.

use std::path::Path;

use plotters::coord::ranged1d::SegmentValue;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use lbmpc_sim::Result;
use lbmpc_studies::compare::ControllerKind;
use lbmpc_studies::suite::{Manifest, SystemResult};

use crate::chart::{self, err, render};
use crate::sweep::{Scale, colour_bar, short, viridis};

/// The file name of the heat map.
pub const HEATMAP: &str = "regret_heatmap.svg";

fn slog(v: f64) -> f64 {
    v.signum() * v.abs().ln_1p()
}

/// The figures of a complete suite as (file name, SVG text); `dir` is only
/// used in messages.
pub fn suite_figures(manifest: &Manifest, results: &[SystemResult], dir: &Path) -> Result<Vec<(String, String)>> {
    Ok(vec![(HEATMAP.to_owned(), heatmap(manifest, results, &dir.join(HEATMAP))?)])
}

fn heatmap(manifest: &Manifest, results: &[SystemResult], path: &Path) -> Result<String> {
    let cols: Vec<ControllerKind> =
        manifest.controllers.iter().copied().filter(|&k| k != ControllerKind::Oracle).collect();
    let labels: Vec<String> = cols.iter().map(|k| k.name().to_owned()).collect();
    let rows: Vec<String> = results.iter().map(|r| r.name.clone()).collect();
    let (nr, nc) = (rows.len(), cols.len());
    // (value, diverged at) of cell (r, c).
    let at = |r: usize, c: usize| {
        results[r]
            .cells
            .iter()
            .find(|cell| cell.controller == cols[c])
            .map(|cell| (cell.normalized_regret, cell.diverged_at))
    };
    let cells: Vec<(usize, usize)> = (0..nr).flat_map(|r| (0..nc).map(move |c| (r, c))).collect();
    let values: Vec<f64> =
        cells.iter().filter_map(|&(r, c)| at(r, c)).filter(|(_, d)| d.is_none()).map(|(v, _)| slog(v)).collect();
    let scale = Scale::linear(&values);
    let title = "normalized regret: mean R_T / the oracle's mean J_T";
    let width = (320 + 130 * nc as u32).clamp(900, 2400);
    let height = (200 + 50 * nr as u32).clamp(500, 4000);
    render(path, (width, height), title, |area| {
        let (main, bar) = area.split_horizontally(width - 150);
        let caption = "colour: sign·ln(1 + |R_T / J_T|); grey: an episode diverged";
        let mut chart = chart::panel(&main, caption, 16, (48, 200))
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
            .x_desc("controller")
            .x_label_formatter(&|v| label(&labels, v))
            .y_label_formatter(&|v| label(&rows, v))
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 16))
            .draw()
            .map_err(err)?;
        let rect = |r: usize, c: usize| {
            let (r, c) = (r as i32, c as i32);
            [(SegmentValue::Exact(c), SegmentValue::Exact(r)), (SegmentValue::Exact(c + 1), SegmentValue::Exact(r + 1))]
        };
        chart
            .draw_series(cells.iter().filter_map(|&(r, c)| {
                let (v, diverged) = at(r, c)?;
                let finite = diverged.is_none() && v.is_finite();
                let color = if finite { viridis(scale.t(slog(v))) } else { RGBColor(200, 200, 200) };
                Some(Rectangle::new(rect(r, c), color.filled()))
            }))
            .map_err(err)?;
        for &(r, c) in &cells {
            let Some((v, diverged)) = at(r, c) else { continue };
            let (text, light) = match diverged {
                Some(t) => (format!("diverged at {t}"), true),
                None => (
                    lbmpc_studies::marked::text(v, lbmpc_studies::marked::OVERFLOW, short),
                    !v.is_finite() || scale.t(slog(v)) > 0.6,
                ),
            };
            let color = if light { BLACK } else { WHITE };
            let style = ("sans-serif", 14).into_font().color(&color).pos(Pos::new(HPos::Center, VPos::Center));
            chart
                .draw_series(std::iter::once(Text::new(
                    text,
                    (SegmentValue::CenterOf(c as i32), SegmentValue::CenterOf(r as i32)),
                    style,
                )))
                .map_err(err)?;
        }
        colour_bar(&bar, &scale)
    })
}
