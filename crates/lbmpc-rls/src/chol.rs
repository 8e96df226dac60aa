//! The refactorization's linear algebra: faer's in-place Cholesky (`llt`)
//! of the (n+m)×(n+m) regularized Gram matrix S_zz and its solves, with
//! every buffer, the `MemStack` scratch included, allocated once.
//!
//! faer rather than a hand loop: measured in one run by
//! `cargo bench -p lbmpc-rls --bench update` (group `rls_refactor`, which
//! keeps the previous hand kernel for the comparison), faer's factor and
//! multi-column solves take 0.3–0.5× the hand kernel's time at d = 4, 6
//! and 12 (docs/performance.md, "faer for the non-hot decompositions").

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt;
use faer::{Mat, MatMut, MatRef, Par};

/// The factor L of S_zz = L Lᵀ and the scratch of faer's factorization
/// (fixed size d, allocated in [`CholWorkspace::new`]).
pub(crate) struct CholWorkspace {
    /// S_zz on entry to [`CholWorkspace::factor`], then L in its lower triangle.
    l: Mat<f64>,
    stack: MemBuffer,
}

impl Clone for CholWorkspace {
    /// Fresh buffers of the same size (the contents are scratch).
    fn clone(&self) -> Self {
        Self::new(self.l.nrows())
    }
}

impl core::fmt::Debug for CholWorkspace {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "CholWorkspace {{ d: {} }}", self.l.nrows())
    }
}

impl CholWorkspace {
    /// Buffers for a d×d matrix.
    pub(crate) fn new(d: usize) -> Self {
        let req = llt::factor::cholesky_in_place_scratch::<f64>(d, Par::Seq, Default::default())
            .or(llt::solve::solve_in_place_scratch::<f64>(d, d, Par::Seq));
        Self { l: Mat::zeros(d, d), stack: MemBuffer::new(req) }
    }

    /// The matrix to factor (d×d; only its lower triangle is read).
    pub(crate) fn matrix_mut(&mut self) -> MatMut<'_, f64> {
        self.l.as_mut()
    }

    /// Overwrites the matrix with its Cholesky factor. Returns `false` if a
    /// pivot is not positive, i.e. the matrix is not numerically positive
    /// definite (a NaN entry makes a pivot fail too); the factor is then
    /// garbage. Allocation-free.
    pub(crate) fn factor(&mut self) -> bool {
        let stack = MemStack::new(&mut self.stack);
        llt::factor::cholesky_in_place(self.l.as_mut(), Default::default(), Par::Seq, stack, Default::default()).is_ok()
    }

    /// Solves S_zz X = B in place for the d rows of `rhs` (B on entry, X on
    /// return; any number of columns up to d), given the factor of
    /// [`CholWorkspace::factor`]. Allocation-free.
    pub(crate) fn solve_in_place(&mut self, rhs: MatMut<'_, f64>) {
        let l: MatRef<'_, f64> = self.l.as_ref();
        llt::solve::solve_in_place(l, rhs, Par::Seq, MemStack::new(&mut self.stack));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factor_and_solve_a_known_spd_system() {
        // A = [[4, 2, 0], [2, 5, 1], [0, 1, 3]]: L = [[2, 0, 0], [1, 2, 0], [0, 0.5, √2.75]].
        let a = [[4.0, 2.0, 0.0], [2.0, 5.0, 1.0], [0.0, 1.0, 3.0]];
        let mut ws = CholWorkspace::new(3);
        ws.matrix_mut().copy_from(Mat::from_fn(3, 3, |i, j| a[i][j]));
        assert!(ws.factor());
        for (i, j, v) in [(0, 0, 2.0), (1, 0, 1.0), (1, 1, 2.0), (2, 1, 0.5)] {
            assert!((ws.l[(i, j)] - v).abs() < 1e-15, "L[{i},{j}] = {}", ws.l[(i, j)]);
        }
        // A x = b with x = [1, -2, 3] and 2x: b = [0, -5, 7] and twice that.
        let mut rhs = Mat::from_fn(3, 2, |i, j| [0.0, -5.0, 7.0][i] * (j + 1) as f64);
        ws.solve_in_place(rhs.as_mut());
        for j in 0..2 {
            for (i, x) in [1.0, -2.0, 3.0].into_iter().enumerate() {
                let want = x * (j + 1) as f64;
                assert!((rhs[(i, j)] - want).abs() < 1e-14, "x[{i},{j}] = {} vs {want}", rhs[(i, j)]);
            }
        }
    }

    #[test]
    fn factor_rejects_indefinite_and_non_finite() {
        for a in [[1.0, 2.0, 2.0, 1.0], [f64::NAN, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 1.0]] {
            let mut ws = CholWorkspace::new(2);
            ws.matrix_mut().copy_from(Mat::from_fn(2, 2, |i, j| a[j * 2 + i]));
            assert!(!ws.factor(), "{a:?}");
        }
    }
}
