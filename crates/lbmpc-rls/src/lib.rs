//! # lbmpc-rls — recursive regularized least squares for θ = [A B]
//!
//! The estimator of the paper's eq. `RLS` (docs/spec.md §2). With θ = [A B] ∈
//! ℝ^{n×(n+m)} and regressors z_s = [x_s; u_s],
//!
//! ```text
//! θ̂_t = argmin_θ Σ_{s=1}^{t} |x_s − θ z_{s−1}|² + ψ‖θ‖_F²
//!     = (Σ_{s=1}^{t} x_s z_{s−1}ᵀ) (Σ_{s=1}^{t} z_{s−1} z_{s−1}ᵀ + ψI)⁻¹,   ψ > 0.
//! ```
//!
//! θ̂_0 is user-given (paper: Â_0 = I, B̂_0 = 0) and returned until the first
//! sample; from t = 1 on θ̂_t is the formula above, whose regularizer pulls
//! toward 0, not toward θ̂_0. [`Rls`] updates θ̂ recursively, one sample per
//! plant step; [`batch_estimate`] evaluates the formula directly.
//!
//! # Numerical design
//!
//! [`Rls`] keeps
//!
//! - the sums S_zz = Σ z zᵀ + ψI and S_xz = Σ x zᵀ, updated by rank-one
//!   additions in O((n+m)²) per sample as *compensated* sums (Knuth's TwoSum
//!   keeps each sum's rounding error in a second array): about one rounding
//!   of error after any number T of samples, where plain summation allows
//!   T·ε (1e-10 at T = 10⁶); S_zz stays exactly symmetric;
//! - P = S_zz⁻¹ and θ̂, advanced by the Sherman–Morrison recursion
//!   ```text
//!   g = P z,   θ̂ ← θ̂ + (x − θ̂ z) gᵀ/(1 + zᵀg),   P ← P − (g gᵀ)/(1 + zᵀg),
//!   ```
//!   O((n+m)²) per sample, started from P = I/ψ, θ̂ = 0 (P stays exactly
//!   symmetric because entry (i, j) and (j, i) get the same rounded update);
//! - and every [`RlsSettings::refactor_every`] samples (default 256) it
//!   recomputes P and θ̂ = S_xz S_zz⁻¹ exactly *from the sums* by a Cholesky
//!   factorization, O((n+m)³), i.e. about one flop per sample amortized for
//!   the paper's n = m = 2.
//!
//! The refactorization bounds the round-off of the recursion whatever the
//! data: θ̂ is never more than `refactor_every` Sherman–Morrison steps away
//! from a direct solve of the (accurately summed) normal equations, so error
//! cannot build up over long runs even where the downdate of P is
//! ill-conditioned. On the paper's system the recursion alone drifts little
//! (measured ≲ 1e-12 relative over 10⁶ steps), so this is insurance, not a
//! correction that is visible there. The compensated sums matter for the
//! refactorization: with plain sums the refactored θ̂ differed from the
//! batch formula by up to 3e-11 on closed-loop data; compensated, by the
//! batch's own round-off (~1e-12). The tests check agreement with
//! [`batch_estimate`] (computed independently with faer) to 1e-9 relative on
//! random data and to 1e-8 relative (Frobenius) along 10⁶ steps of the
//! paper's system with |x| up to 10³ (measured: 2.5e-14).
//!
//! If S_zz is not numerically positive definite at a refactorization (only
//! when ψ is negligible against the data, cond(S_zz) ≳ 1/ε) the recursive
//! P and θ̂ are kept and [`Rls::refactor_failures`] counts it — a status,
//! not an error.
//!
//! No allocation happens after [`Rls::new`]; [`Rls::update_unchecked`] is the
//! hot-loop entry point, [`Rls::update`] the checked one (it leaves the state
//! untouched on any error).
//!
//! Its only lbmpc dependency is `lbmpc-plant`, for the shared shape and
//! finiteness checks and the row-major matrix buffer.
//!
//!
//! Without the default `std` feature the crate is `#![no_std]` + `alloc`
//! (math through libm; docs/architecture.md, "no_std cores").
//! # Example
//! ```
//! use faer::Mat;
//! use lbmpc_rls::{Rls, RlsSettings};
//!
//! // Scalar system x⁺ = 0.5 x + 2 u, started from the paper's Â_0 = I, B̂_0 = 0.
//! let mut rls = Rls::from_ab(Mat::identity(1, 1).as_ref(), Mat::zeros(1, 1).as_ref(), RlsSettings::default())?;
//! assert_eq!(rls.theta()[(0, 0)], 1.0); // θ̂_0 before any sample
//! let mut x = 1.0;
//! for t in 0..200 {
//!     let u = ((t * 7) % 11) as f64 - 5.0; // a rich enough (pseudo-random) input
//!     let x_next = 0.5 * x + 2.0 * u;
//!     rls.update(&[x], &[u], &[x_next])?;
//!     x = x_next;
//! }
//! assert!((rls.a_hat()[(0, 0)] - 0.5).abs() < 1e-3);
//! assert!((rls.b_hat()[(0, 0)] - 2.0).abs() < 1e-3);
//! # Ok::<(), lbmpc_rls::RlsError>(())
//! ```

#![cfg_attr(not(feature = "std"), no_std)]

extern crate alloc;

mod batch;
mod chol;
mod error;
mod rls;
mod settings;

pub use batch::batch_estimate;
pub use error::{Result, RlsError};
pub use rls::Rls;
pub use settings::RlsSettings;

#[cfg(test)]
#[allow(clippy::float_cmp)] // tests compare exactly representable results exactly
mod tests;

/// The crate README's example, compiled and run as a doctest.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
