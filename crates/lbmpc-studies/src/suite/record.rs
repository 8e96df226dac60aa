//! What a suite writes and reads back: the manifest `suite.json` and each
//! system's `systems/<index>/result.json`, the suite's counterparts of a
//! sweep's `sweep.json` and `runs/<index>/result.json`
//! ([`crate::sweep::record`]): a system is complete exactly when its
//! `result.json` exists, and the leaderboard is always built from these
//! files, so an unsharded, a sharded and a resumed suite write the same bytes.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::compare::{ControllerKind, ControllerReport, Spread};
use crate::marked;
use crate::suite::premises::Premises;
use lbmpc_sim::{Overrides, Result, SimError};

/// The version of the files' layout.
pub const FORMAT: u32 = 1;

/// One system of the manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ManifestSystem {
    /// The config's name (its `name`, else its file stem).
    pub name: String,
    /// The config's TOML tree as JSON (the file's path is not part of the
    /// manifest: shards may name it differently).
    pub config: serde_json::Value,
}

/// `suite.json`: what identifies a suite. Two folders hold the same suite
/// exactly when their manifests are byte-identical.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// [`FORMAT`].
    pub format: u32,
    /// The lbmpc-studies version that wrote it.
    pub version: String,
    /// The controllers run on every system, in report order.
    pub controllers: Vec<ControllerKind>,
    /// `--episodes`, if given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub episodes: Option<usize>,
    /// `--steps`, if given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steps: Option<usize>,
    /// The systems, in index order.
    pub systems: Vec<ManifestSystem>,
}

impl Manifest {
    /// The manifest of `systems` run with `controllers` and `overrides`.
    pub fn new(systems: Vec<ManifestSystem>, controllers: Vec<ControllerKind>, overrides: &Overrides) -> Self {
        Self {
            format: FORMAT,
            version: env!("CARGO_PKG_VERSION").to_owned(),
            controllers,
            episodes: overrides.episodes,
            steps: overrides.steps,
            systems,
        }
    }

    /// The bytes of `suite.json`.
    pub fn to_text(&self) -> String {
        let mut text = serde_json::to_string_pretty(self).unwrap_or_default();
        text.push('\n');
        text
    }

    /// Reads `dir/suite.json`.
    pub fn read(dir: &Path) -> Result<Self> {
        let path = dir.join(MANIFEST);
        let text =
            std::fs::read_to_string(&path).map_err(|e| SimError::io(&path, "cannot read the suite manifest", e))?;
        let manifest: Self = serde_json::from_str(&text)
            .map_err(|e| SimError::SweepDir { dir: path.clone(), reason: format!("not a suite manifest: {e}") })?;
        if manifest.format != FORMAT {
            return Err(SimError::SweepDir {
                dir: path,
                reason: format!("suite format {} (this lbmpc reads format {FORMAT})", manifest.format),
            });
        }
        Ok(manifest)
    }
}

/// The manifest's file name.
pub const MANIFEST: &str = "suite.json";

/// One controller on one system: the leaderboard's cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// The controller.
    pub controller: ControllerKind,
    /// R_T against the oracle on the same noise, across episodes (quadratic cost).
    pub regret: MarkedSpread,
    /// Mean R_T over the oracle's mean cumulative cost J_T (scale-free).
    #[serde(serialize_with = "marked::signed_overflow", deserialize_with = "marked::read")]
    pub normalized_regret: f64,
    /// Mean over episodes of the mean |x_t| over t = ⌊T/2⌋, …, T.
    #[serde(serialize_with = "marked::diverged", deserialize_with = "marked::read")]
    pub late_mean_state_norm: f64,
    /// Mean over episodes of ‖θ̂_T − θ*‖₂ ("undefined" for the
    /// controllers that know the model).
    #[serde(serialize_with = "marked::diverged", deserialize_with = "marked::read")]
    pub estimation_error: f64,
    /// Episodes in which |x_t| exceeded the divergence threshold or the run stopped.
    pub diverged: usize,
    /// The first step at which any episode diverged (absent when none did).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub diverged_at: Option<usize>,
    /// The fraction of steps whose nominal input the constraint cut.
    #[serde(serialize_with = "marked::overflow", deserialize_with = "marked::read")]
    pub saturated_fraction: f64,
    /// MPC solves that failed and fell back to the deadbeat law.
    pub solver_failures: usize,
}

