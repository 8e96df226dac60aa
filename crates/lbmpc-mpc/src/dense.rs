//! The solver's own dense kernels, on the row-major buffers of
//! `lbmpc_plant::matrix` (its module docs give the layout and the
//! summation order of the shared kernels `mat_vec`, `mat_vec_add`,
//! `row_dot`, `col_dot`, …, which the solver uses too).
//!
//! The matrices here are a few rows wide (n, κm ≤ ~10), where a generic
//! library's dispatch costs more than the arithmetic; these loops allocate
//! nothing. What stays here has no user but the Riccati step: the products
//! with an update fused into each entry (`mat_t_mat_then`, generic over
//! that closure), the Cholesky and explicit-inverse solves of its small SPD
//! systems, and the box clamp.
//!
//! [`Dims`] lets the solver be monomorphized for the small sizes that a
//! benchmark or a shipped config uses ([`fixed_shapes`]): with compile-time
//! n and κm the loops unroll completely and most bounds checks vanish
//! (about 3× faster for the paper problem); with the horizon N = 5 of the
//! shipped configs at compile time as well, the loops over the stages have
//! fixed trip counts and every per-stage slice a known length (13 % fewer
//! instructions a solve, docs/performance.md).

use alloc::vec;
use alloc::vec::Vec;
#[cfg(not(feature = "std"))]
use lbmpc_plant::math::Float as _;

/// Problem dimensions n (states), p = κm (lifted inputs) and the horizon N,
/// either known at compile time ([`Fixed`]) or at run time ([`Dynamic`]).
pub(crate) trait Dims: Copy {
    /// Where the per-stage matrices of the Riccati step live: stack arrays
    /// for compile-time dimensions, the solver's workspace otherwise.
    type Stage: StageStorage;
    fn n(self) -> usize;
    fn p(self) -> usize;
    fn horizon(self) -> usize;
}

/// Compile-time n and p, and a compile-time horizon `H` unless `H` = 0
/// (then the run-time `horizon`).
#[derive(Clone, Copy)]
pub(crate) struct Fixed<const N: usize, const P: usize, const H: usize> {
    pub(crate) horizon: usize,
}

impl<const N: usize, const P: usize, const H: usize> Dims for Fixed<N, P, H> {
    type Stage = StageArrays<N, P>;
    #[inline(always)]
    fn n(self) -> usize {
        N
    }
    #[inline(always)]
    fn p(self) -> usize {
        P
    }
    #[inline(always)]
    fn horizon(self) -> usize {
        if H > 0 { H } else { self.horizon }
    }
}

/// Passes the shapes the solver is monomorphized for to the macro `$mac`
/// (after the tokens `$prefix`). The rule: a shape is listed only if a
/// benchmark or a shipped config or sweep (configs/, configs/sweeps/)
/// solves it, since every entry is one more copy of the solver and the
/// Y_DB rollout (dropping five unused ones halved lbmpc-mpc's release
/// build, docs/performance.md); any other shape takes the run-time
/// [`Dynamic`] path, which gives the same bits, only slower. With a compile-time horizon, the
/// (n, κm, N) of the shipped configs at N = 5: the paper's (2, 2, 5)
/// (paper, heavy_tail, the compare and paper-tuning sweeps, the
/// `paper_closed_loop` bench), (3, 3, 5) (rotation3, dean_*) and (1, 1, 5)
/// (integrator). With the run-time horizon, the (n, κm): (2, 2) (the paper
/// system at the other horizons of the sweeps and the certified configs),
/// (3, 3) (certified_rotation3, N = 35), and (2, 1) and (4, 2) (the
/// `scaling` bench at n = 2 and 4; its n = 8 runs on the run-time path).
/// The one list [`with_dims`] dispatches on and the bit-identity test
/// (`tests::every_monomorphization_gives_the_same_bits`) walks.
macro_rules! fixed_shapes {
    ($mac:ident!($($prefix:tt)*)) => {
        $mac!($($prefix)* [(2, 2, 5), (3, 3, 5), (1, 1, 5)], [(2, 1), (2, 2), (3, 3), (4, 2)])
    };
}
pub(crate) use fixed_shapes;

