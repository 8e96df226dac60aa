//! The reference solver: P_N as a conic program for Clarabel.
//!
//! Variables z = [û_0..û_{N−1}, x̂_1..x̂_N, t_1..t_N, s_1..s_N] and
//!
//! ```text
//! min  Σ û_iᵀRû_i + Q Σ s_i²  (+ Qσ(x̂_0), a constant)
//! s.t. x̂_{i+1} = Â^κ x̂_i + R_κ(Â,B̂) û_i            (zero cone)
//!      (t_i, x̂_i) ∈ SOC           ⇒ t_i ≥ |x̂_i|
//!      (t_i, 1, s_i + 1) ∈ K_exp   ⇒ s_i + 1 ≥ e^{t_i}
//!      −b ≤ û ≤ b                 (nonnegative cone)
//! ```
//!
//! At the optimum s_i = e^{|x̂_i|} − 1, so Q s_i² = Qσ(x̂_i). Clarabel 0.11
//! has no warm start; each solve builds the problem afresh. The returned
//! inputs are clipped to the box (interior-point iterates may overshoot by
//! ~1e-9) and the reported value is the exact cost of the clipped inputs.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

use crate::clarabel_settings::ClarabelSettings;
use crate::cost::CostValue;
use crate::error::Result;
use crate::problem::MpcProblem;
use crate::solver::{MpcInfo, MpcSolver, SolveStatus};

/// How Clarabel's last attempt ended: its own `SolverStatus`, or a setup
/// error (Clarabel rejected the problem data before iterating).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ClarabelStatus {
    /// Clarabel ran and ended with this status.
    Finished(SolverStatus),
    /// `DefaultSolver::new` refused the problem data or settings.
    SetupError,
}

/// Clarabel-based reference solver (slow; for validation).
///
/// # Example
/// ```
/// use faer::Mat;
/// use lbmpc_mpc::{ClarabelSettings, ClarabelSolver, ClarabelStatus, MpcCost, MpcProblem};
/// let c = std::f64::consts::FRAC_1_SQRT_2;
/// let a = Mat::from_fn(2, 2, |i, j| [[c, c], [-c, c]][i][j]);
/// let b = Mat::from_fn(2, 2, |i, j| [[1.0, 0.2], [-0.3, 1.0]][i][j]);
/// let r = Mat::from_fn(2, 2, |i, j| if i == j { 0.1 } else { 0.0 });
/// let problem = MpcProblem::new(a.as_ref(), b.as_ref(), 1, MpcCost::builder(r).build()?)?;
/// let mut solver = ClarabelSolver::new(ClarabelSettings::default())?;
/// let info = solver.solve(&problem, &[0.5, -0.3])?;
/// assert!(info.status.is_ok());
/// assert_eq!(solver.last_status(), Some(ClarabelStatus::Finished(clarabel::solver::SolverStatus::Solved)));
/// # Ok::<(), lbmpc_mpc::MpcError>(())
/// ```
#[derive(Debug, Clone, Default)]
pub struct ClarabelSolver {
    settings: ClarabelSettings,
    u: Vec<f64>,
    last_status: Option<ClarabelStatus>,
    last_tolerance: Option<f64>,
}

struct Triplets {
    rows: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
}

impl Triplets {
    fn push(&mut self, r: usize, c: usize, v: f64) {
        if v != 0.0 {
            self.rows.push(r);
            self.cols.push(c);
            self.vals.push(v);
        }
    }
}

impl ClarabelSolver {
    /// A solver with the given settings (validated).
    pub fn new(settings: ClarabelSettings) -> Result<Self> {
        settings.validate()?;
        Ok(Self { settings, ..Self::default() })
    }

    /// The settings.
    pub fn settings(&self) -> &ClarabelSettings {
        &self.settings
    }

    /// How Clarabel's last attempt ended (`None` before the first solve).
    pub fn last_status(&self) -> Option<ClarabelStatus> {
        self.last_status
    }

    /// The tolerance of the attempt whose answer was kept
    /// ([`ClarabelSettings::tolerance`], or the retry tolerance after a
    /// retry; `None` before the first solve or after a setup error).
    pub fn last_tolerance(&self) -> Option<f64> {
        self.last_tolerance
    }

