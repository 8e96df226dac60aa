//! The undamped Newton direction for compile-time n and κm with every
//! per-stage matrix a local array value (`[[f64; N]; R]`, row-major): the
//! optimizer keeps them in registers, where the slice kernels of
//! [`super`] pass them through stack buffers (a store and a reload on the
//! serial chain of the recursion at every stage). The same operations in
//! the same order as [`super`]'s `stage_hessian`, `free_gains`,
//! `riccati_update` and `forward_pass`, so the same bits; a stage with held
//! inputs goes through [`super::constrained_gains`] itself.

use super::{Gains, StepData, constrained_gains};
use crate::dense::{SizeVisitor, StageArrays, StageStorage, col_dot, row_dot, spd_factor_into, spd_solve_neg};

/// Rows of a row-major `R × C` slice as an array value.
#[inline(always)]
fn load<const R: usize, const C: usize>(s: &[f64]) -> [[f64; C]; R] {
    let s = &s[..R * C];
    core::array::from_fn(|r| core::array::from_fn(|c| s[r * C + c]))
}

#[inline(always)]
fn load_vec<const R: usize>(s: &[f64]) -> [f64; R] {
    let s = &s[..R];
    core::array::from_fn(|r| s[r])
}

/// A B, summed as [`crate::dense::mat_mat`]: (…((0 + a_i0 b_0j) + a_i1 b_1j) …).
/// (The slice kernels on flattened arrays give the same bits but cost 2 %
/// more instructions a paper solve, so the products have array forms here.)
#[inline(always)]
fn mat_mat<const M: usize, const K: usize, const C: usize>(a: &[[f64; K]; M], b: &[[f64; C]; K]) -> [[f64; C]; M] {
    core::array::from_fn(|i| {
        core::array::from_fn(|j| {
            let mut sum = 0.0;
            for l in 0..K {
                sum += a[i][l] * b[l][j];
            }
            sum
        })
    })
}

/// Aᵀ B, summed as [`crate::dense::mat_t_mat`], each entry finished as
/// `then(i, j, c_ij)`.
#[inline(always)]
fn mat_t_mat_then<const K: usize, const M: usize, const C: usize>(
    a: &[[f64; M]; K],
    b: &[[f64; C]; K],
    then: impl Fn(usize, usize, f64) -> f64,
) -> [[f64; C]; M] {
    core::array::from_fn(|i| {
        core::array::from_fn(|j| {
            let mut sum = 0.0;
            for l in 0..K {
                sum += a[l][i] * b[l][j];
            }
            then(i, j, sum)
        })
    })
}

/// The visitor that runs [`direction`] for compile-time sizes (and declines
/// run-time ones).
pub(super) struct ByValue<'a, 'b> {
    pub(super) data: &'a StepData<'b>,
    /// W_i ((N+1) row-major n × n blocks), q_i ((N+1)·n), û (N·κm), the
    /// active flags (N·κm), the free-input indices (κm).
    pub(super) w: &'a [f64],
    pub(super) qx: &'a [f64],
    pub(super) u: &'a [f64],
    pub(super) active: &'a [i8],
    pub(super) idx: &'a mut [usize],
    /// Outputs: K_i, k_i and the direction d.
    pub(super) kgain: &'a mut [f64],
    pub(super) kff: &'a mut [f64],
    pub(super) dir: &'a mut [f64],
}

impl SizeVisitor for ByValue<'_, '_> {
    /// Whether the direction was found; `None` for run-time sizes.
    type Out = Option<bool>;

    #[inline(always)]
    fn fixed<const N: usize, const P: usize>(self) -> Option<bool> {
        Some(direction::<N, P>(self))
    }

    #[inline(always)]
    fn dynamic(self) -> Option<bool> {
        None
    }
}

