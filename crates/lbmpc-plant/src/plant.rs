//! The true system x⁺ = A x + B u + w.

use alloc::format;

use faer::{Mat, MatRef};

use crate::error::{InputError, Result};
use crate::lifting::Lifted;
use crate::matrix::{check_finite_mat, check_finite_vec, check_len, check_shape, mat_vec_accumulate};

/// A discrete-time linear plant x_{t+1} = A x_t + B u_t + w_t with
/// x ∈ ℝⁿ, u ∈ ℝᵐ (the paper's eq. for the system, docs/spec.md §1).
///
/// # Example
/// ```
/// use lbmpc_plant::{LinearPlant, mat_from_rows};
/// let a = mat_from_rows("A", &[vec![1.0]]).unwrap();
/// let b = mat_from_rows("B", &[vec![0.5]]).unwrap();
/// let plant = LinearPlant::new(a, b).unwrap();
/// let mut x = [0.0];
/// plant.step(&[1.0], &[2.0], &[0.1], &mut x).unwrap();
/// assert!((x[0] - 2.1).abs() < 1e-15);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct LinearPlant {
    a: Mat<f64>,
    b: Mat<f64>,
}

impl LinearPlant {
    /// A plant with square, finite `A` (n×n) and finite `B` (n×m), n, m ≥ 1.
    pub fn new(a: Mat<f64>, b: Mat<f64>) -> Result<Self> {
        let n = a.nrows();
        if n == 0 {
            return Err(InputError::invalid("n (rows of A)", 0.0, "the state dimension must be ≥ 1"));
        }
        check_shape("A", a.as_ref(), n, n)?;
        if b.nrows() != n || b.ncols() == 0 {
            return Err(InputError::Shape {
                what: "B".into(),
                expected: format!("{n}×m with m ≥ 1 (A is {n}×{n})"),
                got: format!("{}×{}", b.nrows(), b.ncols()),
            });
        }
        check_finite_mat("A", a.as_ref())?;
        check_finite_mat("B", b.as_ref())?;
        Ok(Self { a, b })
    }

    /// State dimension n.
    pub fn n(&self) -> usize {
        self.a.nrows()
    }

    /// Input dimension m.
    pub fn m(&self) -> usize {
        self.b.ncols()
    }

    /// The state matrix A.
    pub fn a(&self) -> MatRef<'_, f64> {
        self.a.as_ref()
    }

    /// The input matrix B.
    pub fn b(&self) -> MatRef<'_, f64> {
        self.b.as_ref()
    }

    /// θ = [A B] (n × (n+m)).
    pub fn theta(&self) -> Mat<f64> {
        let (n, m) = (self.n(), self.m());
        Mat::from_fn(n, n + m, |i, j| if j < n { self.a[(i, j)] } else { self.b[(i, j - n)] })
    }

    /// One step `x_next = A x + B u + w`. Checks lengths and finiteness of
    /// the inputs; use [`step_unchecked`](Self::step_unchecked) in hot loops
    /// whose vectors are known good.
    pub fn step(&self, x: &[f64], u: &[f64], w: &[f64], x_next: &mut [f64]) -> Result<()> {
        let n = self.n();
        check_len("x", x, n)?;
        check_len("u", u, self.m())?;
        check_len("w", w, n)?;
        check_len("x_next", x_next, n)?;
        check_finite_vec("x", x)?;
        check_finite_vec("u", u)?;
        check_finite_vec("w", w)?;
        self.step_unchecked(x, u, w, x_next);
        Ok(())
    }

    /// [`step`](Self::step) without checks (lengths are debug-asserted).
    pub fn step_unchecked(&self, x: &[f64], u: &[f64], w: &[f64], x_next: &mut [f64]) {
        x_next.copy_from_slice(w);
        mat_vec_accumulate(self.a.as_ref(), x, x_next);
        mat_vec_accumulate(self.b.as_ref(), u, x_next);
    }

    /// The κ-step lifted system of this plant (docs/spec.md §1).
    pub fn lift(&self, kappa: usize) -> Result<Lifted> {
        Lifted::new(self.a.as_ref(), self.b.as_ref(), kappa)
    }
}
