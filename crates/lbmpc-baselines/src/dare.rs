//! The discrete algebraic Riccati equation of infinite-horizon LQR,
//!
//! ```text
//! P = AᵀPA − AᵀPB (R + BᵀPB)⁻¹ BᵀPA + Q,   K = (R + BᵀPB)⁻¹ BᵀPA,   u = −Kx,
//! ```
//!
//! solved by the structure-preserving doubling algorithm (SDA; Chu, Fan and
//! Lin, 2005): with A₀ = A, G₀ = BR⁻¹Bᵀ, H₀ = Q,
//!
//! ```text
//! W_k = I + G_k H_k,
//! A_{k+1} = A_k W_k⁻¹ A_k,   G_{k+1} = G_k + A_k W_k⁻¹ G_k A_kᵀ,   H_{k+1} = H_k + A_kᵀ H_k W_k⁻¹ A_k,
//! ```
//!
//! H_k is the Riccati iterate of horizon 2^k, so H_k → P quadratically when
//! (A, B) is stabilizable and (A, Q^{1/2}) detectable. The answer is
//! accepted only if it is finite, its relative residual is below
//! [`RESIDUAL_TOL`] and A − BK is Schur stable (spectral radius below
//! 1 − [`SCHUR_MARGIN`]); otherwise the solver refuses with
//! [`DareError::NotStabilizable`]. For an unstabilizable pair H_k grows
//! without bound (like 2^k for a mode on the unit circle, doubly
//! exponentially outside it), which is what the refusal reports.

use faer::linalg::solvers::Solve;
use faer::{Mat, MatRef, Side};
use lbmpc_plant::InputError;

use crate::error::DareError;

/// Doublings before giving up; each doubles the horizon, so 64 cover any
/// closed-loop spectral radius ρ with ρ^{2^64} below round-off.
pub const MAX_DOUBLINGS: usize = 64;

/// Stop when successive iterates differ by this (relative, Frobenius): the
/// iteration converges quadratically, so the next iterate is at round-off.
const STEP_TOL: f64 = 1e-13;

/// The largest accepted relative residual
/// ‖AᵀPA − P − AᵀPBK + Q‖_F / (‖AᵀPA‖_F + ‖P‖_F + ‖Q‖_F).
pub const RESIDUAL_TOL: f64 = 1e-9;

/// A − BK counts as Schur stable if its spectral radius is below 1 − this.
pub const SCHUR_MARGIN: f64 = 1e-10;

/// The stabilizing solution of the DARE.
#[derive(Debug, Clone)]
pub struct DareSolution {
    /// P (n×n, symmetric positive semi-definite).
    pub p: Mat<f64>,
    /// The LQR gain K = (R + BᵀPB)⁻¹BᵀPA (m×n); the control law is u = −Kx.
    pub k: Mat<f64>,
    /// Doublings used.
    pub iterations: usize,
    /// The relative residual of P (see [`RESIDUAL_TOL`]).
    pub residual: f64,
    /// The spectral radius of A − BK (< 1).
    pub closed_loop_radius: f64,
}

fn fro(m: MatRef<'_, f64>) -> f64 {
    m.norm_l2()
}

fn check_shape(what: &'static str, m: MatRef<'_, f64>, rows: usize, cols: usize) -> Result<(), DareError> {
    if m.nrows() != rows || m.ncols() != cols {
        return Err(InputError::shape(what, format!("{rows}×{cols}"), format!("{}×{}", m.nrows(), m.ncols())).into());
    }
    for j in 0..cols {
        for i in 0..rows {
            if !m[(i, j)].is_finite() {
                return Err(DareError::Matrix {
                    what,
                    reason: format!("entry ({i},{j}) = {} is not finite", m[(i, j)]),
                });
            }
        }
    }
    Ok(())
}

fn check_symmetric(what: &'static str, m: MatRef<'_, f64>) -> Result<(), DareError> {
    let scale = fro(m).max(f64::MIN_POSITIVE);
    for j in 0..m.ncols() {
        for i in 0..j {
            if (m[(i, j)] - m[(j, i)]).abs() > 1e-12 * scale {
                return Err(DareError::Matrix { what, reason: format!("is not symmetric at ({i},{j})") });
            }
        }
    }
    Ok(())
}

fn symmetrize(m: &mut Mat<f64>) {
    for j in 0..m.ncols() {
        for i in 0..j {
            let s = 0.5 * (m[(i, j)] + m[(j, i)]);
            m[(i, j)] = s;
            m[(j, i)] = s;
        }
    }
}

fn all_finite(m: MatRef<'_, f64>) -> bool {
    (0..m.ncols()).all(|j| (0..m.nrows()).all(|i| m[(i, j)].is_finite()))
}