/// Evaluates `$body` with `$d` bound to the dimensions `$dynamic` (a
/// [`Dynamic`]): a compile-time [`Fixed`] n and p for the shapes of
/// [`fixed_shapes`], with a compile-time horizon too where it lists one;
/// the run-time [`Dynamic`] for any other. The solver and the Y_DB rollout
/// are monomorphized this way; the arithmetic is the same in either case
/// (the same operations in the same order), only faster.
macro_rules! with_dims {
    ($dynamic:expr, |$d:ident| $body:expr) => {
        $crate::dense::fixed_shapes!(with_dims!(@arms $dynamic, $d, $body,))
    };
    (@arms $dynamic:expr, $d:ident, $body:expr, [$(($hn:literal, $hp:literal, $hh:literal)),*],
        [$(($fn:literal, $fp:literal)),*]) => {{
        let dynamic: $crate::dense::Dynamic = $dynamic;
        match (dynamic.n, dynamic.p, dynamic.horizon) {
            $(($hn, $hp, $hh) => {
                let $d = $crate::dense::Fixed::<$hn, $hp, $hh> { horizon: $hh };
                $body
            })*
            $(($fn, $fp, _) => {
                let $d = $crate::dense::Fixed::<$fn, $fp, 0> { horizon: dynamic.horizon };
                $body
            })*
            _ => {
                let $d = dynamic;
                $body
            }
        }
    }};
}
pub(crate) use with_dims;

/// Run-time dimensions (any size).
#[derive(Clone, Copy)]
pub(crate) struct Dynamic {
    pub(crate) n: usize,
    pub(crate) p: usize,
    pub(crate) horizon: usize,
}

impl Dims for Dynamic {
    type Stage = NoStage;
    #[inline(always)]
    fn n(self) -> usize {
        self.n
    }
    #[inline(always)]
    fn p(self) -> usize {
        self.p
    }
    #[inline(always)]
    fn horizon(self) -> usize {
        self.horizon
    }
}

/// The per-stage matrices of the Riccati step (all row-major, exact
/// lengths): the cost-to-go P (n×n) and p (n), PĀ (n×n), PR̄ (n×p), a spare
/// n×n and n, H_uu (p×p), H_ux (p×n), h_u (p), the reduced H_uu (p×p) and
/// its right-hand sides (p×n and p), and dx_i, dx_{i+1} of the forward pass.
pub(crate) struct Stage<'a> {
    pub(crate) pm: &'a mut [f64],
    pub(crate) pv: &'a mut [f64],
    pub(crate) pa: &'a mut [f64],
    pub(crate) pb: &'a mut [f64],
    pub(crate) tmp_nn: &'a mut [f64],
    pub(crate) tmp_n: &'a mut [f64],
    pub(crate) huu: &'a mut [f64],
    pub(crate) hux: &'a mut [f64],
    pub(crate) hu: &'a mut [f64],
    pub(crate) mred: &'a mut [f64],
    pub(crate) rk: &'a mut [f64],
    pub(crate) rf: &'a mut [f64],
    pub(crate) dx: &'a mut [f64],
    pub(crate) dx_next: &'a mut [f64],
}

/// Storage for a [`Stage`] made fresh for every Riccati pass.
pub(crate) trait StageStorage {
    fn new() -> Self;
    /// The stage matrices, or `None` when the caller's workspace holds them.
    fn stage(&mut self) -> Option<Stage<'_>>;
}

/// A [`Stage`] as separate stack arrays, for compile-time sizes: the
/// optimizer keeps them in registers as long as every index into them is a
/// compile-time constant after unrolling (≈ 30 % fewer instructions in the
/// Riccati step than heap buffers for n = κm = 2).
pub(crate) struct StageArrays<const N: usize, const P: usize> {
    pm: [[f64; N]; N],
    pv: [f64; N],
    pa: [[f64; N]; N],
    pb: [[f64; P]; N],
    tmp_nn: [[f64; N]; N],
    tmp_n: [f64; N],
    huu: [[f64; P]; P],
    hux: [[f64; N]; P],
    hu: [f64; P],
    mred: [[f64; P]; P],
    rk: [[f64; N]; P],
    rf: [f64; P],
    dx: [f64; N],
    dx_next: [f64; N],
}

impl<const N: usize, const P: usize> StageStorage for StageArrays<N, P> {
    #[inline(always)]
    fn new() -> Self {
        Self {
            pm: [[0.0; N]; N],
            pv: [0.0; N],
            pa: [[0.0; N]; N],
            pb: [[0.0; P]; N],
            tmp_nn: [[0.0; N]; N],
            tmp_n: [0.0; N],
            huu: [[0.0; P]; P],
            hux: [[0.0; N]; P],
            hu: [0.0; P],
            mred: [[0.0; P]; P],
            rk: [[0.0; N]; P],
            rf: [0.0; P],
            dx: [0.0; N],
            dx_next: [0.0; N],
        }
    }

