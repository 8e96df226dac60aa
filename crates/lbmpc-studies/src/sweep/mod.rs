//! Parameter sweeps: a `[sweep]` table of key paths → value lists, run as a
//! grid of ensembles (`lbmpc sweep`), sharded over machines (`--shard i/K`),
//! resumable, merged (`lbmpc merge`) into one `sweep.csv` with figures.
//! docs/sweeps.md is the user's guide; this is the map of the code.
//!
//! - [`SweepGrid`] ([`grid`]): the parameters, sorted by key path; the
//!   grid is their product with the **last parameter varying fastest**.
//!   Combination i's config is the base config with the swept paths set on
//!   the TOML value tree, then parsed and validated like any config, so
//!   every error names the path and the combination.
//! - [`run_sweep`] ([`run`]): validates **every** combination (config and
//!   theorem inputs) before the first run, records the manifest
//!   `DIR/sweep.json`, runs the shard's combinations that are not complete,
//!   each as an ensemble with the config's `run.seed` (the same for every
//!   combination, so they see the same noise and excitation draws), and
//!   writes `DIR/runs/<i>/` (the files of `lbmpc run`) with `result.json`
//!   last and atomically: a combination is complete exactly when its
//!   `result.json` exists, which makes killed sweeps resumable.
//! - [`finish`] and [`merge`] ([`collect`]): once every combination is
//!   complete, `sweep.csv` ([`table`]), `timing.csv` and the figures
//!   (a [`StudyFigures`](crate::StudyFigures)) are built from the result files, so the unsharded, the
//!   resumed and the merged sweep write the same bytes.
//! - [`region_rows`] ([`region`]), [`boundaries`] ([`boundary`]) and
//!   the region figure: `lbmpc region`, the premises of the theorem on the
//!   grid without running it, the bisected boundaries where each premise
//!   flips, `region.csv`, `boundary.csv`, `region.svg`.
//! - [`Verdicts`] ([`verdict`]): condition_ISS, N > 1 + γ² and the corollary
//!   from lbmpc-bounds' `theorem_report`, with Ē_w from `[bounds]
//!   ew_samples` (default [`DEFAULT_EW_SAMPLES`]) draws seeded by `[bounds]
//!   seed` (default [`DEFAULT_EW_SEED`]).
//!
//! # Example
//! ```
//! use lbmpc_sim::load::parse_table;
//! use lbmpc_studies::sweep::SweepGrid;
//! use std::path::Path;
//!
//! let text = r#"
//!     [system]
//!     a = [[1.0]]
//!     b = [[1.0]]
//!     [sweep]
//!     "controller.horizon" = [2, 5]
//!     "controller.c" = [1.0, 7.0]
//! "#;
//! let file = Path::new("integrator.toml");
//! let grid = SweepGrid::from_table(parse_table(text, file)?, file)?;
//! assert_eq!(grid.combinations(), 4);
//! assert_eq!(grid.assignment_text(1), "controller.c = 1.0, controller.horizon = 5");
//! let err = grid.experiment(2, &Default::default()).unwrap_err();
//! assert_eq!(
//!     err.to_string(),
//!     "integrator.toml: sweep combination 2 (controller.c = 7.0, controller.horizon = 2): \
//!      controller.c = 7: must satisfy 0 < C < u_max = 6"
//! );
//! # Ok::<(), lbmpc_sim::SimError>(())
//! ```

pub mod boundary;
pub mod collect;
pub mod grid;
pub mod record;
pub mod region;
pub mod run;
pub mod table;
pub mod verdict;

pub use boundary::write_region;
pub use boundary::{Boundary, BoundaryOptions, boundaries, boundary_csv};
pub use collect::{Completion, MergeReport, finish, index_ranges, merge};
pub use grid::{MAX_COMBINATIONS, Parameter, SweepGrid};
pub use record::{CombinationResult, Manifest, Metric, Metrics, Stats};
pub use region::{Premise, PremiseRow, experiment_at, premises_at, region_csv, region_rows};
pub use run::{Shard, SweepOptions, SweepRun, run_sweep};
pub use verdict::{DEFAULT_EW_SAMPLES, DEFAULT_EW_SEED, Verdicts, ew_settings};

#[cfg(test)]
mod tests;
