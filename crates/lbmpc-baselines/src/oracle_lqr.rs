//! The known-model LQR `oracle_lqr`: the optimal controller of the
//! unconstrained problem, clipped to the input bound.

use faer::{Mat, MatRef};
use lbmpc_plant::{InputError, Policy, PolicyError, PolicyStats};
use rand::Rng;

use crate::dare::{DareSolution, solve_dare};
use crate::error::Result;
use crate::settings::{BaselineSettings, LqrSettings};
use crate::step::Alternation;

/// The true model's LQR law, clipped to the hard bound:
///
/// ```text
/// u_t = clip_{u_max}(−K* x_t),   K* = (R + BᵀP*B)⁻¹BᵀP*A,   P* the stabilizing DARE solution of (A, B; Q_lqr, R_lqr)
/// ```
///
/// No estimation and no excitation (it draws nothing from the rng). Where
/// the clip never acts, this is the optimal controller of the stochastic
/// LQR problem x_{t+1} = Ax_t + Bu_t + w_t with E wwᵀ = W, whose long-run
/// average cost lim (1/T) Σ E[x_tᵀQ_lqr x_t + u_tᵀR_lqr u_t] is
/// J* = tr(P* W) ([`OracleLqr::average_cost`]) — the one closed form of
/// the learning-for-LQR literature. Unlike the other baselines it clips
/// to u_max, not u_max − C: it needs no room for exploration.
#[derive(Debug)]
pub struct OracleLqr {
    u_max: f64,
    dare: DareSolution,
    step: Alternation,
    stats: PolicyStats,
}

impl OracleLqr {
    /// The gain of the true (A, B) for the weights of `lqr` (its period and
    /// exploration are unused). Errors: bad settings or weights, shapes,
    /// or a true model without a stabilizing DARE solution
    /// ([`DareError::NotStabilizable`](crate::DareError::NotStabilizable)).
    pub fn new(settings: &BaselineSettings, lqr: &LqrSettings, a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Result<Self> {
        settings.validate()?;
        let (n, m) = (settings.n(), settings.m());
        lqr.check_shapes(n, m)?;
        settings.check_truth(a, b)?;
        let dare = solve_dare(a, b, lqr.q.as_ref(), lqr.r.as_ref())?;
        Ok(Self { u_max: settings.u_max, dare, step: Alternation::new(n, m), stats: PolicyStats::default() })
    }

    /// K* (m×n); the law is u = −K*x before the clip.
    pub fn gain(&self) -> MatRef<'_, f64> {
        self.dare.k.as_ref()
    }

    /// P* (n×n), the stabilizing solution of the DARE.
    pub fn riccati(&self) -> MatRef<'_, f64> {
        self.dare.p.as_ref()
    }

    /// J* = tr(P* W) for the noise covariance W (n×n): the long-run
    /// average cost of the unclipped law. Errors on a wrong shape.
    pub fn average_cost(&self, w: MatRef<'_, f64>) -> Result<f64> {
        let n = self.dare.p.nrows();
        if w.nrows() != n || w.ncols() != n {
            return Err(InputError::shape("W", format!("{n}×{n}"), format!("{}×{}", w.nrows(), w.ncols())).into());
        }
        let pw: Mat<f64> = &self.dare.p * w;
        Ok((0..n).map(|i| pw[(i, i)]).sum())
    }

    fn try_input(&mut self, x: &[f64], u: &mut [f64]) -> Result<()> {
        self.step.check_input(x, u)?;
        let k = self.dare.k.as_ref();
        let mut saturated = false;
        for (i, ui) in u.iter_mut().enumerate() {
            let mut nominal = -(0..x.len()).map(|j| k[(i, j)] * x[j]).sum::<f64>();
            if !nominal.is_finite() {
                nominal = 0.0;
            }
            saturated |= nominal.abs() > self.u_max;
            *ui = nominal.clamp(-self.u_max, self.u_max);
        }
        self.step.applied(x, u);
        self.stats.steps += 1;
        self.stats.saturated_steps += usize::from(saturated);
        Ok(())
    }
}

impl Policy for OracleLqr {
    fn name(&self) -> &str {
        "oracle_lqr"
    }

    fn input(&mut self, x: &[f64], _rng: &mut dyn Rng, u: &mut [f64]) -> std::result::Result<(), PolicyError> {
        self.try_input(x, u).map_err(|e| e.to_policy_error("oracle_lqr"))
    }

    fn observe(&mut self, x_next: &[f64]) -> std::result::Result<(), PolicyError> {
        self.step.observe(x_next, None).map_err(|e| e.to_policy_error("oracle_lqr"))
    }

    fn theta_hat(&self) -> Option<MatRef<'_, f64>> {
        None
    }

    fn stats(&self) -> PolicyStats {
        self.stats
    }

    fn reset(&mut self) {
        self.step.reset();
        self.stats = PolicyStats::default();
    }
}
