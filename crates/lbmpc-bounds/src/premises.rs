//! The premises of the theorems for a plant (A, B) and κ, as `lbmpc bounds
//! --json` reports them under `premises`: Assumption 2 (‖A‖₂ ≤ 1 and rank
//! R_κ(A,B) = n) and the facts that say how far a system is from it.
//!
//! A is *contractive in some coordinates* when a P ≻ 0 with AᵀPA ⪯ P exists,
//! i.e. ‖P^{1/2} A P^{−1/2}‖₂ ≤ 1: exactly when ρ(A) < 1, or ρ(A) = 1 and
//! every eigenvalue on the unit circle is semisimple (its algebraic and
//! geometric multiplicities agree). The decision is made from the
//! spectrum; [`Premises::contraction_norm`] is the smallest
//! ‖P^{1/2} A P^{−1/2}‖₂ over the candidates P = I, the eigenbasis
//! P = Re(V^{−H} V^{−1}) (A = V Λ V^{−1}, when V is well conditioned: the
//! norm is then ρ(A) up to round-off) and the Stein solutions
//! P_γ = I + (A/γ)ᵀ P_γ (A/γ) for γ ∈ ρ(A)·(1 + 10^{−j}), j = 1…6
//! (‖P_γ^{1/2} A P_γ^{−1/2}‖₂ < γ). It is an upper bound on the infimum
//! (= ρ(A)), found by this heuristic, not the infimum itself.
//!
//! Such a P is a change of coordinates z = P^{1/2} x, and it needs A. The
//! learner does not know A, so the theorems' guarantee, stated in the
//! plant's own coordinates, does not transfer: see docs/spec.md §6.

use faer::{Mat, MatRef, Side, c64};
use lbmpc_plant::matrix::{check_finite_mat, check_shape, spectral_norm};
use lbmpc_plant::{Assumption2Report, assumption2, reachability_index};
use serde::Serialize;

use crate::error::Result;
use crate::report::TheoremReport;

/// |λ| within this of 1 counts as on the unit circle, and eigenvalues
/// within this of each other as one (a ZOH of an integrator gives 1 to
/// round-off; a Jordan block of size k splits its eigenvalue by ~ε^{1/k},
/// which this groups for k ≤ 2 on well-scaled matrices).
pub const UNIT_CIRCLE_TOL: f64 = 1e-7;
/// Singular values of A − λI at most this times max(1, ‖A‖₂) count as zero
/// when the geometric multiplicity of a unit-circle eigenvalue is counted.
pub const EIGEN_RANK_RTOL: f64 = 1e-7;
/// A candidate P must beat the best so far by this relative margin.
const CANDIDATE_RTOL: f64 = 1e-12;
/// The eigenbasis candidate is used only when cond(V) is at most this.
const MAX_EIGENBASIS_COND: f64 = 1e8;
/// Doubling steps of the Stein iteration (P_{k+1} = P_k + M_kᵀ P_k M_k,
/// M_{k+1} = M_k²): 2^64 terms of the series, more than γ/ρ = 1 + 10⁻⁶ needs.
const STEIN_DOUBLINGS: usize = 64;

/// The candidate P that gave [`Premises::contraction_norm`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ContractionCertificate {
    /// P = I: ‖A‖₂ itself.
    Identity,
    /// P = Re(V^{−H} V^{−1}) from the eigenvectors of A.
    Eigenbasis,
    /// A solution of the Stein equation P = I + (A/γ)ᵀ P (A/γ).
    Stein,
}

