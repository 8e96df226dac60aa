//! The RLS estimation-error bound of Proposition `non-asymp bound` and its
//! burn-in time, implemented **as printed** (docs/spec.md §6), with the definitions
//! written under eq. `eq:betamax`.
//!
//! Literal readings of ambiguous spots (findings for the errata):
//! - $\bar x(t) = |x_0| + \|B\| t u_{\max} + \sum_{k=0}^{t-1}\bar w(t,\delta)$:
//!   the summand does not depend on k, so the sum is $t\,\bar w(t,\delta)$
//!   (docs/spec.md §7).
//! - $\beta_{\max}(t) = \sum_{i=1}^t[\bar x^2(t) + u_{\max}^2] + \psi$: again
//!   the summand is evaluated at t, not i, so it is $t(\bar x(t)^2 + u_{\max}^2) + \psi$.
//! - $\Phi(T)$, by contrast, is printed with $\bar x^2(i,\delta,x_0)$ under
//!   $\sum_{i=1}^T$, so there the running index is used.
//! - $\Phi$ has $(n+m)$, the dimension of $z = [x; u]$, although the
//!   controller acts on the lifted input of dimension κm; used as printed.
//! - $\Phi(1) = +\infty$ (the factor $1/(T-1)$), and ε_1 has denominator ψ.
//! - $T_{\text{burn-in}} = \min\{T \in \mathbb{N} : T \ge \Phi(T)\}$: the first
//!   crossing, as printed (a commented-out draft in the source asked the
//!   inequality for all t ≥ T instead).
//! - $\|B\|$ is the spectral norm and $\|\theta^*\|_F$ the Frobenius norm of
//!   $[A\ B]$ (the paper's notation section).

use faer::Mat;
use lbmpc_plant::LinearPlant;
use lbmpc_plant::matrix::{check_finite_vec, check_len, norm2, spectral_norm};
use serde::Serialize;

use crate::error::{BoundsError, Result, check_open, check_positive};

/// Inputs of Proposition `non-asymp bound`. c_PE and p_PE (Lemma
/// `lemma_BMSB`) have no closed form in the paper: the caller supplies them.
#[derive(Debug, Clone, PartialEq)]
pub struct EstimationInputs {
    /// True A (n×n).
    pub a: Mat<f64>,
    /// True B (n×m).
    pub b: Mat<f64>,
    /// Input bound u_max > 0.
    pub u_max: f64,
    /// Sub-Gaussian parameter σ_w ≥ 0 of the noise (e.g.
    /// [`lbmpc_plant::Noise::sub_gaussian_sigma`]).
    pub sigma_w: f64,
    /// RLS regularization ψ > 0 (eq. `RLS`).
    pub psi: f64,
    /// Excitation level c_PE > 0 of Lemma `lemma_BMSB`.
    pub c_pe: f64,
    /// Excitation probability p_PE ∈ (0, 1] of Lemma `lemma_BMSB`.
    pub p_pe: f64,
    /// Confidence parameter δ ∈ (0, 1).
    pub delta: f64,
    /// Initial state x₀ (length n).
    pub x0: Vec<f64>,
}

impl EstimationInputs {
    /// Checks every field, naming the first bad one.
    pub fn validate(&self) -> Result<()> {
        let plant = LinearPlant::new(self.a.clone(), self.b.clone())?;
        check_positive("u_max", self.u_max)?;
        if !self.sigma_w.is_finite() || self.sigma_w < 0.0 {
            return Err(BoundsError::invalid("sigma_w", self.sigma_w, "must be finite and ≥ 0"));
        }
        check_positive("psi", self.psi)?;
        check_positive("c_pe", self.c_pe)?;
        if !self.p_pe.is_finite() || self.p_pe <= 0.0 || self.p_pe > 1.0 {
            return Err(BoundsError::invalid("p_pe", self.p_pe, "must be in (0, 1] (a probability)"));
        }
        check_open("delta", self.delta, 0.0, 1.0)?;
        check_len("x0", &self.x0, plant.n())?;
        check_finite_vec("x0", &self.x0)?;
        Ok(())
    }
}

