//! The switching constants (docs/spec.md §5), the mode, and the full controller
//! configuration.

use faer::Mat;
use lbmpc_mpc::{MpcCost, SolverSettings};
use lbmpc_plant::InputError;
use lbmpc_plant::matrix::{check_finite_mat, check_shape};
use lbmpc_rls::RlsSettings;

use crate::error::Result;

/// The mode s_τ of eq. `eq:switch`: which nominal law π_s is applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(rename_all = "snake_case"))]
pub enum Mode {
    /// The saturated deadbeat law π_DB (eq. `controllaw_sat`); s_0 = DB.
    Deadbeat,
    /// The MPC law π_MPC = û_0* of eq. `MPCProblem`.
    Mpc,
}

impl Mode {
    /// The snake_case name used in JSON output (`"deadbeat"`, `"mpc"`).
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Deadbeat => "deadbeat",
            Self::Mpc => "mpc",
        }
    }
}

/// The constants of docs/spec.md §5: the hard input bound u_max, the excitation level
/// C, and the switching levels c_MPC, c_DB with hysteresis width c₃
/// (eq. `eq:hyswitchlevelsetconstants`). Defaults are the paper's
/// (u_max = 6, C = 3, c_MPC = 200, c_DB = 100, c₃ = 50).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(default, deny_unknown_fields))]
pub struct SwitchSettings {
    /// Hard input bound ‖u_t‖∞ ≤ u_max (finite, > 0).
    pub u_max: f64,
    /// Excitation level C ∈ (0, u_max): v̄ ~ U[−C, C]^{κm}, and both nominal
    /// laws are kept in ‖·‖∞ ≤ u_max − C.
    pub c: f64,
    /// Switch to DB when Y_MPC ≥ c_MPC (> 0).
    pub c_mpc: f64,
    /// Switch to MPC when Y_DB < c_DB (> 0).
    pub c_db: f64,
    /// Hysteresis width c₃ > 0 with c_MPC − c₃ ≥ c_DB.
    pub c3: f64,
}

impl Default for SwitchSettings {
    fn default() -> Self {
        Self { u_max: 6.0, c: 3.0, c_mpc: 200.0, c_db: 100.0, c3: 50.0 }
    }
}

fn positive(name: &'static str, value: f64) -> Result<()> {
    if !(value.is_finite() && value > 0.0) {
        return Err(InputError::invalid(name, value, "must be finite and > 0").into());
    }
    Ok(())
}

impl SwitchSettings {
    /// Errors unless u_max is finite and > 0, 0 < C < u_max, c_MPC, c_DB,
    /// c₃ are finite and > 0 and c_MPC − c₃ ≥ c_DB
    /// (eq. `eq:hyswitchlevelsetconstants`). The error names the key.
    pub fn validate(&self) -> Result<()> {
        positive("u_max", self.u_max)?;
        if !(self.c.is_finite() && self.c > 0.0 && self.c < self.u_max) {
            return Err(InputError::invalid(
                "c",
                self.c,
                format!("the excitation level C must satisfy 0 < C < u_max = {}", self.u_max),
            )
            .into());
        }
        positive("c_mpc", self.c_mpc)?;
        positive("c_db", self.c_db)?;
        positive("c3", self.c3)?;
        if self.c_mpc - self.c3 < self.c_db {
            return Err(InputError::invalid(
                "c_db",
                self.c_db,
                format!(
                    "eq:hyswitchlevelsetconstants needs c_mpc − c3 ≥ c_db, but c_mpc = {} and c3 = {} allow c_db ≤ {}",
                    self.c_mpc,
                    self.c3,
                    self.c_mpc - self.c3
                ),
            )
            .into());
        }
        Ok(())
    }

    /// The bound u_max − C on both nominal laws (the MPC box and the deadbeat
    /// saturation radius).
    pub fn nominal_bound(&self) -> f64 {
        self.u_max - self.c
    }
}

