//! The matrix helpers of every lbmpc crate: building faer matrices from
//! rows, validating shapes and finiteness, norms, small products, and the
//! one set of small dense kernels on flat buffers.
//!
//! # Layout
//!
//! The public API takes and returns faer `Mat`/`MatRef` (any strides; an
//! owned `Mat` is column-major). Every flat `&[f64]` matrix inside lbmpc is
//! **row-major**: an `nrows × ncols` buffer holds entry (i, j) at
//! `data[i * ncols + j]`, so row i is the contiguous
//! `data[i * ncols..(i + 1) * ncols]`. [`RowMajor`] owns such a buffer
//! (its name says the layout); the kernels [`row_dot`], [`mat_vec`],
//! [`mat_vec_add`], [`mat_t_vec_add`] and [`col_dot`] read such buffers with
//! their sizes passed alongside, so a matrix–vector product is a dot product
//! over contiguous rows. The functions that take a `MatRef` instead
//! ([`mat_vec_accumulate`], [`matmul`]) index it through faer and work on any
//! layout.
//!
//! # Summation order
//!
//! Each kernel documents the order of its sums, because lbmpc reproduces
//! its results bit for bit. Two orders of y += A x are in use and kept
//! apart by name: [`mat_vec_add`] sums each row's dot product first, then
//! adds it (the MPC problem's predictions); [`mat_vec_accumulate`] adds the
//! terms to y one at a time (the plant's simulation). Likewise
//! [`norm2`] scales against overflow and [`norm2_unscaled`] does not (the
//! MPC solver's hot loop).

mod kernels;

pub use kernels::{col_dot, mat_t_vec_add, mat_vec, mat_vec_add, norm2_unscaled, row_dot};

use alloc::borrow::ToOwned;
use alloc::string::ToString;
use alloc::vec::Vec;
use alloc::{format, vec};

use faer::{Mat, MatMut, MatRef};

#[cfg(not(feature = "std"))]
use crate::math::Float as _;

use crate::error::{InputError, Result};

/// Builds a matrix from an array of rows (the TOML layout), checking that all
/// rows have the same length and every entry is finite.
///
/// # Example
/// ```
/// let a = lbmpc_plant::mat_from_rows("A", &[vec![1.0, 2.0], vec![3.0, 4.0]]).unwrap();
/// assert_eq!(a[(1, 0)], 3.0);
/// ```
pub fn mat_from_rows(what: &str, rows: &[Vec<f64>]) -> Result<Mat<f64>> {
    let nrows = rows.len();
    let ncols = rows.first().map_or(0, Vec::len);
    if let Some((i, row)) = rows.iter().enumerate().find(|(_, r)| r.len() != ncols) {
        return Err(InputError::Shape {
            what: format!("{what} row {i}"),
            expected: format!("{ncols} entries (as row 0)"),
            got: format!("{} entries", row.len()),
        });
    }
    let m = Mat::from_fn(nrows, ncols, |i, j| rows[i][j]);
    check_finite_mat(what, m.as_ref())?;
    Ok(m)
}

/// Builds an `nrows × ncols` matrix from a row-major slice (`data[i * ncols
/// + j]` is entry (i, j)), checking the length and that every entry is
/// finite: the way to hand a matrix to the lbmpc crates without depending
/// on faer, e.g. from a `no_std` target.
///
/// # Example
/// ```
/// let a = lbmpc_plant::matrix::mat_from_slice("A", 2, 2, &[1.0, 2.0, 3.0, 4.0]).unwrap();
/// assert_eq!(a[(1, 0)], 3.0);
/// assert!(lbmpc_plant::matrix::mat_from_slice("A", 2, 2, &[1.0, 2.0, 3.0]).is_err());
/// ```
pub fn mat_from_slice(what: &str, nrows: usize, ncols: usize, data: &[f64]) -> Result<Mat<f64>> {
    if data.len() != nrows * ncols {
        return Err(InputError::Shape {
            what: what.to_owned(),
            expected: format!("{nrows}×{ncols} = {} entries, row-major", nrows * ncols),
            got: format!("{} entries", data.len()),
        });
    }
    check_finite_vec(what, data)?;
    Ok(Mat::from_fn(nrows, ncols, |i, j| data[i * ncols + j]))
}

/// The rows of a matrix, the inverse of [`mat_from_rows`].
pub fn mat_to_rows(m: MatRef<'_, f64>) -> Vec<Vec<f64>> {
    (0..m.nrows()).map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect()).collect()
}

/// Errors unless `m` is `nrows × ncols`.
pub fn check_shape(what: &str, m: MatRef<'_, f64>, nrows: usize, ncols: usize) -> Result<()> {
    if m.nrows() != nrows || m.ncols() != ncols {
        return Err(InputError::Shape {
            what: what.to_owned(),
            expected: format!("{nrows}×{ncols}"),
            got: format!("{}×{}", m.nrows(), m.ncols()),
        });
    }
    Ok(())
}

