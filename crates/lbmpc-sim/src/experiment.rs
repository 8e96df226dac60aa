//! The validated experiment: everything a run needs, checked before
//! anything runs. Every error names the file, the key path and the reason.

use std::path::{Path, PathBuf};

use faer::Mat;
use lbmpc_mpc::{MpcCost, MpcError, SolverSettings};
use lbmpc_plant::{InputError, LinearPlant, NoiseModel, reachability_index};
use lbmpc_rls::RlsSettings;
use lbmpc_switch::{ControllerConfig, SwitchSettings};

use crate::compare_config::CompareSettings;
use crate::config::{Config, NoiseConfig};
use crate::error::{Result, SimError};
use crate::limits::{self, Limit};
use crate::load::read_config;
use crate::values::{Kappa, PerComponent, Rows, Weight};

/// A validated experiment (docs/spec.md §8).
#[derive(Debug, Clone)]
pub struct Experiment {
    /// The config file it came from (used in messages).
    pub file: PathBuf,
    /// `name`, or the file stem.
    pub name: String,
    /// The config as written (echoed into `summary.json`).
    pub config: Config,
    /// The true plant θ* = [A B].
    pub plant: LinearPlant,
    /// The process noise.
    pub noise: NoiseModel,
    /// The controller of Algorithm 1, with κ and R resolved.
    pub controller: ControllerConfig,
    /// The ensemble settings.
    pub run: RunSettings,
    /// `[estimate]`: a fixed (Â, B̂) for `evaluate`, if given.
    pub estimate: Option<(Mat<f64>, Mat<f64>)>,
}

/// The MPC weights (Q, R, N, u_max − C) of a controller configuration.
pub fn mpc_cost(c: &ControllerConfig) -> std::result::Result<MpcCost, MpcError> {
    MpcCost::builder(c.r.clone()).q(c.q).horizon(c.horizon).bound(c.switch.nominal_bound()).build()
}

/// The ensemble settings.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSettings {
    /// Steps per episode T.
    pub steps: usize,
    /// Number of episodes.
    pub episodes: usize,
    /// Base seed.
    pub seed: u64,
    /// Initial state x₀.
    pub x0: Vec<f64>,
    /// |x_t| above this ends an episode as diverged.
    pub divergence_threshold: f64,
}

/// The largest accepted `controller.horizon` ([`limits::HORIZON`]).
pub const MAX_HORIZON: i64 = limits::HORIZON.max as i64;
/// The largest accepted fixed κ ([`limits::KAPPA`]).
pub const MAX_KAPPA: i64 = limits::KAPPA.max as i64;
/// The largest accepted `run.steps` / `--steps` ([`limits::STEPS`]).
pub const MAX_STEPS: i64 = limits::STEPS.max as i64;
/// The largest accepted `run.episodes` / `--episodes` ([`limits::EPISODES`]).
pub const MAX_EPISODES: i64 = limits::EPISODES.max as i64;
/// The largest accepted `bounds.samples` / `bounds.ew_samples` / `--samples`
/// ([`limits::SAMPLES`]).
pub const MAX_SAMPLES: u64 = limits::SAMPLES.max;
/// The largest accepted state dimension n and input dimension m
/// ([`limits::DIMENSION`]).
pub const MAX_DIM: usize = limits::DIMENSION.max as usize;

impl Experiment {
    /// Reads and validates a config file.
    pub fn load(path: &Path) -> Result<Self> {
        let config = read_config(path)?;
        Self::from_config(config, path)
    }

    /// Validates a parsed config; `file` is used in messages and for the
    /// default name.
    pub fn from_config(config: Config, file: &Path) -> Result<Self> {
        let v = Validator { file };
        let name = match &config.name {
            Some(name) => {
                crate::outdir::check_folder_name(file, "name", name)?;
                name.clone()
            }
            None => {
                let stem =
                    file.file_stem().map_or_else(|| "experiment".to_owned(), |s| s.to_string_lossy().into_owned());
                crate::outdir::check_folder_name(file, "file stem (no `name` given)", &stem)?;
                stem
            }
        };

        let a = v.matrix("system.a", &config.system.a)?;
        let n = a.nrows();
        if a.ncols() != n {
            return Err(v.err_key("system.a", format!("is {n}×{}, must be square", a.ncols())));
        }
        let b = v.matrix("system.b", &config.system.b)?;
        if b.nrows() != n {
            return Err(v.err_key(
                "system.b",
                format!("is {}×{}, must have n = {n} rows (A is {n}×{n})", b.nrows(), b.ncols()),
            ));
        }
        let m = b.ncols();
        if !limits::DIMENSION.contains(n as u64) || !limits::DIMENSION.contains(m as u64) {
            return Err(v.err_key_dims(n, m));
        }
        let plant = LinearPlant::new(a.clone(), b.clone()).map_err(|e| v.err_key("system", e.to_string()))?;
        let noise = v.noise(&config.noise, n)?;
        let controller = v.controller(&config, a.as_ref(), b.as_ref())?;
        let run = v.run(&config, n)?;
        let estimate = match &config.estimate {
            Some(est) => {
                let ea = v.matrix_shape("estimate.a", &est.a, n, n)?;
                let eb = v.matrix_shape("estimate.b", &est.b, n, m)?;
                Some((ea, eb))
            }
            None => None,
        };
        if let Some(bounds) = &config.bounds {
            v.bounds(bounds)?;
        }
        if let Some(sweep) = &config.sweep {
            if let Some((key, _)) = sweep.iter().find(|(_, values)| values.is_empty()) {
                return Err(v.err_key(format!("sweep.{key}"), "must list at least one value"));
            }
        }
        let exp = Self { file: file.to_owned(), name, config, plant, noise, controller, run, estimate };
        if exp.config.compare.is_some() {
            exp.compare_settings()?;
        }
        Ok(exp)
    }

