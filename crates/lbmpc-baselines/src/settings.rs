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
}

impl Exploration {
    /// The excitation half-width at time t for level C.
    pub fn half_width(self, c: f64, t: usize) -> f64 {
        match self {
            Self::Constant => c,
            Self::Decaying { t0 } if t <= t0 => c,
            Self::Decaying { t0 } => c * (t as f64 / t0 as f64).powf(-1.0 / 3.0),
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
        if let Exploration::Decaying { t0: 0 } = self.exploration {
            return Err(InputError::invalid("decay_t0", 0.0, "the warm-up t₀ must be ≥ 1").into());
        }
        // A stable test pair: any failure now is the weights' fault.
        let a = Mat::<f64>::zeros(n, n);
        let b = Mat::<f64>::zeros(n, m);
        crate::dare::solve_dare(a.as_ref(), b.as_ref(), self.q.as_ref(), self.r.as_ref())?;
        Ok(())
    }
}