/// Everything the controller needs. `r` is κm×κm (it weights the lifted
/// input); θ̂_0 = [a0 b0].
#[derive(Debug, Clone)]
pub struct ControllerConfig {
    /// Decision period κ ≥ 1 (the lifting horizon).
    pub kappa: usize,
    /// The switching constants.
    pub switch: SwitchSettings,
    /// State weight Q > 0 of ℓ(x, u) = Qσ(x) + uᵀRu.
    pub q: f64,
    /// Input weight R (κm×κm, symmetric positive definite).
    pub r: Mat<f64>,
    /// MPC horizon N ≥ 2.
    pub horizon: usize,
    /// Which MPC solver to use, and the settings of both solvers.
    pub solver: SolverSettings,
    /// Estimator settings (ψ, refactorization period).
    pub rls: RlsSettings,
    /// Â_0 (n×n).
    pub a0: Mat<f64>,
    /// B̂_0 (n×m).
    pub b0: Mat<f64>,
}

impl ControllerConfig {
    /// The paper's experiment (Section "Simulation"): n = m = 2, κ = 1,
    /// u_max = 6, C = 3, Q = 1, R = 0.1·I, N = 5, c_MPC = 200, c_DB = 100,
    /// c₃ = 50, ψ = 0.1, Â_0 = I, B̂_0 = 0, the fast solver with default
    /// settings.
    pub fn paper() -> Self {
        Self {
            kappa: 1,
            switch: SwitchSettings::default(),
            q: 1.0,
            r: Mat::from_fn(2, 2, |i, j| if i == j { 0.1 } else { 0.0 }),
            horizon: 5,
            solver: SolverSettings::default(),
            rls: RlsSettings { psi: 0.1, ..RlsSettings::default() },
            a0: Mat::identity(2, 2),
            b0: Mat::zeros(2, 2),
        }
    }

    /// State dimension n (rows of `a0`).
    pub fn n(&self) -> usize {
        self.a0.nrows()
    }

    /// Input dimension m (columns of `b0`).
    pub fn m(&self) -> usize {
        self.b0.ncols()
    }

    /// Checks everything [`Controller::new`](crate::Controller::new) needs:
    /// κ ≥ 1, the switching constants, Q finite and > 0, N ≥ 2, `a0` n×n and
    /// `b0` n×m (n, m ≥ 1, finite), `r` κm×κm symmetric positive definite,
    /// the estimator and solver settings. Errors name the key.
    pub fn validate(&self) -> Result<()> {
        self.cost().map(|_| ())
    }

    /// Validates and builds the MPC weights.
    pub(crate) fn cost(&self) -> Result<MpcCost> {
        if self.kappa == 0 {
            return Err(InputError::invalid("kappa", 0.0, "the decision period κ must be ≥ 1").into());
        }
        self.switch.validate()?;
        positive("q", self.q)?;
        if self.horizon < 2 {
            return Err(InputError::invalid("horizon", self.horizon as f64, "the MPC horizon N must be ≥ 2").into());
        }
        let (n, m) = (self.n(), self.m());
        if n == 0 {
            return Err(InputError::invalid("n", 0.0, "a0 must have at least one row (state dimension n ≥ 1)").into());
        }
        check_mat("a0", self.a0.as_ref(), n, n)?;
        if m == 0 || self.b0.nrows() != n {
            return Err(InputError::shape(
                "b0",
                format!("{n}×m with m ≥ 1 (a0 is {n}×{n})"),
                format!("{}×{}", self.b0.nrows(), self.b0.ncols()),
            )
            .into());
        }
        check_mat("b0", self.b0.as_ref(), n, m)?;
        let p = self.kappa * m;
        if self.r.nrows() != p || self.r.ncols() != p {
            return Err(InputError::shape(
                "r",
                format!("{p}×{p} (κm × κm, it weights the lifted input)"),
                format!("{}×{}", self.r.nrows(), self.r.ncols()),
            )
            .into());
        }
        check_mat("r", self.r.as_ref(), p, p)?;
        self.rls.validate()?;
        self.solver.validate()?;
        Ok(MpcCost::builder(self.r.clone())
            .q(self.q)
            .horizon(self.horizon)
            .bound(self.switch.nominal_bound())
            .build()?)
    }
}

/// Shape and finiteness of a configuration matrix (the shared checks of `lbmpc-plant`).
fn check_mat(what: &str, m: faer::MatRef<'_, f64>, nrows: usize, ncols: usize) -> Result<()> {
    check_shape(what, m, nrows, ncols)?;
    Ok(check_finite_mat(what, m)?)
}
