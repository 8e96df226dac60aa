//! The saturated deadbeat law π_DB (eq. `controllaw_sat`).

use alloc::format;

use faer::MatRef;
#[cfg(not(feature = "std"))]
use lbmpc_plant::math::Float as _;
use lbmpc_plant::matrix::{check_finite_vec, check_len, norm2};
use lbmpc_plant::{Lifted, RowMajor};

use crate::error::{DeadbeatError, Result};
use crate::gain::{GainWorkspace, exponent, pow2};

/// Euclidean saturation sat_r(y) = y if |y|₂ ≤ r, else r·y/|y|₂, in place.
///
/// The result satisfies |sat_r(y)|₂ ≤ r exactly as a floating-point
/// statement: after scaling, any excess from round-off is removed by one
/// more (tiny) shrink.
#[inline(always)]
pub fn saturate(y: &mut [f64], r: f64) {
    // Plain sum of squares unless it over/underflows; then the scaled norm.
    let sq: f64 = y.iter().map(|v| v * v).sum();
    let norm = if sq.is_normal() || sq == 0.0 { sq.sqrt() } else { norm2(y) };
    if norm <= r {
        return;
    }
    let scale = r / norm;
    y.iter_mut().for_each(|v| *v *= scale);
    // r/‖y‖ rounds; make sure we never exceed r (the box ‖·‖∞ ≤ r relies on it).
    while norm2(y) > r {
        y.iter_mut().for_each(|v| *v *= 1.0 - f64::EPSILON);
    }
}

/// π_DB(x, θ̂, C) = sat_{u_max−C}(−R_κ(Â,B̂)^† Â^κ x) for one estimate.
///
/// The gain K = R_κ(Â,B̂)^† Â^κ (κm × n) is computed once at construction;
/// [`input_unchecked`](Self::input_unchecked) is then one matrix–vector
/// product and a saturation.
/// With the true model and no saturation, π_DB drives x to 0 in exactly κ
/// steps (R K = I on the range of A^κ when rank R = n).
///
/// # Example
/// ```
/// use lbmpc_deadbeat::DeadbeatLaw;
/// use lbmpc_plant::{Lifted, mat_from_rows};
/// let c = std::f64::consts::FRAC_1_SQRT_2;
/// let a = mat_from_rows("A", &[vec![c, c], vec![-c, c]]).unwrap();
/// let b = mat_from_rows("B", &[vec![1.0, 0.2], vec![-0.3, 1.0]]).unwrap();
/// let law = DeadbeatLaw::new(&Lifted::new(a.as_ref(), b.as_ref(), 1).unwrap(), 3.0).unwrap();
/// // docs/spec.md §3: R^†A^κ = [[0.80, 0.53], [−0.47, 0.87]] for the paper's system.
/// assert!((law.gain()[(0, 1)] - 0.53).abs() < 0.005);
/// let mut u = [0.0; 2];
/// law.input(&[0.1, -0.1], &mut u).unwrap();
/// ```
#[derive(Debug, Clone)]
pub struct DeadbeatLaw {
    /// K̂ (κm × n), with K = K̂·2^`gain_exp`.
    gain: RowMajor,
    /// 0 unless K itself is beyond f64 (extreme estimates): then K̂ is K
    /// scaled to finite entries.
    gain_exp: i32,
    radius: f64,
    /// Buffers of the gain computation, reused by [`set_model`](Self::set_model).
    workspace: GainWorkspace,
}

impl PartialEq for DeadbeatLaw {
    fn eq(&self, other: &Self) -> bool {
        (&self.gain, self.gain_exp, self.radius) == (&other.gain, other.gain_exp, other.radius)
    }
}

impl DeadbeatLaw {
    /// The law for the lifted estimate `lifted` with saturation radius
    /// `radius` = u_max − C > 0.
    pub fn new(lifted: &Lifted, radius: f64) -> Result<Self> {
        if !radius.is_finite() || radius <= 0.0 {
            return Err(DeadbeatError::Radius(radius));
        }
        let (n, p) = (lifted.n(), lifted.input_dim());
        let mut workspace = GainWorkspace::new(n, p);
        let (k, gain_exp) = workspace.gain(lifted.r_b(), lifted.a_pow());
        let gain = RowMajor::from_mat(k);
        Ok(Self { gain, gain_exp, radius, workspace })
    }

    /// Re-gains the law for a new lifted estimate of the same shape (n, κm),
    /// keeping the radius; allocation-free (except for an estimate whose
    /// gain K is beyond f64, whose exactly rescaled copy is allocated). Errors (leaving the law
    /// unchanged) if the shape differs.
    pub fn set_model(&mut self, lifted: &Lifted) -> Result<()> {
        if (lifted.n(), lifted.input_dim()) != (self.n(), self.input_dim()) {
            return Err(DeadbeatError::Input(lbmpc_plant::InputError::Shape {
                what: "lifted model (n, κm)".into(),
                expected: format!("({}, {})", self.n(), self.input_dim()),
                got: format!("({}, {})", lifted.n(), lifted.input_dim()),
            }));
        }
        let (k, gain_exp) = self.workspace.gain(lifted.r_b(), lifted.a_pow());
        self.gain.copy_from_mat(k);
        self.gain_exp = gain_exp;
        Ok(())
    }