/// Errors unless `v` has length `len`.
pub fn check_len(what: &str, v: &[f64], len: usize) -> Result<()> {
    if v.len() != len {
        return Err(InputError::Length { what: what.to_owned(), expected: len, got: v.len() });
    }
    Ok(())
}

/// Errors on the first non-finite entry of `m`.
pub fn check_finite_mat(what: &str, m: MatRef<'_, f64>) -> Result<()> {
    if let Some(rows) = m.transpose().try_as_col_major() {
        // Row-major (e.g. a view of a `RowMajor`): all finite is the common
        // case, decided row by row; the first bad entry in column order is
        // then searched below, as for any layout.
        if (0..m.nrows()).all(|i| rows.col(i).as_slice().iter().all(|v| v.is_finite())) {
            return Ok(());
        }
    }
    for j in 0..m.ncols() {
        let bad = match col_slice(m, j) {
            Some(col) => col.iter().position(|v| !v.is_finite()),
            None => (0..m.nrows()).position(|i| !m[(i, j)].is_finite()),
        };
        if let Some(i) = bad {
            return Err(InputError::NonFinite { what: what.to_owned(), index: format!("{i},{j}"), value: m[(i, j)] });
        }
    }
    Ok(())
}

/// Errors on the first non-finite entry of `v`.
pub fn check_finite_vec(what: &str, v: &[f64]) -> Result<()> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(InputError::NonFinite { what: what.to_owned(), index: i.to_string(), value: v[i] }),
        None => Ok(()),
    }
}

/// Singular values of `m`, in non-increasing order (empty for an empty matrix).
///
/// The SVD of a finite matrix does not fail in practice; if faer reports
/// non-convergence the values are returned as NaN so callers see it.
pub fn singular_values(m: MatRef<'_, f64>) -> Vec<f64> {
    if m.nrows() == 0 || m.ncols() == 0 {
        return Vec::new();
    }
    m.singular_values().unwrap_or_else(|_| vec![f64::NAN; m.nrows().min(m.ncols())])
}

/// Spectral norm ‖m‖₂ (largest singular value).
pub fn spectral_norm(m: MatRef<'_, f64>) -> f64 {
    singular_values(m).first().copied().unwrap_or(0.0)
}

/// Smallest singular value σ_min(m) among the min(rows, cols) values.
pub fn sigma_min(m: MatRef<'_, f64>) -> f64 {
    singular_values(m).last().copied().unwrap_or(0.0)
}

/// Numerical rank with the pseudo-inverse tolerance of docs/spec.md §3:
/// singular values ≤ max(rows, cols)·ε·σ_max count as zero.
pub fn numerical_rank(m: MatRef<'_, f64>) -> usize {
    let s = singular_values(m);
    let tol = rank_tolerance(m.nrows(), m.ncols(), s.first().copied().unwrap_or(0.0));
    s.iter().filter(|&&v| v > tol).count()
}

/// The rank cut-off max(rows, cols)·ε·σ_max used throughout lbmpc.
pub fn rank_tolerance(nrows: usize, ncols: usize, sigma_max: f64) -> f64 {
    nrows.max(ncols) as f64 * f64::EPSILON * sigma_max
}

/// The largest dimension [`matmul`] multiplies by its own loop; above it
/// faer's blocked kernels are faster than a triple loop.
pub const SMALL_MATMUL_DIM: usize = 16;

/// C = A·B (no allocation). For matrices up to [`SMALL_MATMUL_DIM`] in
/// every dimension each entry is the chain of fused multiply-adds
/// c_ij = fma(a_{i,k−1}, b_{k−1,j}, … fma(a_{i,0}, b_{0,j}, 0)) — the
/// operations, in the order, of faer's small-matrix kernel on a CPU with
/// FMA, so on such a CPU the result is faer's bit for bit (checked by a
/// test), without faer's dispatch, which costs about a thousand
/// instructions per call at 2 × 2 (docs/performance.md, "Small matrix
/// products"). Unlike faer's kernel the result does not depend on the CPU:
/// `mul_add` is correctly rounded everywhere. Larger products go to faer.
///
/// # Panics
/// If the shapes do not match (C m×n, A m×k, B k×n): a bug of the caller,
/// not an input error.
pub fn matmul(mut c: MatMut<'_, f64>, a: MatRef<'_, f64>, b: MatRef<'_, f64>) {
    let (m, k, n) = (a.nrows(), a.ncols(), b.ncols());
    assert!(b.nrows() == k && c.nrows() == m && c.ncols() == n, "matmul: shapes do not match");
    if m.max(k).max(n) > SMALL_MATMUL_DIM {
        faer::linalg::matmul::matmul(c, faer::Accum::Replace, a, b, 1.0, faer::Par::Seq);
        return;
    }
    // Column j of C accumulates Σ_l A[:, l]·B[l, j] with l ascending: for
    // every entry the same chain as the inner-product loop.
    let mut acc = [0.0_f64; SMALL_MATMUL_DIM];
    let acc = &mut acc[..m];
    let a_cols = a.try_as_col_major();
    for j in 0..n {
        acc.fill(0.0);
        for l in 0..k {
            let blj = b[(l, j)];
            match a_cols {
                Some(a) => acc.iter_mut().zip(a.col(l).as_slice()).for_each(|(s, &ail)| *s = ail.mul_add(blj, *s)),
                None => acc.iter_mut().enumerate().for_each(|(i, s)| *s = a[(i, l)].mul_add(blj, *s)),
            }
        }
        match c.as_mut().try_as_col_major_mut() {
            Some(c) => c.col_mut(j).as_slice_mut().copy_from_slice(acc),
            None => acc.iter().enumerate().for_each(|(i, &v)| c[(i, j)] = v),
        }
    }
}

