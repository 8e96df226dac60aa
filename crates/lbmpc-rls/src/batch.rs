//! The batch formula of eq. `RLS`, computed directly (the reference for the
//! recursive estimator).

use alloc::format;

use faer::{Mat, MatRef, Side, linalg::solvers::Solve};

use lbmpc_plant::InputError;
use lbmpc_plant::matrix::check_finite_mat;

use crate::error::{Result, RlsError};
use crate::settings::check_psi;

/// θ̂ = (Σ x_s z_{s−1}ᵀ)(Σ z_{s−1} z_{s−1}ᵀ + ψI)⁻¹ = Xᵀ Z (Zᵀ Z + ψI)⁻¹
/// from the data matrices: row s of `z` (T×d) is z_sᵀ = [x_s; u_s]ᵀ and row s
/// of `x_next` (T×n) is the matching target x_{s+1}ᵀ. Returns the n×d
/// estimate (zero for T = 0: the regularizer pulls toward 0).
///
/// Solved by faer's Cholesky factorization of Zᵀ Z + ψI, independently of
/// the recursion in [`Rls`](crate::Rls). Errors on non-finite data, ψ ≤ 0,
/// mismatched row counts, and (only for ψ negligible against the data) a
/// Gram matrix that is not numerically positive definite.
///
/// # Example
/// ```
/// use faer::Mat;
/// // One sample z = [1, 0], x_next = 2: θ̂ = x zᵀ / (ψ + |z|²) = [2/1.1, 0].
/// let z = Mat::from_fn(1, 2, |_, j| if j == 0 { 1.0 } else { 0.0 });
/// let x = Mat::from_fn(1, 1, |_, _| 2.0);
/// let theta = lbmpc_rls::batch_estimate(z.as_ref(), x.as_ref(), 0.1)?;
/// assert!((theta[(0, 0)] - 2.0 / 1.1).abs() < 1e-15);
/// # Ok::<(), lbmpc_rls::RlsError>(())
/// ```
pub fn batch_estimate(z: MatRef<'_, f64>, x_next: MatRef<'_, f64>, psi: f64) -> Result<Mat<f64>> {
    check_psi(psi)?;
    if x_next.nrows() != z.nrows() {
        return Err(RlsError::Input(InputError::Shape {
            what: "x_next".into(),
            expected: format!("{}×n (one row per row of z)", z.nrows()),
            got: format!("{}×{}", x_next.nrows(), x_next.ncols()),
        }));
    }
    check_finite_mat("z", z)?;
    check_finite_mat("x_next", x_next)?;
    let mut gram = z.transpose() * z;
    for i in 0..gram.nrows() {
        gram[(i, i)] += psi;
    }
    let sxz = x_next.transpose() * z;
    let llt = gram.llt(Side::Lower).map_err(|_| RlsError::NotPositiveDefinite { psi })?;
    let theta = llt.rsolve(sxz.as_ref());
    check_finite_mat("theta", theta.as_ref())?;
    Ok(theta)
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // tests compare exactly representable results exactly
mod tests {
    use faer::Mat;

    use crate::{RlsError, batch_estimate};

    #[test]
    fn no_data_gives_zero() {
        let theta = batch_estimate(Mat::zeros(0, 3).as_ref(), Mat::zeros(0, 2).as_ref(), 1.0).unwrap();
        assert_eq!((theta.nrows(), theta.ncols()), (2, 3));
        assert!((0..3).all(|j| (0..2).all(|i| theta[(i, j)] == 0.0)));
    }

    #[test]
    fn two_samples_by_hand() {
        // z rows [1, 0] and [0, 2], x = [3, 4]: Zᵀ Z + ψI = diag(1 + ψ, 4 + ψ),
        // Xᵀ Z = [3, 8], so θ̂ = [3/(1 + ψ), 8/(4 + ψ)].
        let z = Mat::from_fn(2, 2, |t, j| [[1.0, 0.0], [0.0, 2.0]][t][j]);
        let x = Mat::from_fn(2, 1, |t, _| [3.0, 4.0][t]);
        let theta = batch_estimate(z.as_ref(), x.as_ref(), 0.5).unwrap();
        assert!((theta[(0, 0)] - 2.0).abs() < 1e-15);
        assert!((theta[(0, 1)] - 8.0 / 4.5).abs() < 1e-15);
    }

    #[test]
    fn bad_input_is_an_error_naming_it() {
        let z = Mat::<f64>::zeros(3, 2);
        let x = Mat::<f64>::zeros(3, 1);
        let err = batch_estimate(z.as_ref(), x.as_ref(), 0.0).unwrap_err();
        assert_eq!(err.to_string(), "psi = 0 is invalid: must be finite and > 0");
        let err = batch_estimate(z.as_ref(), Mat::zeros(2, 1).as_ref(), 1.0).unwrap_err();
        assert_eq!(err.to_string(), "x_next has shape 2×1, expected 3×n (one row per row of z)");
        let mut z_nan = z.clone();
        z_nan[(2, 1)] = f64::NAN;
        let err = batch_estimate(z_nan.as_ref(), x.as_ref(), 1.0).unwrap_err();
        assert_eq!(err.to_string(), "z[2,1] = NaN is not finite");
        let z_one = Mat::from_fn(1, 2, |_, _| 1.0);
        let err = batch_estimate(z_one.as_ref(), Mat::zeros(1, 1).as_ref(), 1e-20).unwrap_err();
        assert_eq!(err, RlsError::NotPositiveDefinite { psi: 1e-20 });
    }
}