/// The bound functions of Proposition `non-asymp bound` for validated inputs.
///
/// # Example
/// ```
/// use lbmpc_bounds::{EstimationBound, EstimationInputs};
/// use lbmpc_plant::mat_from_rows;
/// let inputs = EstimationInputs {
///     a: mat_from_rows("A", &[vec![1.0]]).unwrap(),
///     b: mat_from_rows("B", &[vec![1.0]]).unwrap(),
///     u_max: 1.0, sigma_w: 1.0, psi: 0.1, c_pe: 0.5, p_pe: 0.5, delta: 0.05, x0: vec![0.0],
/// };
/// let bound = EstimationBound::new(&inputs).unwrap();
/// let (e100, e1000) = (bound.epsilon(100).unwrap(), bound.epsilon(1000).unwrap());
/// assert!(e1000 < e100);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct EstimationBound {
    n: usize,
    m: usize,
    x0_norm: f64,
    b_norm: f64,
    theta_fro: f64,
    u_max: f64,
    sigma_w: f64,
    psi: f64,
    c_pe: f64,
    p_pe: f64,
    delta: f64,
}

/// One evaluation of the bound at time t (all finite for t ≥ 1).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EstimationPoint {
    /// The time step t ≥ 1.
    pub t: u64,
    /// $\bar w(t,\delta)$.
    pub w_bar: f64,
    /// $\bar x(t,\delta,x_0)$.
    pub x_bar: f64,
    /// $\beta_{\max}(t)$.
    pub beta_max: f64,
    /// $\epsilon_t$.
    pub epsilon: f64,
}

impl EstimationBound {
    /// Validates `inputs` and precomputes $|x_0|$, $\|B\|$, $\|\theta^*\|_F$.
    pub fn new(inputs: &EstimationInputs) -> Result<Self> {
        inputs.validate()?;
        let (n, m) = (inputs.a.nrows(), inputs.b.ncols());
        let theta_fro = inputs.a.norm_l2().hypot(inputs.b.norm_l2());
        Ok(Self {
            n,
            m,
            x0_norm: norm2(&inputs.x0),
            b_norm: spectral_norm(inputs.b.as_ref()),
            theta_fro,
            u_max: inputs.u_max,
            sigma_w: inputs.sigma_w,
            psi: inputs.psi,
            c_pe: inputs.c_pe,
            p_pe: inputs.p_pe,
            delta: inputs.delta,
        })
    }

    /// $\bar w(t,\delta) = \sigma_w\sqrt{2n\ln(n\pi^2t^2/(3\delta))}$ for t ≥ 1,
    /// 0 at t = 0 (the high-probability noise bound under eq. `eq:betamax`).
    pub fn w_bar(&self, t: u64) -> f64 {
        if t == 0 {
            return 0.0;
        }
        let (n, t) = (self.n as f64, t as f64);
        let pi2 = std::f64::consts::PI * std::f64::consts::PI;
        self.sigma_w * (2.0 * n * (n * pi2 * t * t / (3.0 * self.delta)).ln()).sqrt()
    }

    /// $\bar x(t,\delta,x_0) = |x_0| + \|B\|\,t\,u_{\max} + t\,\bar w(t,\delta)$
    /// (the state bound under eq. `eq:betamax`; its sum has t equal terms).
    pub fn x_bar(&self, t: u64) -> f64 {
        let tf = t as f64;
        self.x0_norm + self.b_norm * tf * self.u_max + tf * self.w_bar(t)
    }

    /// $\beta_{\max}(t) = t(\bar x(t)^2 + u_{\max}^2) + \psi$ (eq. `eq:betamax`,
    /// whose summand does not depend on the summation index).
    pub fn beta_max(&self, t: u64) -> f64 {
        let x = self.x_bar(t);
        t as f64 * (x * x + self.u_max * self.u_max) + self.psi
    }

    /// $\epsilon_t = \dfrac{\psi^{1/2}\|\theta^*\|_F + \sigma_w\sqrt{2n\ln(3n/\delta) +
    /// \frac{n+m}{2}\ln(\beta_{\max}(t)/\psi)}}{\sqrt{c_{\mathrm{PE}}p_{\mathrm{PE}}(t-1)/4} + \psi}$
    /// (Proposition `non-asymp bound`), for t ≥ 1.
    pub fn epsilon(&self, t: u64) -> Result<f64> {
        if t == 0 {
            return Err(BoundsError::invalid("t", 0.0, "epsilon_t needs t ≥ 1"));
        }
        let (n, m) = (self.n as f64, self.m as f64);
        let radicand = 2.0 * n * (3.0 * n / self.delta).ln() + 0.5 * (n + m) * (self.beta_max(t) / self.psi).ln();
        let num = self.psi.sqrt() * self.theta_fro + self.sigma_w * radicand.sqrt();
        let den = (self.c_pe * self.p_pe * (t as f64 - 1.0) / 4.0).sqrt() + self.psi;
        Ok(num / den)
    }

