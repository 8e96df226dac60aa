//! The `[compare]` table of an experiment config (docs/spec.md §8,
//! docs/baselines.md), as written, and its validation into
//! [`CompareSettings`].

use std::path::Path;

use faer::Mat;
use lbmpc_baselines::{
    BaselineSettings, DEFAULT_DECAY_ALPHA, DEFAULT_GPC_EXPLORE, DEFAULT_GPC_H, DEFAULT_GPC_LR, DEFAULT_TS_BETA,
    DEFAULT_TS_EVERY, DEFAULT_TS_TRIES, Exploration, GpcGain, GpcSettings, LqrSettings, TsSettings,
};
use lbmpc_switch::ControllerConfig;
use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};
use crate::values::Weight;

/// The controllers `lbmpc compare` knows, in their report order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// Algorithm 1 of the paper (lbmpc-switch), unchanged.
    Algorithm1,
    /// Algorithm 1's switching with the true (A, B), no estimation, no
    /// excitation: the reference of regret.
    Oracle,
    /// π_MPC with the true (A, B) at every decision.
    OracleMpc,
    /// Certainty-equivalent MPC on the RLS estimate, no hysteresis, with excitation.
    CeMpc,
    /// RLS + the saturated deadbeat law + excitation.
    DeadbeatOnly,
    /// Certainty-equivalent LQR (DARE of the estimate), saturated, with excitation.
    CeLqr,
    /// `ce_lqr` with excitation C·(t/t₀)^{−1/3} after the warm-up t₀.
    CeLqrDecaying,
    /// The true model's LQR gain clipped to u_max, no excitation: average
    /// cost tr(P*W) where the clip never acts.
    OracleLqr,
    /// `ce_mpc` with excitation C·min(1, (t/t₀)^{−α}).
    CeMpcDecaying,
    /// Thompson sampling for LQR on the RLS posterior, clipped, with excitation.
    TsLqr,
    /// Gradient perturbation control after an exploration phase.
    Gpc,
}

impl ControllerKind {
    /// All eleven, in report order.
    pub const ALL: [Self; 11] = [
        Self::Algorithm1,
        Self::Oracle,
        Self::OracleMpc,
        Self::CeMpc,
        Self::DeadbeatOnly,
        Self::CeLqr,
        Self::CeLqrDecaying,
        Self::OracleLqr,
        Self::CeMpcDecaying,
        Self::TsLqr,
        Self::Gpc,
    ];

    /// The default of `[compare] controllers`: the first seven (the
    /// learners of the literature, from `oracle_lqr` on, are run when
    /// listed, so that a config without the key reports what it always did).
    pub const DEFAULT: [Self; 7] = [
        Self::Algorithm1,
        Self::Oracle,
        Self::OracleMpc,
        Self::CeMpc,
        Self::DeadbeatOnly,
        Self::CeLqr,
        Self::CeLqrDecaying,
    ];

    /// The snake_case name used in configs and outputs.
    pub fn name(self) -> &'static str {
        match self {
            Self::Algorithm1 => "algorithm1",
            Self::Oracle => "oracle",
            Self::OracleMpc => "oracle_mpc",
            Self::CeMpc => "ce_mpc",
            Self::DeadbeatOnly => "deadbeat_only",
            Self::CeLqr => "ce_lqr",
            Self::CeLqrDecaying => "ce_lqr_decaying",
            Self::OracleLqr => "oracle_lqr",
            Self::CeMpcDecaying => "ce_mpc_decaying",
            Self::TsLqr => "ts_lqr",
            Self::Gpc => "gpc",
        }
    }

    /// Whether the controller knows the true model (no estimation error).
    pub fn knows_model(self) -> bool {
        matches!(self, Self::Oracle | Self::OracleMpc | Self::OracleLqr)
    }
}

