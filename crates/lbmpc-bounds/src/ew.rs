//! Monte Carlo estimate of the noise constant $\bar E_w$ (eq. `eq:Ew`).

use lbmpc_plant::matrix::{mat_vec_accumulate, norm2};
use lbmpc_plant::{Lifted, Noise, NoiseModel};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{BoundsError, Result, check_computed, check_positive};

/// How to estimate $\bar E_w$: number of Monte Carlo draws (of each of the two
/// expectations) and the seed of the `ChaCha8Rng`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EwSettings {
    /// Draws per expectation, ≥ 2.
    pub samples: usize,
    /// RNG seed (`ChaCha8Rng::seed_from_u64`).
    pub seed: u64,
}

impl Default for EwSettings {
    fn default() -> Self {
        Self { samples: 100_000, seed: 1 }
    }
}

impl EwSettings {
    /// `samples` ≥ 2 (a standard error needs two draws).
    pub fn validate(&self) -> Result<()> {
        if self.samples < 2 {
            return Err(BoundsError::invalid(
                "samples",
                self.samples as f64,
                "must be ≥ 2 (a standard error needs two draws)",
            ));
        }
        Ok(())
    }
}

/// The estimate of $\bar E_w$ with its Monte Carlo uncertainty.
#[derive(Debug, Clone, PartialEq)]
pub struct EwEstimate {
    /// $\hat{\bar E}_w = \exp(|\ln \hat m_v + \ln \hat m_w|) - 1$ (+∞ if it overflows f64).
    pub ew_bar: f64,
    /// $\ln(1 + \hat{\bar E}_w)$, always finite; use it where $(1+\bar E_w)^2$ may overflow.
    pub ln_one_plus_ew_bar: f64,
    /// Delta-method standard error of `ew_bar` (see [`estimate_ew`]).
    pub stderr: f64,
    /// $\ln \hat m_v$, $\hat m_v$ the sample mean of $e^{|\mathcal{R}_* \bar v|}$.
    pub ln_mean_v: f64,
    /// $\ln \hat m_w$, $\hat m_w$ the sample mean of $e^{|R_\kappa(A,I) \bar w|}$.
    pub ln_mean_w: f64,
    /// Draws per expectation.
    pub samples: usize,
    /// The RNG seed.
    pub seed: u64,
    /// Whether the noise model is sub-Gaussian (Assumption 1).
    pub noise_sub_gaussian: bool,
    /// Whether $\mathbb{E} e^{|R_\kappa(A,I)\bar w|}$ is finite. False for
    /// Student-t noise with a non-zero scale: its polynomial tails make the
    /// exponential moment infinite, so the true $\bar E_w = \infty$ and
    /// `ew_bar` is only a finite-sample number that grows without bound with
    /// `samples` — it must not be read as an estimate.
    pub expectation_finite: bool,
}

/// Whether $\mathbb{E} e^{|M w|}$ is finite for this noise model (for any
/// matrix M): Gaussian, uniform and Rademacher noise are sub-Gaussian and
/// have all exponential moments; Student-t noise has none unless its scale
/// is zero.
pub fn exponential_moment_finite(noise: &NoiseModel) -> bool {
    match noise {
        NoiseModel::StudentT { scale, .. } => scale.iter().all(|s| *s == 0.0),
        _ => true,
    }
}

/// Streaming $\ln$ of the mean of $e^{x_i}$, with the variance of the
/// $e^{x_i}$ (Welford), all held relative to the running maximum so nothing
/// overflows: $y_i = e^{x_i - M}$ and on a new maximum the accumulators are
/// rescaled.
#[derive(Debug, Clone, Default)]
struct LogMeanExp {
    count: usize,
    max: f64,
    mean: f64,
    m2: f64,
}

impl LogMeanExp {
    fn push(&mut self, x: f64) {
        if self.count == 0 {
            *self = Self { count: 1, max: x, mean: 1.0, m2: 0.0 };
            return;
        }
        if x > self.max {
            let f = (self.max - x).exp();
            self.mean *= f;
            self.m2 *= f * f;
            self.max = x;
        }
        let y = (x - self.max).exp();
        self.count += 1;
        let delta = y - self.mean;
        self.mean += delta / self.count as f64;
        self.m2 += delta * (y - self.mean);
    }

    /// $\ln \hat m$.
    fn ln_mean(&self) -> f64 {
        self.max + self.mean.ln()
    }

    /// Relative standard error $s/(\hat m\sqrt{S})$ of the sample mean
    /// (scale-free, so the shift by M cancels).
    fn rel_stderr(&self) -> f64 {
        let n = self.count as f64;
        (self.m2 / (n - 1.0) / n).sqrt() / self.mean
    }
}