    /// Solves P_N(x0); see [`MpcSolver::solve`].
    pub fn solve(&mut self, problem: &MpcProblem, x0: &[f64]) -> Result<MpcInfo> {
        problem.check_state(x0)?;
        let (n, p, nh) = (problem.n(), problem.input_dim(), problem.horizon());
        let b = problem.cost().bound();
        let q = problem.cost().q();
        let (iu, ix, it, is) = (0, nh * p, nh * p + nh * n, nh * p + nh * n + nh);
        let nz = is + nh;

        // Objective ½zᵀPz with P upper triangular: 2R per stage, 2Q per s_i.
        let mut pt = Triplets { rows: vec![], cols: vec![], vals: vec![] };
        for i in 0..nh {
            for j in 0..p {
                for k in j..p {
                    pt.push(iu + i * p + j, iu + i * p + k, 2.0 * problem.r_w[j * p + k]);
                }
            }
            pt.push(is + i, is + i, 2.0 * q);
        }
        let pmat = CscMatrix::new_from_triplets(nz, nz, pt.rows, pt.cols, pt.vals);
        let qvec = vec![0.0; nz];

        let mut at = Triplets { rows: vec![], cols: vec![], vals: vec![] };
        let mut rhs = Vec::new();
        let mut cones = Vec::new();
        let mut row = 0;
        // Dynamics: x̂_{i+1} − Āx̂_i − R̄û_i = (Āx̂_0 for i = 0).
        for i in 0..nh {
            for r in 0..n {
                at.push(row + r, ix + i * n + r, 1.0);
                for c in 0..p {
                    at.push(row + r, iu + i * p + c, -problem.r_bar[r * p + c]);
                }
                if i == 0 {
                    rhs.push((0..n).map(|c| problem.a_bar[r * n + c] * x0[c]).sum());
                } else {
                    for c in 0..n {
                        at.push(row + r, ix + (i - 1) * n + c, -problem.a_bar[r * n + c]);
                    }
                    rhs.push(0.0);
                }
            }
            row += n;
        }
        cones.push(SupportedConeT::ZeroConeT(nh * n));
        for i in 0..nh {
            // (t_i, x̂_i) ∈ SOC.
            at.push(row, it + i, -1.0);
            rhs.push(0.0);
            for r in 0..n {
                at.push(row + 1 + r, ix + i * n + r, -1.0);
                rhs.push(0.0);
            }
            row += n + 1;
            cones.push(SupportedConeT::SecondOrderConeT(n + 1));
        }
        for i in 0..nh {
            // (t_i, 1, s_i + 1) ∈ K_exp.
            at.push(row, it + i, -1.0);
            at.push(row + 2, is + i, -1.0);
            rhs.extend([0.0, 1.0, 1.0]);
            row += 3;
            cones.push(SupportedConeT::ExponentialConeT());
        }
        for j in 0..nh * p {
            at.push(row, iu + j, 1.0);
            at.push(row + 1, iu + j, -1.0);
            rhs.extend([b, b]);
            row += 2;
        }
        cones.push(SupportedConeT::NonnegativeConeT(2 * nh * p));
        let amat = CscMatrix::new_from_triplets(row, nz, at.rows, at.cols, at.vals);

        self.u = vec![0.0; nh * p];
        // First at our tight tolerance; if Clarabel only gets "almost" there,
        // once more at its own default (1e-8), and keep whichever solved.
        let mut attempt = None;
        let mut iterations = 0;
        let first = self.settings.tolerance;
        for tol in [first, self.settings.retry_tolerance.max(first)] {
            let settings = DefaultSettings {
                verbose: false,
                tol_gap_abs: tol,
                tol_gap_rel: tol,
                tol_feas: tol,
                max_iter: self.settings.max_iter,
                ..DefaultSettings::default()
            };
            let mut solver = match DefaultSolver::new(&pmat, &qvec, &amat, &rhs, &cones, settings) {
                Ok(s) => s,
                Err(_) => {
                    self.last_status = Some(ClarabelStatus::SetupError);
                    self.last_tolerance = None;
                    self.u = problem.deadbeat_sequence(x0)?;
                    let log_value = problem.cost_of(x0, &self.u)?.log_value;
                    return Ok(MpcInfo { status: SolveStatus::SolverFailed, iterations, log_value });
                }
            };
            solver.solve();
            iterations += solver.solution.iterations as usize;
            let solved = solver.solution.status == SolverStatus::Solved;
            self.last_tolerance = Some(tol);
            attempt = Some(solver.solution);
            if solved {
                break;
            }
        }
        let Some(sol) = attempt else { unreachable!("the loop runs at least once") };
        self.last_status = Some(ClarabelStatus::Finished(sol.status));
        let status = match sol.status {
            SolverStatus::Solved => SolveStatus::Solved,
            SolverStatus::AlmostSolved => SolveStatus::AlmostSolved,
            SolverStatus::PrimalInfeasible
            | SolverStatus::DualInfeasible
            | SolverStatus::AlmostPrimalInfeasible
            | SolverStatus::AlmostDualInfeasible => SolveStatus::AlmostInfeasible,
            SolverStatus::MaxIterations => SolveStatus::MaxIterations,
            SolverStatus::NumericalError => SolveStatus::NumericalError,
            _ => SolveStatus::SolverFailed,
        };
        let usable = matches!(status, SolveStatus::Solved | SolveStatus::AlmostSolved)
            && sol.x[..nh * p].iter().all(|v| v.is_finite());
        if usable {
            for (u, x) in self.u.iter_mut().zip(&sol.x[..nh * p]) {
                *u = x.clamp(-b, b);
            }
        } else {
            // Keep the contract "inputs are always feasible": the deadbeat sequence.
            self.u = problem.deadbeat_sequence(x0)?;
        }
        let log_value = problem.cost_of(x0, &self.u)?.log_value;
        let status = if status == SolveStatus::Solved && !(CostValue { log_value }).is_representable() {
            SolveStatus::ValueOverflow
        } else {
            status
        };
        Ok(MpcInfo { status, iterations, log_value })
    }
}

impl MpcSolver for ClarabelSolver {
    fn solve(&mut self, problem: &MpcProblem, x0: &[f64]) -> Result<MpcInfo> {
        ClarabelSolver::solve(self, problem, x0)
    }
    fn inputs(&self) -> &[f64] {
        &self.u
    }
    fn reset(&mut self) {}
}