/// What the theorems assume of (A, B, κ), and how far from it the plant is.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Premises {
    /// ‖A‖₂ (Assumption 2 asks ≤ 1).
    pub a_norm: f64,
    /// ρ(A), the largest |λ| of A.
    pub spectral_radius: f64,
    /// Eigenvalues of A with |λ| within [`UNIT_CIRCLE_TOL`] of 1.
    pub unit_circle_eigenvalues: usize,
    /// Every unit-circle eigenvalue is semisimple (true when there is none).
    pub unit_circle_semisimple: bool,
    /// A P ≻ 0 with AᵀPA ⪯ P exists: ρ(A) < 1, or ρ(A) = 1 with semisimple
    /// unit-circle eigenvalues.
    pub contractive_in_some_coordinates: bool,
    /// The smallest ‖P^{1/2} A P^{−1/2}‖₂ found (module docs).
    pub contraction_norm: f64,
    /// Which candidate P gave it.
    pub contraction_certificate: ContractionCertificate,
    /// Whether (A, B) is controllable (rank R_κ(A,B) = n for some κ ≤ n).
    pub controllable: bool,
    /// The smallest such κ (`null` if not controllable).
    pub reachability_index: Option<usize>,
    /// The κ of the controller.
    pub kappa: usize,
    /// The numerical rank of R_κ(A,B) at that κ.
    pub rank_r_kappa: usize,
    /// Assumption 2 holds at that κ.
    pub assumption2: bool,
}

/// The JSON of `lbmpc bounds --json`: every key of the [`TheoremReport`]
/// as it was, then `premises`. (The report itself, which sweeps and
/// regions store per point, does not carry the premises, so their files
/// keep their bytes.)
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoundsJson<'a> {
    /// The theorem constants, flattened into the top level.
    #[serde(flatten)]
    pub report: &'a TheoremReport,
    /// The premises of the report's (A, B, κ).
    pub premises: Premises,
}

/// The premises of (A, B) at κ.
///
/// # Example
/// ```
/// use lbmpc_bounds::premises;
/// use lbmpc_plant::mat_from_rows;
/// // Stable but not contractive in the given coordinates: ‖A‖₂ ≈ 2.06 > 1 > ρ(A) = 0.5.
/// let a = mat_from_rows("A", &[vec![0.5, 2.0], vec![0.0, 0.5]]).unwrap();
/// let b = mat_from_rows("B", &[vec![0.0], vec![1.0]]).unwrap();
/// let p = premises(a.as_ref(), b.as_ref(), 2).unwrap();
/// assert!(!p.assumption2 && p.contractive_in_some_coordinates);
/// assert!((p.spectral_radius - 0.5).abs() < 1e-12 && p.contraction_norm < 1.0);
/// ```
pub fn premises(a: MatRef<'_, f64>, b: MatRef<'_, f64>, kappa: usize) -> Result<Premises> {
    let n = a.nrows();
    check_shape("A", a, n, n)?;
    check_finite_mat("A", a)?;
    let a2: Assumption2Report = assumption2(a, b, kappa)?;
    let index = reachability_index(a, b)?;
    let eig = a.eigen().ok();
    let lambdas: Vec<c64> = match &eig {
        Some(e) => (0..n).map(|i| e.S()[i]).collect(),
        None => Vec::new(),
    };
    let rho = lambdas.iter().map(|l| l.norm()).fold(0.0, f64::max);
    let (on_circle, semisimple) = unit_circle(a, &lambdas);
    let contractive = rho < 1.0 - UNIT_CIRCLE_TOL || (rho <= 1.0 + UNIT_CIRCLE_TOL && semisimple);

    let mut best = (spectral_norm(a), ContractionCertificate::Identity);
    // A candidate replaces the best only when it is better beyond round-off,
    // so an orthogonal A keeps P = I rather than a Stein P ∝ I.
    let mut consider = |value: Option<f64>, how| {
        if let Some(v) = value.filter(|v| v.is_finite() && *v < best.0 * (1.0 - CANDIDATE_RTOL)) {
            best = (v, how);
        }
    };
    if let Some(e) = &eig {
        consider(eigenbasis_p(e.U()).and_then(|p| weighted_norm(a, p.as_ref())), ContractionCertificate::Eigenbasis);
    }
    if rho > 0.0 {
        for j in 1..=6 {
            let gamma = rho * (1.0 + 10f64.powi(-j));
            consider(stein_p(a, gamma).and_then(|p| weighted_norm(a, p.as_ref())), ContractionCertificate::Stein);
        }
    }
    Ok(Premises {
        a_norm: a2.a_norm,
        spectral_radius: rho,
        unit_circle_eigenvalues: on_circle,
        unit_circle_semisimple: semisimple,
        contractive_in_some_coordinates: contractive,
        contraction_norm: best.0,
        contraction_certificate: best.1,
        controllable: index.is_some(),
        reachability_index: index,
        kappa,
        rank_r_kappa: a2.rank,
        assumption2: a2.holds,
    })
}

