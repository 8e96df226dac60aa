//! # lbmpc-bounds — the constants of the paper's theorems
//!
//! For the true model θ* = (A, B), lifted over κ steps with
//! $\mathcal{R}_* = R_\kappa(A,B)$ (docs/spec.md §1), and the controller's
//! $u_{\max}, C, Q, R, N, c_{\mathrm{MPC}}, c_{\mathrm{DB}}, c_3$, this crate
//! evaluates the quantities of Theorem `stabilitytheorem`, Corollary
//! `corollarysufficientcondition` and Proposition `non-asymp bound` (docs/spec.md §6):
//!
//! | symbol | paper | code |
//! |---|---|---|
//! | $\sigma_{\min}(\mathcal{R}_*)$ | Assumption 2 | [`Constants::sigma_min`], [`lbmpc_plant::assumption2`] |
//! | $\|\mathcal{R}_*^\dagger A^\kappa\|_2$ | eq. `eq:gamma` | [`deadbeat_gain_norm`] |
//! | $\lambda_{\max}(R)$ | eq. `eq:gamma` | [`lambda_max_spd`] |
//! | $L = Q + \lambda_{\max}(R)\|\mathcal{R}_*^\dagger A^\kappa\|^2$ | eq. `eq:piDBbound` | [`l_constant`] |
//! | $p = e^{-\sigma_{\min}(\mathcal{R}_*)(u_{\max}-C)}$ | eq. `eq:p` | [`p()`] |
//! | $\gamma = L/(Q(1-p^2))$ | eq. `eq:gamma` | [`gamma()`] |
//! | $m_2^2 = \gamma^2/(N-1) + \gamma - 1$ | eq. `eq:m2` | [`m2_sq()`] |
//! | $q_2 = \max\{4\gamma c_{\mathrm{MPC}}/c_3, 1/(2\gamma), 2\gamma\}$ | Thm. `stabilitytheorem` | [`q2()`] |
//! | $q_3^{\min}, q_3^{\max}$ | Thm. `stabilitytheorem` | [`q3_bounds`] |
//! | condition_ISS (as stated / with $\bar E_w$) | `condition_ISS`, `ineq:1` | [`condition_iss_lhs`], [`Constants::condition_iss`], [`ConditionIssWithEw`] |
//! | $N > 1 + \gamma^2$ | Lemmas `lem:lyasat`, `MPCwithoutterminal` | [`Constants::horizon_lemma`] |
//! | $\bar E_w$ | eq. `eq:Ew` | [`estimate_ew`] (seeded Monte Carlo) |
//! | $\xi_{\max}$, $u_{\max}^{\min}$, $\lambda_{\max}(R)^{\max}$, $N^{\min}$ | Cor. `corollarysufficientcondition` | [`xi_max`], [`u_max_min`], [`lambda_max_r_max`], [`horizon_bound`], [`corollary()`] |
//! | $\bar w, \bar x, \beta_{\max}, \epsilon_t, \Phi, T_{\text{burn-in}}$ | Prop. `non-asymp bound`, eq. `eq:betamax` | [`EstimationBound`] |
//! | $\|A\|_2$, $\rho(A)$, contractivity in some coordinates, controllability | Assumption 2 (docs/spec.md §6, "Premises") | [`premises()`], [`BoundsJson`] |
//!
//! Condition `condition_ISS` of the theorem reads
//!
//! $$q_3^{\max}(Q\gamma - Q)m_2^2 - q_3^{\min}Q + q_3^{\max}\frac{Q\gamma^2}{N-1} < 0,$$
//!
//! while the proof (Proposition `SLya1`, inequality `ineq:1`) needs
//! $(Q\gamma(1+\bar E_w)^2 - Q)$ in place of $(Q\gamma - Q)$ (docs/spec.md §7); both
//! are reported. With $\bar v \sim U([-C,C]^{\kappa m})$ and $\bar w$ κ stacked
//! noise draws,
//!
//! $$\bar E_w = \exp\big(\big|\ln\mathbb{E}e^{|\mathcal{R}_*\bar v|} + \ln\mathbb{E}e^{|R_\kappa(A,I)\bar w|}\big|\big) - 1.$$
//!
//! Facts, not opinions: the paper's own example (u_max = 6, C = 3, Q = 1,
//! R = 0.1 I, N = 5, c_MPC = 200, c_3 = 50) gives a condition_ISS left side
//! of ≈ +5.759 — it does **not** satisfy its sufficient condition — and the
//! corollary (whose proof establishes the condition as stated, not the
//! $\bar E_w$ variant) asks for $c_{\mathrm{MPC}} = 2c_3$, which that
//! example does not have. The reports say so rather than bend a formula.
//!
//! **Numerical verification** ([`run_checks`], `lbmpc check`): Monte Carlo
//! checks with the true model of eq. `temp2`, the sandwich
//! $Q\sigma \le Y_{\mathrm{MPC}} \le Y_{\mathrm{DB}} \le \gamma Q\sigma$, the decrease of
//! Lemmas `lem:lyasat` and `MPCwithoutterminal`, the empirical Lipschitz
//! constants of Lemmas `lem:loballipschitzDB` and `localxlipschitzMPC`, p_PE of
//! Lemma `lemma_BMSB`, and Propositions `non-asymp bound` and `SLya1` over
//! closed-loop episodes; each item is a [`CheckItem`] with a [`Verdict`] and
//! its seeded, reproducible [`Worst`] case (see the table in the [`check`]
//! module and `docs/theory.md`). This crate steps no closed loop: the
//! episodes come through the [`Episodes`] trait, which `lbmpc-studies`
//! implements with the workspace's one closed loop (`lbmpc_studies::theorem::run_checks`).
//!
//! Bad input is a [`BoundsError`] naming the quantity and its value (the
//! shared input errors of `lbmpc-plant` as `BoundsError::Input`); no
//! function panics on user input. Report structs serialize with serde; every
//! quantity that can be non-finite is an `Option` (JSON `null`).
//!
//! # Example
//! ```
//! use lbmpc_bounds::{Constants, EwSettings, TheoremInputs, theorem_report};
//! use lbmpc_plant::{NoiseModel, mat_from_rows};
//!
//! let c = std::f64::consts::FRAC_1_SQRT_2;
//! let inputs = TheoremInputs {
//!     a: mat_from_rows("A", &[vec![c, c], vec![-c, c]]).unwrap(),
//!     b: mat_from_rows("B", &[vec![1.0, 0.2], vec![-0.3, 1.0]]).unwrap(),
//!     kappa: 1,
//!     u_max: 6.0,
//!     c: 3.0,
//!     q: 1.0,
//!     r: faer::Mat::from_fn(2, 2, |i, j| if i == j { 0.1 } else { 0.0 }),
//!     horizon: 5,
//!     c_mpc: 200.0,
//!     c_db: 100.0,
//!     c3: 50.0,
//!     noise: NoiseModel::gaussian(vec![1.0, 1.0]).unwrap(),
//!     xi: None,
//! };
//! let k = Constants::new(&inputs).unwrap();
//! assert!((k.p - 0.0527427).abs() < 1e-6);
//! assert_eq!(k.horizon_lemma().n_min, Some(3));
//!
//! let report = theorem_report(&inputs, &EwSettings { samples: 20_000, seed: 7 }).unwrap();
//! assert!(report.condition_iss.lhs > 5.7);
//! assert!(!report.corollary.holds);
//!
//! // Bad input is an error that names the quantity.
//! let err = Constants::new(&TheoremInputs { horizon: 1, ..inputs }).unwrap_err();
//! assert_eq!(err.to_string(), "horizon = 1 is invalid: the horizon N must be ≥ 2");
//! ```