/// Column j of `m` as a slice when `m` is column-major (unit row stride),
/// as every owned faer `Mat` is: the hot copies and products read it
/// without per-entry index checks.
#[inline]
pub(crate) fn col_slice(m: MatRef<'_, f64>, j: usize) -> Option<&[f64]> {
    m.try_as_col_major().map(|c| c.col(j).as_slice())
}

/// y += m·x, the terms added to y one at a time in column order:
/// y_i ← (…((y_i + m_i0 x_0) + m_i1 x_1) …), skipping the columns with
/// x_j = 0 (a zero block, such as the zero disturbance of a noise-free
/// step, costs nothing; a skipped ±0 term can change only the sign of a
/// zero y_i). The
/// plant's simulation steps with it; for y = m·x, fill y with zeros first.
/// Not the order of [`mat_vec_add`] (each row's dot product summed first),
/// so the two give different bits.
pub fn mat_vec_accumulate(m: MatRef<'_, f64>, x: &[f64], y: &mut [f64]) {
    debug_assert_eq!(m.ncols(), x.len());
    debug_assert_eq!(m.nrows(), y.len());
    for (j, &xj) in x.iter().enumerate() {
        if xj != 0.0 {
            for (i, yi) in y.iter_mut().enumerate() {
                *yi += m[(i, j)] * xj;
            }
        }
    }
}

/// Euclidean norm of a slice, robust to overflow of the squares: the
/// squares of x_i / max|x_j| summed left to right, the root scaled back
/// (not the bits of [`norm2_unscaled`]).
#[inline]
pub fn norm2(x: &[f64]) -> f64 {
    let scale = x.iter().fold(0.0_f64, |s, v| s.max(v.abs()));
    if scale == 0.0 || !scale.is_finite() {
        return scale;
    }
    scale * x.iter().map(|v| (v / scale) * (v / scale)).sum::<f64>().sqrt()
}

/// Max-norm ‖x‖∞ of a slice.
pub fn norm_inf(x: &[f64]) -> f64 {
    x.iter().fold(0.0_f64, |s, v| s.max(v.abs()))
}

/// Relative tolerance of the symmetry test of [`check_spd`]: entries are
/// compared to the largest |m_ij|; hand-written configs are symmetric to the
/// last digit, so anything above round-off is a typo.
pub const SYMMETRY_RTOL: f64 = 1e-12;

/// The extreme eigenvalues of a symmetric positive definite matrix, as
/// returned by [`check_spd`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpdEigenvalues {
    /// λ_min > 0.
    pub min: f64,
    /// λ_max ≥ λ_min.
    pub max: f64,
}

