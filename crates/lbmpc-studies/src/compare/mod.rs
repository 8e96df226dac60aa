//! `lbmpc compare`: Algorithm 1 against the known-model oracle and the
//! learning controllers of `lbmpc-baselines`, on common random numbers
//! (docs/baselines.md).
//!
//! - **Controllers** ([`ControllerKind`]): `algorithm1` (lbmpc-switch,
//!   unchanged), `oracle`, `oracle_mpc`, `ce_mpc`, `deadbeat_only`,
//!   `ce_lqr`, `ce_lqr_decaying` (the default seven), and by name
//!   `oracle_lqr`, `ce_mpc_decaying`, `ts_lqr`, `gpc`; all driven through
//!   [`lbmpc_plant::Policy`].
//! - **Common random numbers**: in episode e every controller gets fresh
//!   copies of the episode's two streams ([`lbmpc_sim::episode_rng`] with
//!   [`lbmpc_sim::Stream::Noise`] and [`lbmpc_sim::Stream::Excitation`]): the same
//!   w_t, and — for the controllers that excite — the same uniforms. Streams
//!   depend only on (seed, e), and statistics are folded in episode order,
//!   so every output except timings is identical for any thread count.
//!   `algorithm1` here is bit for bit the episode of `lbmpc run`.
//! - **Regret** against `oracle` on the same noise: R_t = Σ_{s<t}(c_s −
//!   c_s^oracle) with c = x'Q_lqr x + u'Ru, and the same for the paper's
//!   stage cost ℓ = Qσ(x) + u'Ru, carried in log form ([`SignedLog`]) because
//!   ℓ overflows f64 for |x| ≳ 354, and reported as slog = sign·ln(1 + |·|).
//! - **Outputs** ([`write_compare`]): `compare.json`, `compare.csv`,
//!   `compare.md` and the figures of a [`StudyFigures`](crate::StudyFigures)
//!   (`regret.svg`, `states.svg`, `estimation_error.svg` in lbmpc-plots); with
//!   `[compare] c_sweep`, also `c_sweep.csv`, `c_sweep.md`, `c_sweep.svg`.
//!
//! # Example
//! ```
//! use lbmpc_studies::compare::{CompareOptions, CompareSettings, ControllerKind, run_compare};
//! use lbmpc_sim::{Experiment, load::parse_config};
//! use std::path::Path;
//!
//! let text = r#"
//!     [system]
//!     a = [[1.0]]
//!     b = [[1.0]]
//!     [run]
//!     steps = 300
//!     episodes = 2
//!     x0 = [5.0]
//!     [compare]
//!     controllers = ["algorithm1", "oracle", "ce_lqr"]
//! "#;
//! let file = Path::new("integrator.toml");
//! let exp = Experiment::from_config(parse_config(text, file)?, file)?;
//! let settings = exp.compare_settings()?;
//! let cmp = run_compare(&exp, &settings, &CompareOptions { threads: Some(1), progress: false })?;
//! let oracle = cmp.controllers.iter().find(|r| r.kind == ControllerKind::Oracle).unwrap();
//! assert!(oracle.regret.iter().all(|&r| r == 0.0)); // the reference against itself
//! # Ok::<(), lbmpc_sim::SimError>(())
//! ```

mod build;
mod episode;
mod output;
mod run;
mod signed;
mod sweep;

pub use build::build_policy;
pub use episode::{ControllerEpisode, Record, run_controller, time_grid};
pub use lbmpc_sim::compare_config::{
    CompareConfig, CompareSettings, ControllerKind, DEFAULT_DECAY_T0, DEFAULT_DIVERGENCE, DEFAULT_LQR_EVERY,
    DEFAULT_POINTS, GpcGainName,
};
pub use output::{
    LogRegret, compare_csv, compare_json, compare_md, notes, summary_metrics, summary_table, write_compare,
};
pub use run::{
    Bands, CompareOptions, CompareSeries, CompareSize, Comparison, ControllerReport, Spread, check_compare_memory,
    compare_memory, fit_slope, run_compare, run_compare_reporting, run_episode_all,
};
pub use signed::{SignedLog, ln_add_exp, quantile_sorted_log};
pub use sweep::{SweepPoint, c_sweep_csv, c_sweep_md, run_c_sweep, write_c_sweep};

#[cfg(test)]
#[allow(clippy::float_cmp)] // reproducibility and CRN are checked bit for bit on purpose
mod tests;
