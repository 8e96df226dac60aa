//! The small dense kernels on flat **row-major** buffers (the layout of
//! [the module docs](super)): `a` is `rows × cols` with entry (i, j) at
//! `a[i * cols + j]`. They allocate nothing and are `#[inline(always)]`, so
//! a caller that knows the sizes at compile time (the MPC solver's
//! monomorphizations) gets them unrolled with constant trip counts. Each
//! states its summation order: a change of order changes bits, and the
//! results of lbmpc are reproduced bit for bit.

#[cfg(not(feature = "std"))]
use crate::math::Float as _;

/// rowᵀx, summed left to right by `Iterator::sum` (the order of every
/// [`mat_vec`] row).
#[inline(always)]
pub fn row_dot(row: &[f64], x: &[f64]) -> f64 {
    row.iter().zip(x).map(|(r, v)| r * v).sum()
}

/// y = A x: y_i = [`row_dot`] of row i and x.
#[inline(always)]
pub fn mat_vec(a: &[f64], rows: usize, cols: usize, x: &[f64], y: &mut [f64]) {
    let (a, x, y) = (&a[..rows * cols], &x[..cols], &mut y[..rows]);
    for i in 0..rows {
        y[i] = row_dot(&a[i * cols..(i + 1) * cols], x);
    }
}

/// y += A x with each row's dot product summed first: y_i ← y_i +
/// [`row_dot`] of row i and x (the order of the MPC problem's predictions;
/// the plant's simulation adds term by term, see
/// [`mat_vec_accumulate`](super::mat_vec_accumulate)).
#[inline(always)]
pub fn mat_vec_add(a: &[f64], rows: usize, cols: usize, x: &[f64], y: &mut [f64]) {
    let (a, x, y) = (&a[..rows * cols], &x[..cols], &mut y[..rows]);
    for i in 0..rows {
        y[i] += row_dot(&a[i * cols..(i + 1) * cols], x);
    }
}

/// y += Aᵀ x for the `rows × cols` A (x has `rows` entries, y has `cols`):
/// y_j = (…((y_j + a_0j x_0) + a_1j x_1) …), each entry [`col_dot`].
#[inline(always)]
pub fn mat_t_vec_add(a: &[f64], rows: usize, cols: usize, x: &[f64], y: &mut [f64]) {
    let (a, x, y) = (&a[..rows * cols], &x[..rows], &mut y[..cols]);
    for (j, yj) in y.iter_mut().enumerate() {
        *yj = col_dot(a, cols, j, x, *yj);
    }
}

/// `init` + (column j of the `x.len() × cols` A)ᵀx, summed in order as
/// [`mat_t_vec_add`] sums y_j: (…((init + a_0j x_0) + a_1j x_1) …).
///
/// With it (and [`row_dot`]) a caller computes in registers what a chain of
/// the kernels above computes through an output buffer, with the same
/// operations in the same order: in the MPC solver's serial Riccati and
/// adjoint recursions a store followed by a wider load of the same bytes (a
/// vector copy of entries just stored one by one) cannot be forwarded and
/// stalls.
#[inline(always)]
pub fn col_dot(a: &[f64], cols: usize, j: usize, x: &[f64], init: f64) -> f64 {
    let mut s = init;
    for (i, xi) in x.iter().enumerate() {
        s += a[i * cols + j] * xi;
    }
    s
}

/// Euclidean norm √(Σ x_i²), the squares summed left to right, without
/// [`norm2`](super::norm2)'s scaling: one pass and no division, for a hot
/// loop whose vectors are finite and ≤ 1e150 in size (larger ones overflow
/// the squares to +∞).
#[inline(always)]
pub fn norm2_unscaled(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // exactly representable results, compared exactly
mod tests {
    use super::*;

    #[test]
    fn kernels_agree_with_their_definitions() {
        let a = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]; // 2×3, row-major
        let mut y = [0.0; 2];
        mat_vec(&a, 2, 3, &[1.0, 0.0, -1.0], &mut y);
        assert_eq!(y, [-2.0, -2.0]);
        mat_vec_add(&a, 2, 3, &[1.0, 1.0, 1.0], &mut y);
        assert_eq!(y, [4.0, 13.0]);
        let mut z = [1.0, 1.0, 1.0];
        mat_t_vec_add(&a, 2, 3, &[1.0, -1.0], &mut z);
        assert_eq!(z, [-2.0, -2.0, -2.0]);
        assert_eq!(col_dot(&a, 3, 1, &[2.0, 1.0], 0.5), 9.5);
        assert_eq!(row_dot(&a[3..], &[1.0, 1.0, 1.0]), 15.0);
        assert_eq!(norm2_unscaled(&[3.0, 4.0]), 5.0);
    }

    #[test]
    fn the_two_orders_of_y_plus_a_x_differ_as_documented() {
        // y + (a₀x₀ + a₁x₁) against (y + a₀x₀) + a₁x₁ with y = 1, a₀x₀ = 2⁻⁵³,
        // a₁x₁ = 2⁻⁵³: the dot first keeps 2⁻⁵², term by term rounds it away.
        let e = f64::EPSILON / 2.0;
        let (a, x) = ([e, e], [1.0, 1.0]);
        let mut dot_first = [1.0];
        mat_vec_add(&a, 1, 2, &x, &mut dot_first);
        let mut termwise = [1.0];
        super::super::mat_vec_accumulate(faer::MatRef::from_row_major_slice(&a, 1, 2), &x, &mut termwise);
        assert_eq!(dot_first, [1.0 + 2.0 * e]);
        assert_eq!(termwise, [1.0]);
    }
}
