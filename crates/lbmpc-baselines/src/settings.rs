//! The settings the baselines share with Algorithm 1, and those of the
//! certainty-equivalent LQR.

use faer::Mat;
use lbmpc_mpc::{MpcCost, SolverSettings};
use lbmpc_plant::InputError;
use lbmpc_rls::RlsSettings;

use crate::error::Result;

/// What every baseline shares with Algorithm 1 (docs/spec.md §3–§5): the
/// input bound, the excitation level, the MPC problem, the switching levels
/// (used by the oracle's hysteresis) and the estimator. Defaults are the
/// paper's experiment (n = m = 2, κ = 1).
#[derive(Debug, Clone)]
pub struct BaselineSettings {
    /// Decision period κ ≥ 1 of the block controllers (the lifting horizon).
    pub kappa: usize,
    /// Hard input bound ‖u_t‖∞ ≤ u_max.
    pub u_max: f64,
    /// Excitation level C ∈ (0, u_max); nominal inputs stay in u_max − C.
    pub c: f64,
    /// MPC state weight Q > 0 of ℓ(x, u) = Qσ(x) + uᵀRu.
    pub q: f64,
    /// MPC input weight R (κm×κm, symmetric positive definite).
    pub r: Mat<f64>,
    /// MPC horizon N ≥ 2.
    pub horizon: usize,
    /// The MPC solver.
    pub solver: SolverSettings,
    /// Switch levels of eq. `eq:switch` (the oracle's hysteresis).
    pub c_mpc: f64,
    /// MPC when Y_DB < c_DB.
    pub c_db: f64,
    /// Hysteresis width c₃ (c_MPC − c₃ ≥ c_DB).
    pub c3: f64,
    /// Estimator settings.
    pub rls: RlsSettings,
    /// Â₀ (n×n).
    pub a0: Mat<f64>,
    /// B̂₀ (n×m).
    pub b0: Mat<f64>,
}

impl Default for BaselineSettings {
    fn default() -> Self {
        Self {
            kappa: 1,
            u_max: 6.0,
            c: 3.0,
            q: 1.0,
            r: Mat::from_fn(2, 2, |i, j| if i == j { 0.1 } else { 0.0 }),
            horizon: 5,
            solver: SolverSettings::default(),
            c_mpc: 200.0,
            c_db: 100.0,
            c3: 50.0,
            rls: RlsSettings { psi: 0.1, ..RlsSettings::default() },
            a0: Mat::identity(2, 2),
            b0: Mat::zeros(2, 2),
        }
    }
}

fn positive(name: &'static str, value: f64) -> Result<()> {
    if !(value.is_finite() && value > 0.0) {
        return Err(InputError::invalid(name, value, "must be finite and > 0").into());
    }
    Ok(())
}

impl BaselineSettings {
    /// State dimension n.
    pub fn n(&self) -> usize {
        self.a0.nrows()
    }

    /// Input dimension m.
    pub fn m(&self) -> usize {
        self.b0.ncols()
    }

    /// The bound u_max − C of every nominal law.
    pub fn nominal_bound(&self) -> f64 {
        self.u_max - self.c
    }

    /// The true (A, B) of a known-model controller has the shapes of
    /// (a0, b0) (an error names `true (A, B)`).
    pub(crate) fn check_truth(&self, a: faer::MatRef<'_, f64>, b: faer::MatRef<'_, f64>) -> Result<()> {
        let (n, m) = (self.n(), self.m());
        if a.nrows() != n || a.ncols() != n || b.nrows() != n || b.ncols() != m {
            return Err(InputError::shape(
                "true (A, B)",
                format!("{n}×{n} and {n}×{m} (as a0, b0)"),
                format!("{}×{} and {}×{}", a.nrows(), a.ncols(), b.nrows(), b.ncols()),
            )
            .into());
        }
        Ok(())
    }

    /// Checks the settings (errors name the setting) and builds the MPC weights.
    pub fn validate(&self) -> Result<MpcCost> {
        if self.kappa == 0 {
            return Err(InputError::invalid("kappa", 0.0, "the decision period κ must be ≥ 1").into());
        }
        positive("u_max", self.u_max)?;
        if !(self.c.is_finite() && self.c > 0.0 && self.c < self.u_max) {
            return Err(InputError::invalid("c", self.c, format!("must satisfy 0 < C < u_max = {}", self.u_max)).into());
        }
        positive("c_mpc", self.c_mpc)?;
        positive("c_db", self.c_db)?;
        positive("c3", self.c3)?;
        if self.c_mpc - self.c3 < self.c_db {
            return Err(InputError::invalid(
                "c_db",
                self.c_db,
                format!("must satisfy c_mpc − c3 = {} ≥ c_db", self.c_mpc - self.c3),
            )
            .into());
        }
        let (n, m) = (self.n(), self.m());
        if n == 0 || self.a0.ncols() != n {
            return Err(
                InputError::shape("a0", "n×n with n ≥ 1", format!("{}×{}", self.a0.nrows(), self.a0.ncols())).into()
            );
        }
        if m == 0 || self.b0.nrows() != n {
            return Err(InputError::shape(
                "b0",
                format!("{n}×m with m ≥ 1"),
                format!("{}×{}", self.b0.nrows(), self.b0.ncols()),
            )
            .into());
        }
        self.rls.validate()?;
        Ok(MpcCost::builder(self.r.clone()).q(self.q).horizon(self.horizon).bound(self.nominal_bound()).build()?)
    }
}

