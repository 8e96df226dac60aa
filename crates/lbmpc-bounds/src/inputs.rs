//! The inputs of the theorem constants (docs/spec.md §6) and their validation.

use faer::{Mat, MatRef};
use lbmpc_plant::matrix::check_spd;
use lbmpc_plant::{InputError, Lifted, LinearPlant, Noise, NoiseModel};

use crate::error::{BoundsError, Result, check_open, check_positive};

/// $(\sqrt2 - 1)/2$, the second cap on ξ; the positive root of
/// $1/(16(1+\xi)^2) = \xi^2$, i.e. of $4\xi^2 + 4\xi - 1 = 0$.
pub const XI_CAP: f64 = 0.207_106_781_186_547_52;

/// Everything Theorem `stabilitytheorem` and Corollary
/// `corollarysufficientcondition` are stated in: the true model θ* = (A, B),
/// the controller's parameters and the noise model.
///
/// Build it with a struct literal and call [`validate`](Self::validate) (the
/// functions of this crate that take it do so themselves).
#[derive(Debug, Clone, PartialEq)]
pub struct TheoremInputs {
    /// True A (n×n).
    pub a: Mat<f64>,
    /// True B (n×m).
    pub b: Mat<f64>,
    /// Lifting horizon κ ≥ 1.
    pub kappa: usize,
    /// Input bound u_max > 0 (‖u_t‖∞ ≤ u_max).
    pub u_max: f64,
    /// Excitation level C ∈ (0, u_max).
    pub c: f64,
    /// State weight Q > 0 (scalar).
    pub q: f64,
    /// Lifted input weight R (κm×κm, symmetric positive definite).
    pub r: Mat<f64>,
    /// Prediction horizon N ≥ 2.
    pub horizon: usize,
    /// Switching threshold c_MPC > 0.
    pub c_mpc: f64,
    /// Switching threshold c_DB > 0.
    pub c_db: f64,
    /// Hysteresis margin c_3 > 0.
    pub c3: f64,
    /// The process-noise model of w_t (dimension n).
    pub noise: NoiseModel,
    /// The corollary's ξ; `None` means ξ_max/2.
    pub xi: Option<f64>,
}

impl TheoremInputs {
    /// State dimension n.
    pub fn n(&self) -> usize {
        self.a.nrows()
    }

    /// Input dimension m.
    pub fn m(&self) -> usize {
        self.b.ncols()
    }

    /// Checks every field; the first problem found is returned, naming the
    /// quantity and its value. ξ is only checked against (√2−1)/2 here; the
    /// bound 1/(1+Ē_w)² needs Ē_w and is checked by
    /// [`corollary`](crate::corollary()).
    pub fn validate(&self) -> Result<()> {
        // Shapes and finiteness of A and B, n, m ≥ 1, κ ≥ 1.
        let plant = LinearPlant::new(self.a.clone(), self.b.clone())?;
        plant.lift(self.kappa)?;
        check_positive("u_max", self.u_max)?;
        check_open("c", self.c, 0.0, self.u_max)
            .map_err(|_| BoundsError::invalid("c", self.c, &format!("must be in (0, u_max) = (0, {})", self.u_max)))?;
        check_positive("q", self.q)?;
        lambda_max_spd("R", self.r.as_ref(), self.kappa * self.m())?;
        if self.horizon < 2 {
            return Err(BoundsError::invalid("horizon", self.horizon as f64, "the horizon N must be ≥ 2"));
        }
        check_positive("c_mpc", self.c_mpc)?;
        check_positive("c_db", self.c_db)?;
        check_positive("c3", self.c3)?;
        if self.noise.dim() != self.n() {
            return Err(BoundsError::invalid(
                "noise dimension",
                self.noise.dim() as f64,
                &format!("must equal the state dimension n = {}", self.n()),
            ));
        }
        if let Some(xi) = self.xi {
            check_open("xi", xi, 0.0, XI_CAP)?;
        }
        Ok(())
    }

    /// The lifted true model (A^κ, R* = R_κ(A,B), R_κ(A,I)).
    pub fn lifted(&self) -> Result<Lifted> {
        Ok(Lifted::new(self.a.as_ref(), self.b.as_ref(), self.kappa)?)
    }

    /// Whether the thresholds satisfy eq. `eq:hyswitchlevelsetconstants`,
    /// c_MPC − c_3 ≥ c_DB (a premise of Theorem `stabilitytheorem`; the
    /// constants are computed either way).
    pub fn thresholds_ok(&self) -> bool {
        self.c_mpc - self.c3 >= self.c_db
    }
}

/// λ_max(R) of a symmetric positive definite `r` of shape `dim`×`dim`.
///
/// Errors if the shape is wrong or [`check_spd`] (the one SPD test of
/// lbmpc: finite, symmetric to 1e-12·max|R_kl|, smallest eigenvalue > 0)
/// rejects it.
pub fn lambda_max_spd(what: &str, r: MatRef<'_, f64>, dim: usize) -> Result<f64> {
    if dim == 0 || r.nrows() != dim || r.ncols() != dim {
        return Err(InputError::shape(
            what,
            format!("{dim}×{dim} (κm × κm, κm ≥ 1)"),
            format!("{}×{}", r.nrows(), r.ncols()),
        )
        .into());
    }
    Ok(check_spd(what, r)?.max)
}
