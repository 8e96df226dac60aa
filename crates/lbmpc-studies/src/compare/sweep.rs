//! The sweep over the excitation level C (`[compare] c_sweep`): one full
//! comparison per C, summarized in `c_sweep.csv`, `c_sweep.md` and
//! `c_sweep.svg` — the trade-off between identification and regret.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::output::summary_metrics;
use super::run::{CompareOptions, Comparison, run_compare};
use lbmpc_sim::Experiment;
use lbmpc_sim::Result;
use lbmpc_sim::compare_config::{CompareSettings, ControllerKind};
use lbmpc_sim::{fmt_number, write_atomic};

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
            let s = e.compare_settings()?;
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

/// Writes `c_sweep.csv`, `c_sweep.svg` (when `figures` draws it,
/// [`StudyFigures::c_sweep`](crate::figures::StudyFigures::c_sweep)) and
/// `c_sweep.md` into `dir`.
pub fn write_c_sweep(
    exp: &Experiment,
    points: &[SweepPoint],
    dir: &Path,
    figures: &dyn crate::figures::StudyFigures,
) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    let mut outputs = vec![("c_sweep.csv", c_sweep_csv(points))];
    if let Some(svg) = figures.c_sweep(exp, points, dir)? {
        outputs.push(("c_sweep.svg", svg));
    }
    outputs.push(("c_sweep.md", c_sweep_md(exp, points)));
    for (name, text) in outputs {
        let path = dir.join(name);
        write_atomic(&path, text.as_bytes())?;
        files.push(path);
    }
    Ok(files)
}
