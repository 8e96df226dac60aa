//! `region.svg`: the premises of a two-parameter region map, with the
//! bisected boundaries.
//!
//! The first parameter (grid order) is the vertical axis, the second the
//! horizontal; a numeric parameter whose values are positive and span a
//! decade or more is drawn on a log axis, a non-numeric one as categories.
//! Cell colours: grey — Assumption 2 or c_MPC − c₃ ≥ c_DB fails; red —
//! `condition_ISS` fails as stated; orange — it holds as stated but not in
//! its Ē_w form; light green — the Ē_w form holds but not every premise;
//! green — every premise holds (certified). Each cell lists the premises
//! that hold (H: N > 1 + γ², S: stated, E: Ē_w form, C: corollary).
//! Markers are the bisected boundaries: ● stated, ▲ Ē_w form, ■ horizon
//! lemma, ✕ corollary.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use lbmpc_sim::Result;
use lbmpc_studies::sweep::table::value_text;
use lbmpc_studies::sweep::{Boundary, Parameter, Premise, PremiseRow, SweepGrid};

use crate::chart::{err, panel, render};

/// An axis: the coordinate of each grid value and the cell edges.
struct Axis {
    log: bool,
    coords: Vec<f64>,
}

impl Axis {
    fn of(p: &Parameter) -> Self {
        let nums: Option<Vec<f64>> =
            p.values.iter().map(|v| v.as_float().or(v.as_integer().map(|i| i as f64))).collect();
        match nums {
            Some(n) => {
                let (lo, hi) = n.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
                let log = lo > 0.0 && hi / lo >= 10.0;
                Self { log, coords: n.iter().map(|&v| if log { v.ln() } else { v }).collect() }
            }
            None => Self { log: false, coords: (0..p.values.len()).map(|i| i as f64).collect() },
        }
    }

    fn coord(&self, v: f64) -> f64 {
        if self.log { v.ln() } else { v }
    }

    /// The cell of value i: halfway to its neighbours (sorted by coordinate).
    fn cell(&self, i: usize) -> (f64, f64) {
        let c = self.coords[i];
        let mut sorted = self.coords.clone();
        sorted.sort_by(f64::total_cmp);
        let k = sorted.iter().position(|&v| v.to_bits() == c.to_bits()).unwrap_or(0);
        let gap = |j: usize, l: usize| (sorted[j] - sorted[l]).abs();
        let half_lo = if k > 0 {
            0.5 * gap(k, k - 1)
        } else if sorted.len() > 1 {
            0.5 * gap(1, 0)
        } else {
            0.5
        };
        let half_hi = if k + 1 < sorted.len() {
            0.5 * gap(k + 1, k)
        } else if k > 0 {
            0.5 * gap(k, k - 1)
        } else {
            0.5
        };
        (c - half_lo.max(1e-300), c + half_hi.max(1e-300))
    }

    fn range(&self) -> (f64, f64) {
        (0..self.coords.len())
            .map(|i| self.cell(i))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (l, h)| (a.min(l), b.max(h)))
    }
}

fn colour(row: &PremiseRow) -> RGBColor {
    if !(row.get(Premise::Assumption2) && row.get(Premise::Thresholds)) {
        RGBColor(200, 200, 200)
    } else if row.get(Premise::All) {
        RGBColor(44, 160, 44)
    } else if row.get(Premise::ConditionIssWithEw) {
        RGBColor(170, 222, 150)
    } else if row.get(Premise::ConditionIss) {
        RGBColor(255, 190, 120)
    } else {
        RGBColor(250, 150, 150)
    }
}

fn letters(row: &PremiseRow) -> String {
    [
        (Premise::HorizonLemma, "H"),
        (Premise::ConditionIss, "S"),
        (Premise::ConditionIssWithEw, "E"),
        (Premise::Corollary, "C"),
    ]
    .iter()
    .filter(|(p, _)| row.get(*p))
    .map(|(_, l)| *l)
    .collect()
}

