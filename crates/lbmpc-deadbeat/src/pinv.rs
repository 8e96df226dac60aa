//! Moore–Penrose pseudo-inverse with the rank tolerance of SPEC §3.

use faer::{Mat, MatRef};
use lbmpc_plant::matrix::rank_tolerance;

/// M^† from the thin SVD M = U Σ Vᵀ: singular values ≤ max(rows, cols)·ε·σ_max
/// count as zero, so a zero or rank-deficient M is handled (0^† = 0).
///
/// The entries of `m` must be finite (callers validate); should faer's SVD
/// ever fail to converge the result is all NaN, which callers' finiteness
/// checks catch.
pub fn pinv(m: MatRef<'_, f64>) -> Mat<f64> {
    let (rows, cols) = (m.nrows(), m.ncols());
    let mut out = Mat::<f64>::zeros(cols, rows);
    if rows == 0 || cols == 0 {
        return out;
    }
    let Ok(svd) = m.thin_svd() else {
        out.fill(f64::NAN);
        return out;
    };
    let s = svd.S().column_vector();
    let tol = rank_tolerance(rows, cols, s[0]);
    let (u, v) = (svd.U(), svd.V());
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
    out
}
