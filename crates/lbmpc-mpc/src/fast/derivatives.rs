//! Step 2, derivatives and the optimality measures: the stage gradients and
//! Hessians of Qσ, ∇J̃ by the adjoint recursion, the Frank–Wolfe gap and the
//! projected gradient.

use super::FastSolver;
use crate::dense::{Dims, clamp};
use crate::problem::{MpcProblem, Scale, StageCache};
use lbmpc_plant::matrix::{col_dot, row_dot};

impl FastSolver {
    /// Gradients q_i and Hessians W_i of the state terms σ of J̃ (weight 1,
    /// see `Scale`) at x̂_1..x̂_N.
    #[inline(always)]
    pub(super) fn stage_derivatives<D: Dims>(&mut self, d: D, scale: Scale) {
        let n = d.n();
        for i in 1..=d.horizon() {
            let x = &self.cur.xs[i * n..(i + 1) * n];
            let (r, c1, c2) = self.stage_curvature(i, scale);
            let qx = &mut self.qx[i * n..(i + 1) * n];
            for (o, xv) in qx.iter_mut().zip(x) {
                *o = c1 * xv;
            }
            let w = &mut self.w[i * n * n..(i + 1) * n * n];
            let rank1 = if r > 0.0 { (c2 - c1).max(0.0) / (r * r) } else { 0.0 };
            for j in 0..n {
                for k in 0..n {
                    w[j * n + k] = rank1 * x[j] * x[k] + if j == k { c1 } else { 0.0 };
                }
            }
        }
    }

    /// Only the stage gradients q_i (for the final optimality check, which
    /// needs no Hessian).
    #[inline(always)]
    pub(super) fn stage_gradients<D: Dims>(&mut self, d: D, scale: Scale) {
        let n = d.n();
        for i in 1..=d.horizon() {
            let c1 = self.stage_curvature(i, scale).1;
            let x = &self.cur.xs[i * n..(i + 1) * n];
            for (o, xv) in self.qx[i * n..(i + 1) * n].iter_mut().zip(x) {
                *o = c1 * xv;
            }
        }
    }

    /// (r, c1, c2) of stage i from the last cost evaluation's cache:
    /// r = |x̂_i|, c1 = e^{−2h} f'(r)/r, c2 = e^{−2h} f''(r), f = (e^r − 1)²
    /// ((e^r − 1)/r → 1 as r → 0).
    #[inline(always)]
    fn stage_curvature(&self, i: usize, scale: Scale) -> (f64, f64, f64) {
        let StageCache { r, em1: a, exp: bb } = self.cur.sc[i];
        let c1 = if r > 0.0 { 2.0 * a * bb / r } else { 2.0 * scale.eh * bb };
        (r, c1, 2.0 * bb * (bb + a))
    }

    /// ∇J̃(û) by the adjoint recursion.
    #[inline(always)]
    pub(super) fn gradient<D: Dims>(&mut self, problem: &MpcProblem, d: D, scale: Scale) {
        let (n, p, nh) = (d.n(), d.p(), d.horizon());
        let two_e = 2.0 * scale.e2h;
        let (mut lam, mut tmp) = (&mut self.vec_n[..n], &mut self.vec_n2[..n]);
        let (r_w, r_bar, a_bar) = (&problem.r_w[..p * p], &problem.r_bar[..n * p], &problem.a_bar[..n * n]);
        lam.copy_from_slice(&self.qx[nh * n..(nh + 1) * n]);
        // Each entry finished in a register (see `lbmpc_plant::matrix::col_dot`):
        // g_i = 2e^{−2h}Rû_i + R̄ᵀλ, λ ← q_i + Āᵀλ.
        for i in (0..nh).rev() {
            let ui = &self.cur.u[i * p..(i + 1) * p];
            for (j, gj) in self.g[i * p..(i + 1) * p].iter_mut().enumerate() {
                *gj = col_dot(r_bar, p, j, lam, row_dot(&r_w[j * p..(j + 1) * p], ui) * two_e);
            }
            if i > 0 {
                for (r, t) in tmp.iter_mut().enumerate() {
                    *t = col_dot(a_bar, n, r, lam, self.qx[i * n + r]);
                }
                core::mem::swap(&mut lam, &mut tmp);
            }
        }
    }

    /// The Frank–Wolfe gap and the projected gradient ‖û − P(û − g)‖∞, in
    /// one pass. The gap bounds the suboptimality of a convex J on the box:
    /// J(û) − J* ≤ max_v gᵀ(û − v) = Σ_j (g_j û_j + b|g_j|). At round-off
    /// level the value is optimal to f64 precision — also where some inputs
    /// are not determined in f64 (at |x| ≳ 372 e^{−2h}R underflows, and
    /// inputs that only move a negligible tail state leave J unchanged),
    /// where Newton steps would only shuffle them.
    #[inline(always)]
    pub(super) fn gap_and_projected_gradient(&self, b: f64) -> (f64, f64) {
        let (mut gap, mut pg) = (0.0, 0.0_f64);
        for (u, g) in self.cur.u.iter().zip(&self.g) {
            gap = gap + g * u + b * g.abs();
            pg = pg.max((u - clamp(u - g, -b, b)).abs());
        }
        (gap, pg)
    }
}

impl FastSolver {
    /// The optimality certificate of the current iterate (the KKT
    /// conditions of the box-constrained problem, measured in the currency
    /// of J̃): an upper bound on J̃(û) − J̃* from the strong convexity of J̃
    /// (modulus μ = 2e^{−2h}λ_min(R)/Q, the input terms alone; the state
    /// terms are convex),
    ///
    /// J̃(û) − J̃* ≤ max_{‖v‖∞ ≤ b} gᵀ(û − v) − (μ/2)‖û − v‖²
    ///           = Σ_j max_{t ∈ [û_j − b, û_j + b]} (g_j t − (μ/2) t²),
    ///
    /// separable per input. Its terms vanish exactly when the KKT
    /// conditions hold: a free input has g_j = 0 (stationarity), an input
    /// on its bound has a gradient pushing outward (the sign of its
    /// multiplier λ_j = −g_j sign(û_j) ≥ 0; complementarity holds by
    /// construction, as λ_j is only defined on the bound); primal
    /// feasibility ‖û‖∞ ≤ b is exact (every iterate is clamped). For
    /// μ = 0 (e^{−2h} underflows) it is the Frank–Wolfe gap
    /// Σ_j (g_j û_j + b|g_j|). Unlike that gap it is O(g²/μ) when b is
    /// huge, so it certifies solutions far inside a wide box.
    #[inline(always)]
    pub(super) fn suboptimality_bound(&self, b: f64, mu: f64) -> f64 {
        self.cur.u.iter().zip(&self.g).fold(0.0, |sum, (&u, &g)| {
            if g == 0.0 {
                return sum;
            }
            // t = û_j − v_j ranges over [û_j − b, û_j + b]; the unconstrained
            // maximizer is g/μ (±∞ for μ = 0, clamped to the box).
            let t = if mu > 0.0 {
                clamp(g / mu, u - b, u + b)
            } else if g > 0.0 {
                u + b
            } else {
                u - b
            };
            // t·(g − μt/2) rather than gt − μt²/2: μt ≤ |g| keeps it finite.
            sum + (t * (g - 0.5 * mu * t)).max(0.0)
        })
    }
}
