//! The disturbance-action controller of non-stochastic control: `gpc`.

use faer::{Mat, MatRef};
use lbmpc_plant::{Policy, PolicyError, PolicyStats};
use lbmpc_rls::Rls;
use rand::{Rng, RngExt};

use crate::dare::solve_dare;
use crate::error::Result;
use crate::settings::{BaselineSettings, GpcGain, GpcSettings, LqrSettings};
use crate::step::Alternation;

/// Gradient perturbation control (GPC; Agarwal, Bullins, Hazan, Kakade and
/// Singh 2019, Algorithm 1) with system identification first (Hazan,
/// Kakade and Singh 2020):
///
/// ```text
/// t < T₀:  u_t = v_t                                   (exploration; v_t ~ U[−C, C]^m, RLS learns θ̂)
/// t ≥ T₀:  u_t = clip_{u_max−C}(−K x_t + Σ_{i=1}^{H} M_t⁽ⁱ⁾ ŵ_{t−i}) + v_t
///          ŵ_t = x_{t+1} − Â_t x_t − B̂_t u_t            (the disturbance by the current estimate)
///          M_{t+1} = M_t − η_t ∇_M f_t(M_t),   η_t = η/√(t − T₀ + 1)   (deluca: η/(t + 1))
/// ```
///
/// f_t(M) is the counterfactual cost: the stage cost yᵀQ_lqr y + vᵀR_lqr v
/// at time t of the state y and input v that the fixed policy M would have
/// produced on the model (Â_t, B̂_t) over the last H steps from y = 0,
/// driven by the reconstructed ŵ (so it depends on ŵ_{t−2H}, …, ŵ_{t−1}).
/// It is a convex quadratic of M, and its gradient is computed exactly by
/// one forward and one backward pass over the H steps. K is 0 or the
/// CE-LQR gain of θ̂_{T₀} ([`GpcGain`]); a refused DARE keeps K = 0 and is
/// counted in [`PolicyStats::gain_failures`].
///
/// **The bound.** The nominal input is projected (clipped) onto the box
/// ‖·‖∞ ≤ u_max − C before the excitation is added, so ‖u_t‖∞ ≤ u_max at
/// every step; a clipped step counts as saturated. M itself is not
/// projected onto a norm ball (the paper's set M of ‖M⁽ⁱ⁾‖ ≤ κ³(1 − γ)^i
/// needs the strong-stability constants κ, γ that a learner does not know);
/// a non-finite M or ŵ (only from an overflowing estimate) gives the
/// nominal input 0.
///
/// **Allocation.** Every buffer (M, its gradient, the 2H disturbances and
/// the forward/backward pass) is allocated in [`Gpc::new`]; a step
/// allocates nothing except the one DARE at T₀ with [`GpcGain::CeLqr`].
#[derive(Debug)]
pub struct Gpc {
    settings: BaselineSettings,
    lqr: LqrSettings,
    gpc: GpcSettings,
    rls: Rls,
    /// K (m×n).
    gain: Mat<f64>,
    /// M⁽¹⁾ … M⁽ᴴ⁾: H blocks of m×n, row-major, block i−1 for M⁽ⁱ⁾.
    m_blocks: Vec<f64>,
    grad: Vec<f64>,
    /// ŵ_{t−2H}, …, ŵ_{t−1} (2H × n, oldest first).
    w_hist: Vec<f64>,
    /// Forward pass: y_0..y_H (H+1 × n) and v_0..v_H (H+1 × m).
    ys: Vec<f64>,
    vs: Vec<f64>,
    /// Backward pass: ∂f/∂y (n, and a second buffer), ∂f/∂v (H+1 × m).
    gy: Vec<f64>,
    gy_next: Vec<f64>,
    gv: Vec<f64>,
    /// u_t before the excitation, and ŵ_t.
    nominal: Vec<f64>,
    w_new: Vec<f64>,
    /// OGD steps taken.
    updates: usize,
    step: Alternation,
    stats: PolicyStats,
}

