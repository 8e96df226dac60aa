//! The premise verdicts of one system: Assumption 2 and how far the plant
//! is from it (lbmpc-bounds' `premises`, as `lbmpc bounds --json` reports
//! them) and the theorem's conditions (lbmpc-bounds' `theorem_report`, as
//! `lbmpc bounds` and the sweep report them).
//!
//! [`premises`] is the one place the suite asks for them; a new premise
//! (say, whether A is contractive in some coordinates) is a new field here
//! and a new column in [`crate::suite::leaderboard`].

use lbmpc_plant::assumption2;
use serde::{Deserialize, Serialize};

use crate::marked;
use crate::sweep::verdict::theorem;
use lbmpc_sim::{Experiment, Result, SimError};

/// Whether a premise holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// It holds.
    Holds,
    /// It fails.
    Fails,
    /// lbmpc-bounds cannot evaluate it for this system (the reason is in
    /// [`Premises::theorem_note`]).
    NotComputable,
}

impl Verdict {
    fn of(holds: bool) -> Self {
        if holds { Verdict::Holds } else { Verdict::Fails }
    }

    /// `holds`, `fails` or `not computable`.
    pub fn text(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::Fails => "fails",
            Verdict::NotComputable => "not computable",
        }
    }
}

/// The premises of the paper's guarantees for one system's true (A, B, κ).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Premises {
    /// ‖A‖₂.
    #[serde(serialize_with = "marked::overflow", deserialize_with = "marked::read")]
    pub a_norm: f64,
    /// ‖A‖₂ ≤ 1 (Assumption 2, first part).
    pub a_norm_ok: bool,
    /// The κ examined.
    pub kappa: usize,
    /// σ_min(R_κ(A, B)).
    #[serde(serialize_with = "marked::overflow", deserialize_with = "marked::read")]
    pub sigma_min: f64,
    /// rank R_κ(A, B) = n (Assumption 2, second part).
    pub full_rank: bool,
    /// ρ(A).
    #[serde(serialize_with = "marked::overflow", deserialize_with = "marked::read")]
    pub spectral_radius: f64,
    /// A P ≻ 0 with AᵀPA ⪯ P exists (ρ(A) < 1, or ρ(A) = 1 with
    /// semisimple unit-circle eigenvalues); the learner does not know that
    /// change of coordinates, so the guarantee does not transfer
    /// (docs/spec.md §6).
    pub contractive_in_some_coordinates: bool,
    /// The smallest ‖P^{1/2} A P^{−1/2}‖₂ lbmpc-bounds found.
    #[serde(serialize_with = "marked::overflow", deserialize_with = "marked::read")]
    pub contraction_norm: f64,
    /// Both parts of Assumption 2.
    pub assumption2: Verdict,
    /// Condition `condition_ISS` as stated.
    pub condition_iss: Verdict,
    /// The horizon condition N > 1 + γ².
    pub horizon: Verdict,
    /// All premises of Corollary `corollarysufficientcondition`.
    pub corollary: Verdict,
    /// Why the theorem's conditions are not computable (empty when they are).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub theorem_note: String,
}

/// The premise verdicts of `exp`.
///
/// # Errors
/// [`SimError::Config`] when Assumption 2 cannot be evaluated (the config
/// checks make that unreachable for a loaded experiment). A theorem
/// report that lbmpc-bounds refuses is a [`Verdict::NotComputable`], not an
/// error: the suite still runs the system.
pub fn premises(exp: &Experiment) -> Result<Premises> {
    let a2 = assumption2(exp.plant.a(), exp.plant.b(), exp.controller.kappa)
        .map_err(|e| SimError::config_key(&exp.file, "system", e.to_string()))?;
    let facts = lbmpc_bounds::premises(exp.plant.a(), exp.plant.b(), exp.controller.kappa)
        .map_err(|e| SimError::config_key(&exp.file, "system", e.to_string()))?;
    let (condition_iss, horizon, corollary, theorem_note) = match theorem(exp) {
        Ok(r) => (
            Verdict::of(r.condition_iss.holds),
            Verdict::of(r.horizon_lemma.holds),
            Verdict::of(r.corollary.holds),
            String::new(),
        ),
        Err(reason) => (Verdict::NotComputable, Verdict::NotComputable, Verdict::NotComputable, reason),
    };
    Ok(Premises {
        a_norm: a2.a_norm,
        a_norm_ok: a2.a_norm_ok,
        kappa: a2.kappa,
        sigma_min: a2.sigma_min,
        full_rank: a2.full_rank,
        spectral_radius: facts.spectral_radius,
        contractive_in_some_coordinates: facts.contractive_in_some_coordinates,
        contraction_norm: facts.contraction_norm,
        assumption2: Verdict::of(a2.holds),
        condition_iss,
        horizon,
        corollary,
        theorem_note,
    })
}