    #[inline(always)]
    fn stage(&mut self) -> Option<Stage<'_>> {
        Some(self.as_stage())
    }
}

impl<const N: usize, const P: usize> StageArrays<N, P> {
    /// The arrays as a [`Stage`].
    #[inline(always)]
    pub(crate) fn as_stage(&mut self) -> Stage<'_> {
        Stage {
            pm: self.pm.as_flattened_mut(),
            pv: &mut self.pv,
            pa: self.pa.as_flattened_mut(),
            pb: self.pb.as_flattened_mut(),
            tmp_nn: self.tmp_nn.as_flattened_mut(),
            tmp_n: &mut self.tmp_n,
            huu: self.huu.as_flattened_mut(),
            hux: self.hux.as_flattened_mut(),
            hu: &mut self.hu,
            mred: self.mred.as_flattened_mut(),
            rk: self.rk.as_flattened_mut(),
            rf: &mut self.rf,
            dx: &mut self.dx,
            dx_next: &mut self.dx_next,
        }
    }
}

/// No stack storage (run-time dimensions).
pub(crate) struct NoStage;

impl StageStorage for NoStage {
    #[inline(always)]
    fn new() -> Self {
        Self
    }
    #[inline(always)]
    fn stage(&mut self) -> Option<Stage<'_>> {
        None
    }
}

/// A [`Stage`] in heap buffers, part of the solver's workspace (used for
/// run-time dimensions).
#[derive(Debug, Clone, Default)]
pub(crate) struct StageVecs {
    buf: [Vec<f64>; 14],
}

impl StageVecs {
    const fn lens(n: usize, p: usize) -> [usize; 14] {
        [n * n, n, n * n, n * p, n * n, n, p * p, p * n, p, p * p, p * n, p, n, n]
    }

    /// Buffers for dimensions (n, p).
    pub(crate) fn new(n: usize, p: usize) -> Self {
        Self { buf: Self::lens(n, p).map(|len| vec![0.0; len]) }
    }

    /// The number of doubles held.
    #[cfg(test)]
    pub(crate) fn doubles(&self) -> usize {
        self.buf.iter().map(Vec::len).sum()
    }

    /// The buffers (of exactly the lengths for the dimensions they were made for).
    #[inline(always)]
    pub(crate) fn stage(&mut self) -> Stage<'_> {
        let [pm, pv, pa, pb, tmp_nn, tmp_n, huu, hux, hu, mred, rk, rf, dx, dx_next] = &mut self.buf;
        Stage { pm, pv, pa, pb, tmp_nn, tmp_n, huu, hux, hu, mred, rk, rf, dx, dx_next }
    }
}

/// C = Aᵀ B with A `k × m`, B `k × n`, C `m × n`.
#[inline(always)]
pub(crate) fn mat_t_mat(a: &[f64], b: &[f64], k: usize, m: usize, n: usize, c: &mut [f64]) {
    product(&a[..k * m], (1, m), b, (m, k, n), c, |_, _, sum| sum);
}

/// [`mat_t_mat`] with each entry finished as `then(i, j, c_ij)` before it
/// is stored (an update of C fused into the product).
#[inline(always)]
pub(crate) fn mat_t_mat_then(
    a: &[f64],
    b: &[f64],
    (k, m, n): (usize, usize, usize),
    c: &mut [f64],
    then: impl Fn(usize, usize, f64) -> f64,
) {
    product(&a[..k * m], (1, m), b, (m, k, n), c, then);
}

/// C = A B with A `m × k`, B `k × n`.
#[inline(always)]
pub(crate) fn mat_mat(a: &[f64], b: &[f64], m: usize, k: usize, n: usize, c: &mut [f64]) {
    product(&a[..m * k], (k, 1), b, (m, k, n), c, |_, _, sum| sum);
}

/// C = Op(A) B, `m × k` times `k × n`, where Op(A)'s entry (i, l) is
/// `a[i·s.0 + l·s.1]` (strides (k, 1): A itself; (1, m): Aᵀ of a `k × m` A).
/// Each entry is summed in a local, c_ij = (…((0 + a_i0 b_0j) + a_i1 b_1j) …),
/// so it stays in a register (with compile-time sizes the stores to C
/// otherwise follow every addition), and stored as `then(i, j, c_ij)`.
#[inline(always)]
fn product(
    a: &[f64],
    s: (usize, usize),
    b: &[f64],
    (m, k, n): (usize, usize, usize),
    c: &mut [f64],
    then: impl Fn(usize, usize, f64) -> f64,
) {
    let (b, c) = (&b[..k * n], &mut c[..m * n]);
    for i in 0..m {
        for j in 0..n {
            let mut sum = 0.0;
            for l in 0..k {
                sum += a[i * s.0 + l * s.1] * b[l * n + j];
            }
            c[i * n + j] = then(i, j, sum);
        }
    }
}

