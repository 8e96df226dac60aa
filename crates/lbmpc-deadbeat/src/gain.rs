//! The deadbeat gain K = R_κ(Â,B̂)^† Â^κ computed into caller-owned
//! buffers, so that re-gaining the law for a new estimate allocates nothing
//! (the controller does it at every decision).
//!
//! The pseudo-inverse here is the crate's only one ([`pinv`](crate::pinv)
//! is a wrapper that allocates a workspace): rank tolerance
//! max(rows, cols)·ε·σ_max, a closed form for one or two well-conditioned
//! rows and faer's SVD otherwise, with its scratch in a [`MemBuffer`] sized
//! once.

use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::svd::{ComputeSvdVectors, svd, svd_scratch};
use faer::{Mat, MatMut, MatRef, Par};
#[cfg(not(feature = "std"))]
use lbmpc_plant::math::Float as _;
use lbmpc_plant::matrix::{matmul, rank_tolerance};

/// Largest ratio σ_max/σ_min for which the closed form is used: its error
/// grows like (σ_max/σ_min)²·ε, ≤ 1e4·ε here.
const GRAM_MAX_CONDITION: f64 = 1e2;

/// Buffers of the gain computation for an n × κm matrix R (shape fixed at
/// construction).
pub(crate) struct GainWorkspace {
    /// R^† (κm × n).
    pinv: Mat<f64>,
    /// K = R^† A^κ (κm × n).
    gain: Mat<f64>,
    u: Mat<f64>,
    v: Mat<f64>,
    s: Diag<f64>,
    stack: MemBuffer,
}

impl Clone for GainWorkspace {
    /// Fresh buffers of the same shape (the contents are scratch).
    fn clone(&self) -> Self {
        Self::new(self.pinv.ncols(), self.pinv.nrows())
    }
}

impl core::fmt::Debug for GainWorkspace {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "GainWorkspace {{ R: {}×{} }}", self.pinv.ncols(), self.pinv.nrows())
    }
}

impl GainWorkspace {
    /// Buffers for R of shape `rows × cols`.
    pub(crate) fn new(rows: usize, cols: usize) -> Self {
        let size = rows.min(cols);
        let thin = ComputeSvdVectors::Thin;
        let req = svd_scratch::<f64>(rows, cols, thin, thin, Par::Seq, Default::default());
        Self {
            pinv: Mat::zeros(cols, rows),
            gain: Mat::zeros(cols, rows),
            u: Mat::zeros(rows, size),
            v: Mat::zeros(cols, size),
            s: Diag::zeros(size),
            stack: MemBuffer::new(req),
        }
    }

    /// K = R^† A^κ for R = `r_b` (n × κm) and `a_pow` (n × n); the entries
    /// must be finite. Allocation-free. NaN entries if faer's SVD does not
    /// converge (callers see them as a non-finite law).
    /// K = R^†A^κ as K̂·2^e: e = 0 and K̂ = K whenever K is finite;
    /// otherwise (extreme estimates: K, R^† or the Gram matrix of R beyond
    /// f64) R and A^κ are first scaled by powers of two to a largest entry
    /// ≈ 1, so that K̂ = (R/2^{e_R})^†(A^κ/2^{e_A}) is finite, and
    /// e = e_A − e_R. Powers of two keep the scaling exact.
    pub(crate) fn gain(&mut self, r_b: MatRef<'_, f64>, a_pow: MatRef<'_, f64>) -> (MatRef<'_, f64>, i32) {
        self.pinv(r_b);
        matmul(self.gain.as_mut(), self.pinv.as_ref(), a_pow);
        if all_finite(self.gain.as_ref()) {
            return (self.gain.as_ref(), 0);
        }
        let (e_r, e_a) = (max_exponent(r_b), max_exponent(a_pow));
        let r_scaled = Mat::from_fn(r_b.nrows(), r_b.ncols(), |i, j| pow2(r_b[(i, j)], -e_r));
        let a_scaled = Mat::from_fn(a_pow.nrows(), a_pow.ncols(), |i, j| pow2(a_pow[(i, j)], -e_a));
        self.pinv(r_scaled.as_ref());
        matmul(self.gain.as_mut(), self.pinv.as_ref(), a_scaled.as_ref());
        (self.gain.as_ref(), e_a - e_r)
    }

