//! κ-step lifting (docs/spec.md §1) and the controllability facts of Assumption 2.
//!
//! With ū_τ = [u_{τκ}; …; u_{τκ+κ−1}] and w̄_τ stacked the same way,
//!
//! ```text
//! x̄_{τ+1} = A^κ x̄_τ + R_κ(A,B) ū_τ + R_κ(A,I) w̄_τ,
//! R_κ(A,B) = [A^{κ−1}B, …, AB, B],   R_κ(A,I) = [A^{κ−1}, …, A, I].
//! ```
//!
//! The block order is the dynamics-consistent one (docs/spec.md §7: the paper's
//! notation section prints the reverse order, which does not match ū).

use alloc::format;

use faer::{Mat, MatRef};

use crate::error::{PlantError, Result};
use crate::matrix::{
    check_finite_mat, check_shape, mat_vec_add, numerical_rank, rank_tolerance, sigma_min, singular_values,
    spectral_norm,
};

/// The lifted model (A^κ, R_κ(A,B), R_κ(A,I)) of a pair (A, B).
#[derive(Debug, Clone, PartialEq)]
pub struct Lifted {
    kappa: usize,
    a_pow: Mat<f64>,
    r_b: Mat<f64>,
    r_i: Mat<f64>,
}

impl Lifted {
    /// Lifts (A, B) over κ ≥ 1 steps. `A` must be square and `B` have as many
    /// rows as `A`; entries must be finite. Works for any estimate (Â, B̂).
    pub fn new(a: MatRef<'_, f64>, b: MatRef<'_, f64>, kappa: usize) -> Result<Self> {
        if kappa == 0 {
            return Err(PlantError::invalid("kappa", 0.0, "the lifting horizon κ must be ≥ 1"));
        }
        let n = a.nrows();
        check_shape("A", a, n, n)?;
        if b.nrows() != n {
            return Err(PlantError::Shape {
                what: "B".into(),
                expected: format!("{n}×m"),
                got: format!("{}×{}", b.nrows(), b.ncols()),
            });
        }
        check_finite_mat("A", a)?;
        check_finite_mat("B", b)?;
        let m = b.ncols();
        let mut r_b = Mat::<f64>::zeros(n, kappa * m);
        let mut r_i = Mat::<f64>::zeros(n, kappa * n);
        // Fill from the last block (B, I) backwards, multiplying by A each time.
        let mut pow = Mat::<f64>::identity(n, n); // A^{κ−1−block}
        for k in 0..kappa {
            let block = kappa - 1 - k;
            let ab = &pow * b;
            r_b.as_mut().submatrix_mut(0, block * m, n, m).copy_from(&ab);
            r_i.as_mut().submatrix_mut(0, block * n, n, n).copy_from(&pow);
            pow = a * &pow;
        }
        Ok(Self { kappa, a_pow: pow, r_b, r_i })
    }

    /// κ.
    pub fn kappa(&self) -> usize {
        self.kappa
    }

    /// A^κ (n×n).
    pub fn a_pow(&self) -> MatRef<'_, f64> {
        self.a_pow.as_ref()
    }

    /// R_κ(A,B) = [A^{κ−1}B, …, B] (n × κm).
    pub fn r_b(&self) -> MatRef<'_, f64> {
        self.r_b.as_ref()
    }

    /// R_κ(A,I) = [A^{κ−1}, …, I] (n × κn).
    pub fn r_i(&self) -> MatRef<'_, f64> {
        self.r_i.as_ref()
    }

    /// One lifted step x̄⁺ = A^κ x̄ + R_κ(A,B) ū + R_κ(A,I) w̄ (no checks
    /// beyond debug assertions on lengths).
    pub fn step(&self, x: &[f64], u_bar: &[f64], w_bar: &[f64], x_next: &mut [f64]) {
        x_next.fill(0.0);
        mat_vec_add(self.a_pow.as_ref(), x, x_next);
        mat_vec_add(self.r_b.as_ref(), u_bar, x_next);
        mat_vec_add(self.r_i.as_ref(), w_bar, x_next);
    }
}

/// The reachability index of (A, B): the smallest κ ≥ 1 with
/// rank R_κ(A,B) = n, where singular values ≤ max(n, κm)·ε·σ_max count as
/// zero. `None` if the pair is not controllable (no κ ≤ n works).
pub fn reachability_index(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Result<Option<usize>> {
    let n = a.nrows();
    for kappa in 1..=n {
        let lifted = Lifted::new(a, b, kappa)?;
        if numerical_rank(lifted.r_b()) == n {
            return Ok(Some(kappa));
        }
    }
    Ok(None)
}

/// Assumption 2 of the paper for a given κ: ‖A‖₂ ≤ 1 and
/// rank R_κ(A,B) = n with σ_min(R_κ(A,B)) > 0. A report, not a panic: the
/// controller runs either way, only the theorems need it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Assumption2Report {
    /// ‖A‖₂.
    pub a_norm: f64,
    /// The κ examined.
    pub kappa: usize,
    /// σ_min(R_κ(A,B)) (the n-th singular value; 0 if κm < n).
    pub sigma_min: f64,
    /// ‖A‖₂ ≤ 1 (with a relative slack of 1e-12 for round-off in, e.g., rotations).
    pub a_norm_ok: bool,
    /// rank R_κ(A,B) = n under the rank tolerance of [`rank_tolerance`].
    pub full_rank: bool,
    /// Both parts hold.
    pub holds: bool,
}

/// Checks Assumption 2 for (A, B, κ).
pub fn assumption2(a: MatRef<'_, f64>, b: MatRef<'_, f64>, kappa: usize) -> Result<Assumption2Report> {
    let lifted = Lifted::new(a, b, kappa)?;
    let n = a.nrows();
    let a_norm = spectral_norm(a);
    let s = singular_values(lifted.r_b());
    let sigma_min = if s.len() < n { 0.0 } else { sigma_min(lifted.r_b()) };
    let tol = rank_tolerance(lifted.r_b().nrows(), lifted.r_b().ncols(), s.first().copied().unwrap_or(0.0));
    let full_rank = s.len() == n && sigma_min > tol;
    let a_norm_ok = a_norm <= 1.0 + 1e-12;
    Ok(Assumption2Report { a_norm, kappa, sigma_min, a_norm_ok, full_rank, holds: a_norm_ok && full_rank })
}
