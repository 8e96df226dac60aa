//! # lbmpc-studies — what the paper's controller is measured by
//!
//! The studies built on the closed loop of `lbmpc-sim`:
//!
//! - [`compare`]: `lbmpc compare` — Algorithm 1 against the known-model
//!   oracle and the baselines of `lbmpc-baselines` on common random
//!   numbers, with regret (docs/baselines.md).
//! - [`sweep`]: `[sweep]` grids of ensembles — sharded, resumable, merged
//!   into `sweep.csv` with the theorem verdicts of every combination — and
//!   the theorem's region over a grid (`lbmpc region`).
//! - [`suite`]: `lbmpc suite` — every config × every `compare` controller,
//!   sharded and resumable, ranked in `leaderboard.{md,csv,json}`.
//! - [`tube`]: the (1 − 3δ)-quantile of |x_t| across episodes over t with a
//!   confidence band (`lbmpc tube`), the measurable shape of the theorem's tube.
//! - [`theorem`]: the theorem constants (`lbmpc bounds`) and the numerical
//!   checks of the lemmas (`lbmpc check`) of lbmpc-bounds for a config, with
//!   the checks' closed-loop episodes run through the one closed loop.
//! - [`evaluate()`]: π_DB, Y_DB and the MPC solution at one state (docs/spec.md §9).
//!
//! The studies write their data files; the figures come from a
//! [`StudyFigures`] the caller passes ([`NoFigures`] for none, the SVGs of
//! `lbmpc-plots` for the CLI's).

pub mod compare;
mod evaluate;
pub mod figures;
pub mod marked;
pub mod suite;
pub mod sweep;
pub mod theorem;
pub mod tube;

pub use evaluate::{DeadbeatEval, Evaluation, MpcEval, evaluate};
pub use figures::StudyFigures;
pub use lbmpc_sim::NoFigures;

/// The crate README's example, compiled and run as a doctest.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
