//! Estimator settings.

use crate::error::{Result, RlsError};

/// Settings of [`Rls`](crate::Rls).
///
/// Users write `RlsSettings { psi: 1.0, ..Default::default() }`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(default, deny_unknown_fields))]
pub struct RlsSettings {
    /// Regularization ψ > 0 of eq. `RLS` (the paper's ψ; default 0.1).
    pub psi: f64,
    /// Every this many samples the inverse Gram matrix P and θ̂ are recomputed
    /// exactly from the accumulated sums by a Cholesky factorization, so the
    /// round-off of the O((n+m)²) Sherman–Morrison steps cannot accumulate
    /// (≥ 1; default 256; 1 makes every update exact at O((n+m)³) cost).
    pub refactor_every: usize,
}

impl Default for RlsSettings {
    fn default() -> Self {
        Self { psi: 0.1, refactor_every: 256 }
    }
}

impl RlsSettings {
    /// Errors unless ψ is finite and > 0 and `refactor_every` ≥ 1.
    pub fn validate(&self) -> Result<()> {
        check_psi(self.psi)?;
        if self.refactor_every == 0 {
            return Err(RlsError::invalid("refactor_every", 0.0, "must be ≥ 1"));
        }
        Ok(())
    }
}

/// Errors unless ψ is finite and > 0.
pub(crate) fn check_psi(psi: f64) -> Result<()> {
    if !(psi.is_finite() && psi > 0.0) {
        return Err(RlsError::invalid("psi", psi, "must be finite and > 0"));
    }
    Ok(())
}