/// How many eigenvalues lie on the unit circle, and whether each distinct
/// one among them has n − rank(A − λI) equal to its multiplicity.
fn unit_circle(a: MatRef<'_, f64>, lambdas: &[c64]) -> (usize, bool) {
    let n = a.nrows();
    let on: Vec<c64> = lambdas.iter().copied().filter(|l| (l.norm() - 1.0).abs() <= UNIT_CIRCLE_TOL).collect();
    let scale = spectral_norm(a).max(1.0);
    let mut semisimple = true;
    let mut done: Vec<c64> = Vec::new();
    for &l in &on {
        if done.iter().any(|d| (*d - l).norm() <= UNIT_CIRCLE_TOL) {
            continue;
        }
        done.push(l);
        let algebraic = on.iter().filter(|m| (**m - l).norm() <= UNIT_CIRCLE_TOL).count();
        let shifted = Mat::<c64>::from_fn(n, n, |i, j| {
            let v = c64::new(a[(i, j)], 0.0);
            if i == j { v - l } else { v }
        });
        let geometric = match shifted.singular_values() {
            Ok(s) => s.iter().filter(|&&v| v <= EIGEN_RANK_RTOL * scale).count(),
            Err(_) => 0,
        };
        semisimple &= geometric >= algebraic;
    }
    (on.len(), semisimple)
}

/// P = Re(V^{−H} V^{−1}) when V is invertible and well conditioned.
fn eigenbasis_p(v: MatRef<'_, c64>) -> Option<Mat<f64>> {
    let n = v.nrows();
    let s = v.singular_values().ok()?;
    let (max, min) = (s.first().copied()?, s.last().copied()?);
    if !(min > 0.0 && max / min <= MAX_EIGENBASIS_COND) {
        return None;
    }
    // V^{−1} = Σ⁻¹-weighted SVD would do; the LU solve of V X = I is enough here.
    let inv = faer::linalg::solvers::DenseSolveCore::inverse(&v.partial_piv_lu());
    let p = inv.adjoint() * &inv;
    Some(Mat::from_fn(n, n, |i, j| 0.5 * (p[(i, j)].re + p[(j, i)].re)))
}

/// The Stein solution P = Σ_k (Aᵀ/γ)^k (A/γ)^k by doubling; `None` if it
/// does not settle or overflows (γ ≤ ρ(A)).
fn stein_p(a: MatRef<'_, f64>, gamma: f64) -> Option<Mat<f64>> {
    let n = a.nrows();
    let mut m = Mat::from_fn(n, n, |i, j| a[(i, j)] / gamma);
    let mut p = Mat::<f64>::identity(n, n);
    for _ in 0..STEIN_DOUBLINGS {
        let add = m.transpose() * &p * &m;
        p += &add;
        m = &m * &m;
        if !p.norm_max().is_finite() {
            return None;
        }
        if add.norm_max() <= f64::EPSILON * p.norm_max() {
            return Some(p);
        }
    }
    None
}

/// ‖P^{1/2} A P^{−1/2}‖₂ = ‖Lᵀ A L^{−ᵀ}‖₂ for P = L Lᵀ (the two differ by an
/// orthogonal factor); `None` if P is not numerically positive definite.
fn weighted_norm(a: MatRef<'_, f64>, p: MatRef<'_, f64>) -> Option<f64> {
    let n = a.nrows();
    let llt = p.llt(Side::Lower).ok()?;
    let l = llt.L();
    // X = Lᵀ A, then Y = X L^{−ᵀ}, i.e. L Yᵀ = Xᵀ.
    let x = l.transpose() * a;
    let mut yt = x.transpose().to_owned();
    faer::linalg::triangular_solve::solve_lower_triangular_in_place(l, yt.as_mut(), faer::Par::Seq);
    let y = yt.transpose().to_owned();
    let value = spectral_norm(y.as_ref());
    let _ = n;
    value.is_finite().then_some(value)
}