/// In-place Cholesky A = L Lᵀ of an `n × n` SPD matrix (lower triangle
/// overwritten with L). Returns false on a non-positive or non-finite pivot.
#[inline(always)]
pub(crate) fn cholesky(a: &mut [f64], n: usize) -> bool {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if d <= 0.0 || !d.is_finite() {
            return false;
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        let inv = 1.0 / d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s * inv;
        }
    }
    true
}

/// Solves L Lᵀ x = b in place for `cols` right-hand sides stored as the
/// columns of the row-major `n × cols` matrix `b`. Row by row, so there are
/// 2n divisions whatever `cols` is (they dominate the latency for tiny n).
#[inline(always)]
pub(crate) fn cholesky_solve(l: &[f64], n: usize, b: &mut [f64], cols: usize) {
    for i in 0..n {
        let inv = 1.0 / l[i * n + i];
        for c in 0..cols {
            let mut s = b[i * cols + c];
            for k in 0..i {
                s -= l[i * n + k] * b[k * cols + c];
            }
            b[i * cols + c] = s * inv;
        }
    }
    for i in (0..n).rev() {
        let inv = 1.0 / l[i * n + i];
        for c in 0..cols {
            let mut s = b[i * cols + c];
            for k in i + 1..n {
                s -= l[k * n + i] * b[k * cols + c];
            }
            b[i * cols + c] = s * inv;
        }
    }
}

/// How [`spd_factor`] factored M.
#[derive(Clone, Copy, PartialEq, Debug)]
pub(crate) enum SpdFactor {
    /// M⁻¹ of a 1×1 or 2×2 M, row-major (the first f² entries), by value:
    /// it stays in registers for [`spd_apply`] (a store of it and a wider
    /// reload would stall the Riccati recursion).
    Inverse([f64; 4]),
    /// The lower triangle of M holds the Cholesky factor L.
    Cholesky,
}

/// The explicit inverse of a 1×1 or 2×2 SPD M (row-major, `f` = 1 or 2):
/// one division and no square root, a much shorter dependency chain than a
/// Cholesky factorization for the tiny systems of the Riccati step. `None`
/// if M is not positive definite, or for a 2×2 whose determinant leaves the
/// normal range of f64 (entries ≲ 1e-154, as in the far tail of a horizon
/// at |x| ≈ 1000).
#[inline(always)]
fn explicit_inverse(m: &[f64], f: usize) -> Option<[f64; 4]> {
    match f {
        1 => {
            let a = m[0];
            (a > 0.0 && a.is_finite()).then(|| [1.0 / a, 0.0, 0.0, 0.0])
        }
        2 => {
            let (a, c, d) = (m[0], 0.5 * (m[1] + m[2]), m[3]);
            let det = a * d - c * c;
            // a > 0 and det > 0 is positive definiteness of a 2×2 matrix.
            (a > 0.0 && det >= f64::MIN_POSITIVE && det.is_finite()).then(|| {
                let inv = 1.0 / det;
                [d * inv, -c * inv, -c * inv, a * inv]
            })
        }
        _ => None,
    }
}

/// What [`explicit_inverse`] decides for an `f × f` M, before a Cholesky
/// factorization.
enum Small {
    /// The factorization's result: the inverse (f ≤ 2), or `None` for a
    /// 1×1 that is not positive.
    Done(Option<SpdFactor>),
    /// A 2×2 whose determinant left the normal range, or f > 2.
    Cholesky,
}

#[inline(always)]
fn small_factor(m: &[f64], f: usize) -> Small {
    match f {
        0 => Small::Done(Some(SpdFactor::Inverse([0.0; 4]))),
        1 => Small::Done(explicit_inverse(m, 1).map(SpdFactor::Inverse)),
        2 => explicit_inverse(m, 2).map_or(Small::Cholesky, |inv| Small::Done(Some(SpdFactor::Inverse(inv)))),
        _ => Small::Cholesky,
    }
}

