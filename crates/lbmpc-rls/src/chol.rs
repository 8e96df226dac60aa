//! A small allocation-free Cholesky factorization for the (n+m)×(n+m)
//! regularized Gram matrix (column-major `d×d` slices).
//!
//! faer's `llt` allocates its output; the periodic refactorization inside
//! [`Rls::update`](crate::Rls::update) must not, and d is tiny (≤ ~20), where
//! a textbook loop is as fast as anything.

/// Overwrites the lower triangle of the symmetric matrix A held in `l`
/// (column-major d×d) with its Cholesky factor L, A = L Lᵀ. The strict upper
/// triangle is neither read nor written. Returns `false` if a pivot is not
/// positive and finite, i.e. A is not numerically positive definite; `l` is
/// then garbage.
pub(crate) fn factor_in_place(l: &mut [f64], d: usize) -> bool {
    debug_assert_eq!(l.len(), d * d);
    for j in 0..d {
        let mut pivot = l[j * d + j];
        for k in 0..j {
            pivot -= l[k * d + j] * l[k * d + j];
        }
        if !(pivot.is_finite() && pivot > 0.0) {
            return false;
        }
        let ljj = sqrt(pivot);
        l[j * d + j] = ljj;
        for i in j + 1..d {
            let mut s = l[j * d + i];
            for k in 0..j {
                s -= l[k * d + i] * l[k * d + j];
            }
            l[j * d + i] = s / ljj;
        }
    }
    true
}

/// Solves A y = b in place (`y` holds b on entry) given the factor of
/// [`factor_in_place`].
pub(crate) fn solve_in_place(l: &[f64], d: usize, y: &mut [f64]) {
    debug_assert_eq!(y.len(), d);
    // L w = b.
    for j in 0..d {
        let wj = y[j] / l[j * d + j];
        y[j] = wj;
        for i in j + 1..d {
            y[i] -= l[j * d + i] * wj;
        }
    }
    // Lᵀ y = w.
    for j in (0..d).rev() {
        let mut s = y[j];
        for i in j + 1..d {
            s -= l[j * d + i] * y[i];
        }
        y[j] = s / l[j * d + j];
    }
}

/// √x: std's in std builds, libm's (also correctly rounded, so identical)
/// without `std`. This crate depends on no other lbmpc crate, so it does
/// not use `lbmpc_plant::math`.
#[cfg(feature = "std")]
#[inline(always)]
fn sqrt(x: f64) -> f64 {
    x.sqrt()
}

#[cfg(not(feature = "std"))]
#[inline(always)]
fn sqrt(x: f64) -> f64 {
    libm::sqrt(x)
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // tests compare exactly representable results exactly
mod tests {
    use super::*;

    #[test]
    fn factor_and_solve_a_known_spd_system() {
        // A = [[4, 2, 0], [2, 5, 1], [0, 1, 3]] (column-major = row-major, symmetric).
        let mut l = [4.0, 2.0, 0.0, 2.0, 5.0, 1.0, 0.0, 1.0, 3.0];
        assert!(factor_in_place(&mut l, 3));
        assert!((l[0] - 2.0).abs() < 1e-15);
        assert!((l[1] - 1.0).abs() < 1e-15);
        assert!((l[4] - 2.0).abs() < 1e-15);
        // A x = b with x = [1, -2, 3]: b = [0, -5, 7].
        let mut y = [0.0, -5.0, 7.0];
        solve_in_place(&l, 3, &mut y);
        for (yi, xi) in y.iter().zip([1.0, -2.0, 3.0]) {
            assert!((yi - xi).abs() < 1e-14, "{yi} vs {xi}");
        }
    }

    #[test]
    fn factor_rejects_indefinite_and_non_finite() {
        assert!(!factor_in_place(&mut [1.0, 2.0, 2.0, 1.0], 2));
        assert!(!factor_in_place(&mut [f64::NAN, 0.0, 0.0, 1.0], 2));
        assert!(!factor_in_place(&mut [0.0, 0.0, 0.0, 1.0], 2));
    }
}