    /// The law for (Â, B̂) lifted over κ steps.
    pub fn from_model(a_hat: MatRef<'_, f64>, b_hat: MatRef<'_, f64>, kappa: usize, radius: f64) -> Result<Self> {
        Self::new(&Lifted::new(a_hat, b_hat, kappa)?, radius)
    }

    /// K = R_κ(Â,B̂)^† Â^κ (κm × n) — when f64 can hold it; for extreme
    /// estimates it cannot, and this is K·2^{−[`gain_exponent`](Self::gain_exponent)}.
    pub fn gain(&self) -> MatRef<'_, f64> {
        self.gain.as_mat()
    }

    /// e with K = [`gain`](Self::gain)·2^e: 0 unless K has entries beyond
    /// f64 (then `gain` is K scaled exactly by a power of two, and
    /// π_DB still saturates the true −Kx).
    pub fn gain_exponent(&self) -> i32 {
        self.gain_exp
    }

    /// The saturation radius r = u_max − C.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// State dimension n.
    pub fn n(&self) -> usize {
        self.gain.ncols()
    }

    /// Lifted input dimension κm.
    pub fn input_dim(&self) -> usize {
        self.gain.nrows()
    }

    /// Writes π_DB(x) into `u` (length κm). Checks both lengths and the
    /// finiteness of `x`; use [`input_unchecked`](Self::input_unchecked) in
    /// hot loops whose vectors are known good.
    pub fn input(&self, x: &[f64], u: &mut [f64]) -> Result<()> {
        check_len("x", x, self.n())?;
        check_len("u", u, self.input_dim())?;
        check_finite_vec("x", x)?;
        self.input_unchecked(x, u);
        Ok(())
    }

    /// [`input`](Self::input) without checks (lengths are debug-asserted).
    /// No allocation.
    #[inline(always)]
    pub fn input_unchecked(&self, x: &[f64], u: &mut [f64]) {
        debug_assert_eq!(x.len(), self.n());
        debug_assert_eq!(u.len(), self.input_dim());
        let n = x.len();
        for (ui, row) in u.iter_mut().zip(self.gain.chunks_exact(n)) {
            *ui = -row.iter().zip(x).map(|(k, v)| k * v).sum::<f64>();
        }
        if self.gain_exp == 0 && u.iter().all(|v| v.is_finite()) {
            saturate(u, self.radius);
        } else {
            self.input_scaled(x, u);
        }
    }

    /// π_DB(x) when −Kx is beyond f64 (or K is, `gain_exp` ≠ 0): with
    /// z = −(K̂/2^{e_K})(x/2^{e_x}), every term at most 1 in magnitude, and
    /// −Kx = z·2^E, E = `gain_exp` + e_K + e_x: the saturation only needs
    /// the direction of z and whether |z|·2^E > r. Finite for every finite
    /// x (non-finite x stays the caller's to reject).
    #[cold]
    fn input_scaled(&self, x: &[f64], u: &mut [f64]) {
        let n = x.len();
        let max_abs = |v: &[f64]| v.iter().fold(0.0_f64, |m, a| m.max(a.abs()));
        let (e_k, e_x) = (exponent(max_abs(&self.gain)), exponent(max_abs(x)));
        for (ui, row) in u.iter_mut().zip(self.gain.chunks_exact(n)) {
            *ui = -row.iter().zip(x).map(|(k, v)| pow2(*k, -e_k) * pow2(*v, -e_x)).sum::<f64>();
        }
        let e = self.gain_exp + e_k + e_x;
        let z_norm = norm2(u);
        if z_norm.is_nan() && x.iter().all(|v| v.is_finite()) {
            // K̂ itself is not finite: the lifted model overflowed f64 (an
            // estimate MpcProblem refuses, but `set_model` in a diverging
            // closed loop may meet): the law is undefined, the safe input 0.
            u.fill(0.0);
            return;
        }
        if !z_norm.is_finite() || z_norm == 0.0 {
            return; // NaN for non-finite x; 0 when −Kx vanishes to f64 precision
        }
        // |z|·2^E > r  ⇔  |z| > r·2^{−E} (both sides finite or ±∞ consistently).
        if z_norm > pow2(self.radius, -e) {
            let scale = self.radius / z_norm;
            u.iter_mut().for_each(|v| *v *= scale);
            saturate(u, self.radius); // removes the round-off excess, if any
        } else {
            u.iter_mut().for_each(|v| *v = pow2(*v, e));
        }
    }
}
