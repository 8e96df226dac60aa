//! # lbmpc-baselines — the controllers Algorithm 1 is compared with
//!
//! Every controller here implements [`lbmpc_plant::Policy`], as Algorithm 1
//! (`lbmpc_switch::Controller`) does, keeps the paper's hard bound
//! ‖u_t‖∞ ≤ u_max at every step for any estimate, and is built only from
//! the estimator (`lbmpc-rls`), the deadbeat law (`lbmpc-deadbeat`) and the
//! MPC problem (`lbmpc-mpc`). None of them knows TOML; `lbmpc compare`
//! (crate `lbmpc-sim`) runs them on common random numbers.
//!
//! | name | what it is | equation |
//! |---|---|---|
//! | `oracle` | Algorithm 1's switching with the true (A, B), no estimation, v̄ ≡ 0, nominal box u_max − C — the reference of regret | `eq:switch` with θ̂ = θ* |
//! | `oracle_mpc` | π_MPC with the true (A, B) at every decision | `MPCProblem` with θ̂ = θ* |
//! | `ce_mpc` | certainty-equivalent MPC on θ̂_t, no hysteresis, π_DB when a solve fails, excitation U[−C, C] | `MPCProblem`, `controlall` |
//! | `deadbeat_only` | RLS + π_DB + excitation | `controllaw_sat`, `controlall` |
//! | `ce_lqr` | u = clip_{u_max−C}(−K(θ̂_t)x) + v, K the DARE gain of the estimate, re-solved every k steps | DARE ([`solve_dare`]) |
//! | `ce_lqr_decaying` | the same with v ~ U[−C_t, C_t], C_t = C·(t/t₀)^{−1/3} after t₀ | |
//! | `oracle_lqr` | u = clip_{u_max}(−K*x), K* the DARE gain of the true (A, B); average cost tr(P*W) where the clip never acts | DARE |
//! | `ce_mpc_decaying` | `ce_mpc` with v̄ ~ U[−C_t, C_t], C_t = C·min(1, (t/t₀)^{−α}) | `MPCProblem`, `controlall` |
//! | `ts_lqr` | Thompson sampling: every τ steps θ̃ ~ N(θ̂_t, β²V_t⁻¹) until stabilizable, u = clip_{u_max−C}(−K(θ̃)x) + v | DARE, `RLS` |
//! | `gpc` | u = clip_{u_max−C}(−Kx + Σ_{i≤H} M⁽ⁱ⁾ŵ_{t−i}) + v, M by online gradient descent on the counterfactual cost, after an exploration phase | |
//!
//! The block controllers ([`BlockController`]) decide every κ steps on the
//! lifted model, exactly like Algorithm 1; the LQR baselines ([`CeLqr`])
//! act every step on the one-step model.
//!
//! # Example
//! ```
//! use lbmpc_baselines::{BaselineSettings, BlockController, CeLqr, LqrSettings};
//! use lbmpc_plant::{Policy, mat_from_rows};
//! use rand::SeedableRng;
//!
//! let c = std::f64::consts::FRAC_1_SQRT_2;
//! let a = mat_from_rows("A", &[vec![c, c], vec![-c, c]])?;
//! let b = mat_from_rows("B", &[vec![1.0, 0.2], vec![-0.3, 1.0]])?;
//! let settings = BaselineSettings::default(); // the paper's constants
//! let mut policies: Vec<Box<dyn Policy>> = vec![
//!     Box::new(BlockController::oracle(&settings, a.as_ref(), b.as_ref())?),
//!     Box::new(BlockController::ce_mpc(&settings)?),
//!     Box::new(CeLqr::new(&settings, LqrSettings::identity(2, 2))?),
//! ];
//! for policy in &mut policies {
//!     let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
//!     let (mut x, mut u) = (vec![20.0, -20.0], vec![0.0; 2]);
//!     for _ in 0..20 {
//!         policy.input(&x, &mut rng, &mut u)?;
//!         assert!(u.iter().all(|v| v.abs() <= 6.0));
//!         x = vec![c * x[0] + c * x[1] + u[0] + 0.2 * u[1], -c * x[0] + c * x[1] - 0.3 * u[0] + u[1]];
//!         policy.observe(&x)?;
//!     }
//!     println!("{}: |x_20| = {:.2}", policy.name(), lbmpc_plant::matrix::norm2(&x));
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod block;
mod dare;
mod error;
mod gpc;
mod lqr;
mod oracle_lqr;
mod settings;
mod step;
mod ts;

pub use block::{BlockController, BlockLaw};
pub use dare::{DareSolution, MAX_DOUBLINGS, RESIDUAL_TOL, SCHUR_MARGIN, solve_dare, spectral_radius};
pub use error::{BaselineError, DareError, Result};
pub use gpc::Gpc;
pub use lqr::CeLqr;
pub use oracle_lqr::OracleLqr;
pub use settings::{
    BaselineSettings, DEFAULT_DECAY_ALPHA, DEFAULT_GPC_EXPLORE, DEFAULT_GPC_H, DEFAULT_GPC_LR, DEFAULT_TS_BETA,
    DEFAULT_TS_EVERY, DEFAULT_TS_TRIES, Exploration, GpcGain, GpcSettings, LqrSettings, TsSettings,
};
pub use ts::TsLqr;

#[cfg(test)]
mod tests;

/// The crate README's example, compiled and run as a doctest.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