    /// The validated `[compare]` table (absent: all defaults). Every error
    /// names `compare.<key>`.
    pub fn compare_settings(&self) -> Result<CompareSettings> {
        CompareSettings::new(self.config.compare.as_ref(), &self.file, self.n(), self.m(), &self.controller)
    }

    /// State dimension n.
    pub fn n(&self) -> usize {
        self.plant.n()
    }

    /// Input dimension m.
    pub fn m(&self) -> usize {
        self.plant.m()
    }

    /// Episode `episode` of the ensemble for the closed loop: the true
    /// plant, the noise, x_0, T and the seed of `[run]`.
    pub fn episode_setup(&self, episode: usize) -> crate::closed_loop::EpisodeSetup<'_> {
        crate::closed_loop::EpisodeSetup {
            plant: &self.plant,
            noise: &self.noise,
            x0: &self.run.x0,
            steps: self.run.steps,
            seed: self.run.seed,
            episode,
        }
    }
}

struct Validator<'a> {
    file: &'a Path,
}

impl Validator<'_> {
    fn err(&self, key: impl Into<String>, value: impl ToString, reason: impl Into<String>) -> SimError {
        SimError::config(self.file, key, value, reason)
    }

    fn err_key(&self, key: impl Into<String>, reason: impl Into<String>) -> SimError {
        SimError::config_key(self.file, key, reason)
    }

    fn err_key_dims(&self, n: usize, m: usize) -> SimError {
        self.err_key("system", format!("n = {n}, m = {m}: each must be in {}..={MAX_DIM}", limits::DIMENSION.min))
    }

    fn finite(&self, key: &str, value: f64) -> Result<f64> {
        if value.is_finite() { Ok(value) } else { Err(self.err(key, value, "must be finite")) }
    }

    fn positive(&self, key: &str, value: f64) -> Result<f64> {
        self.finite(key, value)?;
        if value > 0.0 { Ok(value) } else { Err(self.err(key, value, "must be > 0")) }
    }

    fn in_range(&self, key: &str, value: i64, limit: Limit) -> Result<usize> {
        let (min, max) = (limit.min, limit.max);
        let v =
            limit.check(key, value.into()).map_err(|_| self.err(key, value, format!("must be in {min}..={max}")))?;
        usize::try_from(v).map_err(|_| self.err(key, value, "is too large"))
    }

    fn at_least(&self, key: &str, value: i64, min: i64, what: &str) -> Result<usize> {
        if value < min {
            let reason =
                if what.is_empty() { format!("must be ≥ {min}") } else { format!("{what} must be ≥ {min}") };
            return Err(self.err(key, value, reason));
        }
        usize::try_from(value).map_err(|_| self.err(key, value, "is too large"))
    }

    fn vector(&self, key: &str, v: &[f64], len: usize) -> Result<Vec<f64>> {
        if v.len() != len {
            return Err(self.err_key(key, format!("has {} entries, expected {len}", v.len())));
        }
        for (i, &x) in v.iter().enumerate() {
            self.finite(&format!("{key}[{i}]"), x)?;
        }
        Ok(v.to_vec())
    }

    fn matrix(&self, key: &str, rows: &Rows) -> Result<Mat<f64>> {
        let ncols = rows.first().map_or(0, Vec::len);
        if rows.is_empty() || ncols == 0 {
            return Err(self.err_key(key, "must be a non-empty array of non-empty rows"));
        }
        if let Some((i, row)) = rows.iter().enumerate().find(|(_, r)| r.len() != ncols) {
            return Err(self.err_key(key, format!("row {i} has {} entries, row 0 has {ncols}", row.len())));
        }
        for (i, row) in rows.iter().enumerate() {
            for (j, &x) in row.iter().enumerate() {
                self.finite(&format!("{key}[{i}][{j}]"), x)?;
            }
        }
        Ok(Mat::from_fn(rows.len(), ncols, |i, j| rows[i][j]))
    }

    fn matrix_shape(&self, key: &str, rows: &Rows, nrows: usize, ncols: usize) -> Result<Mat<f64>> {
        let m = self.matrix(key, rows)?;
        if m.nrows() != nrows || m.ncols() != ncols {
            return Err(self.err_key(key, format!("is {}×{}, expected {nrows}×{ncols}", m.nrows(), m.ncols())));
        }
        Ok(m)
    }

    fn per_component(&self, key: &str, p: &PerComponent, n: usize) -> Result<Vec<f64>> {
        let v = match p {
            PerComponent::Scalar(_) => p.to_vec(n),
            PerComponent::Vector(v) => self.vector(key, v, n)?,
        };
        for (i, &x) in v.iter().enumerate() {
            let k = if matches!(p, PerComponent::Scalar(_)) { key.to_owned() } else { format!("{key}[{i}]") };
            self.finite(&k, x)?;
            if x < 0.0 {
                return Err(self.err(k, x, "must be ≥ 0"));
            }
        }
        Ok(v)
    }

    fn noise(&self, noise: &NoiseConfig, n: usize) -> Result<NoiseModel> {
        let model = match noise {
            NoiseConfig::Gaussian { std } => NoiseModel::gaussian(self.per_component("noise.std", std, n)?),
            NoiseConfig::Uniform { half_width } => {
                NoiseModel::uniform(self.per_component("noise.half_width", half_width, n)?)
            }
            NoiseConfig::Rademacher { scale } => NoiseModel::rademacher(self.per_component("noise.scale", scale, n)?),
            NoiseConfig::StudentT { dof, scale } => {
                self.positive("noise.dof", *dof)?;
                NoiseModel::student_t(*dof, self.per_component("noise.scale", scale, n)?)
            }
        };
        model.map_err(|e| self.err_key("noise", e.to_string()))
    }

    fn controller(
        &self,
        config: &Config,
        a: faer::MatRef<'_, f64>,
        b: faer::MatRef<'_, f64>,
    ) -> Result<ControllerConfig> {
        let c = &config.controller;
        let (n, m) = (a.nrows(), b.ncols());
        let u_max = self.positive("controller.u_max", c.u_max)?;
        self.finite("controller.c", c.c)?;
        if !(c.c > 0.0 && c.c < u_max) {
            return Err(self.err("controller.c", c.c, format!("must satisfy 0 < C < u_max = {u_max}")));
        }
        let q = self.positive("controller.q", c.q)?;
        let horizon = self.in_range("controller.horizon", c.horizon, limits::HORIZON)?;
        let c_mpc = self.positive("controller.c_mpc", c.c_mpc)?;
        let c_db = self.positive("controller.c_db", c.c_db)?;
        let c3 = self.positive("controller.c3", c.c3)?;
        if c_mpc - c3 < c_db {
            return Err(self.err(
                "controller.c_db",
                c_db,
                format!(
                    "must satisfy c_MPC − c₃ ≥ c_DB (eq:hyswitchlevelsetconstants), but c_mpc − c3 = {}",
                    c_mpc - c3
                ),
            ));
        }
        let fixed = match c.kappa {
            Kappa::Fixed(k) => Some(self.in_range("controller.kappa", k, limits::KAPPA)?),
            Kappa::Auto => None,
        };
        let shown = fixed.map_or_else(|| "\"auto\"".to_owned(), |k| k.to_string());
        // The deadbeat law needs rank R_κ(A,B) = n, for a fixed κ as for "auto".
        let kappa = match (reachability_index(a, b), fixed) {
            (Ok(Some(k)), None) => k,
            (Ok(Some(k)), Some(f)) if f >= k => f,
            (Ok(Some(k)), Some(_)) => {
                return Err(self.err(
                    "controller.kappa",
                    shown,
                    format!("rank R_κ(A,B) < n for this κ: (A, B) needs κ ≥ {k} (its reachability index)"),
                ));
            }
            (Ok(None), _) => {
                return Err(self.err(
                    "controller.kappa",
                    shown,
                    "(A, B) is not controllable: no κ gives rank R_κ(A,B) = n",
                ));
            }
            (Err(e), _) => return Err(self.err_key("controller.kappa", e.to_string())),
        };
        let p = kappa * m;
        let r = match &c.r {
            Weight::Scalar(r) => {
                let r = self.positive("controller.r", *r)?;
                Mat::from_fn(p, p, |i, j| if i == j { r } else { 0.0 })
            }
            Weight::Diagonal(d) => {
                let d = self.vector("controller.r", d, p).map_err(|_| {
                    self.err_key("controller.r", format!("has {} diagonal entries, expected κm = {p}", d.len()))
                })?;
                for (i, &x) in d.iter().enumerate() {
                    self.positive(&format!("controller.r[{i}]"), x)?;
                }
                Mat::from_fn(p, p, |i, j| if i == j { d[i] } else { 0.0 })
            }
            Weight::Matrix(rows) => self.matrix_shape("controller.r", rows, p, p)?,
        };
        let rls = RlsSettings {
            psi: self.positive("estimator.psi", config.estimator.psi)?,
            refactor_every: self.at_least(
                "estimator.refactor_every",
                config.estimator.refactor_every,
                limits::REFACTOR_EVERY.min as i64,
                "",
            )?,
        };
        let a0 = match &config.estimator.a0 {
            Some(rows) => self.matrix_shape("estimator.a0", rows, n, n)?,
            None => Mat::identity(n, n),
        };
        let b0 = match &config.estimator.b0 {
            Some(rows) => self.matrix_shape("estimator.b0", rows, n, m)?,
            None => Mat::zeros(n, m),
        };
        let spec = ControllerConfig {
            kappa,
            switch: SwitchSettings { u_max, c: c.c, c_mpc, c_db, c3 },
            q,
            r,
            horizon,
            solver: self.solver(c)?,
            rls,
            a0,
            b0,
        };
        mpc_cost(&spec).map_err(|e| match e {
            MpcError::Input(InputError::NotPositiveDefinite { reason, .. }) => {
                self.err_key("controller.r", format!("must be symmetric positive definite: {reason}"))
            }
            other => self.err_key("controller", other.to_string()),
        })?;
        // Whatever the switch crate checks beyond the above.
        spec.validate().map_err(|e| self.err_key("controller", e.to_string()))?;
        Ok(spec)
    }

    /// `controller.solver`, `[controller.fast]` and `[controller.clarabel]`;
    /// a bad value is reported at its key path, e.g. `controller.fast.max_iter`.
    fn solver(&self, c: &crate::config::ControllerSection) -> Result<SolverSettings> {
        let settings = SolverSettings { kind: c.solver, fast: c.fast, clarabel: c.clarabel };
        let at = |table: &str, e: MpcError| match e {
            MpcError::Input(InputError::Invalid { what, value, reason }) => {
                self.err(format!("controller.{table}.{what}"), value, reason)
            }
            other => self.err_key(format!("controller.{table}"), other.to_string()),
        };
        settings.fast.validate().map_err(|e| at("fast", e))?;
        settings.clarabel.validate().map_err(|e| at("clarabel", e))?;
        Ok(settings)
    }

    fn run(&self, config: &Config, n: usize) -> Result<RunSettings> {
        let r = &config.run;
        let steps = self.in_range("run.steps", r.steps, limits::STEPS)?;
        let episodes = self.in_range("run.episodes", r.episodes, limits::EPISODES)?;
        let x0 = match &r.x0 {
            Some(x0) => self.vector("run.x0", x0, n)?,
            None => vec![0.0; n],
        };
        let threshold = r.divergence_threshold;
        let x0_norm = lbmpc_plant::matrix::norm2(&x0);
        if threshold.is_nan() || threshold <= x0_norm {
            return Err(self.err(
                "run.divergence_threshold",
                threshold,
                format!("must be > |x₀| = {x0_norm} (it may be inf: then only non-finite numbers count)"),
            ));
        }
        Ok(RunSettings { steps, episodes, seed: r.seed, x0, divergence_threshold: threshold })
    }

    fn bounds(&self, b: &crate::config::BoundsConfig) -> Result<()> {
        if let Some(delta) = b.delta {
            self.finite("bounds.delta", delta)?;
            if !(delta > 0.0 && delta < 1.0) {
                return Err(self.err("bounds.delta", delta, "must satisfy 0 < δ < 1"));
            }
        }
        if let Some(xi) = b.xi {
            self.positive("bounds.xi", xi)?;
        }
        if let Some(c_pe) = b.c_pe {
            self.positive("bounds.c_pe", c_pe)?;
        }
        if let Some(p_pe) = b.p_pe {
            self.finite("bounds.p_pe", p_pe)?;
            if !(p_pe > 0.0 && p_pe <= 1.0) {
                return Err(self.err("bounds.p_pe", p_pe, "must satisfy 0 < p_PE ≤ 1"));
            }
        }
        for (key, value) in [("bounds.ew_samples", b.ew_samples), ("bounds.samples", b.samples)] {
            if let Some(v) = value.filter(|&v| !limits::SAMPLES.contains(v)) {
                let (min, max) = (limits::SAMPLES.min, limits::SAMPLES.max);
                return Err(self.err(key, v, format!("must be in {min}..={max}")));
            }
        }
        Ok(())
    }
}