impl Gpc {
    /// `gpc` with the cost weights of `lqr` (its period and exploration are
    /// unused). The estimator starts at θ̂₀ = [a0 b0] of `settings`.
    pub fn new(settings: &BaselineSettings, lqr: &LqrSettings, gpc: GpcSettings) -> Result<Self> {
        settings.validate()?;
        let (n, m) = (settings.n(), settings.m());
        lqr.validate(n, m)?;
        gpc.validate()?;
        let h = gpc.h;
        Ok(Self {
            settings: settings.clone(),
            lqr: lqr.clone(),
            gpc,
            rls: Rls::from_ab(settings.a0.as_ref(), settings.b0.as_ref(), settings.rls)?,
            gain: Mat::zeros(m, n),
            m_blocks: vec![0.0; h * m * n],
            grad: vec![0.0; h * m * n],
            w_hist: vec![0.0; 2 * h * n],
            ys: vec![0.0; (h + 1) * n],
            vs: vec![0.0; (h + 1) * m],
            gy: vec![0.0; n],
            gy_next: vec![0.0; n],
            gv: vec![0.0; (h + 1) * m],
            nominal: vec![0.0; m],
            w_new: vec![0.0; n],
            updates: 0,
            step: Alternation::new(n, m),
            stats: PolicyStats::default(),
        })
    }

