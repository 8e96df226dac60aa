//! The cross-crate scenarios and property tests, one test binary (`it`):
//! each module below was a test binary of its own (`tests/*.rs`), and each
//! of those linked faer and Clarabel again. A new scenario is a module
//! here; run one with `cargo test -p lbmpc-tests -- sandwich::`.

mod common;

mod architecture;
mod check_episodes;
mod check_report;
mod corollary_premise;
mod deadbeat_lipschitz;
mod fuzz_corpus;
mod lyapunov_decrease;
mod reachability_perturbation;
mod sandwich;