/// Solves the DARE for (A, B) with weights Q (n×n, symmetric positive
/// semi-definite) and R (m×m, symmetric positive definite).
///
/// Errors: shapes, non-finite entries or non-symmetric/indefinite weights
/// ([`DareError::Input`], [`DareError::Matrix`]); no stabilizing solution
/// ([`DareError::NotStabilizable`]).
///
/// # Example
/// ```
/// use faer::Mat;
/// // Scalar x⁺ = a x + b u with q = r = 1: P solves b²P² − (a² − 1 + b²)P − 1 = 0 (q = r = 1).
/// let (a, b) = (1.2, 0.5);
/// let m = |v: f64| Mat::from_fn(1, 1, |_, _| v);
/// let sol = lbmpc_baselines::solve_dare(m(a).as_ref(), m(b).as_ref(), m(1.0).as_ref(), m(1.0).as_ref())?;
/// let s = a * a - 1.0 + b * b;
/// let p = (s + (s * s + 4.0 * b * b).sqrt()) / (2.0 * b * b);
/// assert!((sol.p[(0, 0)] - p).abs() < 1e-12 * p);
/// assert!(sol.closed_loop_radius < 1.0);
/// # Ok::<(), lbmpc_baselines::DareError>(())
/// ```
pub fn solve_dare(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
) -> Result<DareSolution, DareError> {
    let n = a.nrows();
    if n == 0 {
        return Err(InputError::shape("A", "n×n with n ≥ 1", "0×0").into());
    }
    check_shape("A", a, n, n)?;
    let m = b.ncols();
    if m == 0 {
        return Err(InputError::shape("B", format!("{n}×m with m ≥ 1"), format!("{n}×0")).into());
    }
    check_shape("B", b, n, m)?;
    check_shape("Q", q, n, n)?;
    check_shape("R", r, m, m)?;
    check_symmetric("Q", q)?;
    check_symmetric("R", r)?;
    if q.self_adjoint_eigenvalues(Side::Lower)
        .ok()
        .and_then(|ev| ev.first().copied())
        .is_none_or(|l| l < -1e-12 * fro(q))
    {
        return Err(DareError::Matrix { what: "Q", reason: "must be positive semi-definite".into() });
    }
    let r_llt =
        r.llt(Side::Lower).map_err(|_| DareError::Matrix { what: "R", reason: "must be positive definite".into() })?;

    let (h, iterations) = doubling(a, b, q, r_llt.solve(b.transpose()))?;
    finish(a, b, q, r, h, iterations)
}

/// The SDA iteration from G₀ = B R⁻¹Bᵀ (given R⁻¹Bᵀ); returns H_k ≈ P.
fn doubling(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    r_inv_bt: Mat<f64>,
) -> Result<(Mat<f64>, usize), DareError> {
    let n = a.nrows();
    let mut ak = a.to_owned();
    let mut g = b * &r_inv_bt;
    symmetrize(&mut g);
    let mut h = q.to_owned();
    let identity = Mat::<f64>::identity(n, n);
    for k in 1..=MAX_DOUBLINGS {
        let w = &identity + &g * &h;
        let lu = w.partial_piv_lu();
        let w_inv_a = lu.solve(&ak);
        let w_inv_g = lu.solve(&g);
        let h_next = &h + ak.transpose() * &h * &w_inv_a;
        let mut g_next = &g + &ak * &w_inv_g * ak.transpose();
        let mut h_next = h_next;
        symmetrize(&mut h_next);
        symmetrize(&mut g_next);
        ak = &ak * &w_inv_a;
        if !all_finite(h_next.as_ref()) || !all_finite(g_next.as_ref()) || !all_finite(ak.as_ref()) {
            return Err(DareError::NotStabilizable {
                reason: format!("the doubling iteration diverged after {k} doublings (‖P_k‖ → ∞)"),
            });
        }
        let step = fro((&h_next - &h).as_ref());
        let size = fro(h_next.as_ref());
        h = h_next;
        g = g_next;
        if step <= STEP_TOL * size {
            return Ok((h, k));
        }
    }
    Err(DareError::NotStabilizable {
        reason: format!(
            "the doubling iteration did not converge in {MAX_DOUBLINGS} doublings (‖P_k‖_F = {:.3e}): \
             (A, B) has an uncontrollable mode with |λ| ≥ 1",
            fro(h.as_ref())
        ),
    })
}

/// The gain, the residual and the closed-loop check of a converged P.
fn finish(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
    p: Mat<f64>,
    iterations: usize,
) -> Result<DareSolution, DareError> {
    let pb = &p * b;
    let s = r + b.transpose() * &pb;
    let k = s.partial_piv_lu().solve(pb.transpose() * a);
    let atpa = a.transpose() * &p * a;
    let res = &atpa - &p - a.transpose() * &pb * &k + q;
    let residual = fro(res.as_ref()) / (fro(atpa.as_ref()) + fro(p.as_ref()) + fro(q)).max(f64::MIN_POSITIVE);
    // (A NaN residual fails too.)
    if residual.is_nan() || residual > RESIDUAL_TOL {
        return Err(DareError::NotStabilizable {
            reason: format!("the doubling limit has relative residual {residual:.3e} > {RESIDUAL_TOL:e}"),
        });
    }
    let closed = a - b * &k;
    let radius = spectral_radius(closed.as_ref());
    if radius.is_nan() || radius >= 1.0 - SCHUR_MARGIN {
        return Err(DareError::NotStabilizable {
            reason: format!("the Riccati solution leaves A − BK with spectral radius {radius:.6} ≥ 1"),
        });
    }
    Ok(DareSolution { p, k, iterations, residual, closed_loop_radius: radius })
}

/// max |λ_i(M)| (NaN if the eigenvalue iteration fails).
pub fn spectral_radius(m: MatRef<'_, f64>) -> f64 {
    match m.eigenvalues() {
        Ok(ev) => ev.iter().fold(0.0_f64, |acc, l| acc.max(l.re.hypot(l.im))),
        Err(_) => f64::NAN,
    }
}