    /// The gain K (m×n).
    pub fn gain(&self) -> MatRef<'_, f64> {
        self.gain.as_ref()
    }

    /// M⁽ⁱ⁾ (m×n, row-major) for i = 1..=H; `None` for another i.
    pub fn m_block(&self, i: usize) -> Option<&[f64]> {
        let mn = self.settings.m() * self.settings.n();
        (1..=self.gpc.h).contains(&i).then(|| &self.m_blocks[(i - 1) * mn..i * mn])
    }

    /// ∇_M f_t by a forward and a backward pass over the last H steps.
    fn gradient(&mut self) {
        let (n, m, h) = (self.settings.n(), self.settings.m(), self.gpc.h);
        let Self { rls, lqr, gain, m_blocks, grad, w_hist, ys, vs, gy, gy_next, gv, .. } = self;
        let (a, b, k) = (rls.a_hat(), rls.b_hat(), gain.as_ref());
        // Forward: y_0 = 0; v_j = −K y_j + Σ_i M⁽ⁱ⁾ ŵ_{t−H+j−i}; y_{j+1} = Â y_j + B̂ v_j + ŵ_{t−H+j}
        // (ŵ_{t−H+j} is w_hist[H + j]).
        ys[..n].fill(0.0);
        for j in 0..=h {
            let (done, rest) = ys.split_at_mut((j + 1) * n);
            let y = &done[j * n..];
            let vj = &mut vs[j * m..(j + 1) * m];
            dac_action(k, m_blocks, w_hist, h, y, h + j, vj);
            if j < h {
                let w = &w_hist[(h + j) * n..(h + j + 1) * n];
                for (r, yr) in rest[..n].iter_mut().enumerate() {
                    *yr = (0..n).map(|c| a[(r, c)] * y[c]).sum::<f64>()
                        + (0..m).map(|c| b[(r, c)] * vj[c]).sum::<f64>()
                        + w[r];
                }
            }
        }
        // Backward from f = y_Hᵀ Q y_H + v_Hᵀ R v_H.
        let (q, rw) = (lqr.q.as_ref(), lqr.r.as_ref());
        let (y_h, v_h) = (&ys[h * n..(h + 1) * n], &vs[h * m..(h + 1) * m]);
        for r in 0..m {
            gv[h * m + r] = 2.0 * (0..m).map(|c| rw[(r, c)] * v_h[c]).sum::<f64>();
        }
        for r in 0..n {
            gy[r] = 2.0 * (0..n).map(|c| q[(r, c)] * y_h[c]).sum::<f64>()
                - (0..m).map(|c| k[(c, r)] * gv[h * m + c]).sum::<f64>();
        }
        for j in (0..h).rev() {
            // ∂v_j = B̂ᵀ ∂y_{j+1};  ∂y_j = Âᵀ ∂y_{j+1} − Kᵀ ∂v_j.
            for r in 0..m {
                gv[j * m + r] = (0..n).map(|c| b[(c, r)] * gy[c]).sum::<f64>();
            }
            for r in 0..n {
                gy_next[r] = (0..n).map(|c| a[(c, r)] * gy[c]).sum::<f64>()
                    - (0..m).map(|c| k[(c, r)] * gv[j * m + c]).sum::<f64>();
            }
            std::mem::swap(gy, gy_next);
        }
        // ∂M⁽ⁱ⁾ = Σ_j ∂v_j ŵ_{t−H+j−i}ᵀ.
        let mn = m * n;
        grad.fill(0.0);
        for j in 0..=h {
            for i in 1..=h {
                let w = &w_hist[(h + j - i) * n..(h + j - i + 1) * n];
                for r in 0..m {
                    let g = gv[j * m + r];
                    let row = &mut grad[(i - 1) * mn + r * n..(i - 1) * mn + (r + 1) * n];
                    for (gr, wc) in row.iter_mut().zip(w) {
                        *gr += g * wc;
                    }
                }
            }
        }
    }

    fn try_input(&mut self, x: &[f64], rng: &mut dyn Rng, u: &mut [f64]) -> Result<()> {
        self.step.check_input(x, u)?;
        let t = self.step.t();
        let (explore, h) = (self.gpc.explore, self.gpc.h);
        if t == explore && self.gpc.gain == GpcGain::CeLqr {
            self.stats.gain_updates += 1;
            match solve_dare(self.rls.a_hat(), self.rls.b_hat(), self.lqr.q.as_ref(), self.lqr.r.as_ref()) {
                Ok(sol) => self.gain = sol.k,
                Err(_) => self.stats.gain_failures += 1,
            }
        }
        let mut nominal = std::mem::take(&mut self.nominal);
        if t < explore {
            nominal.fill(0.0);
        } else {
            dac_action(self.gain.as_ref(), &self.m_blocks, &self.w_hist, h, x, 2 * h, &mut nominal);
        }
        let (bound, u_max, c) = (self.settings.nominal_bound(), self.settings.u_max, self.settings.c);
        let mut saturated = false;
        for (ui, &p) in u.iter_mut().zip(&nominal) {
            let p = if p.is_finite() { p } else { 0.0 };
            saturated |= p.abs() > bound;
            *ui = (p.clamp(-bound, bound) + c * (2.0 * rng.random::<f64>() - 1.0)).clamp(-u_max, u_max);
        }
        self.nominal = nominal;
        self.step.applied(x, u);
        self.stats.steps += 1;
        self.stats.saturated_steps += usize::from(saturated);
        Ok(())
    }

    /// After x_{t+1}: the estimator, ŵ_t, and (after the exploration) one
    /// OGD step on f_t.
    fn try_observe(&mut self, x_next: &[f64]) -> Result<()> {
        self.step.observe(x_next, Some(&mut self.rls))?;
        let (n, h) = (self.settings.n(), self.gpc.h);
        let t = self.step.t() - 1;
        let (x, u) = self.step.last();
        let (a, b) = (self.rls.a_hat(), self.rls.b_hat());
        for (r, w) in self.w_new.iter_mut().enumerate() {
            *w = x_next[r]
                - (0..n).map(|c| a[(r, c)] * x[c]).sum::<f64>()
                - (0..u.len()).map(|c| b[(r, c)] * u[c]).sum::<f64>();
        }
        self.w_hist.copy_within(n.., 0);
        self.w_hist[(2 * h - 1) * n..].copy_from_slice(&self.w_new);
        if t >= self.gpc.explore {
            self.gradient();
            if self.grad.iter().all(|g| g.is_finite()) {
                self.updates += 1;
                let lr = self.gpc.lr / (self.updates as f64).sqrt();
                for (mi, gi) in self.m_blocks.iter_mut().zip(&self.grad) {
                    *mi -= lr * gi;
                }
            }
        }
        Ok(())
    }
}

/// out = −K y + Σ_{i=1}^{H} M⁽ⁱ⁾ ŵ[end − i] (ŵ[k] the k-th row of
/// `w_hist`). Allocation-free.
fn dac_action(k: MatRef<'_, f64>, m_blocks: &[f64], w_hist: &[f64], h: usize, y: &[f64], end: usize, out: &mut [f64]) {
    let n = y.len();
    let mn = out.len() * n;
    for (r, o) in out.iter_mut().enumerate() {
        let mut s = -(0..n).map(|j| k[(r, j)] * y[j]).sum::<f64>();
        for i in 1..=h {
            let w = &w_hist[(end - i) * n..(end - i + 1) * n];
            let row = &m_blocks[(i - 1) * mn + r * n..(i - 1) * mn + (r + 1) * n];
            s += row.iter().zip(w).map(|(a, b)| a * b).sum::<f64>();
        }
        *o = s;
    }
}