/// The SVG of a two-parameter region map; `path` only names the file in errors.
pub fn region_svg(grid: &SweepGrid, rows: &[PremiseRow], boundaries: &[Boundary], path: &Path) -> Result<String> {
    let (pr, pc) = (&grid.parameters[0], &grid.parameters[1]);
    let (ay, ax) = (Axis::of(pr), Axis::of(pc));
    let (nr, nc) = (pr.values.len(), pc.values.len());
    let title = format!("{} — premises of the theorem", grid.name());
    let width = (300 + 70 * nc as u32).clamp(900, 2400);
    let height = (220 + 45 * nr as u32).clamp(650, 2000);
    render(path, (width, height), &title, |area| {
        let (x0, x1) = ax.range();
        let (y0, y1) = ay.range();
        let caption = "grey: Assumption 2 / thresholds fail · red: condition_ISS fails · orange: holds as stated only · \
                       light green: Ē_w form holds · green: all premises. H N>1+γ², S stated, E Ē_w form, C corollary. \
                       Bisected boundaries: ● stated, ▲ Ē_w form, ■ horizon lemma, ✕ corollary";
        let mut chart = panel(area, caption, 13, (48, 90)).build_cartesian_2d(x0..x1, y0..y1).map_err(err)?;
        // Ticks at the grid values themselves (auto ticks on a log axis land
        // on odd numbers): the mesh draws the axes, the labels are placed by hand.
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(0)
            .y_labels(0)
            .x_desc(format!("{}{}", pc.path, if ax.log { " (log)" } else { "" }))
            .y_desc(format!("{}{}", pr.path, if ay.log { " (log)" } else { "" }))
            .axis_desc_style(("sans-serif", 15))
            .draw()
            .map_err(err)?;
        let base = area.get_base_pixel();
        let rel = |(x, y): (i32, i32)| (x - base.0, y - base.1);
        for (c, v) in pc.values.iter().enumerate() {
            let (x, y) = rel(chart.backend_coord(&(ax.coords[c], y0)));
            let style = ("sans-serif", 13).into_font().color(&BLACK).pos(Pos::new(HPos::Center, VPos::Top));
            area.draw(&Text::new(value_text(v), (x, y + 6), style)).map_err(err)?;
        }
        for (r, v) in pr.values.iter().enumerate() {
            let (x, y) = rel(chart.backend_coord(&(x0, ay.coords[r])));
            let style = ("sans-serif", 13).into_font().color(&BLACK).pos(Pos::new(HPos::Right, VPos::Center));
            area.draw(&Text::new(value_text(v), (x - 6, y), style)).map_err(err)?;
        }
        let cells: Vec<(usize, usize)> = (0..nr).flat_map(|r| (0..nc).map(move |c| (r, c))).collect();
        chart
            .draw_series(cells.iter().map(|&(r, c)| {
                let ((xl, xh), (yl, yh)) = (ax.cell(c), ay.cell(r));
                Rectangle::new([(xl, yl), (xh, yh)], colour(&rows[r * nc + c]).filled())
            }))
            .map_err(err)?;
        chart
            .draw_series(cells.iter().map(|&(r, c)| {
                let style = ("sans-serif", 12).into_font().color(&BLACK).pos(Pos::new(HPos::Center, VPos::Center));
                Text::new(letters(&rows[r * nc + c]), (ax.coords[c], ay.coords[r]), style)
            }))
            .map_err(err)?;
        // A boundary along the horizontal parameter sits at its bisected x on
        // the row of its fixed value; along the vertical one, vice versa.
        let position = |b: &Boundary| -> Option<(f64, f64)> {
            let fixed = b.fixed.first().map(|(_, v)| v.as_str())?;
            if b.parameter == pc.path {
                let r = pr.values.iter().position(|v| value_text(v) == fixed)?;
                Some((ax.coord(b.point()), ay.coords[r]))
            } else {
                let c = pc.values.iter().position(|v| value_text(v) == fixed)?;
                Some((ax.coords[c], ay.coord(b.point())))
            }
        };
        for b in boundaries {
            let Some(p) = position(b) else { continue };
            match b.premise {
                Premise::ConditionIss => {
                    chart.draw_series(std::iter::once(Circle::new(p, 5, BLACK.filled()))).map_err(err)?;
                }
                Premise::ConditionIssWithEw => {
                    chart
                        .draw_series(std::iter::once(TriangleMarker::new(p, 7, RGBColor(31, 119, 180).filled())))
                        .map_err(err)?;
                }
                Premise::HorizonLemma => {
                    let s = 0.012 * (x1 - x0);
                    let t = 0.012 * (y1 - y0);
                    chart
                        .draw_series(std::iter::once(Rectangle::new(
                            [(p.0 - s, p.1 - t), (p.0 + s, p.1 + t)],
                            RGBColor(148, 103, 189).filled(),
                        )))
                        .map_err(err)?;
                }
                Premise::Corollary => {
                    chart.draw_series(std::iter::once(Cross::new(p, 6, BLACK.stroke_width(2)))).map_err(err)?;
                }
                _ => {}
            }
        }
        Ok(())
    })
}
