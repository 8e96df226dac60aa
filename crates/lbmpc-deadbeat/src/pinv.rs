//! Moore–Penrose pseudo-inverse with the rank tolerance of docs/spec.md §3.

use faer::{Mat, MatRef};

use crate::gain::GainWorkspace;

/// M^†: singular values ≤ max(rows, cols)·ε·σ_max count as zero, so a zero
/// or rank-deficient M is handled (0^† = 0). One or two well-conditioned
/// rows (the paper's R_κ(Â,B̂)) take a closed form through the 2×2 Gram
/// matrix; every other shape faer's SVD.
///
/// This allocates its workspace; the deadbeat law keeps one and re-gains
/// without allocating (the same code, so the results are the same bits).
/// The entries of `m` must be finite (callers validate); should faer's SVD
/// ever fail to converge the result is all NaN, which callers' finiteness
/// checks catch.
pub fn pinv(m: MatRef<'_, f64>) -> Mat<f64> {
    let mut ws = GainWorkspace::new(m.nrows(), m.ncols());
    ws.pinv(m).to_owned()
}
