//! # lbmpc-switch — the learning-based MPC/deadbeat switching controller
//!
//! Algorithm 1 of the paper (docs/spec.md §5): certainty-equivalence control with the
//! RLS estimate θ̂ (eq. `RLS`, crate `lbmpc-rls`), hysteresis switching
//! between the saturated deadbeat law π_DB (eq. `controllaw_sat`, crate
//! `lbmpc-deadbeat`) and the exponential-cost MPC law π_MPC
//! (eq. `MPCProblem`, crate `lbmpc-mpc`), plus uniform excitation.
//!
//! ```text
//! given  u_max > 0, C ∈ (0, u_max), θ̂_0 = [Â_0 B̂_0], κ ≥ 1, N ≥ 2, Q > 0, R ≻ 0 (κm×κm),
//!        c_MPC, c_DB, c_3 > 0 with c_MPC − c_3 ≥ c_DB       (eq:hyswitchlevelsetconstants)
//! s_0 = DB
//! for τ = 0, 1, …:
//!     x̄_τ = x_{κτ},  θ̂ = θ̂_{κτ}
//!     s_{τ+1} = MPC   if Y_DB(θ̂, x̄_τ) < c_DB
//!               DB    else if Y_MPC(θ̂, x̄_τ) ≥ c_MPC                       (eq:switch)
//!               s_τ   otherwise
//!     ū_τ = π_{s_{τ+1}}(x̄_τ, θ̂) + v̄_τ,   v̄_τ ~ Uniform([−C, C]^{κm}) i.i.d.   (controlall)
//!     for i = 0, …, κ−1:
//!         apply u_{κτ+i} = S_i ū_τ  (block i, length m)          (eq:controlpolicyperstep)
//!         measure x_{κτ+i+1};  θ̂_{κτ+i+1} by RLS                  (eq:RLS)
//! ```
//!
//! Y_DB (eq. `eq:Y2hat`) is the MPC cost along the N-step deadbeat rollout
//! under the estimated lifted model; Y_MPC its minimum over feasible input
//! sequences. Both nominal laws satisfy ‖π‖∞ ≤ u_max − C (π_DB is saturated
//! in the 2-norm, π_MPC is boxed), so ‖u_t‖∞ ≤ u_max by construction, for
//! any θ̂; a final clamp to ±u_max removes the round-off of the addition.
//!
//! ## Which solves are skipped, and why that is exact
//!
//! Every decision computes Y_DB (cheap: a rollout). [`Controller`] runs the
//! MPC solver only when the decision or the applied law needs it:
//!
//! 1. **Y_DB < c_DB** → MPC. A solve is run, for π_MPC only: its value cannot
//!    change the mode, since Y_MPC ≤ Y_DB < c_DB ≤ c_MPC − c₃ < c_MPC (the
//!    deadbeat sequence is feasible), so lines 1 and 2 of `eq:switch` never
//!    compete.
//! 2. **Y_DB ≥ c_DB and s_τ = DB** → DB, *no solve*: line 2 gives DB, and
//!    line 3 keeps s_τ = DB, so s_{τ+1} = DB whatever Y_MPC is, and π_DB
//!    needs no solve either.
//! 3. **Y_DB ≥ c_DB, s_τ = MPC and Qσ(x̄_τ) ≥ c_MPC** → DB, *no solve*
//!    ([`Decision::shortcut`]): every term of the MPC cost is ≥ 0 and the
//!    i = 0 term is Qσ(x̄_τ), so Y_MPC ≥ Qσ(x̄_τ) ≥ c_MPC and line 2 fires.
//!    This bound (`MpcProblem::lower_bound`) is evaluated in log form and
//!    stays exact where σ overflows f64 (|x| ≳ 354).
//! 4. Otherwise (s_τ = MPC in the band) a solve decides: Y_MPC ≥ c_MPC → DB,
//!    else stay MPC and apply π_MPC.
//!
//! All threshold tests compare logarithms ([`lbmpc_mpc::CostValue`]), so
//! they are exact beyond the range of f64; a solve that ends with
//! `ValueOverflow` is a valid solve whose value is surely ≥ c_MPC.
//!
//! ## Fallback policy
//!
//! A solve *fails* when its status is not ok (`MaxIterations`, `Stalled`,
//! `NumericalError`, Clarabel's failures), its value is NaN, its value
//! exceeds Y_DB (impossible for an optimum; beyond a 1e-6 relative slack for
//! Clarabel's accuracy) or π_MPC has a non-finite entry. Then the deadbeat
//! law is applied for this block, the mode is set to DB
//! ([`Decision::fallback`]), [`ControllerStats::solver_failures`] counts it
//! and the solver's warm start is dropped. Setting DB is conservative: in
//! case 1 it forgoes one MPC block, in case 4 it is what line 2 would give
//! for a large value; the next decision re-evaluates from scratch.
//!
//! An estimate so wild that the deadbeat rollout overflows makes Y_DB NaN,
//! which passes no threshold (it counts as Y_DB = +∞); a non-finite nominal
//! input (only if θ̂^κ overflows) is replaced by 0 before the excitation is
//! added. Neither happens for estimates RLS produces from finite data of
//! sane size, but the input bound holds regardless.
//!
//! [`Controller`] implements [`lbmpc_plant::Policy`], the interface through
//! which `lbmpc compare` drives it next to the baselines.
//!
//! ## Timing and randomness
//!
//! [`Controller::input`] and [`Controller::observe`] alternate: `input(x_t)`
//! returns u_t, `observe(x_{t+1})` feeds the RLS update. At t = κτ the
//! decision uses θ̂_t, which includes every sample up to x_t. Each decision
//! draws exactly κm uniforms from the caller's rng (v̄_τ, in block order),
//! whatever the mode, so runs are reproducible from the seed and
//! [`Controller::reset`] restarts an identical episode.
//!
//! # Example
//! A closed loop on the paper's system:
//! ```
//! use lbmpc_plant::{LinearPlant, Noise, NoiseModel, mat_from_rows};
//! use lbmpc_switch::{Controller, ControllerConfig, Mode};
//! use rand::SeedableRng;
//!
//! let c = std::f64::consts::FRAC_1_SQRT_2;
//! let a = mat_from_rows("A", &[vec![c, c], vec![-c, c]])?;
//! let b = mat_from_rows("B", &[vec![1.0, 0.2], vec![-0.3, 1.0]])?;
//! let plant = LinearPlant::new(a, b)?;
//! let noise = NoiseModel::gaussian(vec![1.0, 1.0])?;
//!
//! // u_max = 6, C = 3, Q = 1, R = 0.1·I, N = 5, c_MPC = 200, c_DB = 100, c₃ = 50, Â_0 = I, B̂_0 = 0.
//! let mut controller = Controller::new(ControllerConfig::paper())?;
//! assert_eq!(controller.mode(), Mode::Deadbeat);
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
//! let (mut x, mut x_next, mut u, mut w) = (vec![20.0, -20.0], vec![0.0; 2], vec![0.0; 2], vec![0.0; 2]);
//! for _ in 0..50 {
//!     controller.input(&x, &mut rng, &mut u)?;
//!     assert!(u.iter().all(|v| v.abs() <= 6.0));
//!     noise.sample(&mut rng, &mut w);
//!     plant.step(&x, &u, &w, &mut x_next)?;
//!     controller.observe(&x_next)?;
//!     std::mem::swap(&mut x, &mut x_next);
//! }
//! let stats = controller.stats();
//! assert_eq!((stats.steps, stats.decisions), (50, 50));
//! println!("|x_50| = {:.2}, MPC decisions: {}", lbmpc_plant::matrix::norm2(&x), stats.mpc_decisions);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod controller;
mod decision;
mod error;
mod policy;
mod settings;

pub use controller::Controller;
pub use decision::{ControllerStats, Decision};
pub use error::{Result, SwitchError};
pub use settings::{ControllerConfig, Mode, SwitchSettings};

#[cfg(test)]
#[allow(clippy::float_cmp)] // the reproducibility and block tests compare bitwise on purpose
mod tests;

/// The crate README's example, compiled and run as a doctest.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