pub mod check;
mod constants;
mod corollary;
mod error;
mod estimation;
mod ew;
mod inputs;
mod premises;
mod report;

pub use check::{
    CheckItem, CheckReport, CheckSettings, DRIFT_Z, EpisodeState, Episodes, PeConstants, PeSource, ROUND_OFF_RTOL,
    Slya1Settings, Verdict, Worst, run_checks, sample_seed,
};
pub use constants::{
    ConditionIss, Constants, HorizonLemma, IssTerms, condition_iss_lhs, deadbeat_gain_norm, gamma, l_constant, m2_sq,
    p, q2, q3_bounds, smallest_integer_above,
};
pub use corollary::{CorollaryReport, corollary, horizon_bound, lambda_max_r_max, u_max_min, xi_max};
pub use error::{BoundsError, Result};
pub use estimation::{EstimationBound, EstimationInputs, EstimationPoint};
pub use ew::{EwEstimate, EwSettings, estimate_ew, exponential_moment_finite};
pub use inputs::{TheoremInputs, XI_CAP, lambda_max_spd};
pub use premises::{BoundsJson, ContractionCertificate, EIGEN_RANK_RTOL, Premises, UNIT_CIRCLE_TOL, premises};
pub use report::{ConditionIssWithEw, TheoremReport, theorem_report};

#[cfg(test)]
#[allow(clippy::float_cmp)] // tests compare exactly representable results exactly
mod tests;

/// The crate README's example, compiled and run as a doctest.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
