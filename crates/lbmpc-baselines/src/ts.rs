//! Thompson sampling for LQR: `ts_lqr`.

use faer::{Mat, MatRef};
use lbmpc_plant::{Policy, PolicyError, PolicyStats};
use lbmpc_rls::Rls;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::dare::solve_dare;
use crate::error::Result;
use crate::lqr::clipped_gain_input;
use crate::settings::{BaselineSettings, LqrSettings, TsSettings};
use crate::step::Alternation;

/// Thompson sampling for LQR (Abeille and Lazaric 2018; the "TS" of Dean
/// et al.'s robust-adaptive-lqr) on the RLS estimate, with the same
/// clipped law and excitation as `ce_lqr`:
///
/// ```text
/// every τ steps (t = τ, 2τ, …):  θ̃ = [Ã B̃] ~ N(θ̂_t, β² V_t⁻¹) row by row,   V_t = Σ z zᵀ + ψI   (RLS, eq. `RLS`)
///                 resampled until the DARE of (Ã, B̃; Q_lqr, R_lqr) has a stabilizing solution,
///                 at most `tries` times; K_t = its gain (kept from before if no sample is stabilizable)
/// u_t = clip_{u_max−C}(−K_t x_t) + v_t,   v_t ~ U[−C, C]^m
/// ```
///
/// - **Sampling.** Row i of θ̃ is θ̂_i + β L ξ_i with L Lᵀ = V_t⁻¹ (the
///   Cholesky factor, [`Rls::inverse_gram`]) and ξ_i ~ N(0, I), so every row
///   has covariance β²V_t⁻¹ — the posterior of Bayesian least squares for
///   β = σ_w ([`DEFAULT_TS_BETA`](crate::DEFAULT_TS_BETA)).
/// - **Refusals.** An update whose `tries` samples are all unstabilizable
///   keeps the last gain (K = 0 before the first success) and counts one
///   [`PolicyStats::gain_failures`]; every update counts one
///   [`PolicyStats::gain_updates`].
/// - **Random numbers.** The excitation v_t reads m uniforms per step from
///   the caller's rng, the same draws as `ce_lqr` and Algorithm 1 (κ = 1).
///   The Gaussians ξ must not shift that stream, so they come from a
///   ChaCha8 generator seeded at each update with a hash of t and of the
///   bits of x_t: reproducible from the config and seed, and different in
///   every episode because x_t carries the episode's noise.
/// - **Allocation.** A step without an update allocates nothing; an update
///   allocates what its DARE solves allocate, as `ce_lqr`'s do.
#[derive(Debug)]
pub struct TsLqr {
    settings: BaselineSettings,
    lqr: LqrSettings,
    ts: TsSettings,
    rls: Rls,
    /// K (m×n): u = −Kx.
    gain: Mat<f64>,
    /// The lower Cholesky factor L of V_t⁻¹ (d×d, row-major).
    chol: Vec<f64>,
    /// The sample θ̃ (n×d).
    theta: Mat<f64>,
    /// ξ_i (d).
    xi: Vec<f64>,
    step: Alternation,
    stats: PolicyStats,
}

impl TsLqr {
    /// `ts_lqr` with the weights of `lqr` (its period and exploration are
    /// unused: `ts` has its own period, the excitation is constant C). The
    /// estimator starts at θ̂₀ = [a0 b0] of `settings`.
    pub fn new(settings: &BaselineSettings, lqr: &LqrSettings, ts: TsSettings) -> Result<Self> {
        settings.validate()?;
        let (n, m) = (settings.n(), settings.m());
        lqr.validate(n, m)?;
        ts.validate()?;
        let d = n + m;
        Ok(Self {
            settings: settings.clone(),
            lqr: lqr.clone(),
            ts,
            rls: Rls::from_ab(settings.a0.as_ref(), settings.b0.as_ref(), settings.rls)?,
            gain: Mat::zeros(m, n),
            chol: vec![0.0; d * d],
            theta: Mat::zeros(n, d),
            xi: vec![0.0; d],
            step: Alternation::new(n, m),
            stats: PolicyStats::default(),
        })
    }

