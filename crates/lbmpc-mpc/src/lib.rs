//! # lbmpc-mpc — MPC with the exponential stage cost
//!
//! The paper's problem (eq. `MPCProblem`, docs/spec.md §4) on the lifted estimated
//! model (Â^κ, R_κ(Â,B̂)):
//!
//! ```text
//! σ(x) = (e^{|x|₂} − 1)²,   ℓ(x, u) = Qσ(x) + uᵀRu,   ℓ_f(x) = Qσ(x),
//! Y_MPC(θ̂, x) = min Σ_{i=0}^{N−1} ℓ(x̂_i, û_i) + ℓ_f(x̂_N)
//!   s.t. x̂_0 = x, x̂_{i+1} = Â^κ x̂_i + R_κ(Â,B̂) û_i, ‖û_i‖∞ ≤ u_max − C,
//! ```
//!
//! π_MPC(x, θ̂) = û_0*. Y_DB (eq. `eq:Y2hat`) is the same cost along the
//! N-step rollout of the deadbeat law ([`MpcProblem::deadbeat_cost`]);
//! always Qσ(x) ≤ Y_MPC ≤ Y_DB ([`MpcProblem::lower_bound`] is the exact
//! shortcut for threshold tests).
//!
//! Two solvers behind [`MpcSolver`], chosen by [`SolverKind`]:
//! - [`FastSolver`] (`"fast"`, the default): projected Newton with a
//!   Riccati-structured step, warm-started, allocation-free after the first
//!   solve, O(N) per iteration;
//! - [`ClarabelSolver`] (`"clarabel"`): the conic formulation (SOC +
//!   exponential cones) for Clarabel 0.11, the reference.
//!
//! Costs are carried in log form ([`CostValue`]) because σ overflows f64
//! for |x| ≳ 354; [`SolveStatus::ValueOverflow`] flags a correct solution
//! whose value f64 cannot hold. Every returned input sequence satisfies the
//! box exactly.
//!
//! Without the default `std` feature the crate is `#![no_std]` + `alloc`:
//! [`MpcProblem`] (also from plain slices, [`MpcProblem::from_slices`]),
//! [`MpcCost`], [`FastSolver`] and the run-time choice [`Solver`]/[`SolverKind`]
//! remain; the Clarabel reference needs `std` and the `clarabel` feature
//! (docs/architecture.md).
//!
//! # Example
//! ```
//! use faer::Mat;
//! use lbmpc_mpc::{MpcCost, MpcProblem, MpcSolver, Solver, SolverKind};
//!
//! let c = std::f64::consts::FRAC_1_SQRT_2;
//! let a = Mat::from_fn(2, 2, |i, j| [[c, c], [-c, c]][i][j]);
//! let b = Mat::from_fn(2, 2, |i, j| [[1.0, 0.2], [-0.3, 1.0]][i][j]);
//! let r = Mat::from_fn(2, 2, |i, j| if i == j { 0.1 } else { 0.0 });
//! let cost = MpcCost::builder(r).q(1.0).horizon(5).bound(3.0).build().unwrap(); // bound = u_max − C
//! let problem = MpcProblem::new(a.as_ref(), b.as_ref(), 1, cost).unwrap();
//!
//! let x = [0.5, -0.3];
//! let mut solver = Solver::of_kind(SolverKind::Fast).unwrap();
//! let info = solver.solve(&problem, &x).unwrap();
//! let y_db = problem.deadbeat_cost(&x).unwrap();
//! assert!(info.status.is_ok());
//! assert!(problem.lower_bound(&x).unwrap().value() <= info.value() && info.value() <= y_db.value());
//! println!("π_MPC = {:?}", solver.first_input(&problem));
//! ```

#![cfg_attr(not(feature = "std"), no_std)]

extern crate alloc;

#[cfg(feature = "clarabel")]
mod clarabel;
mod clarabel_settings;
mod cost;
mod dense;
mod error;
mod fast;
mod isa;
mod problem;
mod solver;

#[cfg(feature = "clarabel")]
pub use clarabel::{ClarabelSolver, ClarabelStatus};
pub use clarabel_settings::ClarabelSettings;
pub use cost::{CostValue, MpcCost, MpcCostBuilder, ln_sigma, sigma};
pub use error::{MpcError, Result};
pub use fast::{FastSettings, FastSolver};
pub use problem::MpcProblem;
pub use solver::{MpcInfo, MpcSolver, SolveStatus, Solver, SolverKind, SolverSettings};

#[cfg(all(test, feature = "std"))]
#[allow(clippy::float_cmp)] // tests compare exactly representable results exactly
mod tests;

/// The crate README's example, compiled and run as a doctest.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
