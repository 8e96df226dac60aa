//! Step 2, derivatives and the optimality measures: the stage gradients and
//! Hessians of Qσ, ∇J̃ by the adjoint recursion, the Frank–Wolfe gap and the
//! projected gradient.

use super::FastSolver;
use crate::dense::{Dims, matvec, matvec_t_add};
use crate::problem::{MpcProblem, Scale};

impl FastSolver {
    /// Gradients q_i and Hessians W_i of e^{−2h}Qσ at x̂_1..x̂_N.
    #[inline(always)]
    pub(super) fn stage_derivatives<D: Dims>(&mut self, problem: &MpcProblem, d: D, scale: Scale) {
        let n = d.n();
        let q = problem.cost().q();
        for i in 1..=self.horizon {
            let x = &self.cur.xs[i * n..(i + 1) * n];
            // |x̂_i| and the scaled exponentials, from the last cost evaluation.
            let (r, a, bb) = (self.cur.sc[3 * i], self.cur.sc[3 * i + 1], self.cur.sc[3 * i + 2]);
            // c1 = e^{−2h} f'(r)/r, c2 = e^{−2h} f''(r), f = (e^r − 1)²;
            // (e^r − 1)/r → 1 as r → 0.
            let c1 = if r > 0.0 { 2.0 * a * bb / r } else { 2.0 * scale.eh * bb };
            let c2 = 2.0 * bb * (bb + a);
            let qx = &mut self.qx[i * n..(i + 1) * n];
            for (o, xv) in qx.iter_mut().zip(x) {
                *o = q * c1 * xv;
            }
            let w = &mut self.w[i * n * n..(i + 1) * n * n];
            let rank1 = if r > 0.0 { q * (c2 - c1).max(0.0) / (r * r) } else { 0.0 };
            for j in 0..n {
                for k in 0..n {
                    w[j * n + k] = rank1 * x[j] * x[k] + if j == k { q * c1 } else { 0.0 };
                }
            }
        }
    }

    /// ∇J̃(û) by the adjoint recursion.
    #[inline(always)]
    pub(super) fn gradient<D: Dims>(&mut self, problem: &MpcProblem, d: D, scale: Scale) {
        let (n, p, nh) = (d.n(), d.p(), self.horizon);
        let two_e = 2.0 * scale.e2h;
        let (lam, tmp) = (&mut self.vec_n[..n], &mut self.vec_n2[..n]);
        lam.copy_from_slice(&self.qx[nh * n..]);
        for i in (0..nh).rev() {
            let gi = &mut self.g[i * p..(i + 1) * p];
            matvec(&problem.r_w, p, p, &self.cur.u[i * p..(i + 1) * p], gi);
            gi.iter_mut().for_each(|v| *v *= two_e);
            matvec_t_add(&problem.r_bar, n, p, lam, gi);
            if i > 0 {
                tmp.copy_from_slice(&self.qx[i * n..(i + 1) * n]);
                matvec_t_add(&problem.a_bar, n, n, lam, tmp);
                lam.copy_from_slice(tmp);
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
        self.cur.u.iter().zip(&self.g).fold((0.0, 0.0_f64), |(gap, pg), (u, g)| {
            (gap + g * u + b * g.abs(), pg.max((u - (u - g).clamp(-b, b)).abs()))
        })
    }
}