    /// The bound and its ingredients at t ≥ 1.
    pub fn point(&self, t: u64) -> Result<EstimationPoint> {
        let epsilon = self.epsilon(t)?;
        Ok(EstimationPoint { t, w_bar: self.w_bar(t), x_bar: self.x_bar(t), beta_max: self.beta_max(t), epsilon })
    }

    /// $\Phi(T)$ from $\sum_{i=1}^T(\bar x^2(i) + u_{\max}^2)$ (shared by
    /// [`phi`](Self::phi) and [`burn_in`](Self::burn_in)).
    fn phi_from_sum(&self, t: u64, sum: f64) -> f64 {
        if t < 2 {
            return f64::INFINITY;
        }
        let (nm, tf) = ((self.n + self.m) as f64, t as f64);
        let cp = self.c_pe * self.p_pe;
        let pi2 = std::f64::consts::PI * std::f64::consts::PI;
        let bracket = (pi2 / (2.0 * self.delta)).ln() + 2.0 * tf.ln() + nm * (16.0 * sum / (cp * (tf - 1.0))).ln_1p();
        2.0 / ((1.0 - std::f64::consts::LN_2) * self.p_pe) * bracket + 1.0
    }

    /// $\Phi(T,\delta,x_0) = \frac{2}{(1-\ln 2)p_{\mathrm{PE}}}\big[\ln\frac{\pi^2}{2\delta} + 2\ln T +
    /// (n+m)\ln\big(1 + \frac{16}{c_{\mathrm{PE}}p_{\mathrm{PE}}(T-1)}\sum_{i=1}^T(\bar x^2(i,\delta,x_0) +
    /// u_{\max}^2)\big)\big] + 1$ (under eq. `eq:betamax`); $+\infty$ for T ≤ 1.
    /// Costs O(T).
    pub fn phi(&self, t: u64) -> f64 {
        let sum: f64 = (1..=t).map(|i| self.summand(i)).sum();
        self.phi_from_sum(t, sum)
    }

    fn summand(&self, i: u64) -> f64 {
        let x = self.x_bar(i);
        x * x + self.u_max * self.u_max
    }

