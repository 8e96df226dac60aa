//! SVG figures (feature `plot`, on by default and with the CLI).
//!
//! [`figures`] draws the paper's figure "States and estimation errors
//! ensemble" (Fig. `estimationerror_ensemble`) from a run: ensemble mean and
//! 5–95 % band of every state component and of |x_t|, the estimation error
//! ‖θ̂_t − θ*‖₂ on a log axis, and the fraction of episodes in MPC mode.
//! The comparison, C-sweep, tube, sweep and region figures are drawn by
//! their modules with the same pieces (a private `chart` module: one SVG
//! with a title, panels, the faint mesh, legends and glyphs).
//!
//! Lines are drawn through at most [`MAX_POINTS`] time steps (every k-th t,
//! plus the last), which keeps the files small; the CSV has every step.
//! Bands are drawn through those of these steps where the quantiles are
//! kept ([`crate::aggregate::quantile_times`]).
//!
//! Without the `plot` feature (plotters is then not compiled) the figure
//! functions do not exist, and every writer of the crate writes all its
//! files but the SVGs: the lists of written files it returns say so.

/// The largest number of time steps drawn per line.
pub const MAX_POINTS: usize = 1000;

#[cfg(feature = "plot")]
mod chart;
#[cfg(feature = "plot")]
mod ensemble;

#[cfg(feature = "plot")]
pub(crate) use chart::{Res, band, err, labelled_band, labelled_line, legend, mesh, panel, render, time_mesh};
#[cfg(feature = "plot")]
pub use ensemble::figures;
