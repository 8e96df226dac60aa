//! The Newton direction on the free inputs by a backward Riccati recursion
//! over the stages, with the active inputs held at their bounds: per stage
//! the Hessian blocks of the cost-to-go, the gains (free or constrained),
//! the cost-to-go update (standard, or Joseph form when damped); then a
//! forward pass. O(N(n³ + n²κm + (κm)³)); no condensed Hessian is formed.
//!
//! Layout: every matrix is a row-major slice (`m[r * cols + c]`), every
//! per-stage block of a sequence stage-major, as in [`crate::dense`]. One
//! body serves every size and both the undamped pass and the damped
//! retries: for compile-time n and κm its per-stage matrices are stack
//! arrays the optimizer keeps in registers, provided every index into them
//! is a compile-time constant after unrolling — so buffers are copied, not
//! swapped, and a stage with held inputs solves on arrays of its own
//! ([`held_gains`]). The bit-identity test compares every monomorphized
//! shape with the run-time one
//! (`tests::every_monomorphization_gives_the_same_bits`), and
//! `tests::damped_retries_give_the_recorded_bits` the damped retries with
//! their recorded results.

use super::tolerances::DAMPED_RETRIES;
use super::{FastSolver, damp};
use crate::dense::{
    Dims, Stage, StageStorage, mat_mat, mat_t_mat, mat_t_mat_then, spd_apply, spd_factor, spd_factor_into,
    spd_solve_neg,
};
use crate::problem::{MpcProblem, Scale};
use lbmpc_plant::matrix::{col_dot, mat_t_vec_add, mat_vec, row_dot};

/// What the recursion reads at every stage: the lifted model, R, and the
/// constants of this pass (all slices of exact length).
struct StepData<'a> {
    n: usize,
    p: usize,
    horizon: usize,
    /// Â^κ (n × n), R_κ(Â,B̂) (n × κm), R (κm × κm).
    abar: &'a [f64],
    rbar: &'a [f64],
    r_w: &'a [f64],
    /// 2e^{−2h}, the scaled weight of uᵀRu's derivatives.
    two_e: f64,
    bound: f64,
    damping: f64,
}

/// One stage's policy du_i = K_i dx_i + k_i: K (κm × n) and k (κm).
struct Gains<'a> {
    k: &'a mut [f64],
    kff: &'a mut [f64],
}

#[cfg(test)]
std::thread_local! {
    /// How often this thread's solves needed the damped retries (for the
    /// test that they give the same bits through every monomorphization).
    pub(crate) static DAMPED_CALLS: core::cell::Cell<usize> = const { core::cell::Cell::new(0) };
}

impl FastSolver {
    /// The Newton direction with a Levenberg–Marquardt safeguard: undamped
    /// first; if a reduced Hessian is (numerically) singular or the Riccati
    /// cost-to-go loses definiteness — only for wild estimates, e.g.
    /// rank-deficient B̂ with states ≫ 1 — retry with growing damping.
    /// Returns the damping used, `None` if every attempt failed.
    ///
    /// The undamped pass is inlined into the caller (with the damping a
    /// constant 0, its damped branches fold away); the rare retries are a
    /// function of their own, out of the hot loop.
    #[inline(always)]
    pub(super) fn damped_direction<D: Dims>(
        &mut self,
        problem: &MpcProblem,
        d: D,
        scale: Scale,
        b: f64,
    ) -> Option<f64> {
        if self.newton_direction(problem, d, scale, b, 0.0) {
            return Some(0.0);
        }
        self.damped_retries(problem, d, scale, b)
    }

    /// The damped attempts of [`damped_direction`](Self::damped_direction),
    /// in the order of [`DAMPED_RETRIES`]: the first damping whose pass
    /// succeeds.
    #[cold]
    #[inline(never)]
    fn damped_retries<D: Dims>(&mut self, problem: &MpcProblem, d: D, scale: Scale, b: f64) -> Option<f64> {
        #[cfg(test)]
        DAMPED_CALLS.with(|c| c.set(c.get() + 1));
        DAMPED_RETRIES.into_iter().find(|&mu| self.newton_direction(problem, d, scale, b, mu))
    }