impl Policy for Gpc {
    fn name(&self) -> &str {
        "gpc"
    }

    fn input(&mut self, x: &[f64], rng: &mut dyn Rng, u: &mut [f64]) -> std::result::Result<(), PolicyError> {
        self.try_input(x, rng, u).map_err(|e| e.to_policy_error("gpc"))
    }

    fn observe(&mut self, x_next: &[f64]) -> std::result::Result<(), PolicyError> {
        self.try_observe(x_next).map_err(|e| e.to_policy_error("gpc"))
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
        self.m_blocks.fill(0.0);
        self.w_hist.fill(0.0);
        self.updates = 0;
        self.step.reset();
        self.stats = PolicyStats::default();
    }
}

#[cfg(test)]
mod tests {
    use faer::Mat;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;

    /// f_t(M) of the last forward pass: y_Hᵀ Q y_H + v_Hᵀ R v_H.
    fn loss(g: &Gpc) -> f64 {
        let (n, m, h) = (g.settings.n(), g.settings.m(), g.gpc.h);
        let (y, v) = (&g.ys[h * n..(h + 1) * n], &g.vs[h * m..(h + 1) * m]);
        let quad = |w: MatRef<'_, f64>, z: &[f64]| {
            (0..z.len()).map(|r| (0..z.len()).map(|c| z[r] * w[(r, c)] * z[c]).sum::<f64>()).sum::<f64>()
        };
        quad(g.lqr.q.as_ref(), y) + quad(g.lqr.r.as_ref(), v)
    }

    /// The backward pass is the exact gradient of the counterfactual cost:
    /// f is a quadratic in M, so central differences agree to round-off.
    #[test]
    fn the_ogd_gradient_matches_central_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let (n, m, h) = (3, 2, 4);
        let settings = BaselineSettings {
            r: Mat::from_fn(m, m, |i, j| if i == j { 0.3 } else { 0.0 }),
            a0: Mat::identity(n, n),
            b0: Mat::zeros(n, m),
            ..BaselineSettings::default()
        };
        let lqr = LqrSettings {
            q: Mat::from_fn(n, n, |i, j| if i == j { 1.0 + i as f64 } else { 0.1 }),
            ..LqrSettings::identity(n, m)
        };
        let mut g =
            Gpc::new(&settings, &lqr, GpcSettings { h, gain: GpcGain::Zero, ..GpcSettings::default() }).unwrap();
        // A data-fitted estimate, a non-zero K, M and disturbances.
        for _ in 0..30 {
            let (x, u, xn): (Vec<f64>, Vec<f64>, Vec<f64>) = (
                (0..n).map(|_| rng.random::<f64>() - 0.5).collect(),
                (0..m).map(|_| rng.random::<f64>() - 0.5).collect(),
                (0..n).map(|_| rng.random::<f64>() - 0.5).collect(),
            );
            g.rls.update(&x, &u, &xn).unwrap();
        }
        g.gain = Mat::from_fn(m, n, |_, _| rng.random::<f64>() - 0.5);
        g.m_blocks.iter_mut().for_each(|v| *v = rng.random::<f64>() - 0.5);
        g.w_hist.iter_mut().for_each(|v| *v = 2.0 * rng.random::<f64>() - 1.0);
        g.gradient();
        let analytic = g.grad.clone();
        let scale = analytic.iter().fold(0.0_f64, |s, v| s.max(v.abs()));
        let eps = 1e-4;
        let mut worst = 0.0_f64;
        for k in 0..g.m_blocks.len() {
            let orig = g.m_blocks[k];
            g.m_blocks[k] = orig + eps;
            g.gradient();
            let up = loss(&g);
            g.m_blocks[k] = orig - eps;
            g.gradient();
            let down = loss(&g);
            g.m_blocks[k] = orig;
            worst = worst.max(((up - down) / (2.0 * eps) - analytic[k]).abs());
        }
        assert!(scale > 0.1, "a gradient worth checking: max |∂f/∂M| = {scale}");
        assert!(worst <= 1e-7 * scale, "max deviation {worst:e} against max |∂f/∂M| = {scale}");
    }
}