    /// $T_{\text{burn-in}}(\delta,x_0) = \min\{T\in\mathbb{N} : T \ge \Phi(T,\delta,x_0)\}$
    /// (under eq. `eq:betamax`), searched for T = 2, …, `t_max` in one O(T)
    /// pass; `None` if no T ≤ `t_max` qualifies.
    pub fn burn_in(&self, t_max: u64) -> Option<u64> {
        let mut sum = self.summand(1);
        for t in 2..=t_max {
            sum += self.summand(t);
            if t as f64 >= self.phi_from_sum(t, sum) {
                return Some(t);
            }
        }
        None
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // tests compare exactly representable results exactly
mod tests {
    use super::*;
    use lbmpc_plant::mat_from_rows;

    fn scalar(sigma_w: f64) -> EstimationInputs {
        EstimationInputs {
            a: mat_from_rows("A", &[vec![1.0]]).unwrap(),
            b: mat_from_rows("B", &[vec![1.0]]).unwrap(),
            u_max: 1.0,
            sigma_w,
            psi: 0.25,
            c_pe: 1.0,
            p_pe: 1.0,
            delta: 0.5,
            x0: vec![0.0],
        }
    }

    fn paper() -> EstimationInputs {
        let (c, s) = (std::f64::consts::FRAC_PI_4.cos(), std::f64::consts::FRAC_PI_4.sin());
        EstimationInputs {
            a: mat_from_rows("A", &[vec![c, s], vec![-s, c]]).unwrap(),
            b: mat_from_rows("B", &[vec![1.0, 0.2], vec![-0.3, 1.0]]).unwrap(),
            u_max: 6.0,
            sigma_w: 1.0,
            psi: 0.1,
            c_pe: 0.5,
            p_pe: 0.5,
            delta: 0.05,
            x0: vec![20.0, -20.0],
        }
    }

    #[test]
    fn noiseless_scalar_case_by_hand() {
        // σ_w = 0: w̄ = 0, x̄(t) = t, β_max(t) = t(t² + 1) + ψ,
        // ε_t = √ψ·‖[1 1]‖_F / (√((t−1)/4) + ψ): ε_5 = 0.5·√2/1.25.
        let b = EstimationBound::new(&scalar(0.0)).unwrap();
        assert_eq!((b.w_bar(0), b.w_bar(7)), (0.0, 0.0));
        assert!((b.x_bar(3) - 3.0).abs() < 1e-15);
        assert!((b.beta_max(3) - (3.0 * 10.0 + 0.25)).abs() < 1e-13);
        assert!((b.epsilon(5).unwrap() - 0.565685424949238).abs() < 1e-15);
        // Φ(2): Σ = (1+1) + (4+1) = 7; [ln(π²/1) + 2 ln 2 + 2 ln(1 + 16·7)]·2/(1−ln 2) + 1.
        assert!((b.phi(2) - 86.58193986422529).abs() < 1e-12, "{}", b.phi(2));
        assert!(b.phi(1).is_infinite());
    }

    #[test]
    fn noise_bound_by_hand() {
        // n = 1, δ = 0.5, t = 2: σ√(2 ln(π²·4/1.5)).
        let b = EstimationBound::new(&scalar(2.0)).unwrap();
        let want = 2.0 * (2.0 * (std::f64::consts::PI.powi(2) * 4.0 / 1.5).ln()).sqrt();
        assert!((b.w_bar(2) - want).abs() < 1e-14);
        assert!((b.x_bar(2) - (2.0 + 2.0 * want)).abs() < 1e-13);
    }

    #[test]
    fn burn_in_is_the_first_crossing() {
        let b = EstimationBound::new(&paper()).unwrap();
        let t = b.burn_in(1_000_000).expect("Φ = O(ln T) is crossed");
        assert!(t as f64 >= b.phi(t));
        for s in 2..t {
            assert!((s as f64) < b.phi(s), "T = {s} < {t} already crosses");
        }
        assert_eq!(b.burn_in(t - 1), None);
    }

    #[test]
    fn epsilon_decays_like_one_over_sqrt_t() {
        let b = EstimationBound::new(&paper()).unwrap();
        let e: Vec<f64> = [100, 1000, 8000, 100_000].iter().map(|&t| b.epsilon(t).unwrap()).collect();
        assert!(e.windows(2).all(|w| w[1] < w[0]), "{e:?}");
        // ε_t·√t grows only logarithmically.
        let (r1, r2) = (e[0] * 10.0, e[3] * 100_000f64.sqrt());
        assert!(r2 > r1 && r2 < 2.0 * r1, "{r1} {r2}");
    }

    #[test]
    fn bad_inputs_are_named() {
        let cases = [
            (EstimationInputs { delta: 1.5, ..paper() }, "delta = 1.5 is invalid: must be in (0, 1)"),
            (EstimationInputs { delta: 0.0, ..paper() }, "delta = 0 is invalid: must be in (0, 1)"),
            (EstimationInputs { c_pe: 0.0, ..paper() }, "c_pe = 0 is invalid: must be finite and > 0"),
            (EstimationInputs { p_pe: -0.1, ..paper() }, "p_pe = -0.1 is invalid: must be in (0, 1] (a probability)"),
            (EstimationInputs { psi: 0.0, ..paper() }, "psi = 0 is invalid: must be finite and > 0"),
            (EstimationInputs { sigma_w: f64::NAN, ..paper() }, "sigma_w = NaN is invalid: must be finite and ≥ 0"),
            (EstimationInputs { x0: vec![1.0], ..paper() }, "x0 has length 1, expected 2"),
        ];
        for (inputs, want) in cases {
            assert_eq!(EstimationBound::new(&inputs).unwrap_err().to_string(), want);
        }
        let b = EstimationBound::new(&paper()).unwrap();
        assert_eq!(b.epsilon(0).unwrap_err().to_string(), "t = 0 is invalid: epsilon_t needs t ≥ 1");
    }
}
