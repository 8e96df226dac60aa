//! The experiment config as written in TOML (docs/spec.md §8), before validation.
//!
//! Every table denies unknown keys. Defaults are the paper's experiment
//! (u_max = 6, C = 3, Q = 1, R = 0.1·I, N = 5, c_MPC = 200, c_DB = 100,
//! c₃ = 50, ψ = 0.1, Â₀ = I, B̂₀ = 0, 20 episodes × 8000 steps); only
//! `[system]` is required. [`Experiment::load`](crate::Experiment::load)
//! turns a [`Config`] into a validated experiment.

use std::collections::BTreeMap;

use lbmpc_mpc::{ClarabelSettings, FastSettings, SolverKind};
use serde::{Deserialize, Serialize};

use crate::values::{Kappa, PerComponent, Rows, Weight};

/// The whole file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// The experiment's name (default: the file stem); outputs go to `runs/<name>/`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// The true plant.
    pub system: SystemConfig,
    /// The process noise w_t.
    #[serde(default)]
    pub noise: NoiseConfig,
    /// The controller of Algorithm 1.
    #[serde(default)]
    pub controller: ControllerSection,
    /// The RLS estimator.
    #[serde(default)]
    pub estimator: EstimatorConfig,
    /// The ensemble.
    #[serde(default)]
    pub run: RunConfig,
    /// A fixed estimate θ̂ for `lbmpc evaluate` (default there: θ*).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimate: Option<EstimateConfig>,
    /// Inputs of the `bounds` / `check` commands (kept, not used by `run`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bounds: Option<BoundsConfig>,
    /// Parameter sweeps: key path → list of values, for the `sweep`
    /// command. Accepted and kept as written; `run` and `evaluate` ignore it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sweep: Option<BTreeMap<String, Vec<toml::Value>>>,
    /// `lbmpc compare`: which controllers, the LQR weights, the C sweep
    /// (docs/baselines.md). Checked on load; `run` ignores it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compare: Option<crate::compare_config::CompareConfig>,
}

/// `[system]`: x_{t+1} = A x_t + B u_t + w_t.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SystemConfig {
    /// A (n × n), rows.
    pub a: Rows,
    /// B (n × m), rows.
    pub b: Rows,
}

/// `[noise]`, tagged by `kind`. Default: Gaussian with std 1 (the paper).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum NoiseConfig {
    /// w_i ~ N(0, std_i²).
    Gaussian {
        /// Standard deviation(s) (default 1).
        #[serde(default = "one")]
        std: PerComponent,
    },
    /// w_i ~ Uniform[−h_i, h_i].
    Uniform {
        /// Half width(s) h.
        half_width: PerComponent,
    },
    /// w_i = ±s_i.
    Rademacher {
        /// Scale(s) s.
        scale: PerComponent,
    },
    /// w_i = s_i·T_i, T_i Student-t with ν = `dof` (heavy-tailed, not sub-Gaussian).
    StudentT {
        /// Degrees of freedom ν > 0.
        dof: f64,
        /// Scale(s) s (default 1).
        #[serde(default = "one")]
        scale: PerComponent,
    },
}

fn one() -> PerComponent {
    PerComponent::Scalar(1.0)
}

impl Default for NoiseConfig {
    fn default() -> Self {
        Self::Gaussian { std: one() }
    }
}

/// `[controller]`: the switch, the deadbeat law and the MPC problem (docs/spec.md §3–§5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerSection {
    /// Input bound u_max > 0 (‖u_t‖∞ ≤ u_max always).
    pub u_max: f64,
    /// Excitation level C, 0 < C < u_max.
    pub c: f64,
    /// State weight Q > 0.
    pub q: f64,
    /// Input weight R (κm × κm): scalar, diagonal or matrix.
    pub r: Weight,
    /// MPC horizon N ≥ 2.
    pub horizon: i64,
    /// Lifting horizon κ ≥ 1 or `"auto"`.
    pub kappa: Kappa,
    /// Switch threshold c_MPC > 0 (DB when Y_MPC ≥ c_MPC).
    pub c_mpc: f64,
    /// Switch threshold c_DB > 0 (MPC when Y_DB < c_DB).
    pub c_db: f64,
    /// c₃ > 0 with c_MPC − c₃ ≥ c_DB.
    pub c3: f64,
    /// The MPC solver (`"fast"` or `"clarabel"`).
    pub solver: SolverKind,
    /// `[controller.fast]`: settings of the fast solver (docs/spec.md §8).
    pub fast: FastSettings,
    /// `[controller.clarabel]`: settings of the Clarabel reference.
    pub clarabel: ClarabelSettings,
}

impl Default for ControllerSection {
    fn default() -> Self {
        Self {
            u_max: 6.0,
            c: 3.0,
            q: 1.0,
            r: Weight::Scalar(0.1),
            horizon: 5,
            kappa: Kappa::Auto,
            c_mpc: 200.0,
            c_db: 100.0,
            c3: 50.0,
            solver: SolverKind::Fast,
            fast: FastSettings::default(),
            clarabel: ClarabelSettings::default(),
        }
    }
}

/// `[estimator]`: the RLS of eq. `RLS`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EstimatorConfig {
    /// Regularization ψ > 0.
    pub psi: f64,
    /// Samples between exact refactorizations of the RLS (≥ 1).
    pub refactor_every: i64,
    /// Â₀ (n × n, default I).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub a0: Option<Rows>,
    /// B̂₀ (n × m, default 0).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub b0: Option<Rows>,
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        let rls = lbmpc_rls::RlsSettings::default();
        Self { psi: rls.psi, refactor_every: rls.refactor_every as i64, a0: None, b0: None }
    }
}

/// `[run]`: the ensemble.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunConfig {
    /// Steps per episode T ≥ 1.
    pub steps: i64,
    /// Episodes ≥ 1.
    pub episodes: i64,
    /// Base seed; episode e's streams depend only on (seed, e).
    pub seed: u64,
    /// Initial state x₀ (length n, default 0).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub x0: Option<Vec<f64>>,
    /// An episode whose |x_t| exceeds this (or whose state or estimate is
    /// not finite) ends as "diverged at step t" (default 10¹²; > |x₀|).
    pub divergence_threshold: f64,
}

impl Default for RunConfig {
    fn default() -> Self {
        Self { steps: 8000, episodes: 20, seed: 1, x0: None, divergence_threshold: 1e12 }
    }
}

/// `[estimate]`: a fixed θ̂ = [Â B̂] for `lbmpc evaluate`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimateConfig {
    /// Â (n × n).
    pub a: Rows,
    /// B̂ (n × m).
    pub b: Rows,
}

/// `[bounds]`: inputs of the theorem-constant commands. All optional; the
/// commands that use them choose their own defaults.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundsConfig {
    /// Confidence level δ ∈ (0, 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delta: Option<f64>,
    /// ξ of the Corollary, ξ > 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub xi: Option<f64>,
    /// c_PE > 0 of Lemma `lemma_BMSB` (else estimated by Monte Carlo).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c_pe: Option<f64>,
    /// p_PE ∈ (0, 1] of Lemma `lemma_BMSB`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_pe: Option<f64>,
    /// Monte Carlo samples for Ē_w (≥ 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ew_samples: Option<u64>,
    /// Monte Carlo samples for c_PE, p_PE (≥ 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub samples: Option<u64>,
    /// Seed of those Monte Carlo estimates.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Sampling of check item `slya1` (Proposition `SLya1`): episodes,
    /// steps, points, noise_draws, c4, ew_samples.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slya1: Option<lbmpc_bounds::Slya1Settings>,
}
