//! `lbmpc suite`: every config × every `compare` controller on common
//! random numbers, ranked in one leaderboard (docs/benchmarks.md is the
//! user's guide; this is the map of the code).
//!
//! - [`run_suite`] ([`run`]): loads every config ([`config_files`]: a
//!   folder is every `*.toml` below it but sweep configs), checks each
//!   one's comparison settings and evaluates its premises ([`premises()`])
//!   before the first run, records the manifest `DIR/suite.json`, and runs
//!   the shard's systems that are not complete: each is
//!   [`crate::compare::run_compare_reporting`] with every controller of
//!   [`ControllerKind::ALL`](crate::compare::ControllerKind::ALL) and the
//!   config's `run.seed`, under one progress bar. Each system's figures
//!   (the comparison's, from the [`StudyFigures`](crate::StudyFigures)) go to
//!   `DIR/systems/<i>/`, and its `result.json` ([`record`]) is written last and
//!   atomically, so a killed suite resumes, and shards (`--shard i/K`, the
//!   sweep's [`Shard`](lbmpc_sim::shard::Shard)) share one folder, which
//!   its manifest marks as a sweep's `sweep.json` does.
//! - [`finish`] ([`leaderboard`]): once every system is complete,
//!   `leaderboard.md`, `leaderboard.csv`, `leaderboard.json` (no timing:
//!   byte-identical for any thread count, sharding or resumption),
//!   `timing.csv` and the figures of a
//!   [`StudyFigures`](crate::StudyFigures), all from the result files.
//!   Non-finite numbers are the [`crate::marked`] markers; a diverged
//!   controller's regret reads "diverged at t (k of E)".

pub mod leaderboard;
pub mod premises;
pub mod record;
pub mod run;

pub use leaderboard::{
    Completion, Standing, finish, leaderboard_csv, leaderboard_json, leaderboard_md, ranks, standings,
};
pub use premises::{Premises, Verdict, premises};
pub use record::{Cell, Manifest, MarkedSpread, SystemResult};
pub use run::{SuiteOptions, SuiteRun, config_files, run_suite};