/// Mean and 5 / 50 / 95 % quantiles with markers for non-finite values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MarkedSpread {
    /// Mean.
    #[serde(serialize_with = "marked::signed_overflow", deserialize_with = "marked::read")]
    pub mean: f64,
    /// 5 % quantile.
    #[serde(serialize_with = "marked::signed_overflow", deserialize_with = "marked::read")]
    pub q05: f64,
    /// Median.
    #[serde(serialize_with = "marked::signed_overflow", deserialize_with = "marked::read")]
    pub q50: f64,
    /// 95 % quantile.
    #[serde(serialize_with = "marked::signed_overflow", deserialize_with = "marked::read")]
    pub q95: f64,
}

impl From<Spread> for MarkedSpread {
    fn from(s: Spread) -> Self {
        Self { mean: s.mean, q05: s.q05, q50: s.q50, q95: s.q95 }
    }
}

impl Cell {
    /// The cell of `r` in `cmp`, with the oracle's mean cumulative cost
    /// `oracle_cost` for the normalization.
    pub fn of(r: &ControllerReport, oracle_cost: f64) -> Self {
        let mean = |f: &dyn Fn(&crate::compare::ControllerEpisode) -> f64| {
            r.episodes.iter().map(f).sum::<f64>() / r.episodes.len().max(1) as f64
        };
        let regret = Spread::of(&mut r.regret.clone());
        let stopped = |e: &crate::compare::ControllerEpisode| match (e.divergence_time, e.stopped_at) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        Self {
            controller: r.kind,
            normalized_regret: regret.mean / oracle_cost,
            regret: regret.into(),
            late_mean_state_norm: mean(&|e| e.mean_state_norm_second_half),
            estimation_error: mean(&|e| e.final_estimation_error),
            diverged: r.episodes.iter().filter(|e| stopped(e).is_some()).count(),
            diverged_at: r.episodes.iter().filter_map(stopped).min(),
            saturated_fraction: mean(&|e| e.saturated_fraction),
            solver_failures: r.stats.solver_failures,
        }
    }
}

/// `systems/<index>/result.json`: one finished system.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SystemResult {
    /// The system's index in the manifest.
    pub index: usize,
    /// Its name.
    pub name: String,
    /// State and input dimensions.
    pub n: usize,
    /// Input dimension.
    pub m: usize,
    /// Episodes run.
    pub episodes: usize,
    /// Steps per episode.
    pub steps: usize,
    /// The config's `run.seed`.
    pub seed: u64,
    /// The premise verdicts.
    pub premises: Premises,
    /// The oracle's mean cumulative cost J_T (the normalization of the regret).
    #[serde(serialize_with = "marked::overflow", deserialize_with = "marked::read")]
    pub oracle_cost: f64,
    /// One cell per controller, in report order.
    pub cells: Vec<Cell>,
    /// Wall-clock seconds per closed-loop step of each cell's controller
    /// (timing: only here and in `timing.csv`, never in the leaderboard,
    /// which is byte-identical for any thread count).
    pub time_per_step_s: Vec<f64>,
    /// Wall-clock seconds of the system's comparison.
    pub wall_s: f64,
    /// Worker threads.
    pub threads: usize,
    /// [`lbmpc_sim::platform::platform`] where it ran.
    pub platform: String,
}

/// `dir/systems/<index>/`.
pub fn system_dir(dir: &Path, index: usize) -> PathBuf {
    dir.join("systems").join(index.to_string())
}

/// `dir/systems/<index>/result.json`.
pub fn result_path(dir: &Path, index: usize) -> PathBuf {
    system_dir(dir, index).join("result.json")
}

/// The result of system `index` in `dir`, if it is complete.
pub fn read_result(dir: &Path, index: usize) -> Option<SystemResult> {
    let text = std::fs::read_to_string(result_path(dir, index)).ok()?;
    serde_json::from_str::<SystemResult>(&text).ok().filter(|r| r.index == index)
}
