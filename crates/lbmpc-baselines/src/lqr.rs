//! Certainty-equivalent LQR with a saturated gain: `ce_lqr` and
//! `ce_lqr_decaying`.

use faer::{Mat, MatRef};
use lbmpc_plant::{Policy, PolicyError, PolicyStats};
use lbmpc_rls::Rls;
use rand::{Rng, RngExt};

use crate::dare::solve_dare;
use crate::error::Result;
use crate::settings::{BaselineSettings, Exploration, LqrSettings};
use crate::step::Alternation;

/// Certainty-equivalent LQR on the RLS estimate:
///
/// ```text
/// every k steps:  K_t = DARE gain of (Â_t, B̂_t; Q_lqr, R_lqr)   (kept if the DARE refuses)
/// u_t = clip_{u_max−C}(−K_t x_t) + v_t,   v_t ~ U[−C_t, C_t]^m,   clip = componentwise to the box
/// ```
///
/// with C_t = C (`ce_lqr`) or the decaying schedule of
/// [`Exploration::Decaying`] (`ce_lqr_decaying`). Before the first DARE
/// that succeeds K = 0 (the paper's θ̂₀ = [I 0] has none: B̂₀ = 0 leaves
/// the unit-circle modes of Â₀ = I uncontrollable). Every refusal keeps the
/// previous gain and counts in [`PolicyStats::gain_failures`].
///
/// The excitation uses m uniforms per step from the caller's rng, the same
/// draws (in the same order) as Algorithm 1's excitation with κ = 1, scaled
/// by C_t instead of C. ‖u‖∞ ≤ (u_max − C) + C_t ≤ u_max, and a final clamp
/// removes round-off.
#[derive(Debug)]
pub struct CeLqr {
    name: &'static str,
    settings: BaselineSettings,
    lqr: LqrSettings,
    rls: Rls,
    /// K (m×n): u = −Kx.
    gain: Mat<f64>,
    step: Alternation,
    stats: PolicyStats,
}

impl CeLqr {
    /// `ce_lqr` (constant exploration) or `ce_lqr_decaying` (decaying), by
    /// `lqr.exploration`. The estimator starts at θ̂₀ = [a0 b0] of `settings`.
    pub fn new(settings: &BaselineSettings, lqr: LqrSettings) -> Result<Self> {
        settings.validate()?;
        let (n, m) = (settings.n(), settings.m());
        lqr.validate(n, m)?;
        let name = match lqr.exploration {
            Exploration::Constant => "ce_lqr",
            Exploration::Decaying { .. } | Exploration::Power { .. } => "ce_lqr_decaying",
        };
        Ok(Self {
            name,
            settings: settings.clone(),
            rls: Rls::from_ab(settings.a0.as_ref(), settings.b0.as_ref(), settings.rls)?,
            lqr,
            gain: Mat::zeros(m, n),
            step: Alternation::new(n, m),
            stats: PolicyStats::default(),
        })
    }

    /// The gain K in use (u = −Kx before clipping and excitation).
    pub fn gain(&self) -> MatRef<'_, f64> {
        self.gain.as_ref()
    }

    fn update_gain(&mut self) {
        self.stats.gain_updates += 1;
        match solve_dare(self.rls.a_hat(), self.rls.b_hat(), self.lqr.q.as_ref(), self.lqr.r.as_ref()) {
            Ok(sol) => self.gain = sol.k,
            Err(_) => self.stats.gain_failures += 1,
        }
    }

    fn try_input(&mut self, x: &[f64], rng: &mut dyn Rng, u: &mut [f64]) -> Result<()> {
        self.step.check_input(x, u)?;
        let t = self.step.t();
        if t % self.lqr.every == 0 {
            self.update_gain();
        }
        let half_width = self.lqr.exploration.half_width(self.settings.c, t);
        let saturated = clipped_gain_input(self.gain.as_ref(), x, &self.settings, half_width, rng, u);
        self.step.applied(x, u);
        self.stats.steps += 1;
        self.stats.saturated_steps += usize::from(saturated);
        Ok(())
    }
}

impl Policy for CeLqr {
    fn name(&self) -> &str {
        self.name
    }

    fn input(&mut self, x: &[f64], rng: &mut dyn Rng, u: &mut [f64]) -> std::result::Result<(), PolicyError> {
        self.try_input(x, rng, u).map_err(|e| e.to_policy_error(self.name))
    }

    fn observe(&mut self, x_next: &[f64]) -> std::result::Result<(), PolicyError> {
        self.step.observe(x_next, Some(&mut self.rls)).map_err(|e| e.to_policy_error(self.name))
    }

    fn theta_hat(&self) -> Option<MatRef<'_, f64>> {
        Some(self.rls.theta())
    }

    fn stats(&self) -> PolicyStats {
        self.stats
    }

    fn reset(&mut self) {
        self.rls.reset();
        self.gain.fill(0.0);
        self.step.reset();
        self.stats = PolicyStats::default();
    }
}

/// u = clip_{u_max−C}(−Kx) + h·(2r − 1) with r ~ U[0, 1) per component
/// (m draws from `rng`, in component order), clamped to u_max against
/// round-off; a non-finite −Kx (only from an overflowing estimate) is
/// replaced by 0. Returns whether the clip cut −Kx. Allocation-free.
pub(crate) fn clipped_gain_input(
    gain: MatRef<'_, f64>,
    x: &[f64],
    settings: &BaselineSettings,
    half_width: f64,
    rng: &mut dyn Rng,
    u: &mut [f64],
) -> bool {
    let bound = settings.nominal_bound();
    let u_max = settings.u_max;
    let mut saturated = false;
    for (i, ui) in u.iter_mut().enumerate() {
        let mut nominal = -(0..x.len()).map(|j| gain[(i, j)] * x[j]).sum::<f64>();
        if !nominal.is_finite() {
            nominal = 0.0;
        }
        saturated |= nominal.abs() > bound;
        *ui = (nominal.clamp(-bound, bound) + half_width * (2.0 * rng.random::<f64>() - 1.0)).clamp(-u_max, u_max);
    }
    saturated
}
