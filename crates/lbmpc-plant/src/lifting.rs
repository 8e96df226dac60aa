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
use alloc::string::String;
use alloc::vec::Vec;

use faer::{Mat, MatRef};

use crate::error::{InputError, Result};
use crate::matrix::{
    check_finite_mat, check_finite_vec, check_len, check_shape, mat_vec_accumulate, matmul, numerical_rank,
    rank_tolerance, sigma_min, singular_values, spectral_norm,
};

/// The lifted model (A^κ, R_κ(A,B), R_κ(A,I)) of a pair (A, B).
///
/// [`Lifted::set_model`] re-lifts a new estimate of the same shape in place,
/// without allocating (the controller does this at every decision).
#[derive(Debug, Clone)]
pub struct Lifted {
    kappa: usize,
    a_pow: Mat<f64>,
    r_b: Mat<f64>,
    r_i: Mat<f64>,
    /// Scratch for the next power of A (n×n); not part of the value.
    scratch: Mat<f64>,
}

impl PartialEq for Lifted {
    fn eq(&self, other: &Self) -> bool {
        (self.kappa, &self.a_pow, &self.r_b, &self.r_i) == (other.kappa, &other.a_pow, &other.r_b, &other.r_i)
    }
}

/// Checks that `a` is square and finite and `b` finite with as many rows.
fn check_pair(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Result<()> {
    let n = a.nrows();
    check_shape("A", a, n, n)?;
    if b.nrows() != n {
        return Err(InputError::Shape {
            what: "B".into(),
            expected: format!("{n}×m"),
            got: format!("{}×{}", b.nrows(), b.ncols()),
        });
    }
    check_finite_mat("A", a)?;
    check_finite_mat("B", b)
}

impl Lifted {
    /// Lifts (A, B) over κ ≥ 1 steps. `A` must be square and `B` have as many
    /// rows as `A`; entries must be finite. Works for any estimate (Â, B̂).
    pub fn new(a: MatRef<'_, f64>, b: MatRef<'_, f64>, kappa: usize) -> Result<Self> {
        if kappa == 0 {
            return Err(InputError::invalid("kappa", 0.0, "the lifting horizon κ must be ≥ 1"));
        }
        check_pair(a, b)?;
        let (n, m) = (a.nrows(), b.ncols());
        let mut lifted = Self {
            kappa,
            a_pow: Mat::zeros(n, n),
            r_b: Mat::zeros(n, kappa * m),
            r_i: Mat::zeros(n, kappa * n),
            scratch: Mat::zeros(n, n),
        };
        lifted.lift_unchecked(a, b);
        Ok(lifted)
    }

    /// Re-lifts a new pair (A, B) of the same shape (n×n, n×m) over the same
    /// κ, in place and without allocating. Checks shapes and finiteness;
    /// on error `self` is unchanged.
    pub fn set_model(&mut self, a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Result<()> {
        check_pair(a, b)?;
        let (n, m) = (self.a_pow.nrows(), self.r_b.ncols() / self.kappa);
        if a.nrows() != n || b.ncols() != m {
            return Err(InputError::Shape {
                what: "[A B]".into(),
                expected: format!("A {n}×{n}, B {n}×{m} (the shape this lifting was built for)"),
                got: format!("A {}×{}, B {}×{}", a.nrows(), a.ncols(), b.nrows(), b.ncols()),
            });
        }
        self.lift_unchecked(a, b);
        Ok(())
    }

    /// Fills the blocks from the last one (B, I) backwards, multiplying by A
    /// each time; `a_pow` holds A^{κ−1−block} during the loop and A^κ after.
    /// The products by A⁰ = I are not formed: [`matmul`]'s fused chain
    /// gives exactly v + 0.0 for every entry v there (the entry itself, −0
    /// turned into +0), which is what is stored.
    fn lift_unchecked(&mut self, a: MatRef<'_, f64>, b: MatRef<'_, f64>) {
        let (n, m, kappa) = (a.nrows(), b.ncols(), self.kappa);
        let last = (kappa - 1) * m;
        for j in 0..m {
            let col = self.r_b.col_as_slice_mut(last + j);
            col.iter_mut().enumerate().for_each(|(i, v)| *v = b[(i, j)] + 0.0);
        }
        let last = (kappa - 1) * n;
        for j in 0..n {
            let col = self.r_i.col_as_slice_mut(last + j);
            col.iter_mut().enumerate().for_each(|(i, v)| *v = if i == j { 1.0 } else { 0.0 });
            let col = self.a_pow.col_as_slice_mut(j);
            col.iter_mut().enumerate().for_each(|(i, v)| *v = a[(i, j)] + 0.0);
        }
        for block in (0..kappa - 1).rev() {
            matmul(self.r_b.as_mut().submatrix_mut(0, block * m, n, m), self.a_pow.as_ref(), b);
            for j in 0..n {
                for i in 0..n {
                    self.r_i[(i, block * n + j)] = self.a_pow[(i, j)];
                }
            }
            matmul(self.scratch.as_mut(), a, self.a_pow.as_ref());
            core::mem::swap(&mut self.a_pow, &mut self.scratch);
        }
    }

    /// κ.
    pub fn kappa(&self) -> usize {
        self.kappa
    }

    /// State dimension n.
    pub fn n(&self) -> usize {
        self.a_pow.nrows()
    }

    /// Lifted input dimension κm.
    pub fn input_dim(&self) -> usize {
        self.r_b.ncols()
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

    /// One lifted step x̄⁺ = A^κ x̄ + R_κ(A,B) ū + R_κ(A,I) w̄. Checks the
    /// lengths (n, κm, κn, n) and the finiteness of the inputs; use
    /// [`step_unchecked`](Self::step_unchecked) in hot loops.
    pub fn step(&self, x: &[f64], u_bar: &[f64], w_bar: &[f64], x_next: &mut [f64]) -> Result<()> {
        let n = self.n();
        check_len("x", x, n)?;
        check_len("u_bar", u_bar, self.input_dim())?;
        check_len("w_bar", w_bar, self.kappa * n)?;
        check_len("x_next", x_next, n)?;
        check_finite_vec("x", x)?;
        check_finite_vec("u_bar", u_bar)?;
        check_finite_vec("w_bar", w_bar)?;
        self.step_unchecked(x, u_bar, w_bar, x_next);
        Ok(())
    }

    /// [`step`](Self::step) without checks (lengths are debug-asserted).
    pub fn step_unchecked(&self, x: &[f64], u_bar: &[f64], w_bar: &[f64], x_next: &mut [f64]) {
        debug_assert_eq!(x.len(), self.n());
        debug_assert_eq!(u_bar.len(), self.input_dim());
        debug_assert_eq!(w_bar.len(), self.kappa * self.n());
        x_next.fill(0.0);
        mat_vec_accumulate(self.a_pow.as_ref(), x, x_next);
        mat_vec_accumulate(self.r_b.as_ref(), u_bar, x_next);
        mat_vec_accumulate(self.r_i.as_ref(), w_bar, x_next);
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
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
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
    /// The state dimension n (not serialized: the JSON keys stay as they were).
    #[cfg_attr(feature = "serde", serde(skip))]
    pub n: usize,
    /// The numerical rank of R_κ(A,B) under [`rank_tolerance`] (not serialized).
    #[cfg_attr(feature = "serde", serde(skip))]
    pub rank: usize,
}

impl Assumption2Report {
    /// One line naming each failing part with its value, `None` when the
    /// assumption holds: what `lbmpc run` and `compare` and Python's `run`
    /// print before they start.
    pub fn warning(&self) -> Option<String> {
        if self.holds {
            return None;
        }
        let mut parts = Vec::new();
        if !self.a_norm_ok {
            parts.push(format!("‖A‖₂ = {:.6} > 1", self.a_norm));
        }
        if !self.full_rank {
            parts.push(format!(
                "rank R_κ(A,B) = {} < n = {} at κ = {} (σ_min = {:.3e})",
                self.rank, self.n, self.kappa, self.sigma_min
            ));
        }
        Some(format!(
            "Assumption 2 fails: {}; the paper's guarantees do not cover this system (docs/spec.md §6)",
            parts.join("; ")
        ))
    }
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
    let rank = s.iter().filter(|&&v| v > tol).count();
    let a_norm_ok = a_norm <= 1.0 + 1e-12;
    Ok(Assumption2Report { a_norm, kappa, sigma_min, a_norm_ok, full_rank, holds: a_norm_ok && full_rank, n, rank })
}