/// The one symmetric-positive-definite test of lbmpc: `m` must be square,
/// non-empty and finite, symmetric to [`SYMMETRY_RTOL`] relative to its
/// largest entry, and its smallest eigenvalue (faer's self-adjoint
/// eigenvalues of the symmetrized matrix) must be > 0. Returns the extreme
/// eigenvalues; errors name `what` and the first problem found.
///
/// # Example
/// ```
/// use lbmpc_plant::matrix::check_spd;
/// let r = lbmpc_plant::mat_from_rows("R", &[vec![2.0, 1.0], vec![1.0, 2.0]]).unwrap();
/// let eig = check_spd("R", r.as_ref()).unwrap();
/// assert!((eig.min - 1.0).abs() < 1e-12 && (eig.max - 3.0).abs() < 1e-12);
/// let indefinite = lbmpc_plant::mat_from_rows("R", &[vec![1.0, 2.0], vec![2.0, 1.0]]).unwrap();
/// assert!(check_spd("R", indefinite.as_ref()).is_err());
/// ```
pub fn check_spd(what: &str, m: MatRef<'_, f64>) -> Result<SpdEigenvalues> {
    let dim = m.nrows();
    if dim == 0 || m.ncols() != dim {
        return Err(InputError::Shape {
            what: what.to_owned(),
            expected: "square and non-empty".to_owned(),
            got: format!("{}×{}", m.nrows(), m.ncols()),
        });
    }
    check_finite_mat(what, m)?;
    let scale = (0..dim).flat_map(|i| (0..dim).map(move |j| (i, j))).fold(0.0_f64, |s, (i, j)| s.max(m[(i, j)].abs()));
    for i in 0..dim {
        for j in 0..i {
            if (m[(i, j)] - m[(j, i)]).abs() > SYMMETRY_RTOL * scale {
                return Err(InputError::NotPositiveDefinite {
                    what: what.to_owned(),
                    reason: format!("{what}[{i},{j}] = {} but {what}[{j},{i}] = {}", m[(i, j)], m[(j, i)]),
                });
            }
        }
    }
    let sym = Mat::from_fn(dim, dim, |i, j| 0.5 * (m[(i, j)] + m[(j, i)]));
    let eig = sym.self_adjoint_eigenvalues(faer::Side::Lower).map_err(|e| InputError::NotPositiveDefinite {
        what: what.to_owned(),
        reason: format!("the eigenvalue decomposition failed ({e:?})"),
    })?;
    let (min, max) = (eig[0], eig[dim - 1]);
    if min.is_nan() || min <= 0.0 {
        return Err(InputError::NotPositiveDefinite {
            what: what.to_owned(),
            reason: format!("smallest eigenvalue = {min}"),
        });
    }
    Ok(SpdEigenvalues { min, max })
}

/// A dense matrix stored **row-major** in one `Vec<f64>`: entry (i, j) is
/// `data[i * ncols + j]`, so row i is the contiguous slice
/// `data[i * ncols..(i + 1) * ncols]`.
///
/// This is the one internal layout of the lbmpc crates (the
/// [module docs](self), docs/architecture.md "Conventions"): every flat
/// buffer a hot loop reads is a `RowMajor` or a slice of one, read by the
/// kernels [`mat_vec`], [`mat_vec_add`], …. [`RowMajor::as_mat`]
/// views it as a faer `MatRef` without copying, and
/// [`RowMajor::copy_from_mat`] refreshes it in place (no allocation when the
/// shape is unchanged). It dereferences to the flat row-major slice.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RowMajor {
    nrows: usize,
    ncols: usize,
    data: Vec<f64>,
}

impl RowMajor {
    /// The `nrows × ncols` zero matrix.
    pub fn zeros(nrows: usize, ncols: usize) -> Self {
        Self { nrows, ncols, data: vec![0.0; nrows * ncols] }
    }

    /// A row-major copy of `m`.
    pub fn from_mat(m: MatRef<'_, f64>) -> Self {
        let mut out = Self::zeros(m.nrows(), m.ncols());
        out.copy_from_mat(m);
        out
    }

    /// Overwrites `self` with `m`; allocates only if the number of entries grows.
    pub fn copy_from_mat(&mut self, m: MatRef<'_, f64>) {
        (self.nrows, self.ncols) = (m.nrows(), m.ncols());
        self.data.resize(m.nrows() * m.ncols(), 0.0);
        let ncols = m.ncols();
        for j in 0..ncols {
            match col_slice(m, j) {
                Some(col) => col.iter().enumerate().for_each(|(i, &v)| self.data[i * ncols + j] = v),
                None => (0..m.nrows()).for_each(|i| self.data[i * ncols + j] = m[(i, j)]),
            }
        }
    }

    /// Number of rows.
    pub fn nrows(&self) -> usize {
        self.nrows
    }

    /// Number of columns.
    pub fn ncols(&self) -> usize {
        self.ncols
    }

    /// Row i (contiguous).
    pub fn row(&self, i: usize) -> &[f64] {
        &self.data[i * self.ncols..(i + 1) * self.ncols]
    }

    /// The matrix as a faer view (row stride `ncols`, column stride 1).
    pub fn as_mat(&self) -> MatRef<'_, f64> {
        MatRef::from_row_major_slice(&self.data, self.nrows, self.ncols)
    }

    /// The matrix as a mutable faer view.
    pub fn as_mat_mut(&mut self) -> faer::MatMut<'_, f64> {
        faer::MatMut::from_row_major_slice_mut(&mut self.data, self.nrows, self.ncols)
    }
}

impl core::ops::Deref for RowMajor {
    type Target = [f64];
    fn deref(&self) -> &[f64] {
        &self.data
    }
}

impl core::ops::DerefMut for RowMajor {
    fn deref_mut(&mut self) -> &mut [f64] {
        &mut self.data
    }
}