/// How a certainty-equivalent LQR explores.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Exploration {
    /// v_t ~ U[−C, C]^m every step, as Algorithm 1.
    Constant,
    /// v_t ~ U[−C_t, C_t]^m with C_t = C for t ≤ t₀ and C·(t/t₀)^{−1/3}
    /// after the warm-up t₀ (the t^{−1/3} exploration schedule of the
    /// learning-for-LQR literature, which gives O(√T) regret there).
    Decaying {
        /// Warm-up length t₀ ≥ 1.
        t0: usize,
    },
    /// v_t ~ U[−C_t, C_t]^m with C_t = C·min(1, (t/t₀)^{−α}): the schedule
    /// of `ce_mpc_decaying`, with the exponent a setting (α = 1/4 by
    /// default, [`DEFAULT_DECAY_ALPHA`]).
    Power {
        /// Warm-up length t₀ ≥ 1.
        t0: usize,
        /// Exponent α > 0.
        alpha: f64,
    },
}

/// The default exponent α of [`Exploration::Power`]: exploration of size
/// t^{−1/4}, i.e. excitation power C_t² ∝ t^{−1/2}, the rate that balances
/// the excitation cost Σ C_t² ∝ √T against the estimation error
/// ∝ (Σ C_t²)^{−1/2} in the √T-regret arguments for certainty equivalence
/// (Mania, Tu and Recht 2019; Simchowitz and Foster 2020).
pub const DEFAULT_DECAY_ALPHA: f64 = 0.25;

impl Exploration {
    /// The excitation half-width at time t for level C.
    pub fn half_width(self, c: f64, t: usize) -> f64 {
        match self {
            Self::Constant => c,
            Self::Decaying { t0 } if t <= t0 => c,
            Self::Decaying { t0 } => c * (t as f64 / t0 as f64).powf(-1.0 / 3.0),
            Self::Power { t0, .. } if t <= t0 => c,
            Self::Power { t0, alpha } => c * (t as f64 / t0 as f64).powf(-alpha),
        }
    }

    /// Checks t₀ ≥ 1 and α > 0 (errors name `decay_t0`, `decay_alpha`).
    pub fn validate(self) -> Result<()> {
        match self {
            Self::Constant => Ok(()),
            Self::Decaying { t0: 0 } | Self::Power { t0: 0, .. } => {
                Err(InputError::invalid("decay_t0", 0.0, "the warm-up t₀ must be ≥ 1").into())
            }
            Self::Decaying { .. } => Ok(()),
            Self::Power { alpha, .. } => positive("decay_alpha", alpha),
        }
    }
}

/// The certainty-equivalent LQR: the weights of its DARE and how often it is
/// re-solved.
#[derive(Debug, Clone)]
pub struct LqrSettings {
    /// State weight Q_lqr (n×n, symmetric positive semi-definite).
    pub q: Mat<f64>,
    /// Input weight R_lqr (m×m, symmetric positive definite).
    pub r: Mat<f64>,
    /// Re-solve the DARE for the current estimate every this many steps (≥ 1).
    pub every: usize,
    /// The excitation schedule.
    pub exploration: Exploration,
}

impl LqrSettings {
    /// Q_lqr = I, R_lqr = 0.1·I, every 100 steps, constant exploration.
    pub fn identity(n: usize, m: usize) -> Self {
        Self {
            q: Mat::identity(n, n),
            r: Mat::from_fn(m, m, |i, j| if i == j { 0.1 } else { 0.0 }),
            every: 100,
            exploration: Exploration::Constant,
        }
    }

    /// Checks shapes and ranges (the weights are checked by the DARE solver
    /// on a test problem, so a bad weight is an error here, not a refusal
    /// counted during the run).
    pub fn validate(&self, n: usize, m: usize) -> Result<()> {
        if self.every == 0 {
            return Err(InputError::invalid("lqr_every", 0.0, "must be ≥ 1").into());
        }
        self.exploration.validate()?;
        self.check_shapes(n, m)?;
        // A stable test pair: any failure now is the weights' fault.
        let a = Mat::<f64>::zeros(n, n);
        let b = Mat::<f64>::zeros(n, m);
        crate::dare::solve_dare(a.as_ref(), b.as_ref(), self.q.as_ref(), self.r.as_ref())?;
        Ok(())
    }
}