/// Factors an `f × f` symmetric positive definite M (row-major) for
/// [`spd_apply`]; `None` if M is not (numerically) positive definite. Sizes
/// 1 and 2 keep the [`explicit_inverse`] (M is left as it is); a 2×2 whose
/// determinant leaves the normal range goes to [`cholesky`], which works on
/// square roots and handles such scales; so does every larger size (L
/// overwrites M's lower triangle).
#[inline(always)]
pub(crate) fn spd_factor(m: &mut [f64], f: usize) -> Option<SpdFactor> {
    match small_factor(m, f) {
        Small::Done(factor) => factor,
        Small::Cholesky => cholesky(m, f).then_some(SpdFactor::Cholesky),
    }
}

/// [`spd_factor`] of `src`, with `dst` as the workspace of a Cholesky
/// factor (`src` unchanged): the same bits as copying `src` to `dst` and
/// factoring that, without the copy when the explicit inverse serves.
#[inline(always)]
pub(crate) fn spd_factor_into(src: &[f64], dst: &mut [f64], f: usize) -> Option<SpdFactor> {
    match small_factor(src, f) {
        Small::Done(factor) => factor,
        Small::Cholesky => {
            dst[..f * f].copy_from_slice(&src[..f * f]);
            cholesky(dst, f).then_some(SpdFactor::Cholesky)
        }
    }
}

/// B ← M⁻¹B for the `cols` columns of the row-major `f × cols` matrix B,
/// with M factored by [`spd_factor`] (`m` as it left it).
#[inline(always)]
pub(crate) fn spd_apply(m: &[f64], f: usize, factor: SpdFactor, b: &mut [f64], cols: usize) {
    match (f, factor) {
        (0, _) => {}
        (1, SpdFactor::Inverse(inv)) => b[..cols].iter_mut().for_each(|v| *v *= inv[0]),
        (2, SpdFactor::Inverse(inv)) => {
            let (b0, b1) = b[..2 * cols].split_at_mut(cols);
            for (x0, x1) in b0.iter_mut().zip(b1.iter_mut()) {
                let (r0, r1) = (*x0, *x1);
                *x0 = inv[0] * r0 + inv[1] * r1;
                *x1 = inv[2] * r0 + inv[3] * r1;
            }
        }
        _ => cholesky_solve(m, f, b, cols),
    }
}

/// `dst` ← −M⁻¹`src` for the `cols` columns of the row-major `f × cols`
/// `src`, M factored by [`spd_factor`]: the same bits as [`spd_apply`] on a
/// copy of `src` followed by a negation (−x is exact).
#[inline(always)]
pub(crate) fn spd_solve_neg(m: &[f64], f: usize, factor: SpdFactor, src: &[f64], dst: &mut [f64], cols: usize) {
    match (f, factor) {
        (2, SpdFactor::Inverse(inv)) => {
            let (s0, s1) = src[..2 * cols].split_at(cols);
            let (d0, d1) = dst[..2 * cols].split_at_mut(cols);
            for c in 0..cols {
                let (r0, r1) = (s0[c], s1[c]);
                d0[c] = -(inv[0] * r0 + inv[1] * r1);
                d1[c] = -(inv[2] * r0 + inv[3] * r1);
            }
        }
        _ => {
            let dst = &mut dst[..f * cols];
            dst.copy_from_slice(&src[..f * cols]);
            spd_apply(m, f, factor, dst, cols);
            dst.iter_mut().for_each(|v| *v = -*v);
        }
    }
}