    /// The projected-Newton direction into `d`, the gains into `kgain` and
    /// `kff`. Returns false if a reduced Hessian is not positive definite
    /// even after regularization.
    #[inline(always)]
    fn newton_direction<D: Dims>(&mut self, problem: &MpcProblem, dims: D, scale: Scale, b: f64, damping: f64) -> bool {
        let (n, p, nh) = (dims.n(), dims.p(), dims.horizon());
        let Self { stage, kff: kff_all, kgain, idx, w, qx, cur, active, d: dir, .. } = self;
        let idx = &mut idx[..p];
        let (w, qx, u, active) = (&w[..(nh + 1) * n * n], &qx[..(nh + 1) * n], &cur.u[..nh * p], &active[..nh * p]);
        let (kff_all, kgain, dir) = (&mut kff_all[..nh * p], &mut kgain[..nh * p * n], &mut dir[..nh * p]);
        let data = StepData {
            n,
            p,
            horizon: nh,
            abar: &problem.a_bar[..n * n],
            rbar: &problem.r_bar[..n * p],
            r_w: &problem.r_w[..p * p],
            two_e: 2.0 * scale.e2h,
            bound: b,
            damping,
        };
        // The per-stage matrices: on the stack for compile-time dimensions,
        // in the workspace otherwise.
        let mut arrays = D::Stage::new();
        let mut st = match arrays.stage() {
            Some(on_stack) => on_stack,
            None => stage.stage(),
        };
        st.pm.copy_from_slice(&w[nh * n * n..]);
        st.pv.copy_from_slice(&qx[nh * n..]);
        for i in (0..nh).rev() {
            let ui = &u[i * p..(i + 1) * p];
            let act = &active[i * p..(i + 1) * p];
            stage_hessian(&data, &mut st, ui);
            let mut gains = Gains { k: &mut kgain[i * p * n..(i + 1) * p * n], kff: &mut kff_all[i * p..(i + 1) * p] };
            let factored = if act.iter().all(|&a| a == 0) {
                free_gains(&data, &mut st, &mut gains)
            } else {
                held_gains::<D>(&data, &mut st, ui, act, idx, &mut gains)
            };
            if !factored {
                return false;
            }
            if i == 0 {
                break; // x̂_0 is fixed: P_0 is not needed.
            }
            let (wi, qi) = (&w[i * n * n..(i + 1) * n * n], &qx[i * n..(i + 1) * n]);
            if damping == 0.0 {
                riccati_update(&data, &mut st, wi, qi);
            } else {
                joseph_update(&data, &mut st, ui, wi, qi);
            }
            // A cost-to-go with a negative diagonal is round-off garbage (the
            // Joseph form is PSD in exact arithmetic): reject this step.
            if (0..n).any(|r| st.pm[r * n + r].is_nan() || st.pm[r * n + r] < 0.0) {
                return false;
            }
            // p ← the update in `tmp_n`: a copy, not a swap of the buffers,
            // so that with compile-time sizes both stay registers.
            st.pv.copy_from_slice(st.tmp_n);
        }
        forward_pass(&data, &mut st, kgain, kff_all, dir)
    }
}

/// The Hessian blocks of stage i given the cost-to-go (P, p) of stage i + 1:
/// PĀ, PR̄, H_uu = R̄ᵀPR̄ + 2e^{−2h}R, H_ux = R̄ᵀPĀ, h_u = 2e^{−2h}Rû_i + R̄ᵀp
/// (each entry finished in a register, see [`col_dot`]).
#[inline(always)]
fn stage_hessian(data: &StepData<'_>, st: &mut Stage<'_>, ui: &[f64]) {
    let (n, p, two_e, r_w) = (data.n, data.p, data.two_e, data.r_w);
    let Stage { pm, pv, pa, pb, huu, hux, hu, .. } = st;
    mat_mat(pm, data.abar, n, n, n, pa);
    mat_mat(pm, data.rbar, n, n, p, pb);
    mat_t_mat_then(data.rbar, pb, (n, p, p), huu, |i, j, s| s + two_e * r_w[i * p + j]);
    mat_t_mat(data.rbar, pa, n, p, n, hux);
    for (j, h) in hu[..p].iter_mut().enumerate() {
        *h = col_dot(data.rbar, p, j, pv, row_dot(&r_w[j * p..(j + 1) * p], ui) * two_e);
    }
}

/// All inputs free (the common case): K = −H_uu⁻¹H_ux, k = −H_uu⁻¹h_u; with
/// compile-time κm the whole block unrolls. False if H_uu is not definite.
#[inline(always)]
fn free_gains(data: &StepData<'_>, st: &mut Stage<'_>, g: &mut Gains<'_>) -> bool {
    let (n, p) = (data.n, data.p);
    let factor = if data.damping > 0.0 {
        st.mred.copy_from_slice(st.huu);
        damp(st.mred, p, data.damping);
        spd_factor(st.mred, p)
    } else {
        spd_factor_into(st.huu, st.mred, p)
    };
    let Some(factor) = factor else {
        return false;
    };
    spd_solve_neg(st.mred, p, factor, st.hux, st.rk, n);
    spd_solve_neg(st.mred, p, factor, st.hu, st.rf, 1);
    g.k.copy_from_slice(st.rk);
    g.kff.copy_from_slice(st.rf);
    true
}

