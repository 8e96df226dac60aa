//! Settings of the Clarabel reference solver. Always compiled, so a config
//! naming them parses and validates whether or not the `clarabel` feature is
//! on (choosing the solver without the feature is then a typed error).

use crate::error::{Result, invalid};

/// Settings of `ClarabelSolver`. Users write
/// `ClarabelSettings { tolerance: 1e-9, ..Default::default() }`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(default, deny_unknown_fields))]
pub struct ClarabelSettings {
    /// Clarabel's gap and feasibility tolerances for the first attempt
    /// (Clarabel's own default is 1e-8; ours is 1e-10, tight enough to pin
    /// the inputs to ~1e-7 as a reference). Finite and > 0.
    pub tolerance: f64,
    /// The tolerance of the one retry when the first attempt ends other than
    /// `Solved` (default 1e-8, Clarabel's default); the larger of this and
    /// `tolerance` is used. Finite and > 0.
    pub retry_tolerance: f64,
    /// Clarabel's interior-point iteration limit per attempt (≥ 1; default
    /// 200, Clarabel's default).
    pub max_iter: u32,
}

impl Default for ClarabelSettings {
    fn default() -> Self {
        Self { tolerance: 1e-10, retry_tolerance: 1e-8, max_iter: 200 }
    }
}

impl ClarabelSettings {
    /// Errors unless both tolerances are finite and > 0 and `max_iter` ≥ 1.
    pub fn validate(&self) -> Result<()> {
        for (name, value) in [("tolerance", self.tolerance), ("retry_tolerance", self.retry_tolerance)] {
            if !value.is_finite() || value <= 0.0 {
                return Err(invalid(name, value, "must be finite and > 0"));
            }
        }
        if self.max_iter == 0 {
            return Err(invalid("max_iter", 0.0, "must be ≥ 1"));
        }
        Ok(())
    }
}
