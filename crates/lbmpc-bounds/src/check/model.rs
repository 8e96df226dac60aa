//! The true model and everything the checks derive from it once.

use faer::Mat;
use lbmpc_deadbeat::DeadbeatLaw;
use lbmpc_mpc::{MpcCost, MpcProblem};
use lbmpc_plant::matrix::norm2;
use lbmpc_plant::{Assumption2Report, Lifted};

use crate::constants::Constants;
use crate::error::Result;
use crate::inputs::TheoremInputs;

/// θ* lifted, its deadbeat law and MPC problem, and the theorem constants.
pub(crate) struct TrueModel<'a> {
    pub(crate) inputs: &'a TheoremInputs,
    pub(crate) constants: Constants,
    pub(crate) assumption2: Assumption2Report,
    pub(crate) lifted: Lifted,
    /// π_DB(·, θ*, C) (eq. `controllaw_sat`).
    pub(crate) deadbeat: DeadbeatLaw,
    /// P_N(·, A, B) (eq. `eq:OptimalCost`: the MPC problem with the true model).
    pub(crate) problem: MpcProblem,
    /// u_max − C.
    pub(crate) radius: f64,
    /// Zero lifted noise (κn), for the noiseless closed loops.
    zero_w: Vec<f64>,
}

impl<'a> TrueModel<'a> {
    pub(crate) fn new(inputs: &'a TheoremInputs) -> Result<Self> {
        let (constants, assumption2) = Constants::with_assumption2(inputs)?;
        let lifted = inputs.lifted()?;
        let radius = inputs.u_max - inputs.c;
        let deadbeat = DeadbeatLaw::new(&lifted, radius)?;
        let problem = MpcProblem::from_lifted(&lifted, mpc_cost(inputs)?)?;
        let zero_w = vec![0.0; inputs.kappa * inputs.n()];
        Ok(Self { inputs, constants, assumption2, lifted, deadbeat, problem, radius, zero_w })
    }

    pub(crate) fn n(&self) -> usize {
        self.inputs.n()
    }

    /// κm.
    pub(crate) fn input_dim(&self) -> usize {
        self.inputs.kappa * self.inputs.m()
    }

    /// The MPC weights (Q, R, N, u_max − C).
    pub(crate) fn cost(&self) -> Result<MpcCost> {
        mpc_cost(self.inputs)
    }

    /// The noiseless lifted closed loop $A^\kappa x + \mathcal{R}_* u$.
    pub(crate) fn step(&self, x: &[f64], u: &[f64], x_next: &mut [f64]) {
        self.lifted.step_unchecked(x, u, &self.zero_w, x_next);
    }

    /// $g^{\mathrm{sat}}(x) = A^\kappa x + \mathcal{R}_*\,\mathrm{sat}_{u_{\max}-C}(-\mathcal{R}_*^\dagger A^\kappa x)$
    /// (proof of Lemma `lem:lyasat`); returns whether π_DB saturated.
    pub(crate) fn g_sat(&self, x: &[f64], u: &mut [f64], x_next: &mut [f64]) -> bool {
        self.deadbeat.input_unchecked(x, u);
        let mut raw = vec![0.0; u.len()];
        lbmpc_plant::matrix::mat_vec_accumulate(self.deadbeat.gain(), x, &mut raw);
        self.step(x, u, x_next);
        norm2(&raw) > self.radius
    }

    /// θ* + Δ split into (Â, B̂).
    pub(crate) fn perturbed(&self, delta: &Mat<f64>) -> (Mat<f64>, Mat<f64>) {
        let (a, b) = (&self.inputs.a, &self.inputs.b);
        let n = a.nrows();
        (
            Mat::from_fn(n, n, |i, j| a[(i, j)] + delta[(i, j)]),
            Mat::from_fn(n, b.ncols(), |i, j| b[(i, j)] + delta[(i, n + j)]),
        )
    }

    /// $\ln \gamma$.
    pub(crate) fn ln_gamma(&self) -> f64 {
        self.constants.gamma.ln()
    }

    /// The right side coefficient $-1 + \gamma^2/(N-1)$ of eq. `eq:onestepdecrease_sat`
    /// and eq. `Y1decreasetrueparam` (in units of $Q\sigma(x)$).
    pub(crate) fn decrease_bound(&self) -> f64 {
        let g = self.constants.gamma;
        -1.0 + g * g / (self.inputs.horizon as f64 - 1.0)
    }
}

fn mpc_cost(inputs: &TheoremInputs) -> Result<MpcCost> {
    Ok(MpcCost::builder(inputs.r.clone()).q(inputs.q).horizon(inputs.horizon).bound(inputs.u_max - inputs.c).build()?)
}

/// The mode s of eq. `eq:switch` (lbmpc-switch's `Mode`; this crate
/// decides it with the true-model costs and does not depend on the switch).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Mode {
    Deadbeat,
    Mpc,
}

impl Mode {
    pub(crate) fn as_str(self) -> &'static str {
        match self {
            Self::Deadbeat => "deadbeat",
            Self::Mpc => "mpc",
        }
    }
}