/// [`constrained_gains`] for a stage with held inputs, the gains then also
/// in the stage's `rk` and `rf`, where the cost-to-go update reads them (as
/// [`free_gains`] leaves them). With compile-time sizes it runs on a copy of
/// H_uu, H_ux and h_u in stack arrays of its own: its indices depend on the
/// active set, and such indexing would keep the stage's arrays in memory
/// instead of registers for every stage (as much as 9 % more instructions a
/// paper solve).
#[inline(always)]
fn held_gains<D: Dims>(
    data: &StepData<'_>,
    st: &mut Stage<'_>,
    ui: &[f64],
    act: &[i8],
    idx: &mut [usize],
    g: &mut Gains<'_>,
) -> bool {
    let mut arrays = D::Stage::new();
    let factored = match arrays.stage() {
        Some(mut own) => {
            own.huu.copy_from_slice(st.huu);
            own.hux.copy_from_slice(st.hux);
            own.hu.copy_from_slice(st.hu);
            constrained_gains(data, &mut own, ui, act, idx, g)
        }
        None => constrained_gains(data, st, ui, act, idx, g),
    };
    st.rk.copy_from_slice(g.k);
    st.rf.copy_from_slice(g.kff);
    factored
}

/// Some inputs held at a bound: their moves d_A onto it are fixed, and the
/// free inputs F solve the reduced system H_FF d_F = −(h_F + H_FA d_A)
/// (gains of the held inputs are 0). False if H_FF is not definite.
#[inline(always)]
fn constrained_gains(
    data: &StepData<'_>,
    st: &mut Stage<'_>,
    ui: &[f64],
    act: &[i8],
    idx: &mut [usize],
    g: &mut Gains<'_>,
) -> bool {
    let (n, p) = (data.n, data.p);
    let Stage { huu, hux, hu, mred, rk, rf, .. } = st;
    let mut f = 0;
    for j in 0..p {
        g.kff[j] = match act[j] {
            0 => {
                idx[f] = j;
                f += 1;
                0.0
            }
            s => f64::from(s) * data.bound - ui[j],
        };
    }
    for (l, &j) in idx[..f].iter().enumerate() {
        for (l2, &j2) in idx[..f].iter().enumerate() {
            mred[l * f + l2] = huu[j * p + j2];
        }
        rk[l * n..(l + 1) * n].copy_from_slice(&hux[j * n..(j + 1) * n]);
        let coupling: f64 = (0..p).filter(|&a| act[a] != 0).map(|a| huu[j * p + a] * g.kff[a]).sum();
        rf[l] = hu[j] + coupling;
    }
    damp(&mut mred[..f * f], f, data.damping);
    let Some(factor) = spd_factor(&mut mred[..f * f], f) else {
        return false;
    };
    spd_apply(&mred[..f * f], f, factor, &mut rk[..f * n], n);
    spd_apply(&mred[..f * f], f, factor, &mut rf[..f], 1);
    g.k.fill(0.0);
    for (l, &j) in idx[..f].iter().enumerate() {
        for c in 0..n {
            g.k[j * n + c] = -rk[l * n + c];
        }
        g.kff[j] = -rf[l];
    }
    true
}

/// The standard (cheapest) Riccati update into (P, p) = (`pm`, `tmp_n`):
/// P ← W_i + ĀᵀPĀ + Hux_Fᵀ K_F (symmetrized),
/// p ← q_i + Āᵀp + Hux_Aᵀ d_A + Hux_Fᵀ k_F.
#[inline(always)]
fn riccati_update(data: &StepData<'_>, st: &mut Stage<'_>, wi: &[f64], qi: &[f64]) {
    let (n, p) = (data.n, data.p);
    let Stage { pm, pv, pa, tmp_nn, tmp_n, hux, rk, rf, .. } = st;
    let (k, kff) = (&**rk, &**rf);
    // Each entry finished in a register: ĀᵀPĀ + Hux_Fᵀ K_F and
    // q_i + Āᵀp + Hux_Fᵀ k_F, summed over j after the product.
    let hux = &**hux;
    mat_t_mat_then(data.abar, pa, (n, n, n), tmp_nn, |r, c, mut s| {
        for j in 0..p {
            s += hux[j * n + r] * k[j * n + c];
        }
        s
    });
    for (r, t) in tmp_n[..n].iter_mut().enumerate() {
        let mut s = col_dot(data.abar, n, r, pv, qi[r]);
        for j in 0..p {
            s += hux[j * n + r] * kff[j];
        }
        *t = s;
    }
    for r in 0..n {
        for c in 0..n {
            pm[r * n + c] = wi[r * n + c] + 0.5 * (tmp_nn[r * n + c] + tmp_nn[c * n + r]);
        }
    }
}