/// The backward recursion and the forward pass of `newton_direction` with
/// damping 0.
#[inline(always)]
fn direction<const N: usize, const P: usize>(v: ByValue<'_, '_>) -> bool {
    let ByValue { data, w, qx, u, active, idx, kgain, kff, dir } = v;
    let nh = data.horizon;
    let two_e = data.two_e;
    let abar: [[f64; N]; N] = load(data.abar);
    let rbar: [[f64; P]; N] = load(data.rbar);
    let r_w: [[f64; P]; P] = load(data.r_w);
    let mut pm: [[f64; N]; N] = load(&w[nh * N * N..]);
    let mut pv: [f64; N] = load_vec(&qx[nh * N..]);
    for i in (0..nh).rev() {
        let ui: [f64; P] = load_vec(&u[i * P..]);
        let act = &active[i * P..(i + 1) * P];
        // The Hessian blocks (`stage_hessian`).
        let pa = mat_mat(&pm, &abar);
        let pb = mat_mat(&pm, &rbar);
        let huu: [[f64; P]; P] = mat_t_mat_then(&rbar, &pb, |r, c, s| s + two_e * r_w[r][c]);
        let hux: [[f64; N]; P] = mat_t_mat_then(&rbar, &pa, |_, _, s| s);
        let hu: [f64; P] =
            core::array::from_fn(|j| col_dot(rbar.as_flattened(), P, j, &pv, row_dot(&r_w[j], &ui) * two_e));
        // The gains (`free_gains`, or `constrained_gains` through buffers).
        let (ki, kfi) = (&mut kgain[i * P * N..(i + 1) * P * N], &mut kff[i * P..(i + 1) * P]);
        let (k, kf): ([[f64; N]; P], [f64; P]) = if act.iter().all(|&a| a == 0) {
            let mut mred = [[0.0; P]; P];
            let Some(factor) = spd_factor_into(huu.as_flattened(), mred.as_flattened_mut(), P) else {
                return false;
            };
            let (mut k, mut kf) = ([[0.0; N]; P], [0.0; P]);
            spd_solve_neg(mred.as_flattened(), P, factor, hux.as_flattened(), k.as_flattened_mut(), N);
            spd_solve_neg(mred.as_flattened(), P, factor, &hu, &mut kf, 1);
            ki.copy_from_slice(k.as_flattened());
            kfi.copy_from_slice(&kf);
            (k, kf)
        } else {
            let mut arrays = StageArrays::<N, P>::new();
            let mut st = arrays.as_stage();
            st.huu.copy_from_slice(huu.as_flattened());
            st.hux.copy_from_slice(hux.as_flattened());
            st.hu.copy_from_slice(&hu);
            if !constrained_gains(data, &mut st, &ui, act, idx, &mut Gains { k: ki, kff: kfi }) {
                return false;
            }
            (load(ki), load_vec(kfi))
        };
        if i == 0 {
            break; // x̂_0 is fixed: P_0 is not needed.
        }
        // The cost-to-go (`riccati_update`).
        let wi: [[f64; N]; N] = load(&w[i * N * N..]);
        let qi = &qx[i * N..(i + 1) * N];
        let t: [[f64; N]; N] = mat_t_mat_then(&abar, &pa, |r, c, mut s| {
            for j in 0..P {
                s += hux[j][r] * k[j][c];
            }
            s
        });
        pv = core::array::from_fn(|r| {
            let mut s = col_dot(abar.as_flattened(), N, r, &pv, qi[r]);
            for j in 0..P {
                s += hux[j][r] * kf[j];
            }
            s
        });
        pm = core::array::from_fn(|r| core::array::from_fn(|c| wi[r][c] + 0.5 * (t[r][c] + t[c][r])));
        if (0..N).any(|r| pm[r][r].is_nan() || pm[r][r] < 0.0) {
            return false;
        }
    }
    // The forward pass (`forward_pass`).
    let mut dx = [0.0; N];
    for i in 0..nh {
        let gain: [[f64; N]; P] = load(&kgain[i * P * N..]);
        let ff = &kff[i * P..(i + 1) * P];
        let di: [f64; P] = core::array::from_fn(|j| row_dot(&gain[j], &dx) + ff[j]);
        dir[i * P..(i + 1) * P].copy_from_slice(&di);
        dx = core::array::from_fn(|r| row_dot(&abar[r], &dx) + row_dot(&rbar[r], &di));
    }
    dir[..nh * P].iter().all(|v| v.is_finite())
}