    /// M^† for M = `m` of the workspace's shape (entries finite), with the
    /// rank tolerance of docs/spec.md §3: the closed form for one or two
    /// well-conditioned rows, else the SVD route. Allocation-free; this is
    /// the crate's one pseudo-inverse ([`pinv`](crate::pinv) calls it).
    pub(crate) fn pinv(&mut self, m: MatRef<'_, f64>) -> MatRef<'_, f64> {
        debug_assert_eq!((m.ncols(), m.nrows()), self.pinv.shape());
        if m.nrows() == 0 || m.ncols() == 0 {
            self.pinv.fill(0.0);
        } else if !pinv_two_rows(m, self.pinv.as_mut()) {
            self.pinv_svd(m);
        }
        self.pinv.as_ref()
    }

    /// The SVD route for every shape: R^† = Σ_k v_k u_kᵀ/σ_k over σ_k > tol.
    fn pinv_svd(&mut self, m: MatRef<'_, f64>) {
        let (rows, cols) = (m.nrows(), m.ncols());
        let out = &mut self.pinv;
        out.fill(0.0);
        let stack = MemStack::new(&mut self.stack);
        let done =
            svd(m, self.s.as_mut(), Some(self.u.as_mut()), Some(self.v.as_mut()), Par::Seq, stack, Default::default());
        if done.is_err() {
            out.fill(f64::NAN);
            return;
        }
        let s = self.s.column_vector();
        let tol = rank_tolerance(rows, cols, s[0]);
        let (u, v) = (self.u.as_ref(), self.v.as_ref());
        for k in 0..s.nrows() {
            let sk = s[k];
            if sk <= tol {
                break; // sorted non-increasing
            }
            let inv = 1.0 / sk;
            for j in 0..rows {
                let ujk = u[(j, k)] * inv;
                if ujk != 0.0 {
                    for i in 0..cols {
                        out[(i, j)] += v[(i, k)] * ujk;
                    }
                }
            }
        }
    }
}

/// The closed form for one or two rows (n ≤ 2, e.g. the paper's R_κ(Â,B̂)):
/// with full row rank M^† = Mᵀ(MMᵀ)⁻¹, the singular values in closed form
/// from the 2×2 Gram matrix so the rank decision is the SVD's. Writes `out`
/// and returns `true`, or returns `false` (use the SVD) when the rank is not
/// full or M is not well conditioned.
fn all_finite(m: MatRef<'_, f64>) -> bool {
    (0..m.ncols()).all(|j| (0..m.nrows()).all(|i| m[(i, j)].is_finite()))
}

/// The binary exponent of the largest |entry| (0 for a zero matrix).
fn max_exponent(m: MatRef<'_, f64>) -> i32 {
    let max = (0..m.ncols())
        .flat_map(|j| (0..m.nrows()).map(move |i| (i, j)))
        .fold(0.0_f64, |s, (i, j)| s.max(m[(i, j)].abs()));
    exponent(max)
}

/// The binary exponent of |v| (its IEEE exponent field; subnormals count as
/// −1022, 0 as 0).
pub(crate) fn exponent(v: f64) -> i32 {
    if v == 0.0 || !v.is_finite() {
        return 0;
    }
    let field = ((v.to_bits() >> 52) & 0x7ff) as i32;
    field.max(1) - 1023
}

/// v·2^e, exact unless the result under- or overflows; in steps of at most
/// 2^±1000 so that every factor is a normal f64.
pub(crate) fn pow2(mut v: f64, mut e: i32) -> f64 {
    while e != 0 {
        let k = e.clamp(-1000, 1000);
        v *= f64::from_bits(((1023 + k) as u64) << 52);
        e -= k;
    }
    v
}

fn pinv_two_rows(m: MatRef<'_, f64>, mut out: MatMut<'_, f64>) -> bool {
    let (rows, cols) = (m.nrows(), m.ncols());
    if rows > 2 || cols < rows {
        return false;
    }
    let dot = |i: usize, j: usize| (0..cols).map(|k| m[(i, k)] * m[(j, k)]).sum::<f64>();
    let (g00, g01, g11) = if rows == 1 { (dot(0, 0), 0.0, 1.0) } else { (dot(0, 0), dot(0, 1), dot(1, 1)) };
    // Eigenvalues of the Gram matrix = squared singular values (for one row
    // the placeholder 1 is not a singular value and is excluded below).
    let (l_max, l_min) = if rows == 1 {
        (g00, g00)
    } else {
        let half_gap = (0.25 * (g00 - g11) * (g00 - g11) + g01 * g01).sqrt();
        let l_max = 0.5 * (g00 + g11) + half_gap;
        (l_max, if l_max > 0.0 { (g00 * g11 - g01 * g01) / l_max } else { 0.0 })
    };
    let (s_max, s_min) = (l_max.sqrt(), l_min.max(0.0).sqrt());
    if !(s_max.is_finite() && s_min > rank_tolerance(rows, cols, s_max) && s_max <= GRAM_MAX_CONDITION * s_min) {
        return false;
    }
    let det = g00 * g11 - g01 * g01;
    let (i00, i01, i11) = if rows == 1 { (1.0 / g00, 0.0, 0.0) } else { (g11 / det, -g01 / det, g00 / det) };
    for k in 0..cols {
        for j in 0..rows {
            let (a, b) = if j == 0 { (i00, i01) } else { (i01, i11) };
            out[(k, j)] = m[(0, k)] * a + if rows == 2 { m[(1, k)] * b } else { 0.0 };
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_row_fast_path_equals_the_svd_route() {
        // Deterministic pseudo-random matrices of 1 or 2 rows and 1..6 columns,
        // from well to badly conditioned and rank deficient.
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let mut fast_used = 0;
        for case in 0..2000 {
            let rows = 1 + case % 2;
            let cols = rows + (case / 2) % 5;
            let squeeze = [1.0, 0.5, 1e-3, 1e-9, 0.0][case % 5];
            let m =
                Mat::from_fn(rows, cols, |i, _| if i == 1 { squeeze * next() + (1.0 - squeeze) * 0.7 } else { next() });
            let mut ws = GainWorkspace::new(rows, cols);
            ws.pinv_svd(m.as_ref());
            let reference = ws.pinv.clone();
            let mut fast = Mat::zeros(cols, rows);
            if pinv_two_rows(m.as_ref(), fast.as_mut()) {
                fast_used += 1;
                let scale = (0..cols)
                    .flat_map(|k| (0..rows).map(move |j| (k, j)))
                    .map(|(k, j)| reference[(k, j)].abs())
                    .fold(0.0, f64::max);
                for k in 0..cols {
                    for j in 0..rows {
                        assert!((fast[(k, j)] - reference[(k, j)]).abs() <= 1e-11 * scale, "case {case}: {m:?}");
                    }
                }
            }
        }
        assert!(fast_used > 500, "fast path used only {fast_used} times");
    }
}