/// `[compare]` as written. Every key is optional; unknown keys are errors.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompareConfig {
    /// The controllers to run (default: the seven of
    /// [`ControllerKind::DEFAULT`]). `oracle` is always run,
    /// as the reference of regret, and reported only if listed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controllers: Option<Vec<ControllerKind>>,
    /// Q_lqr (n×n) of the quadratic cost x'Q_lqr x + u'Ru and of the LQR
    /// baselines: scalar (×I), diagonal or matrix (default 1, i.e. I).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lqr_q: Option<Weight>,
    /// Steps between two DARE solves of the LQR baselines (default 100).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lqr_every: Option<i64>,
    /// Warm-up t₀ of `ce_lqr_decaying` (default 100).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub decay_t0: Option<i64>,
    /// Exponent α of `ce_mpc_decaying`'s C·min(1, (t/t₀)^{−α}) (default 1/4).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub decay_alpha: Option<f64>,
    /// Steps between two Thompson samples of `ts_lqr` (default 100).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ts_every: Option<i64>,
    /// Scale β of `ts_lqr`'s sampling covariance β²V_t⁻¹ (default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ts_beta: Option<f64>,
    /// Samples `ts_lqr` tries per update until one is stabilizable (default 10).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ts_tries: Option<i64>,
    /// Memory H of `gpc` (default 3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gpc_h: Option<i64>,
    /// Step size η of `gpc`'s online gradient descent (default 0.005).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gpc_lr: Option<f64>,
    /// Exploration steps of `gpc` before the disturbance-action law (default 100).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gpc_explore: Option<i64>,
    /// The fixed gain K of `gpc`: `"zero"` (default) or `"ce_lqr"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gpc_gain: Option<GpcGainName>,
    /// An episode diverges when |x_t| exceeds this (default 1e6).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub divergence: Option<f64>,
    /// Time points recorded per series (default 1000; every k-th t and T).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points: Option<i64>,
    /// Excitation levels C for a sweep: one comparison per value, written
    /// into `c_sweep.csv` (each 0 < C < u_max).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c_sweep: Option<Vec<f64>>,
}

/// `[compare] gpc_gain` as written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GpcGainName {
    /// K = 0.
    Zero,
    /// K = the CE-LQR gain of the estimate at the end of the exploration.
    CeLqr,
}

/// Default steps between DARE solves.
pub const DEFAULT_LQR_EVERY: usize = 100;
/// Default warm-up of the decaying exploration.
pub const DEFAULT_DECAY_T0: usize = 100;
/// Default divergence threshold on |x_t|.
pub const DEFAULT_DIVERGENCE: f64 = 1e6;
/// Default number of recorded time points.
pub const DEFAULT_POINTS: usize = 1000;

/// A validated `[compare]` table with everything the runner needs.
#[derive(Debug, Clone)]
pub struct CompareSettings {
    /// The controllers reported, in [`ControllerKind::ALL`] order, without duplicates.
    pub controllers: Vec<ControllerKind>,
    /// The settings the baselines share with Algorithm 1 (from `[controller]`, `[estimator]`).
    pub baseline: BaselineSettings,
    /// Q_lqr, R_lqr (the first m×m block of `controller.r`), DARE period, t₀.
    pub lqr: LqrSettings,
    /// Warm-up t₀ of `ce_lqr_decaying` and `ce_mpc_decaying`.
    pub decay_t0: usize,
    /// Exponent α of `ce_mpc_decaying`.
    pub decay_alpha: f64,
    /// `ts_lqr`'s period, β and tries.
    pub ts: TsSettings,
    /// `gpc`'s memory, step size, exploration and gain.
    pub gpc: GpcSettings,
    /// The divergence threshold on |x_t|.
    pub divergence: f64,
    /// Recorded time points (≥ 2).
    pub points: usize,
    /// The C values of a sweep, if any.
    pub c_sweep: Option<Vec<f64>>,
}

