//! The recursive estimator [`Rls`].

use alloc::borrow::ToOwned;
use alloc::vec::Vec;
use alloc::{format, vec};

use faer::{Mat, MatRef};
use lbmpc_plant::matrix::{check_finite_mat, check_finite_vec, check_len, check_shape};
use lbmpc_plant::{InputError, RowMajor};

use crate::chol::CholWorkspace;
use crate::error::{Result, RlsError};
use crate::settings::RlsSettings;

/// Recursive regularized least-squares estimator of θ = [A B] (eq. `RLS`).
///
/// Holds the exact sums Σ z zᵀ + ψI and Σ x zᵀ, the inverse Gram matrix
/// P = (Σ z zᵀ + ψI)⁻¹ and θ̂; see the crate docs for the numerical design.
/// All buffers are allocated in [`Rls::new`]; [`Rls::update`],
/// [`Rls::update_unchecked`], [`Rls::refactor`] and [`Rls::reset`] allocate
/// nothing.
#[derive(Debug, Clone)]
pub struct Rls {
    n: usize,
    m: usize,
    settings: RlsSettings,
    /// θ̂_0 (n×(n+m)); returned by [`Rls::theta`] until the first sample.
    theta0: RowMajor,
    state: State,
    /// Copy of `state` taken by the checked [`Rls::update`] to roll back on overflow.
    backup: State,
    scratch: Scratch,
}

/// Everything a sample changes; d = n + m. Matrices are [`RowMajor`] (the
/// workspace's one internal layout).
#[derive(Debug, Clone)]
struct State {
    /// θ̂_t (n×d). Before any sample it is the data-free solution 0, not θ̂_0:
    /// the recursion needs the argmin of eq. `RLS`, whose regularizer pulls to 0.
    theta: RowMajor,
    /// P = S_zz⁻¹ (d×d, exactly symmetric).
    p: RowMajor,
    /// S_zz = Σ z zᵀ + ψI (d×d, exactly symmetric) as the compensated sum
    /// `gram + gram_lo`: `gram` is the rounded running sum, `gram_lo` collects
    /// its rounding errors.
    gram: RowMajor,
    gram_lo: RowMajor,
    /// S_xz = Σ x zᵀ (n×d) as the compensated sum `sxz + sxz_lo`.
    sxz: RowMajor,
    sxz_lo: RowMajor,
    samples: usize,
    since_refactor: usize,
    refactor_failures: usize,
}

/// Work vectors of one update.
#[derive(Debug, Clone)]
struct Scratch {
    /// z = [x_prev; u_prev] (d).
    z: Vec<f64>,
    /// P z, and the right-hand side of the refactorization solves (d).
    g: Vec<f64>,
    /// Prediction error x_next − θ̂ z (n).
    e: Vec<f64>,
    /// The Cholesky factor of S_zz and its scratch.
    chol: CholWorkspace,
    /// The refactorization's right-hand sides, solved in place: the identity
    /// (d×d, giving P) and S_xzᵀ (d×n, giving θ̂ᵀ). faer `Mat`s, column-major.
    rhs_p: Mat<f64>,
    rhs_theta: Mat<f64>,
}

impl State {
    fn zeros(n: usize, d: usize) -> Self {
        Self {
            theta: RowMajor::zeros(n, d),
            p: RowMajor::zeros(d, d),
            gram: RowMajor::zeros(d, d),
            gram_lo: RowMajor::zeros(d, d),
            sxz: RowMajor::zeros(n, d),
            sxz_lo: RowMajor::zeros(n, d),
            samples: 0,
            since_refactor: 0,
            refactor_failures: 0,
        }
    }

    /// The state without data: S_zz = ψI, P = I/ψ, S_xz = 0, θ̂ = 0.
    fn reset(&mut self, d: usize, psi: f64) {
        self.theta.fill(0.0);
        self.sxz.fill(0.0);
        self.sxz_lo.fill(0.0);
        self.gram.fill(0.0);
        self.gram_lo.fill(0.0);
        self.p.fill(0.0);
        for i in 0..d {
            self.gram[i * d + i] = psi;
            self.p[i * d + i] = 1.0 / psi;
        }
        self.samples = 0;
        self.since_refactor = 0;
        self.refactor_failures = 0;
    }

    /// Allocation-free copy (derived `clone_from` would reallocate).
    fn copy_from(&mut self, other: &Self) {
        self.theta.copy_from_slice(&other.theta);
        self.p.copy_from_slice(&other.p);
        self.gram.copy_from_slice(&other.gram);
        self.gram_lo.copy_from_slice(&other.gram_lo);
        self.sxz.copy_from_slice(&other.sxz);
        self.sxz_lo.copy_from_slice(&other.sxz_lo);
        self.samples = other.samples;
        self.since_refactor = other.since_refactor;
        self.refactor_failures = other.refactor_failures;
    }

