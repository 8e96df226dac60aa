//! The figures of the studies, drawn by whoever the caller chooses.
//!
//! The studies write their CSV, JSON and Markdown files themselves and ask
//! a [`StudyFigures`] for the figures: [`NoFigures`] draws none, and
//! `lbmpc_plots::Svg` draws the SVGs that the `lbmpc` CLI writes. Every
//! method has a default that draws nothing, so an implementation may draw
//! only some of them.

use std::path::Path;

use lbmpc_sim::{Experiment, FigureFiles, Figures, NoFigures, Result};

use crate::compare::{Comparison, SweepPoint};
use crate::suite::{Manifest as SuiteManifest, SystemResult};
use crate::sweep::{Boundary, CombinationResult, Manifest, Metric, PremiseRow, SweepGrid};
use crate::tube::Tube;

/// Draws the figures of the studies (and, through [`Figures`], of a run).
///
/// `dir` and `path` name the output folder or the figure's file: they
/// appear in titles and in error messages only; the studies write the
/// files.
pub trait StudyFigures: Figures {
    /// The figures of a comparison (`regret.svg`, `states.svg`,
    /// `estimation_error.svg` in lbmpc-plots).
    ///
    /// # Errors
    /// [`lbmpc_sim::SimError::Render`] when a figure cannot be drawn.
    fn compare(&self, exp: &Experiment, cmp: &Comparison, dir: &Path) -> Result<FigureFiles> {
        let _ = (exp, cmp, dir);
        Ok(Vec::new())
    }

    /// `c_sweep.svg`: the comparison's metrics against the excitation level C.
    ///
    /// # Errors
    /// As for [`StudyFigures::compare`].
    fn c_sweep(&self, exp: &Experiment, points: &[SweepPoint], dir: &Path) -> Result<Option<String>> {
        let _ = (exp, points, dir);
        Ok(None)
    }

    /// The figures of a complete sweep as (file name, SVG text).
    ///
    /// # Errors
    /// As for [`StudyFigures::compare`].
    fn sweep(
        &self,
        manifest: &Manifest,
        results: &[CombinationResult],
        metric: Metric,
        dir: &Path,
    ) -> Result<Vec<(String, String)>> {
        let _ = (manifest, results, metric, dir);
        Ok(Vec::new())
    }

    /// The figures of a complete suite as (file name, SVG text).
    ///
    /// # Errors
    /// As for [`StudyFigures::compare`].
    fn suite(&self, manifest: &SuiteManifest, results: &[SystemResult], dir: &Path) -> Result<Vec<(String, String)>> {
        let _ = (manifest, results, dir);
        Ok(Vec::new())
    }

    /// `region.svg` of a two-parameter grid.
    ///
    /// # Errors
    /// As for [`StudyFigures::compare`].
    fn region(
        &self,
        grid: &SweepGrid,
        rows: &[PremiseRow],
        boundaries: &[Boundary],
        path: &Path,
    ) -> Result<Option<String>> {
        let _ = (grid, rows, boundaries, path);
        Ok(None)
    }

    /// `tube.svg` of a measured tube of the config named `name`.
    ///
    /// # Errors
    /// As for [`StudyFigures::compare`].
    fn tube(&self, tube: &Tube, name: &str, path: &Path) -> Result<Option<String>> {
        let _ = (tube, name, path);
        Ok(None)
    }
}

impl StudyFigures for NoFigures {}
