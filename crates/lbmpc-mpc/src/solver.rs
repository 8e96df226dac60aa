//! The common solver interface: status, info, the solver choice.

#[cfg(not(feature = "std"))]
use lbmpc_plant::math::Float as _;

#[cfg(feature = "clarabel")]
use crate::clarabel::ClarabelSolver;
use crate::clarabel_settings::ClarabelSettings;
#[cfg(not(feature = "clarabel"))]
use crate::error::MpcError;
use crate::error::Result;
use crate::fast::{FastSettings, FastSolver};
use crate::problem::MpcProblem;
use alloc::format;
use alloc::string::String;

/// How a solve ended. Anything but [`Solved`](Self::Solved) and
/// [`ValueOverflow`](Self::ValueOverflow) means the returned inputs are
/// feasible but not certified optimal; the controller then falls back to the
/// deadbeat law and counts the event.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize), serde(rename_all = "snake_case"))]
pub enum SolveStatus {
    /// Converged to the optimum (within the solver's tolerances).
    Solved,
    /// Converged, but Y_MPC exceeds the range of f64: the inputs are right,
    /// the value is only available as its logarithm.
    ValueOverflow,
    /// Clarabel: solved to reduced accuracy.
    AlmostSolved,
    /// The iteration limit was reached; the inputs are the best iterate.
    MaxIterations,
    /// The line search could not make progress above round-off level before
    /// the optimality test passed.
    Stalled,
    /// Non-finite numbers appeared (e.g. a wildly wrong estimate makes the
    /// predicted states overflow); the inputs are the deadbeat sequence.
    NumericalError,
    /// Clarabel reported (almost) primal/dual infeasibility — the known
    /// failure at large states, where σ ≈ 10²⁴ ruins its scaling.
    AlmostInfeasible,
    /// Clarabel failed otherwise (its own status is
    /// `ClarabelSolver::last_status`).
    SolverFailed,
}

impl SolveStatus {
    /// The returned inputs are optimal (the value may still overflow).
    pub fn is_ok(self) -> bool {
        matches!(self, Self::Solved | Self::ValueOverflow)
    }

    /// The snake_case name used in JSON output.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Solved => "solved",
            Self::ValueOverflow => "value_overflow",
            Self::AlmostSolved => "almost_solved",
            Self::MaxIterations => "max_iterations",
            Self::Stalled => "stalled",
            Self::NumericalError => "numerical_error",
            Self::AlmostInfeasible => "almost_infeasible",
            Self::SolverFailed => "solver_failed",
        }
    }
}

/// What a solve returns besides the inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct MpcInfo {
    /// How the solve ended.
    pub status: SolveStatus,
    /// Newton (fast) or interior-point (Clarabel) iterations.
    pub iterations: usize,
    /// ln Y_MPC, the cost of the returned inputs (exact evaluation, not the
    /// solver's internal objective).
    pub log_value: f64,
}

impl MpcInfo {
    /// Y_MPC = e^{log_value} (+∞ when it overflows f64; see `status`).
    pub fn value(&self) -> f64 {
        self.log_value.exp()
    }

    /// The value as a [`CostValue`](crate::CostValue).
    pub fn cost(&self) -> crate::CostValue {
        crate::CostValue { log_value: self.log_value }
    }
}

/// Which solver to use, chosen by name (`"fast"` or `"clarabel"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(rename_all = "snake_case"))]
pub enum SolverKind {
    /// The dedicated projected-Newton solver ([`FastSolver`]).
    #[default]
    Fast,
    /// The conic reference through Clarabel (`ClarabelSolver`, feature
    /// `clarabel`).
    Clarabel,
}

impl SolverKind {
    /// The snake_case name (`"fast"`, `"clarabel"`).
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Fast => "fast",
            Self::Clarabel => "clarabel",
        }
    }
}

/// The solver choice and the settings of both solvers (only those of the
/// chosen one are used). Users write
/// `SolverSettings { kind: SolverKind::Clarabel, ..Default::default() }`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(default, deny_unknown_fields))]
pub struct SolverSettings {
    /// Which solver [`Solver::new`] builds.
    pub kind: SolverKind,
    /// Settings of the fast solver.
    pub fast: FastSettings,
    /// Settings of the Clarabel reference.
    pub clarabel: ClarabelSettings,
}