/// `x.clamp(lo, hi)` for lo ≤ hi (NaN stays NaN, −0.0 stays −0.0) without
/// `f64::clamp`'s check of the bounds, which the solver's projections onto
/// the box pay for every input of every trial point (its bounds are ordered
/// by construction).
#[inline(always)]
pub(crate) fn clamp(mut x: f64, lo: f64, hi: f64) -> f64 {
    debug_assert!(lo <= hi, "clamp bounds {lo} > {hi}");
    if x < lo {
        x = lo;
    }
    if x > hi {
        x = hi;
    }
    x
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // tests compare exactly representable results exactly
mod tests {
    use super::*;
    use lbmpc_plant::matrix::{mat_t_vec_add, mat_vec};

    #[test]
    fn cholesky_solves_a_small_spd_system() {
        let a = [4.0, 2.0, 0.4, 2.0, 5.0, 1.0, 0.4, 1.0, 3.0];
        let mut l = a;
        assert!(cholesky(&mut l, 3));
        let mut b = [1.0, 2.0, 3.0];
        cholesky_solve(&l, 3, &mut b, 1);
        let mut r = [0.0; 3];
        mat_vec(&a, 3, 3, &b, &mut r);
        for (ri, bi) in r.iter().zip([1.0, 2.0, 3.0]) {
            assert!((ri - bi).abs() < 1e-14);
        }
        let mut not_pd = [1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky(&mut not_pd, 2));
    }

    #[test]
    fn spd_factor_and_apply_solve_every_size_and_reject_indefinite() {
        // M = G Gᵀ + I for a fixed G, sizes 1..=4, two right-hand sides.
        for f in 1..=4 {
            let g: Vec<f64> = (0..f * f).map(|k| ((k * 7 % 11) as f64 - 5.0) / 4.0).collect();
            let mut m = vec![0.0; f * f];
            mat_mat(
                &g,
                &g.iter().enumerate().map(|(k, _)| g[(k % f) * f + k / f]).collect::<Vec<_>>(),
                f,
                f,
                f,
                &mut m,
            );
            (0..f).for_each(|i| m[i * f + i] += 1.0);
            let rhs: Vec<f64> = (0..2 * f).map(|k| k as f64 - 1.5).collect();
            let (mut m1, mut x1) = (m.clone(), rhs.clone());
            let factor = spd_factor(&mut m1, f).unwrap();
            spd_apply(&m1, f, factor, &mut x1, 2);
            // Residual M X − B, column by column.
            for c in 0..2 {
                for i in 0..f {
                    let r: f64 = (0..f).map(|k| m[i * f + k] * x1[k * 2 + c]).sum::<f64>() - rhs[i * 2 + c];
                    assert!(r.abs() < 1e-12, "f = {f}: residual {r}");
                }
            }
        }
        for f in 1..=3 {
            let mut m = vec![0.0; f * f];
            (0..f).for_each(|i| m[i * f + i] = if i == f - 1 { -1.0 } else { 2.0 });
            assert!(spd_factor(&mut m, f).is_none(), "f = {f}: indefinite accepted");
        }
        assert!(spd_factor(&mut [1.0, 1.0, 1.0, 1.0], 2).is_none(), "singular accepted");
        // A 2×2 at the scale 1e-200: the determinant underflows, Cholesky
        // takes over (the regression of the |x| = 1000 property-test case).
        let tiny = [1.2e-200, -3.7e-200, -3.7e-200, 1.17e-199];
        let (mut m, mut x) = (tiny, [1.0e-200, 2.0e-200]);
        let factor = spd_factor(&mut m, 2).unwrap();
        assert_eq!(factor, SpdFactor::Cholesky);
        spd_apply(&m, 2, factor, &mut x, 1);
        for i in 0..2 {
            let r = tiny[2 * i] * x[0] + tiny[2 * i + 1] * x[1] - [1.0e-200, 2.0e-200][i];
            assert!(r.abs() < 1e-12 * 1e-200, "residual {r}");
        }
    }

    #[test]
    fn clamp_is_f64_clamp_bit_for_bit() {
        let xs = [-0.0, 0.0, -3.0, 3.0, -3.5, 2.5, 1e300, -1e-300, f64::INFINITY, f64::NEG_INFINITY, f64::NAN];
        for (lo, hi) in [(-3.0, 3.0), (0.0, 0.0), (-0.0, 0.0), (-1e300, 1e-300), (f64::NEG_INFINITY, f64::INFINITY)] {
            for x in xs {
                assert_eq!(clamp(x, lo, hi).to_bits(), x.clamp(lo, hi).to_bits(), "clamp({x}, {lo}, {hi})");
            }
        }
    }

    #[test]
    fn products_agree_with_their_definitions() {
        let a = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]; // 2×3
        let b = [1.0, 0.0, 2.0, 1.0]; // 2×2
        let mut c = [0.0; 6];
        mat_t_mat(&a, &b, 2, 3, 2, &mut c); // Aᵀ B: 3×2
        assert_eq!(c, [9.0, 4.0, 12.0, 5.0, 15.0, 6.0]);
        let mut d = [0.0; 6];
        mat_mat(&b, &a, 2, 2, 3, &mut d); // B A: 2×3
        assert_eq!(d, [1.0, 2.0, 3.0, 6.0, 9.0, 12.0]);
        let mut y = [1.0, 1.0, 1.0];
        mat_t_vec_add(&a, 2, 3, &[1.0, -1.0], &mut y);
        assert_eq!(y, [-2.0, -2.0, -2.0]);
    }
}
