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

/// The model of a pass as array values: Ā (n × n), R̄ (n × κm), R (κm × κm)
/// and 2e^{−2h}.
struct Model<const N: usize, const P: usize> {
    abar: [[f64; N]; N],
    rbar: [[f64; P]; N],
    r_w: [[f64; P]; P],
    two_e: f64,
}

/// One stage's Hessian blocks: PĀ, H_uu, H_ux, h_u.
struct Blocks<const N: usize, const P: usize> {
    pa: [[f64; N]; N],
    huu: [[f64; P]; P],
    hux: [[f64; N]; P],
    hu: [f64; P],
}

/// The backward recursion and the forward pass of `newton_direction` with
/// damping 0.
#[inline(always)]
fn direction<const N: usize, const P: usize>(v: ByValue<'_, '_>) -> bool {
    let ByValue { data, w, qx, u, active, idx, kgain, kff, dir } = v;
    let nh = data.horizon;
    let model = Model::<N, P> { abar: load(data.abar), rbar: load(data.rbar), r_w: load(data.r_w), two_e: data.two_e };
    let mut pm: [[f64; N]; N] = load(&w[nh * N * N..]);
    let mut pv: [f64; N] = load_vec(&qx[nh * N..]);
    for i in (0..nh).rev() {
        let ui: [f64; P] = load_vec(&u[i * P..]);
        let act = &active[i * P..(i + 1) * P];
        let blocks = stage_hessian(&model, &pm, &pv, &ui);
        let (ki, kfi) = (&mut kgain[i * P * N..(i + 1) * P * N], &mut kff[i * P..(i + 1) * P]);
        let Some((k, kf)) = gains(data, &blocks, &ui, act, idx, Gains { k: ki, kff: kfi }) else {
            return false;
        };
        if i == 0 {
            break; // x̂_0 is fixed: P_0 is not needed.
        }
        (pm, pv) = riccati_update(&model, &blocks, (&k, &kf), &pv, (load(&w[i * N * N..]), &qx[i * N..(i + 1) * N]));
        if (0..N).any(|r| pm[r][r].is_nan() || pm[r][r] < 0.0) {
            return false;
        }
    }
    forward_pass(&model, nh, kgain, kff, dir)
}

/// `stage_hessian`: PĀ, PR̄, H_uu = R̄ᵀPR̄ + 2e^{−2h}R, H_ux = R̄ᵀPĀ,
/// h_u = 2e^{−2h}Rû_i + R̄ᵀp.
#[inline(always)]
fn stage_hessian<const N: usize, const P: usize>(
    m: &Model<N, P>,
    pm: &[[f64; N]; N],
    pv: &[f64; N],
    ui: &[f64; P],
) -> Blocks<N, P> {
    let pa = mat_mat(pm, &m.abar);
    let pb = mat_mat(pm, &m.rbar);
    let huu = mat_t_mat_then(&m.rbar, &pb, |r, c, s| s + m.two_e * m.r_w[r][c]);
    let hux = mat_t_mat_then(&m.rbar, &pa, |_, _, s| s);
    let hu = core::array::from_fn(|j| col_dot(m.rbar.as_flattened(), P, j, pv, row_dot(&m.r_w[j], ui) * m.two_e));
    Blocks { pa, huu, hux, hu }
}

/// The gains K and k, stored into `out` and returned: `free_gains`, or
/// `constrained_gains` through the stack arrays when inputs are held.
/// `None` if the (reduced) H_uu is not definite.
#[inline(always)]
fn gains<const N: usize, const P: usize>(
    data: &StepData<'_>,
    b: &Blocks<N, P>,
    ui: &[f64; P],
    act: &[i8],
    idx: &mut [usize],
    out: Gains<'_>,
) -> Option<([[f64; N]; P], [f64; P])> {
    if act.iter().all(|&a| a == 0) {
        let mut mred = [[0.0; P]; P];
        let factor = spd_factor_into(b.huu.as_flattened(), mred.as_flattened_mut(), P)?;
        let (mut k, mut kf) = ([[0.0; N]; P], [0.0; P]);
        spd_solve_neg(mred.as_flattened(), P, factor, b.hux.as_flattened(), k.as_flattened_mut(), N);
        spd_solve_neg(mred.as_flattened(), P, factor, &b.hu, &mut kf, 1);
        out.k.copy_from_slice(k.as_flattened());
        out.kff.copy_from_slice(&kf);
        Some((k, kf))
    } else {
        let mut arrays = StageArrays::<N, P>::new();
        let mut st = arrays.as_stage();
        st.huu.copy_from_slice(b.huu.as_flattened());
        st.hux.copy_from_slice(b.hux.as_flattened());
        st.hu.copy_from_slice(&b.hu);
        let mut out = out;
        constrained_gains(data, &mut st, ui, act, idx, &mut out).then(|| (load(out.k), load_vec(out.kff)))
    }
}

/// `riccati_update`: the next (P, p) = (W_i + ½(T + Tᵀ), q_i + Āᵀp +
/// Hux_Fᵀk_F) with T = ĀᵀPĀ + Hux_FᵀK_F.
#[inline(always)]
fn riccati_update<const N: usize, const P: usize>(
    m: &Model<N, P>,
    b: &Blocks<N, P>,
    (k, kf): (&[[f64; N]; P], &[f64; P]),
    pv: &[f64; N],
    (wi, qi): ([[f64; N]; N], &[f64]),
) -> ([[f64; N]; N], [f64; N]) {
    let t: [[f64; N]; N] = mat_t_mat_then(&m.abar, &b.pa, |r, c, mut s| {
        for j in 0..P {
            s += b.hux[j][r] * k[j][c];
        }
        s
    });
    let pv = core::array::from_fn(|r| {
        let mut s = col_dot(m.abar.as_flattened(), N, r, pv, qi[r]);
        for j in 0..P {
            s += b.hux[j][r] * kf[j];
        }
        s
    });
    (core::array::from_fn(|r| core::array::from_fn(|c| wi[r][c] + 0.5 * (t[r][c] + t[c][r]))), pv)
}

/// `forward_pass`: d_i = K_i dx_i + k_i, dx_{i+1} = Ā dx_i + R̄ d_i, dx_0 = 0.
/// False if the direction is not finite.
#[inline(always)]
fn forward_pass<const N: usize, const P: usize>(
    m: &Model<N, P>,
    nh: usize,
    kgain: &[f64],
    kff: &[f64],
    dir: &mut [f64],
) -> bool {
    let mut dx = [0.0; N];
    for i in 0..nh {
        let gain: [[f64; N]; P] = load(&kgain[i * P * N..]);
        let ff = &kff[i * P..(i + 1) * P];
        let di: [f64; P] = core::array::from_fn(|j| row_dot(&gain[j], &dx) + ff[j]);
        dir[i * P..(i + 1) * P].copy_from_slice(&di);
        dx = core::array::from_fn(|r| row_dot(&m.abar[r], &dx) + row_dot(&m.rbar[r], &di));
    }
    dir[..nh * P].iter().all(|v| v.is_finite())
}