    /// The first quantity holding a NaN or ∞, if any.
    fn non_finite(&self) -> Option<&'static str> {
        // A fold without early exit (the state is finite at nearly every
        // call): the compiler vectorizes it, unlike `any`.
        let bad = |v: &[f64]| v.iter().fold(false, |bad, x| bad | !x.is_finite());
        if bad(&self.gram) || bad(&self.gram_lo) {
            Some("the Gram matrix Σ z zᵀ + ψI")
        } else if bad(&self.sxz) || bad(&self.sxz_lo) {
            Some("the cross sum Σ x zᵀ")
        } else if bad(&self.p) {
            Some("the inverse Gram matrix P")
        } else if bad(&self.theta) {
            Some("theta")
        } else {
            None
        }
    }
}

impl Rls {
    /// An estimator for x ∈ ℝⁿ, u ∈ ℝᵐ (n, m ≥ 1) with initial estimate
    /// θ̂_0 = `theta0` (n×(n+m), finite). Validates `settings`.
    ///
    /// Allocates 7(n+m)² + 7n(n+m) + 2(n+m) + n doubles (state, its rollback
    /// copy for [`Rls::update`], θ̂_0 and scratch) once; nothing afterwards.
    pub fn new(n: usize, m: usize, theta0: Mat<f64>, settings: RlsSettings) -> Result<Self> {
        settings.validate()?;
        if n == 0 {
            return Err(RlsError::invalid("n", 0.0, "the state dimension must be ≥ 1"));
        }
        if m == 0 {
            return Err(RlsError::invalid("m", 0.0, "the input dimension must be ≥ 1"));
        }
        let d = n + m;
        check_shape("theta0", theta0.as_ref(), n, d)?;
        check_finite_mat("theta0", theta0.as_ref())?;
        let theta0 = RowMajor::from_mat(theta0.as_ref());
        let mut state = State::zeros(n, d);
        state.reset(d, settings.psi);
        let backup = state.clone();
        let scratch = Scratch {
            z: vec![0.0; d],
            g: vec![0.0; d],
            e: vec![0.0; n],
            chol: CholWorkspace::new(d),
            rhs_p: Mat::zeros(d, d),
            rhs_theta: Mat::zeros(d, n),
        };
        Ok(Self { n, m, settings, theta0, state, backup, scratch })
    }

    /// An estimator with θ̂_0 = [Â_0 B̂_0] (paper: Â_0 = I, B̂_0 = 0).
    /// `a0` must be n×n and `b0` n×m, both finite.
    ///
    /// # Example
    /// ```
    /// use faer::Mat;
    /// use lbmpc_rls::{Rls, RlsSettings};
    ///
    /// let rls = Rls::from_ab(Mat::identity(2, 2).as_ref(), Mat::zeros(2, 1).as_ref(), RlsSettings::default())?;
    /// assert_eq!((rls.n(), rls.m(), rls.samples()), (2, 1, 0));
    /// assert_eq!(rls.a_hat()[(1, 1)], 1.0);
    /// # Ok::<(), lbmpc_rls::RlsError>(())
    /// ```
    pub fn from_ab(a0: MatRef<'_, f64>, b0: MatRef<'_, f64>, settings: RlsSettings) -> Result<Self> {
        let n = a0.nrows();
        check_shape("A0", a0, n, n)?;
        if b0.nrows() != n {
            return Err(RlsError::Input(InputError::Shape {
                what: "B0".into(),
                expected: format!("{n}×m"),
                got: format!("{}×{}", b0.nrows(), b0.ncols()),
            }));
        }
        check_finite_mat("A0", a0)?;
        check_finite_mat("B0", b0)?;
        let m = b0.ncols();
        let theta0 = Mat::from_fn(n, n + m, |i, j| if j < n { a0[(i, j)] } else { b0[(i, j - n)] });
        Self::new(n, m, theta0, settings)
    }

    /// Adds the sample x_next = θ z + w with z = [x_prev; u_prev], giving
    /// θ̂_{t+1} from θ̂_t in O((n+m)²) (plus an O((n+m)³) refactorization
    /// every [`RlsSettings::refactor_every`] samples). Allocation-free.
    ///
    /// Errors on a wrong length or a non-finite entry, and on a finite sample
    /// so large that the sums would overflow; in every error case the
    /// estimator is left exactly as it was.
    pub fn update(&mut self, x_prev: &[f64], u_prev: &[f64], x_next: &[f64]) -> Result<()> {
        check_len("x_prev", x_prev, self.n)?;
        check_len("u_prev", u_prev, self.m)?;
        check_len("x_next", x_next, self.n)?;
        check_finite_vec("x_prev", x_prev)?;
        check_finite_vec("u_prev", u_prev)?;
        check_finite_vec("x_next", x_next)?;
        self.backup.copy_from(&self.state);
        self.step(x_prev, u_prev, x_next);
        if let Some(what) = self.state.non_finite() {
            self.state.copy_from(&self.backup);
            return Err(RlsError::Overflow { what: what.to_owned() });
        }
        Ok(())
    }