impl SolverSettings {
    /// Validates the settings of both solvers (so a config is checked
    /// whatever solver it picks).
    pub fn validate(&self) -> Result<()> {
        self.fast.validate()?;
        self.clarabel.validate()
    }
}

impl core::str::FromStr for SolverKind {
    type Err = String;
    fn from_str(s: &str) -> core::result::Result<Self, String> {
        match s {
            "fast" => Ok(Self::Fast),
            "clarabel" => Ok(Self::Clarabel),
            other => Err(format!("unknown solver {other:?}: expected \"fast\" or \"clarabel\"")),
        }
    }
}

/// A solver of [`MpcProblem`]s. Solvers keep their solution (and, for the
/// fast solver, the warm start) between calls.
pub trait MpcSolver {
    /// Solves P_N(x0) for `problem`. `Err` only for bad input (wrong length,
    /// non-finite x0); non-convergence is a status.
    fn solve(&mut self, problem: &MpcProblem, x0: &[f64]) -> Result<MpcInfo>;
    /// The last solution û_0..û_{N−1} (N·κm, stage-major), always within
    /// the box ‖û_i‖∞ ≤ u_max − C.
    fn inputs(&self) -> &[f64];
    /// Forgets the warm start (e.g. after a jump in state or model).
    fn reset(&mut self);
    /// π_MPC = û_0*, the first lifted input (κm) of the last solution.
    fn first_input(&self, problem: &MpcProblem) -> &[f64] {
        &self.inputs()[..problem.input_dim()]
    }
}

/// Either solver, chosen at run time by [`SolverKind`].
// Solvers are created once per controller and never moved in hot loops, so
// the size difference between the variants costs nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug)]
pub enum Solver {
    /// The dedicated solver.
    Fast(FastSolver),
    /// The Clarabel reference.
    #[cfg(feature = "clarabel")]
    Clarabel(ClarabelSolver),
}

impl Solver {
    /// The solver `settings.kind` with its settings (validated). Errors with
    /// [`MpcError::SolverUnavailable`](crate::MpcError::SolverUnavailable) for `SolverKind::Clarabel` when the
    /// `clarabel` feature is off.
    pub fn new(settings: &SolverSettings) -> Result<Self> {
        settings.validate()?;
        match settings.kind {
            SolverKind::Fast => Ok(Self::Fast(FastSolver::new(settings.fast)?)),
            #[cfg(feature = "clarabel")]
            SolverKind::Clarabel => Ok(Self::Clarabel(ClarabelSolver::new(settings.clarabel)?)),
            #[cfg(not(feature = "clarabel"))]
            SolverKind::Clarabel => Err(MpcError::SolverUnavailable { solver: "clarabel", feature: "clarabel" }),
        }
    }

    /// A solver of the given kind with default settings.
    pub fn of_kind(kind: SolverKind) -> Result<Self> {
        Self::new(&SolverSettings { kind, ..SolverSettings::default() })
    }

    /// The kind of this solver.
    pub fn kind(&self) -> SolverKind {
        match self {
            Self::Fast(_) => SolverKind::Fast,
            #[cfg(feature = "clarabel")]
            Self::Clarabel(_) => SolverKind::Clarabel,
        }
    }
}

impl MpcSolver for Solver {
    fn solve(&mut self, problem: &MpcProblem, x0: &[f64]) -> Result<MpcInfo> {
        match self {
            Self::Fast(s) => s.solve(problem, x0),
            #[cfg(feature = "clarabel")]
            Self::Clarabel(s) => s.solve(problem, x0),
        }
    }
    fn inputs(&self) -> &[f64] {
        match self {
            Self::Fast(s) => s.inputs(),
            #[cfg(feature = "clarabel")]
            Self::Clarabel(s) => s.inputs(),
        }
    }
    fn reset(&mut self) {
        match self {
            Self::Fast(s) => s.reset(),
            #[cfg(feature = "clarabel")]
            Self::Clarabel(s) => s.reset(),
        }
    }
}