/// Estimates $\bar E_w = \exp(|\ln \mathbb{E} e^{|\mathcal{R}_* \bar v|} +
/// \ln \mathbb{E} e^{|R_\kappa(A,I)\bar w|}|) - 1$ (eq. `eq:Ew`) by seeded Monte Carlo.
///
/// $\bar v \sim \mathrm{Uniform}([-C, C]^{\kappa m})$ and $\bar w$ stacks κ
/// i.i.d. draws of `noise`; $|\cdot|$ is the Euclidean norm. Each expectation
/// is the sample mean of `settings.samples` draws from one
/// `ChaCha8Rng::seed_from_u64(settings.seed)` stream (first all $\bar v$, then
/// all $\bar w$), so the two sample means are independent and the result is
/// bit-for-bit reproducible. The means are accumulated as log-mean-exp
/// relative to the running maximum, so $|R\bar v|$ in the hundreds does not
/// overflow.
///
/// **Standard error (delta method):** with $\hat m_j$ the two sample means and
/// $r_j = s_j/(\hat m_j \sqrt{S})$ their relative standard errors,
/// $\mathrm{Var}(\ln \hat m_j) \approx r_j^2$ and, since both logs are ≥ 0 and
/// $1 + \bar E_w = \hat m_v \hat m_w$,
/// $\mathrm{se}(\hat{\bar E}_w) \approx (1+\hat{\bar E}_w)\sqrt{r_v^2 + r_w^2}$.
///
/// For noise without exponential moments (Student-t) the true value is
/// $+\infty$: the sample number is returned but
/// [`EwEstimate::expectation_finite`] is false.
pub fn estimate_ew(lifted: &Lifted, c: f64, noise: &NoiseModel, settings: &EwSettings) -> Result<EwEstimate> {
    settings.validate()?;
    check_positive("c", c)?;
    let r_b = lifted.r_b();
    let r_i = lifted.r_i();
    let (n, km) = (r_b.nrows(), r_b.ncols());
    if noise.dim() != n {
        return Err(BoundsError::invalid(
            "noise dimension",
            noise.dim() as f64,
            &format!("must equal the state dimension n = {n}"),
        ));
    }
    let kappa = lifted.kappa();
    let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
    let mut out = vec![0.0; n];

    let mut v = vec![0.0; km];
    let mut acc_v = LogMeanExp::default();
    for _ in 0..settings.samples {
        v.iter_mut().for_each(|vi| *vi = c * (2.0 * rng.random::<f64>() - 1.0));
        out.fill(0.0);
        mat_vec_accumulate(r_b, &v, &mut out);
        acc_v.push(norm2(&out));
    }

    let mut w = vec![0.0; kappa * n];
    let mut acc_w = LogMeanExp::default();
    for _ in 0..settings.samples {
        for block in w.chunks_exact_mut(n) {
            noise.sample(&mut rng, block);
        }
        out.fill(0.0);
        mat_vec_accumulate(r_i, &w, &mut out);
        acc_w.push(norm2(&out));
    }

    let (ln_mean_v, ln_mean_w) = (acc_v.ln_mean(), acc_w.ln_mean());
    // Only a non-finite draw (an f64 overflow of |R w̄|) can make these non-finite.
    let ln_one_plus_ew_bar = check_computed("ln(1 + E_w)", (ln_mean_v + ln_mean_w).abs())?;
    let ew_bar = ln_one_plus_ew_bar.exp_m1();
    let stderr = (1.0 + ew_bar) * acc_v.rel_stderr().hypot(acc_w.rel_stderr());
    Ok(EwEstimate {
        ew_bar,
        ln_one_plus_ew_bar,
        stderr,
        ln_mean_v,
        ln_mean_w,
        samples: settings.samples,
        seed: settings.seed,
        noise_sub_gaussian: noise.sub_gaussian_sigma().is_some(),
        expectation_finite: exponential_moment_finite(noise),
    })
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // tests compare exactly representable results exactly
mod tests {
    use super::*;
    use lbmpc_plant::mat_from_rows;

    fn lifted(a: &[Vec<f64>], b: &[Vec<f64>], kappa: usize) -> Lifted {
        let (a, b) = (mat_from_rows("A", a).unwrap(), mat_from_rows("B", b).unwrap());
        Lifted::new(a.as_ref(), b.as_ref(), kappa).unwrap()
    }

    fn paper() -> Lifted {
        let c = std::f64::consts::FRAC_1_SQRT_2;
        lifted(&[vec![c, c], vec![-c, c]], &[vec![1.0, 0.2], vec![-0.3, 1.0]], 1)
    }

    fn std_normal_cdf_at_1() -> f64 {
        0.841_344_746_068_542_9 // Φ(1)
    }

    #[test]
    fn same_seed_same_bits_other_seed_other_value() {
        let noise = NoiseModel::gaussian(vec![1.0, 1.0]).unwrap();
        let s = EwSettings { samples: 5000, seed: 42 };
        let (e1, e2) =
            (estimate_ew(&paper(), 3.0, &noise, &s).unwrap(), estimate_ew(&paper(), 3.0, &noise, &s).unwrap());
        assert_eq!(e1.ew_bar.to_bits(), e2.ew_bar.to_bits());
        assert_eq!(e1.stderr.to_bits(), e2.stderr.to_bits());
        let e3 = estimate_ew(&paper(), 3.0, &noise, &EwSettings { seed: 43, ..s }).unwrap();
        assert_ne!(e1.ew_bar.to_bits(), e3.ew_bar.to_bits());
    }

    #[test]
    fn scalar_system_matches_closed_form() {
        // n = m = 1, R* = 2, R_κ(A,I) = 1: E e^{|2v|} = (e^{2C} − 1)/(2C) at C = 1 and
        // E e^{|w|} = 2 e^{1/2} Φ(1) for w ~ N(0, 1).
        let l = lifted(&[vec![0.5]], &[vec![2.0]], 1);
        let noise = NoiseModel::gaussian(vec![1.0]).unwrap();
        let e = estimate_ew(&l, 1.0, &noise, &EwSettings { samples: 200_000, seed: 5 }).unwrap();
        let exact = (2.0_f64.exp() - 1.0) / 2.0 * (2.0 * 0.5_f64.exp() * std_normal_cdf_at_1()) - 1.0;
        assert!((e.ew_bar - exact).abs() < 4.0 * e.stderr, "{} ± {} vs {exact}", e.ew_bar, e.stderr);
        assert!(e.stderr < 0.01 * exact, "stderr {}", e.stderr);
    }

    #[test]
    fn paper_ew_matches_quadrature() {
        // E e^{|B v|} by the midpoint rule on [−3, 3]² (400² cells, error ≪ 1e-4) and
        // E e^{|w|} = 1 + √(2π) e^{1/2} Φ(1) for w ~ N(0, I₂) (|w| is Rayleigh).
        let cells = 400;
        let h = 6.0 / cells as f64;
        let mut sum = 0.0;
        for i in 0..cells {
            for j in 0..cells {
                let (x, y) = (-3.0 + (i as f64 + 0.5) * h, -3.0 + (j as f64 + 0.5) * h);
                sum += (x + 0.2 * y).hypot(-0.3 * x + y).exp();
            }
        }
        let ev = sum / (cells * cells) as f64;
        let ew = 1.0 + (2.0 * std::f64::consts::PI).sqrt() * 0.5_f64.exp() * std_normal_cdf_at_1();
        let exact = ev * ew - 1.0; // ≈ 66.985
        let noise = NoiseModel::gaussian(vec![1.0, 1.0]).unwrap();
        let e = estimate_ew(&paper(), 3.0, &noise, &EwSettings { samples: 200_000, seed: 11 }).unwrap();
        assert!((e.ew_bar - exact).abs() < 4.0 * e.stderr, "{} ± {} vs {exact}", e.ew_bar, e.stderr);
    }

    #[test]
    fn delta_method_stderr_matches_the_spread_over_seeds() {
        let noise = NoiseModel::gaussian(vec![1.0, 1.0]).unwrap();
        let runs: Vec<EwEstimate> = (0..40)
            .map(|seed| estimate_ew(&paper(), 3.0, &noise, &EwSettings { samples: 4000, seed }).unwrap())
            .collect();
        let mean = runs.iter().map(|e| e.ew_bar).sum::<f64>() / runs.len() as f64;
        let sd = (runs.iter().map(|e| (e.ew_bar - mean).powi(2)).sum::<f64>() / (runs.len() - 1) as f64).sqrt();
        let se = runs.iter().map(|e| e.stderr).sum::<f64>() / runs.len() as f64;
        // 40 runs: the sample sd is within ±35% of the truth with overwhelming probability.
        assert!(sd > 0.6 * se && sd < 1.6 * se, "spread {sd} vs reported {se}");
    }

    #[test]
    fn small_excitation_and_noise_give_small_ew() {
        let noise = NoiseModel::gaussian(vec![1e-6, 1e-6]).unwrap();
        let e = estimate_ew(&paper(), 1e-6, &noise, &EwSettings { samples: 1000, seed: 1 }).unwrap();
        // |R* v̄| ≤ ‖B‖·√2·1e-6 and |w̄| ~ 1e-6, so Ē_w ≈ 2e-6 (expm1 keeps the digits).
        assert!(e.ew_bar > 0.0 && e.ew_bar < 1e-5, "{}", e.ew_bar);
        assert!(e.stderr < e.ew_bar);
    }

    #[test]
    fn huge_exponents_stay_in_the_log_domain() {
        // C = 2000: e^{|v|} overflows f64 but ln E e^{|v|} = C − ln C + ln(1 − e^{−C}) is fine.
        // Var(e^{|v|})/m² ≈ C/2, so with 10⁵ draws ln m̂ is within ~0.1 of the truth.
        let l = lifted(&[vec![1.0]], &[vec![1.0]], 1);
        let noise = NoiseModel::gaussian(vec![0.0]).unwrap();
        let c = 2000.0_f64;
        let e = estimate_ew(&l, c, &noise, &EwSettings { samples: 100_000, seed: 2 }).unwrap();
        assert!((e.ln_mean_v - (c - c.ln())).abs() < 0.5, "{}", e.ln_mean_v);
        assert!(e.ln_mean_w.abs() < 1e-15 && e.ln_one_plus_ew_bar.is_finite());
        assert!(e.ew_bar.is_infinite(), "exp overflow is reported as +inf, not NaN");
    }

    #[test]
    fn kappa_two_stacks_kappa_noise_draws() {
        // A = 0, κ = 2: R_κ(A,I) = [A, I] = [0, I], so only the last draw counts and
        // E e^{|R w̄|} = E e^{|w|}; with A = I it is E e^{|w₁ + w₂|} = E e^{√2|w|}.
        let noise = NoiseModel::gaussian(vec![1.0]).unwrap();
        let s = EwSettings { samples: 200_000, seed: 9 };
        let zero = estimate_ew(&lifted(&[vec![0.0]], &[vec![1.0]], 2), 1e-9, &noise, &s).unwrap();
        let want = (2.0 * 0.5_f64.exp() * std_normal_cdf_at_1()).ln();
        // Relative standard error ≈ √(0.88/2e5) ≈ 0.002: 0.01 is ~5σ.
        assert!((zero.ln_mean_w - want).abs() < 0.01, "{} vs {want}", zero.ln_mean_w);
        let id = estimate_ew(&lifted(&[vec![1.0]], &[vec![1.0]], 2), 1e-9, &noise, &s).unwrap();
        // E e^{s|w|} = 2 e^{s²/2} Φ(s) with s = √2: 2e·Φ(√2).
        let want = (2.0 * 1.0_f64.exp() * 0.921_350_396_474_857_5).ln();
        // Relative standard error ≈ √(3.35/2e5) ≈ 0.004: 0.02 is ~5σ.
        assert!((id.ln_mean_w - want).abs() < 0.02, "{} vs {want}", id.ln_mean_w);
    }

    #[test]
    fn student_t_is_flagged() {
        let noise = NoiseModel::student_t(3.0, vec![1.0, 1.0]).unwrap();
        let e = estimate_ew(&paper(), 3.0, &noise, &EwSettings { samples: 1000, seed: 1 }).unwrap();
        assert!(!e.noise_sub_gaussian && !e.expectation_finite);
        assert!(exponential_moment_finite(&NoiseModel::student_t(3.0, vec![0.0]).unwrap()));
        assert!(exponential_moment_finite(&NoiseModel::uniform(vec![1.0]).unwrap()));
    }

    #[test]
    fn bad_settings_are_named() {
        let noise = NoiseModel::gaussian(vec![1.0, 1.0]).unwrap();
        let e = estimate_ew(&paper(), 3.0, &noise, &EwSettings { samples: 0, seed: 1 }).unwrap_err();
        assert_eq!(e.to_string(), "samples = 0 is invalid: must be ≥ 2 (a standard error needs two draws)");
        let e = estimate_ew(&paper(), -1.0, &noise, &EwSettings::default()).unwrap_err();
        assert_eq!(e.to_string(), "c = -1 is invalid: must be finite and > 0");
        let e = estimate_ew(&paper(), 1.0, &NoiseModel::gaussian(vec![1.0]).unwrap(), &EwSettings::default());
        assert!(e.unwrap_err().to_string().starts_with("noise dimension = 1 is invalid"));
    }
}