    /// [`Rls::update`] without the checks, for hot loops: lengths and
    /// finiteness are only debug-asserted, and an overflowing sample leaves
    /// non-finite numbers in the state instead of an error.
    #[inline]
    pub fn update_unchecked(&mut self, x_prev: &[f64], u_prev: &[f64], x_next: &[f64]) {
        debug_assert_eq!(x_prev.len(), self.n, "x_prev length");
        debug_assert_eq!(u_prev.len(), self.m, "u_prev length");
        debug_assert_eq!(x_next.len(), self.n, "x_next length");
        debug_assert!(x_prev.iter().chain(u_prev).chain(x_next).all(|v| v.is_finite()), "non-finite sample");
        self.step(x_prev, u_prev, x_next);
    }

    fn step(&mut self, x_prev: &[f64], u_prev: &[f64], x_next: &[f64]) {
        let n = self.n;
        let d = self.d();
        let Scratch { z, g, e, .. } = &mut self.scratch;
        let s = &mut self.state;
        z[..n].copy_from_slice(x_prev);
        z[n..].copy_from_slice(u_prev);

        // The sums, compensated. S_zz stays exactly symmetric: entries (i, j)
        // and (j, i) receive the same rounded product z_i z_j.
        let gram = s.gram.chunks_exact_mut(d).zip(s.gram_lo.chunks_exact_mut(d));
        for ((hi, lo), &zi) in gram.zip(z.iter()) {
            for ((hi, lo), &zj) in hi.iter_mut().zip(lo.iter_mut()).zip(z.iter()) {
                two_sum_add(hi, lo, zi * zj);
            }
        }
        let sxz = s.sxz.chunks_exact_mut(d).zip(s.sxz_lo.chunks_exact_mut(d));
        for ((hi, lo), &xi) in sxz.zip(x_next) {
            for ((hi, lo), &zj) in hi.iter_mut().zip(lo.iter_mut()).zip(z.iter()) {
                two_sum_add(hi, lo, xi * zj);
            }
        }

        // Sherman–Morrison with g = P z: θ̂ += e gᵀ/(1 + zᵀg), P −= g gᵀ/(1 + zᵀg).
        for (gi, row) in g.iter_mut().zip(s.p.chunks_exact(d)) {
            *gi = 0.0;
            for (&pij, &zj) in row.iter().zip(z.iter()) {
                *gi += pij * zj;
            }
        }
        e.copy_from_slice(x_next);
        for (ei, row) in e.iter_mut().zip(s.theta.chunks_exact(d)) {
            for (&tij, &zj) in row.iter().zip(z.iter()) {
                *ei -= tij * zj;
            }
        }
        let inv = 1.0 / (1.0 + z.iter().zip(g.iter()).map(|(a, b)| a * b).sum::<f64>());
        for (row, &ei) in s.theta.chunks_exact_mut(d).zip(e.iter()) {
            for (tij, &gj) in row.iter_mut().zip(g.iter()) {
                *tij += ei * (gj * inv);
            }
        }
        // (g_i g_j)·inv, not g_i (g_j·inv): keeps P exactly symmetric.
        for (row, &gi) in s.p.chunks_exact_mut(d).zip(g.iter()) {
            for (pij, &gj) in row.iter_mut().zip(g.iter()) {
                *pij -= gi * gj * inv;
            }
        }

        s.samples += 1;
        s.since_refactor += 1;
        if s.since_refactor >= self.settings.refactor_every {
            self.refactor();
        }
    }

