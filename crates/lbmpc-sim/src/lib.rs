//! # lbmpc-sim — closed-loop ensembles of Algorithm 1
//!
//! Runs the learning-based controller of crate `lbmpc-switch` (Algorithm 1,
//! docs/spec.md §5) on the true plant `x_{t+1} = A x_t + B u_t + w_t` (docs/spec.md §1) for
//! an ensemble of episodes, as configured by a TOML file (docs/spec.md §8), and
//! writes what the paper's figure "States and estimation errors ensemble"
//! (Fig. `estimationerror_ensemble`) shows.
//!
//! This is the library core of the workspace. The studies built on it
//! (compare, sweeps, the theorem region, the tube, the theorem constants and
//! checks) are in `lbmpc-studies`, the SVG figures in `lbmpc-plots`, and the
//! `lbmpc` command line in `lbmpc-cli`.
//!
//! - [`config`]: the TOML schema, unknown keys denied; [`Experiment::load`]
//!   validates it before anything runs — every error is one line naming
//!   the file, the key path and the reason.
//! - [`closed_loop`]: the one closed loop of the workspace: any
//!   `Policy` on the true plant, with the episode's two random streams
//!   and a [`closed_loop::Recorder`] of the caller's.
//! - [`run_ensemble`]: the episodes in parallel (rayon, [`RunOptions::threads`]).
//!   Episode e draws its plant noise and its excitation v̄ from two ChaCha8
//!   streams that depend only on (seed, e) ([`episode_rng`]), and results are
//!   reduced in episode order: the outputs do not depend on the thread count.
//! - [`write_outputs`]: `summary.json`, `ensemble.csv` and the figures that a
//!   [`Figures`] implementation draws (none with [`NoFigures`]; the SVGs of
//!   `lbmpc-plots`), each written atomically. `ensemble.csv` and the SVGs are
//!   byte-identical across thread counts; `summary.json` differs only in
//!   `timing`.
//! - [`shard`]: `run --shard i/K` and `merge`, byte-identical to an
//!   unsharded run; [`traces`]: every episode's trace as `.npy` files.
//!
//! Recorded per step t = 0, …, T: x_t, |x_t|, the estimation error
//! ‖θ̂_t − θ*‖₂ (θ̂_t is the estimate used for the input u_t) and whether
//! u_t came from the MPC law.
//!
//! # Example
//! ```
//! use lbmpc_sim::{Experiment, RunOptions, config::Config, load::parse_config, run_ensemble};
//! use std::path::Path;
//!
//! let text = r#"
//!     [system]
//!     a = [[1.0]]
//!     b = [[1.0]]
//!     [run]
//!     steps = 200
//!     episodes = 2
//!     x0 = [5.0]
//! "#;
//! let file = Path::new("integrator.toml");
//! let exp = Experiment::from_config(parse_config(text, file)?, file)?;
//! assert_eq!((exp.name.as_str(), exp.controller.kappa), ("integrator", 1));
//! let ens = run_ensemble(&exp, &RunOptions { threads: Some(1), progress: false })?;
//! assert!(ens.episodes.iter().all(|e| e.max_abs_input <= 6.0));
//! # Ok::<(), lbmpc_sim::SimError>(())
//! ```

pub mod aggregate;
pub mod checksum;
pub mod closed_loop;
pub mod compare_config;
pub mod config;
mod ensemble;
mod episode;
mod error;
mod experiment;
pub mod interrupt;
pub mod limits;
pub mod load;
pub mod outdir;
mod output;
pub mod platform;
pub mod progress;
pub mod resources;
pub mod shard;
pub mod traces;
mod values;

pub use aggregate::{Band, Series, quantile_sorted};
pub use closed_loop::{Stream, episode_rng};
pub use ensemble::{
    Ensemble, MAX_THREADS, RunOptions, ensemble_in_current_pool, run_ensemble, run_ensemble_with_each,
    run_ensemble_with_traces, thread_pool,
};
pub use episode::{EpisodeSummary, EpisodeTrace, ErrorNorm, run_episode, run_episode_with_inputs};
pub use error::{Result, SimError};
pub use experiment::{
    Experiment, MAX_DIM, MAX_EPISODES, MAX_HORIZON, MAX_KAPPA, MAX_SAMPLES, MAX_STEPS, RunSettings, mpc_cost,
};
pub use output::{
    Divergence, EnsembleMeans, ExperimentInfo, FigureFiles, Figures, NoFigures, Outputs, SolverInfo, Summary, Timing,
    ensemble_columns, ensemble_csv, ensemble_row, fmt_number, write_atomic, write_ensemble_csv, write_outputs,
    write_outputs_into,
};
pub use values::{Kappa, PerComponent, Rows, Weight};

/// Command-line overrides of `[run]` (`--episodes`, `--steps`, `--seed`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Overrides {
    /// Episodes (≥ 1).
    pub episodes: Option<usize>,
    /// Steps per episode (≥ 1).
    pub steps: Option<usize>,
    /// Base seed.
    pub seed: Option<u64>,
}

impl Experiment {
    /// Applies command-line overrides to the run settings and to the config
    /// echoed in `summary.json`.
    pub fn apply(&mut self, o: &Overrides) -> Result<()> {
        for (option, value, limit) in
            [("--episodes", o.episodes, limits::EPISODES), ("--steps", o.steps, limits::STEPS)]
        {
            if let Some(v) = value.filter(|&v| !limit.contains(v as u64)) {
                let (min, max) = (limit.min, limit.max);
                return Err(SimError::Usage {
                    option: option.into(),
                    reason: format!("{v}: must be in {min}..={max}"),
                });
            }
        }
        if let Some(e) = o.episodes {
            self.run.episodes = e;
            self.config.run.episodes = e as i64;
        }
        if let Some(s) = o.steps {
            self.run.steps = s;
            self.config.run.steps = s as i64;
        }
        if let Some(seed) = o.seed {
            self.run.seed = seed;
            self.config.run.seed = seed;
        }
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // loader tests compare values copied from the file
mod tests;

/// The crate README's example, compiled and run as a doctest.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