    /// The gain K in use (u = −Kx before clipping and excitation).
    pub fn gain(&self) -> MatRef<'_, f64> {
        self.gain.as_ref()
    }

    /// One update: factor V_t⁻¹, then sample until a DARE succeeds.
    fn update_gain(&mut self, x: &[f64], t: usize) {
        self.stats.gain_updates += 1;
        let (n, d) = (self.settings.n(), self.settings.n() + self.settings.m());
        cholesky_psd(self.rls.inverse_gram(), &mut self.chol);
        let mut rng = ChaCha8Rng::seed_from_u64(state_seed(x, t));
        let beta = self.ts.beta;
        for _ in 0..self.ts.tries {
            let theta_hat = self.rls.theta();
            for i in 0..n {
                for xi in &mut self.xi {
                    *xi = StandardNormal.sample(&mut rng);
                }
                for r in 0..d {
                    let lx: f64 = (0..=r).map(|c| self.chol[r * d + c] * self.xi[c]).sum();
                    self.theta[(i, r)] = theta_hat[(i, r)] + beta * lx;
                }
            }
            let (a, b) = (self.theta.as_ref().subcols(0, n), self.theta.as_ref().subcols(n, d - n));
            if let Ok(sol) = solve_dare(a, b, self.lqr.q.as_ref(), self.lqr.r.as_ref()) {
                self.gain = sol.k;
                return;
            }
        }
        self.stats.gain_failures += 1;
    }

    fn try_input(&mut self, x: &[f64], rng: &mut dyn Rng, u: &mut [f64]) -> Result<()> {
        self.step.check_input(x, u)?;
        let t = self.step.t();
        // No sample before the first data: the prior N(0, I/ψ) alone would
        // give a gain of an arbitrary model (K = 0 until then, like `ce_lqr`
        // after its refusal of θ̂₀).
        if t > 0 && t % self.ts.every == 0 {
            self.update_gain(x, t);
        }
        let saturated = clipped_gain_input(self.gain.as_ref(), x, &self.settings, self.settings.c, rng, u);
        self.step.applied(x, u);
        self.stats.steps += 1;
        self.stats.saturated_steps += usize::from(saturated);
        Ok(())
    }
}

/// The lower Cholesky factor of a symmetric positive semi-definite matrix
/// (row-major into `l`); a pivot that round-off makes ≤ 0 gives a zero
/// column (no sampling spread in that direction), and a non-finite matrix
/// a zero factor (θ̃ = θ̂). Allocation-free.
fn cholesky_psd(p: MatRef<'_, f64>, l: &mut [f64]) {
    let d = p.nrows();
    l.fill(0.0);
    for j in 0..d {
        let diag = p[(j, j)] - (0..j).map(|k| l[j * d + k] * l[j * d + k]).sum::<f64>();
        if !diag.is_finite() {
            l.fill(0.0);
            return;
        }
        if diag <= 0.0 {
            continue;
        }
        let ljj = diag.sqrt();
        l[j * d + j] = ljj;
        for i in j + 1..d {
            let s = p[(i, j)] - (0..j).map(|k| l[i * d + k] * l[j * d + k]).sum::<f64>();
            l[i * d + j] = s / ljj;
        }
    }
}

/// A 64-bit seed from t and the bits of x (SplitMix64 finalizer over each word).
fn state_seed(x: &[f64], t: usize) -> u64 {
    let mix = |mut z: u64| {
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    x.iter().fold(mix(t as u64 ^ 0x9e37_79b9_7f4a_7c15), |h, v| mix(h ^ v.to_bits()))
}

impl Policy for TsLqr {
    fn name(&self) -> &str {
        "ts_lqr"
    }

    fn input(&mut self, x: &[f64], rng: &mut dyn Rng, u: &mut [f64]) -> std::result::Result<(), PolicyError> {
        self.try_input(x, rng, u).map_err(|e| e.to_policy_error("ts_lqr"))
    }

    fn observe(&mut self, x_next: &[f64]) -> std::result::Result<(), PolicyError> {
        self.step.observe(x_next, Some(&mut self.rls)).map_err(|e| e.to_policy_error("ts_lqr"))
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

#[cfg(test)]
mod tests {
    use rand::{RngExt, SeedableRng};

    use super::*;

    /// L Lᵀ reproduces V⁻¹ (so each row of θ̃ − θ̂ has covariance β²V⁻¹),
    /// also for a singular V⁻¹, and a non-finite matrix gives L = 0.
    #[test]
    fn the_sampling_factor_reproduces_the_inverse_gram_matrix() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let d = 5;
        let g = Mat::from_fn(d, d, |_, _| rng.random::<f64>() - 0.5);
        let spd = &g * g.transpose() + Mat::<f64>::identity(d, d) * 1e-3;
        // Rank 2: a PSD matrix with three zero eigenvalues.
        let h = Mat::from_fn(d, 2, |_, _| rng.random::<f64>() - 0.5);
        let psd = &h * h.transpose();
        for (what, p) in [("SPD", spd), ("rank 2", psd)] {
            let mut l = vec![0.0; d * d];
            cholesky_psd(p.as_ref(), &mut l);
            let lm = Mat::from_fn(d, d, |i, j| l[i * d + j]);
            let err = (&lm * lm.transpose() - &p).norm_l2() / p.norm_l2();
            assert!(err < 1e-8, "{what}: ‖LLᵀ − P‖/‖P‖ = {err:e}");
            assert!((0..d).all(|i| (i + 1..d).all(|j| l[i * d + j].to_bits() == 0)), "{what}: L is lower triangular");
        }
        let mut l = vec![1.0; d * d];
        cholesky_psd(Mat::from_fn(d, d, |_, _| f64::NAN).as_ref(), &mut l);
        assert!(l.iter().all(|v| v.to_bits() == 0), "a zero factor");
    }
}