    /// Recomputes P = S_zz⁻¹ and θ̂ = S_xz S_zz⁻¹ exactly from the sums
    /// (Cholesky of S_zz), discarding the round-off of the recursive steps.
    /// Runs automatically every [`RlsSettings::refactor_every`] samples.
    ///
    /// Returns `false` if S_zz is not numerically positive definite (only
    /// when ψ is negligible against the data, cond(S_zz) ≳ 1/ε); then the
    /// recursive P and θ̂ are kept and [`Rls::refactor_failures`] counts it.
    pub fn refactor(&mut self) -> bool {
        let (n, d) = (self.n, self.d());
        let Scratch { chol, rhs_p, rhs_theta, .. } = &mut self.scratch;
        let s = &mut self.state;
        s.since_refactor = 0;
        // S_zz is exactly symmetric, so its row-major entries fill the matrix as they are.
        let mut a = chol.matrix_mut();
        for i in 0..d {
            for j in 0..d {
                a[(i, j)] = s.gram[i * d + j] + s.gram_lo[i * d + j];
            }
        }
        if !chol.factor() {
            s.refactor_failures += 1;
            return false;
        }
        // P solves S_zz P = I; its round-off is not symmetric, so it is averaged.
        for j in 0..d {
            for i in 0..d {
                rhs_p[(i, j)] = if i == j { 1.0 } else { 0.0 };
            }
        }
        chol.solve_in_place(rhs_p.as_mut());
        for i in 0..d {
            s.p[i * d + i] = rhs_p[(i, i)];
            for j in i + 1..d {
                let v = 0.5 * (rhs_p[(i, j)] + rhs_p[(j, i)]);
                s.p[i * d + j] = v;
                s.p[j * d + i] = v;
            }
        }
        // θ̂ᵀ solves S_zz θ̂ᵀ = S_xzᵀ (S_zz is symmetric).
        for i in 0..n {
            for j in 0..d {
                rhs_theta[(j, i)] = s.sxz[i * d + j] + s.sxz_lo[i * d + j];
            }
        }
        chol.solve_in_place(rhs_theta.as_mut());
        for i in 0..n {
            for j in 0..d {
                s.theta[i * d + j] = rhs_theta[(j, i)];
            }
        }
        true
    }

    /// Forgets all samples: back to θ̂_0 and S_zz = ψI (allocation-free).
    pub fn reset(&mut self) {
        let d = self.d();
        self.state.reset(d, self.settings.psi);
    }

    /// θ̂_t = [Â_t B̂_t] (n×(n+m)): θ̂_0 before the first sample, the
    /// minimizer of eq. `RLS` after.
    pub fn theta(&self) -> MatRef<'_, f64> {
        if self.state.samples == 0 { self.theta0.as_mat() } else { self.state.theta.as_mat() }
    }

    /// Â_t, the first n columns of [`Rls::theta`] (n×n).
    pub fn a_hat(&self) -> MatRef<'_, f64> {
        self.theta().submatrix(0, 0, self.n, self.n)
    }

    /// B̂_t, the last m columns of [`Rls::theta`] (n×m).
    pub fn b_hat(&self) -> MatRef<'_, f64> {
        self.theta().submatrix(0, self.n, self.n, self.m)
    }

    /// The user-given initial estimate θ̂_0 (n×(n+m)).
    pub fn theta0(&self) -> MatRef<'_, f64> {
        self.theta0.as_mat()
    }

    /// The regularized Gram matrix Σ_{s=1}^{t} z_{s−1} z_{s−1}ᵀ + ψI
    /// ((n+m)×(n+m), exactly symmetric; allocates the returned matrix).
    pub fn gram(&self) -> Mat<f64> {
        let d = self.d();
        Mat::from_fn(d, d, |i, j| self.state.gram[i * d + j] + self.state.gram_lo[i * d + j])
    }

    /// The inverse regularized Gram matrix P_t = (Σ z zᵀ + ψI)⁻¹
    /// ((n+m)×(n+m), exactly symmetric; I/ψ before the first sample), the
    /// matrix V_t⁻¹ of the confidence ellipsoids of least squares. Borrowed,
    /// allocation-free.
    pub fn inverse_gram(&self) -> MatRef<'_, f64> {
        self.state.p.as_mat()
    }

    /// The number t of samples added since construction or [`Rls::reset`].
    pub fn samples(&self) -> usize {
        self.state.samples
    }

    /// How many refactorizations since construction or [`Rls::reset`] found
    /// S_zz not numerically positive definite.
    pub fn refactor_failures(&self) -> usize {
        self.state.refactor_failures
    }

    /// State dimension n.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Input dimension m.
    pub fn m(&self) -> usize {
        self.m
    }

    /// The settings the estimator was built with.
    pub fn settings(&self) -> &RlsSettings {
        &self.settings
    }

    fn d(&self) -> usize {
        self.n + self.m
    }
}

/// `hi + lo += v` as a compensated sum: Knuth's TwoSum puts the exact
/// rounding error of `hi + v` into `lo`, so Σ over 10⁶ samples keeps about
/// full precision instead of losing up to log₁₀(10⁶) digits.
#[inline(always)]
fn two_sum_add(hi: &mut f64, lo: &mut f64, v: f64) {
    let s = *hi + v;
    let v_virtual = s - *hi;
    *lo += (*hi - (s - v_virtual)) + (v - v_virtual);
    *hi = s;
}