/// The damped retries' update into (P, p) = (`pm`, `tmp_n`): the cost-to-go
/// of the policy du = K dx + k in Joseph form,
///   P ← W_i + KᵀR_uK + (Ā + R̄K)ᵀ P (Ā + R̄K),
///   p ← q_i + Kᵀ R_u(û_i + k) + (Ā + R̄K)ᵀ (P R̄ k + p),
/// a sum of PSD terms: unlike W + ĀᵀPĀ − Hux_Fᵀ Huu⁻¹ Hux_F it cannot turn
/// indefinite through cancellation when Huu is nearly singular (tiny
/// e^{−2h}R with rank-deficient R̄ at large states).
#[inline(always)]
fn joseph_update(data: &StepData<'_>, st: &mut Stage<'_>, ui: &[f64], wi: &[f64], qi: &[f64]) {
    let (n, p, two_e, r_w) = (data.n, data.p, data.two_e, data.r_w);
    let Stage { pm, pv, pa, pb, tmp_nn, tmp_n, hu, dx, dx_next, rk, rf, .. } = st;
    let (k, kff) = (&**rk, &**rf);
    mat_mat(data.rbar, k, n, p, n, tmp_nn); // R̄K
    for (t, a) in tmp_nn.iter_mut().zip(data.abar.iter()) {
        *t += a; // A_cl = Ā + R̄K
    }
    mat_vec(data.rbar, n, p, kff, dx); // R̄k
    mat_vec(pm, n, n, dx, dx_next); // P R̄k
    for (v, pvv) in dx_next.iter_mut().zip(pv.iter()) {
        *v += pvv;
    }
    mat_mat(pm, tmp_nn, n, n, n, pa); // P A_cl
    mat_t_mat(tmp_nn, pa, n, n, n, pm); // A_clᵀ P A_cl (P itself is no longer needed)
    tmp_n.copy_from_slice(qi);
    mat_t_vec_add(tmp_nn, n, n, dx_next, tmp_n);
    // R_u K (p × n) into pb, then Kᵀ R_u K; R_u(û_i + k) into hu.
    mat_mat(r_w, k, p, p, n, pb);
    for v in pb.iter_mut() {
        *v *= two_e;
    }
    for (j, h) in hu.iter_mut().enumerate() {
        let rrow = &r_w[j * p..(j + 1) * p];
        *h = two_e * rrow.iter().zip(ui.iter().zip(kff.iter())).map(|(r, (u, k))| r * (u + k)).sum::<f64>();
    }
    mat_t_vec_add(k, p, n, hu, tmp_n);
    mat_t_mat(k, pb, p, n, n, tmp_nn); // KᵀR_uK
    for r in 0..n {
        for c in 0..=r {
            let v =
                wi[r * n + c] + 0.5 * (pm[r * n + c] + pm[c * n + r]) + 0.5 * (tmp_nn[r * n + c] + tmp_nn[c * n + r]);
            pm[r * n + c] = v;
            pm[c * n + r] = v;
        }
    }
}

/// Forward pass: d_i = K_i dx_i + k_i, dx_{i+1} = Ā dx_i + R̄ d_i, dx_0 = 0.
/// False if the direction is not finite.
#[inline(always)]
fn forward_pass(data: &StepData<'_>, st: &mut Stage<'_>, kgain: &[f64], kff: &[f64], dir: &mut [f64]) -> bool {
    let (n, p) = (data.n, data.p);
    let (dx, dx_next) = (&mut *st.dx, &mut *st.dx_next);
    dx.fill(0.0);
    for i in 0..data.horizon {
        let (di, gain, ff) =
            (&mut dir[i * p..(i + 1) * p], &kgain[i * p * n..(i + 1) * p * n], &kff[i * p..(i + 1) * p]);
        for (j, dv) in di.iter_mut().enumerate() {
            *dv = row_dot(&gain[j * n..(j + 1) * n], dx) + ff[j];
        }
        for (r, next) in dx_next[..n].iter_mut().enumerate() {
            *next = row_dot(&data.abar[r * n..(r + 1) * n], dx) + row_dot(&data.rbar[r * p..(r + 1) * p], di);
        }
        // A copy, not a swap of the buffers: with compile-time sizes both
        // stay registers.
        dx.copy_from_slice(dx_next);
    }
    dir.iter().all(|v| v.is_finite())
}