impl LqrSettings {
    /// Q_lqr is n×n and R_lqr m×m (errors name `lqr_q`, `lqr_r`).
    pub fn check_shapes(&self, n: usize, m: usize) -> Result<()> {
        for (what, mat, rows) in [("lqr_q", &self.q, n), ("lqr_r", &self.r, m)] {
            if mat.nrows() != rows || mat.ncols() != rows {
                return Err(InputError::shape(
                    what,
                    format!("{rows}×{rows}"),
                    format!("{}×{}", mat.nrows(), mat.ncols()),
                )
                .into());
            }
        }
        Ok(())
    }
}

/// Thompson sampling for LQR (`ts_lqr`): how often a model is sampled, the
/// scale of the sampling covariance, and how many samples may be tried.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TsSettings {
    /// Sample a new θ̃ (and its DARE gain) every this many steps (≥ 1).
    pub every: usize,
    /// θ̃ ~ N(θ̂_t, β² V_t⁻¹) row by row, V_t the regularized Gram matrix
    /// (finite, > 0).
    pub beta: f64,
    /// Samples tried per update until one is stabilizable (≥ 1); if none
    /// is, the last gain is kept and the refusal counted.
    pub tries: usize,
}

/// Default `ts_every`: a new sample every 100 steps, the `lqr_every` of
/// the certainty-equivalent LQR (Abeille and Lazaric 2018 update at a
/// fixed period τ).
pub const DEFAULT_TS_EVERY: usize = 100;
/// Default β = 1: with unit noise variance N(θ̂_t, V_t⁻¹) is the posterior
/// of Bayesian least squares under the prior N(0, ψ⁻¹I) — Thompson's
/// posterior sampling (for noise of standard deviation σ take β = σ).
pub const DEFAULT_TS_BETA: f64 = 1.0;
/// Default number of samples tried per update.
pub const DEFAULT_TS_TRIES: usize = 10;

impl Default for TsSettings {
    fn default() -> Self {
        Self { every: DEFAULT_TS_EVERY, beta: DEFAULT_TS_BETA, tries: DEFAULT_TS_TRIES }
    }
}

impl TsSettings {
    /// Checks the ranges (errors name `ts_every`, `ts_beta`, `ts_tries`).
    pub fn validate(&self) -> Result<()> {
        if self.every == 0 {
            return Err(InputError::invalid("ts_every", 0.0, "must be ≥ 1").into());
        }
        positive("ts_beta", self.beta)?;
        if self.tries == 0 {
            return Err(InputError::invalid("ts_tries", 0.0, "must be ≥ 1").into());
        }
        Ok(())
    }
}

/// The fixed gain K of the disturbance-action controller `gpc`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GpcGain {
    /// K = 0 (the plant is taken as stable, as in Agarwal et al. 2019's
    /// experiments on stable systems).
    Zero,
    /// K = the certainty-equivalent LQR gain of the estimate at the end of
    /// the exploration phase (a refusal keeps K = 0 and is counted).
    CeLqr,
}

/// The disturbance-action controller `gpc` (Agarwal, Bullins, Hazan,
/// Kakade and Singh 2019) after an exploration phase (Hazan, Kakade and
/// Singh 2020).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpcSettings {
    /// The memory H ≥ 1: u_t = −Kx_t + Σ_{i=1}^{H} M⁽ⁱ⁾ ŵ_{t−i}.
    pub h: usize,
    /// The step size η of online gradient descent (finite, > 0): the k-th
    /// update after the exploration steps by η/√k (the η_k = Θ(1/√k) of
    /// online gradient descent on convex losses).
    pub lr: f64,
    /// Exploration steps (≥ 1): only the excitation is applied while the
    /// estimator learns; M = 0 and K is fixed at the end.
    pub explore: usize,
    /// The gain K.
    pub gain: GpcGain,
}

/// Default memory H = 3, the default of the GPC agent of deluca (the
/// reference code of the non-stochastic control papers; the theory takes
/// H = Θ(log T) with constants of the system that a learner does not know).
pub const DEFAULT_GPC_H: usize = 3;
/// Default step size η = 0.005, deluca's GPC `lr_scale`.
pub const DEFAULT_GPC_LR: f64 = 5e-3;
/// Default exploration length: 100 steps (Hazan et al. 2020 explore for
/// T^{2/3} steps, 400 for the paper's T = 8000; the `lqr_every` = 100
/// warm-up of the LQR baselines is used instead so that the learners
/// start alike).
pub const DEFAULT_GPC_EXPLORE: usize = 100;

impl Default for GpcSettings {
    fn default() -> Self {
        Self { h: DEFAULT_GPC_H, lr: DEFAULT_GPC_LR, explore: DEFAULT_GPC_EXPLORE, gain: GpcGain::Zero }
    }
}

impl GpcSettings {
    /// Checks the ranges (errors name `gpc_h`, `gpc_lr`, `gpc_explore`).
    pub fn validate(&self) -> Result<()> {
        if self.h == 0 {
            return Err(InputError::invalid("gpc_h", 0.0, "the memory H must be ≥ 1").into());
        }
        positive("gpc_lr", self.lr)?;
        if self.explore == 0 {
            return Err(InputError::invalid("gpc_explore", 0.0, "must be ≥ 1").into());
        }
        Ok(())
    }
}
