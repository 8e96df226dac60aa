//! # lbmpc-plant — the linear plant, its noise and its κ-step lifting
//!
//! The system of the paper (docs/spec.md §1):
//!
//! ```text
//! x_{t+1} = A x_t + B u_t + w_t,   x ∈ ℝⁿ, u ∈ ℝᵐ,   ‖u_t‖∞ ≤ u_max,
//! ```
//!
//! with w_t i.i.d. zero-mean noise ([`NoiseModel`]). The controller acts
//! every κ steps on the lifted system
//!
//! ```text
//! x̄_{τ+1} = A^κ x̄_τ + R_κ(A,B) ū_τ + R_κ(A,I) w̄_τ,
//! R_κ(A,B) = [A^{κ−1}B, …, AB, B],
//! ```
//!
//! computed by [`Lifted`]. [`reachability_index`] gives the smallest κ with
//! rank R_κ(A,B) = n and [`assumption2`] reports the paper's Assumption 2
//! (‖A‖₂ ≤ 1, σ_min(R_κ(A,B)) > 0).
//!
//! [`Policy`] is the interface through which a closed-loop runner drives
//! any controller (Algorithm 1 of `lbmpc-switch`, the baselines of
//! `lbmpc-baselines`).
//!
//! This crate depends on no other lbmpc crate; its [`matrix`] helpers are
//! shared by the others, and so is [`InputError`], the one vocabulary of
//! input errors (a value out of range, a wrong shape or length, a
//! non-finite entry, a matrix that is not symmetric positive definite, a
//! `Policy` call out of order): every other crate's error enum wraps it in
//! a transparent `Input` variant instead of repeating these variants.
//!
//! Without its default `std` feature the crate is `#![no_std]` + `alloc`:
//! the plant, the lifting and the matrix helpers remain (math through
//! libm, see [`math`]); the noise models need `std`.
//!
//! # Example
//! ```
//! use lbmpc_plant::{LinearPlant, Noise, NoiseModel, mat_from_rows, reachability_index};
//! use rand::SeedableRng;
//!
//! // A 3-state chain driven by one input is reachable in κ = 3 steps.
//! let a = mat_from_rows("A", &[vec![0.0, 1.0, 0.0], vec![0.0, 0.0, 1.0], vec![0.0, 0.0, 0.0]]).unwrap();
//! let b = mat_from_rows("B", &[vec![0.0], vec![0.0], vec![1.0]]).unwrap();
//! assert_eq!(reachability_index(a.as_ref(), b.as_ref()).unwrap(), Some(3));
//!
//! let plant = LinearPlant::new(a, b).unwrap();
//! let noise = NoiseModel::gaussian(vec![1.0; 3]).unwrap();
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
//! let mut w = [0.0; 3];
//! noise.sample(&mut rng, &mut w);
//! let mut x = [0.0; 3];
//! plant.step(&[1.0, 2.0, 3.0], &[0.5], &w, &mut x).unwrap();
//! ```

#![cfg_attr(not(feature = "std"), no_std)]

extern crate alloc;

mod error;
mod lifting;
pub mod math;
pub mod matrix;
#[cfg(feature = "std")]
mod noise;
mod plant;
#[cfg(feature = "std")]
mod policy;

pub use error::{InputError, Result};
pub use lifting::{Assumption2Report, Lifted, assumption2, reachability_index};
pub use matrix::{RowMajor, mat_from_rows, mat_to_rows};
#[cfg(feature = "std")]
pub use noise::{Noise, NoiseModel};
pub use plant::LinearPlant;
#[cfg(feature = "std")]
pub use policy::{Policy, PolicyError, PolicyFailure, PolicyStats};

#[cfg(all(test, feature = "std"))]
#[allow(clippy::float_cmp)] // tests compare exactly representable results exactly
mod tests;

/// The crate README's example, compiled and run as a doctest.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