impl CompareSettings {
    /// Validates a `[compare]` table (absent: all defaults) against the
    /// experiment's dimensions and controller, as
    /// [`Experiment::compare_settings`](crate::Experiment::compare_settings)
    /// does; `file` names the config in messages. Every error names
    /// `compare.<key>`.
    pub fn new(
        table: Option<&CompareConfig>,
        file: &Path,
        n: usize,
        m: usize,
        controller: &ControllerConfig,
    ) -> Result<Self> {
        let table = table.cloned().unwrap_or_default();
        let err = |key: &str, value: String, reason: String| SimError::Config {
            file: file.to_owned(),
            key: format!("compare.{key}"),
            value: Some(value),
            reason,
        };
        let mut controllers = table.controllers.clone().unwrap_or_else(|| ControllerKind::DEFAULT.to_vec());
        if controllers.is_empty() {
            return Err(err("controllers", "[]".into(), "must list at least one controller".into()));
        }
        controllers.sort();
        controllers.dedup();

        let q = match &table.lqr_q {
            None => Mat::identity(n, n),
            Some(Weight::Scalar(v)) => {
                if !(v.is_finite() && *v >= 0.0) {
                    return Err(err("lqr_q", v.to_string(), "must be finite and ≥ 0".into()));
                }
                Mat::from_fn(n, n, |i, j| if i == j { *v } else { 0.0 })
            }
            Some(Weight::Diagonal(d)) => {
                if d.len() != n {
                    return Err(err("lqr_q", format!("{d:?}"), format!("has {} entries, expected n = {n}", d.len())));
                }
                if let Some((i, v)) = d.iter().enumerate().find(|(_, v)| !(v.is_finite() && **v >= 0.0)) {
                    return Err(err(&format!("lqr_q[{i}]"), v.to_string(), "must be finite and ≥ 0".into()));
                }
                Mat::from_fn(n, n, |i, j| if i == j { d[i] } else { 0.0 })
            }
            Some(Weight::Matrix(rows)) => {
                if rows.len() != n || rows.iter().any(|r| r.len() != n) {
                    return Err(err("lqr_q", format!("{rows:?}"), format!("must be {n}×{n}")));
                }
                Mat::from_fn(n, n, |i, j| rows[i][j])
            }
        };
        let positive_int = |key: &str, value: Option<i64>, default: usize, min: i64| -> Result<usize> {
            match value {
                None => Ok(default),
                Some(v) if v >= min => usize::try_from(v).map_err(|_| err(key, v.to_string(), "is too large".into())),
                Some(v) => Err(err(key, v.to_string(), format!("must be ≥ {min}"))),
            }
        };
        let every = positive_int("lqr_every", table.lqr_every, DEFAULT_LQR_EVERY, 1)?;
        let decay_t0 = positive_int("decay_t0", table.decay_t0, DEFAULT_DECAY_T0, 1)?;
        let points = positive_int("points", table.points, DEFAULT_POINTS, 2)?;
        let positive_real = |key: &str, value: Option<f64>, default: f64| -> Result<f64> {
            match value {
                None => Ok(default),
                Some(v) if v.is_finite() && v > 0.0 => Ok(v),
                Some(v) => Err(err(key, v.to_string(), "must be finite and > 0".into())),
            }
        };
        let decay_alpha = positive_real("decay_alpha", table.decay_alpha, DEFAULT_DECAY_ALPHA)?;
        let ts = TsSettings {
            every: positive_int("ts_every", table.ts_every, DEFAULT_TS_EVERY, 1)?,
            beta: positive_real("ts_beta", table.ts_beta, DEFAULT_TS_BETA)?,
            tries: positive_int("ts_tries", table.ts_tries, DEFAULT_TS_TRIES, 1)?,
        };
        let gpc = GpcSettings {
            h: positive_int("gpc_h", table.gpc_h, DEFAULT_GPC_H, 1)?,
            lr: positive_real("gpc_lr", table.gpc_lr, DEFAULT_GPC_LR)?,
            explore: positive_int("gpc_explore", table.gpc_explore, DEFAULT_GPC_EXPLORE, 1)?,
            gain: match table.gpc_gain {
                None | Some(GpcGainName::Zero) => GpcGain::Zero,
                Some(GpcGainName::CeLqr) => GpcGain::CeLqr,
            },
        };
        let divergence = table.divergence.unwrap_or(DEFAULT_DIVERGENCE);
        if !(divergence.is_finite() && divergence > 0.0) {
            return Err(err("divergence", divergence.to_string(), "must be finite and > 0".into()));
        }
        let u_max = controller.switch.u_max;
        if let Some(cs) = &table.c_sweep {
            if cs.is_empty() {
                return Err(err("c_sweep", "[]".into(), "must list at least one value".into()));
            }
            if let Some((i, c)) = cs.iter().enumerate().find(|(_, c)| !(c.is_finite() && **c > 0.0 && **c < u_max)) {
                return Err(err(
                    &format!("c_sweep[{i}]"),
                    c.to_string(),
                    format!("must satisfy 0 < C < u_max = {u_max}"),
                ));
            }
        }

        let c = controller;
        let baseline = BaselineSettings {
            kappa: c.kappa,
            u_max,
            c: c.switch.c,
            q: c.q,
            r: c.r.clone(),
            horizon: c.horizon,
            solver: c.solver,
            c_mpc: c.switch.c_mpc,
            c_db: c.switch.c_db,
            c3: c.switch.c3,
            rls: c.rls,
            a0: c.a0.clone(),
            b0: c.b0.clone(),
        };
        // R_lqr: the first m×m diagonal block of the (κm×κm) MPC weight R,
        // which is R itself for κ = 1.
        let r = Mat::from_fn(m, m, |i, j| c.r[(i, j)]);
        let lqr = LqrSettings { q, r, every, exploration: Exploration::Constant };
        lqr.validate(n, m).map_err(|e| err("lqr_q", format!("{:?}", table.lqr_q), e.to_string()))?;
        Ok(Self {
            controllers,
            baseline,
            lqr,
            decay_t0,
            decay_alpha,
            ts,
            gpc,
            divergence,
            points,
            c_sweep: table.c_sweep,
        })
    }

    /// The controllers run: the reported ones plus `oracle` (the regret
    /// reference), oracle first.
    pub fn run_order(&self) -> Vec<ControllerKind> {
        let mut order = vec![ControllerKind::Oracle];
        order.extend(self.controllers.iter().copied().filter(|&k| k != ControllerKind::Oracle));
        order
    }
}
