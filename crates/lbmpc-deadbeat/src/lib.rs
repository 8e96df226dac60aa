//! # lbmpc-deadbeat — the saturated deadbeat law
//!
//! The paper's eq. `controllaw_sat` (docs/spec.md §3):
//!
//! ```text
//! π_DB(x, θ̂, C) = sat_{u_max−C}( −R_κ(Â,B̂)^† Â^κ x ),
//! sat_r(y) = y if |y|₂ ≤ r, else r·y/|y|₂,
//! ```
//!
//! where † is the Moore–Penrose pseudo-inverse with singular values below
//! max(rows, cols)·ε·σ_max treated as zero ([`pinv`]). It works for any
//! estimate: B̂ = 0 gives π_DB = 0, a rank-deficient R_κ(Â,B̂) gives the
//! least-norm least-squares deadbeat input. Since |π_DB|₂ ≤ u_max − C, also
//! ‖π_DB‖∞ ≤ u_max − C, so adding excitation in [−C, C] keeps the hard bound.
//!
//!
//! Without the default `std` feature the crate is `#![no_std]` + `alloc`
//! (math through libm; docs/architecture.md, "no_std cores").
//! # Example
//! ```
//! use lbmpc_deadbeat::DeadbeatLaw;
//! use lbmpc_plant::{Lifted, mat_from_rows};
//!
//! // Double integrator-like chain, κ = 2: deadbeat in two steps.
//! let a = mat_from_rows("A", &[vec![0.0, 1.0], vec![0.0, 0.0]]).unwrap();
//! let b = mat_from_rows("B", &[vec![0.0], vec![1.0]]).unwrap();
//! let lifted = Lifted::new(a.as_ref(), b.as_ref(), 2).unwrap();
//! let law = DeadbeatLaw::new(&lifted, 10.0).unwrap();
//! let x = [0.3, -0.2];
//! let mut u = [0.0; 2];
//! law.input(&x, &mut u).unwrap();
//! let mut x_next = [0.0; 2];
//! lifted.step(&x, &u, &[0.0; 4], &mut x_next).unwrap();
//! assert!(x_next.iter().all(|v| v.abs() < 1e-12));
//! ```

#![cfg_attr(not(feature = "std"), no_std)]

extern crate alloc;

mod error;
mod gain;
mod law;
mod pinv;

pub use error::{DeadbeatError, Result};
pub use law::{DeadbeatLaw, saturate};
pub use pinv::pinv;

#[cfg(test)]
#[allow(clippy::float_cmp)] // tests compare exactly representable results exactly
mod tests;

/// The crate README's example, compiled and run as a doctest.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
