//! # lbmpc-plots — the SVG figures of lbmpc
//!
//! Every figure the `lbmpc` CLI and the Python package write, drawn with
//! plotters' SVG backend:
//!
//! - [`figures`]: the paper's figure "States and estimation errors
//!   ensemble" (Fig. `estimationerror_ensemble`) from a run: ensemble mean
//!   and 5–95 % band of every state component and of |x_t|, the estimation
//!   error ‖θ̂_t − θ*‖₂ on a log axis, and the fraction of episodes in MPC
//!   mode;
//! - [`compare_figures`] and [`c_sweep_svg`]: `lbmpc compare`;
//! - [`sweep_figures`] and [`region_svg`]: `lbmpc sweep` and `lbmpc region`;
//! - [`suite_figures`]: `lbmpc suite` (`regret_heatmap.svg`);
//! - [`tube_svg`]: `lbmpc tube`.
//!
//! [`Svg`] hands them to the runs of lbmpc-sim and the studies of
//! lbmpc-studies, which write the files: pass `&Svg` where they ask for a
//! [`Figures`] or a [`StudyFigures`].
//!
//! All are drawn with the same pieces (a private `chart` module: one SVG
//! with a title, panels, the faint mesh, legends and glyphs). Lines are
//! drawn through at most [`MAX_POINTS`] time steps (every k-th t, plus the
//! last), which keeps the files small; the CSV has every step. Bands are
//! drawn through those of these steps where the quantiles are kept
//! ([`lbmpc_sim::aggregate::quantile_times`]).

use std::path::Path;

use lbmpc_sim::{Ensemble, Experiment, FigureFiles, Figures, Result};
use lbmpc_studies::StudyFigures;
use lbmpc_studies::compare::{Comparison, SweepPoint};
use lbmpc_studies::suite::{Manifest as SuiteManifest, SystemResult};
use lbmpc_studies::sweep::{Boundary, CombinationResult, Manifest, Metric, PremiseRow, SweepGrid};
use lbmpc_studies::tube::Tube;

pub use lbmpc_sim::aggregate::MAX_POINTS;

mod c_sweep;
mod chart;
mod compare;
mod ensemble;
mod region;
mod suite;
mod sweep;
mod tube;

pub use c_sweep::c_sweep_svg;
pub use compare::figures as compare_figures;
pub use ensemble::figures;
pub use region::region_svg;
pub use suite::suite_figures;
pub use sweep::figures as sweep_figures;
pub use tube::tube_svg;

/// Every figure of this crate, for the runs and the studies.
#[derive(Debug, Clone, Copy, Default)]
pub struct Svg;

impl Figures for Svg {
    fn ensemble(&self, exp: &Experiment, ens: &Ensemble, dir: &Path) -> Result<FigureFiles> {
        figures(exp, ens, dir)
    }
}

impl StudyFigures for Svg {
    fn compare(&self, exp: &Experiment, cmp: &Comparison, dir: &Path) -> Result<FigureFiles> {
        compare_figures(exp, cmp, dir)
    }

    fn c_sweep(&self, exp: &Experiment, points: &[SweepPoint], dir: &Path) -> Result<Option<String>> {
        c_sweep_svg(exp, points, dir).map(Some)
    }

    fn sweep(
        &self,
        manifest: &Manifest,
        results: &[CombinationResult],
        metric: Metric,
        dir: &Path,
    ) -> Result<Vec<(String, String)>> {
        sweep_figures(manifest, results, metric, dir)
    }

    fn region(
        &self,
        grid: &SweepGrid,
        rows: &[PremiseRow],
        boundaries: &[Boundary],
        path: &Path,
    ) -> Result<Option<String>> {
        region_svg(grid, rows, boundaries, path).map(Some)
    }

    fn tube(&self, tube: &Tube, name: &str, path: &Path) -> Result<Option<String>> {
        tube_svg(tube, name, path).map(Some)
    }

    fn suite(&self, manifest: &SuiteManifest, results: &[SystemResult], dir: &Path) -> Result<Vec<(String, String)>> {
        suite_figures(manifest, results, dir)
    }
}

/// The crate README's example, compiled and run as a doctest.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
