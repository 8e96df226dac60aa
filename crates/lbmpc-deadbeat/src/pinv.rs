//! Moore–Penrose pseudo-inverse with the rank tolerance of docs/spec.md §3.

use faer::{Mat, MatRef};
#[cfg(not(feature = "std"))]
use lbmpc_plant::math::Float as _;
use lbmpc_plant::matrix::rank_tolerance;

/// M^† from the thin SVD M = U Σ Vᵀ: singular values ≤ max(rows, cols)·ε·σ_max
/// count as zero, so a zero or rank-deficient M is handled (0^† = 0).
///
/// The entries of `m` must be finite (callers validate); should faer's SVD
/// ever fail to converge the result is all NaN, which callers' finiteness
/// checks catch.
pub fn pinv(m: MatRef<'_, f64>) -> Mat<f64> {
    let (rows, cols) = (m.nrows(), m.ncols());
    if rows == 0 || cols == 0 {
        return Mat::<f64>::zeros(cols, rows);
    }
    if let Some(fast) = pinv_two_rows(m) {
        return fast;
    }
    pinv_svd(m)
}

/// Largest ratio σ_max/σ_min for which the Gram-matrix formula is used: its
/// error grows like (σ_max/σ_min)²·ε, ≤ 1e4·ε here.
const GRAM_MAX_CONDITION: f64 = 1e2;

/// Fast path for the common 1- or 2-row case (n ≤ 2, e.g. the paper's
/// R_κ(Â,B̂)): with full row rank, M^† = Mᵀ(MMᵀ)⁻¹, and the singular values
/// come in closed form from the 2×2 Gram matrix, so the rank decision is the
/// same as the SVD's. Returns `None` (use the SVD) when the rank is not full
/// or M is not well conditioned.
fn pinv_two_rows(m: MatRef<'_, f64>) -> Option<Mat<f64>> {
    let (rows, cols) = (m.nrows(), m.ncols());
    if rows > 2 || cols < rows {
        return None;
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
        return None;
    }
    let det = g00 * g11 - g01 * g01;
    let (i00, i01, i11) = if rows == 1 { (1.0 / g00, 0.0, 0.0) } else { (g11 / det, -g01 / det, g00 / det) };
    Some(Mat::from_fn(cols, rows, |k, j| {
        let (a, b) = if j == 0 { (i00, i01) } else { (i01, i11) };
        m[(0, k)] * a + if rows == 2 { m[(1, k)] * b } else { 0.0 }
    }))
}

/// The SVD route for every shape: faer's pseudo-inverse of the thin SVD.
/// Its default cut-off — singular values ≤ max(rows, cols)·ε·σ_max count as
/// zero — is the rank tolerance of docs/spec.md §3 ([`rank_tolerance`]).
fn pinv_svd(m: MatRef<'_, f64>) -> Mat<f64> {
    match m.thin_svd() {
        Ok(svd) => svd.pseudoinverse(),
        Err(_) => Mat::from_fn(m.ncols(), m.nrows(), |_, _| f64::NAN),
    }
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
            let reference = pinv_svd(m.as_ref());
            if let Some(fast) = pinv_two_rows(m.as_ref()) {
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
