//! Process-noise models w_t (docs/spec.md §1).
//!
//! The paper assumes i.i.d., zero-mean, sub-Gaussian noise with diagonal
//! covariance; its experiment uses N(0, I). Besides the Gaussian, lbmpc ships
//! uniform and scaled Rademacher noise (both sub-Gaussian) and a Student-t
//! model, which is heavy-tailed and **not** sub-Gaussian — it is there to
//! stress-test the controller outside the paper's assumptions, and
//! [`Noise::sub_gaussian_sigma`] says so by returning `None`.

use rand::{Rng, RngExt};
use rand_distr::{Distribution, StandardNormal, StudentT};

use crate::error::{InputError, Result};

/// A noise model: draws w ∈ ℝⁿ from a caller-provided RNG, so runs are
/// reproducible from the RNG's seed.
pub trait Noise {
    /// Dimension n of w.
    fn dim(&self) -> usize;
    /// Writes one draw into `out` (`out.len() == dim()`).
    fn sample<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut [f64]);
    /// The diagonal of Cov(w) (∞ where the variance does not exist).
    fn covariance_diag(&self) -> Vec<f64>;
    /// A sub-Gaussian parameter σ_w valid for every component (E e^{λw_i} ≤
    /// e^{λ²σ_w²/2}), or `None` if the model is not sub-Gaussian.
    fn sub_gaussian_sigma(&self) -> Option<f64>;
}

/// The shipped noise models. Per-component parameters are vectors of length n.
#[derive(Debug, Clone, PartialEq)]
pub enum NoiseModel {
    /// w_i ~ N(0, std_i²) independent (the paper's experiment: std = 1).
    Gaussian {
        /// Per-component standard deviations (≥ 0).
        std: Vec<f64>,
    },
    /// w_i ~ Uniform[−h_i, h_i].
    Uniform {
        /// Per-component half widths (≥ 0).
        half_width: Vec<f64>,
    },
    /// w_i = s_i·ε_i with ε_i = ±1 equally likely.
    Rademacher {
        /// Per-component scales (≥ 0).
        scale: Vec<f64>,
    },
    /// w_i = s_i·T_i with T_i Student-t with `dof` degrees of freedom —
    /// heavy-tailed, not sub-Gaussian.
    StudentT {
        /// Degrees of freedom ν > 0.
        dof: f64,
        /// Per-component scales (≥ 0).
        scale: Vec<f64>,
    },
}

fn check_scales(name: &str, v: &[f64]) -> Result<()> {
    if v.is_empty() {
        return Err(InputError::invalid(format!("{name} (length)"), 0.0, "needs one entry per state component"));
    }
    for (i, &s) in v.iter().enumerate() {
        if !s.is_finite() || s < 0.0 {
            return Err(InputError::invalid(format!("{name}[{i}]"), s, "must be finite and ≥ 0"));
        }
    }
    Ok(())
}

impl NoiseModel {
    /// Gaussian noise with per-component standard deviations.
    pub fn gaussian(std: Vec<f64>) -> Result<Self> {
        check_scales("noise.std", &std)?;
        Ok(Self::Gaussian { std })
    }

    /// Uniform noise on [−h_i, h_i].
    pub fn uniform(half_width: Vec<f64>) -> Result<Self> {
        check_scales("noise.half_width", &half_width)?;
        Ok(Self::Uniform { half_width })
    }

    /// Scaled Rademacher noise.
    pub fn rademacher(scale: Vec<f64>) -> Result<Self> {
        check_scales("noise.scale", &scale)?;
        Ok(Self::Rademacher { scale })
    }

    /// Scaled Student-t noise with ν = `dof` > 0.
    pub fn student_t(dof: f64, scale: Vec<f64>) -> Result<Self> {
        if !dof.is_finite() || dof <= 0.0 {
            return Err(InputError::invalid("noise.dof", dof, "degrees of freedom must be finite and > 0"));
        }
        check_scales("noise.scale", &scale)?;
        Ok(Self::StudentT { dof, scale })
    }

    fn params(&self) -> &[f64] {
        match self {
            Self::Gaussian { std } => std,
            Self::Uniform { half_width } => half_width,
            Self::Rademacher { scale } | Self::StudentT { scale, .. } => scale,
        }
    }
}

fn max_of(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |a, &b| a.max(b))
}

impl Noise for NoiseModel {
    fn dim(&self) -> usize {
        self.params().len()
    }

    fn sample<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut [f64]) {
        debug_assert_eq!(out.len(), self.dim());
        match self {
            Self::Gaussian { std } => {
                for (o, s) in out.iter_mut().zip(std) {
                    let z: f64 = StandardNormal.sample(rng);
                    *o = s * z;
                }
            }
            Self::Uniform { half_width } => {
                for (o, h) in out.iter_mut().zip(half_width) {
                    *o = h * (2.0 * rng.random::<f64>() - 1.0);
                }
            }
            Self::Rademacher { scale } => {
                for (o, s) in out.iter_mut().zip(scale) {
                    *o = if rng.random::<bool>() { *s } else { -*s };
                }
            }
            Self::StudentT { dof, scale } => {
                // Validated in the constructor; a direct enum literal with a bad
                // ν falls back to a Cauchy-like ν = 1 rather than panicking.
                let t = StudentT::new(*dof).unwrap_or_else(|_| StudentT::new(1.0).expect("ν = 1 is valid"));
                for (o, s) in out.iter_mut().zip(scale) {
                    *o = s * t.sample(rng);
                }
            }
        }
    }

    fn covariance_diag(&self) -> Vec<f64> {
        match self {
            Self::Gaussian { std } => std.iter().map(|s| s * s).collect(),
            Self::Uniform { half_width } => half_width.iter().map(|h| h * h / 3.0).collect(),
            Self::Rademacher { scale } => scale.iter().map(|s| s * s).collect(),
            Self::StudentT { dof, scale } => {
                scale.iter().map(|s| if *dof > 2.0 { s * s * dof / (dof - 2.0) } else { f64::INFINITY }).collect()
            }
        }
    }

    fn sub_gaussian_sigma(&self) -> Option<f64> {
        match self {
            Self::Gaussian { std } => Some(max_of(std)),
            // Uniform[−h, h] and ±s are strictly sub-Gaussian: the variance
            // proxy equals the variance (h²/3, resp. s²).
            Self::Uniform { half_width } => Some(max_of(half_width) / 3.0_f64.sqrt()),
            Self::Rademacher { scale } => Some(max_of(scale)),
            Self::StudentT { .. } => None,
        }
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // tests compare exactly representable results exactly
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn sample_var(model: &NoiseModel, draws: usize) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let n = model.dim();
        let mut acc = vec![0.0; n];
        let mut w = vec![0.0; n];
        for _ in 0..draws {
            model.sample(&mut rng, &mut w);
            for (a, v) in acc.iter_mut().zip(&w) {
                *a += v * v;
            }
        }
        acc.iter().map(|a| a / draws as f64).collect()
    }

    #[test]
    fn empirical_variances_match_the_reported_covariance() {
        let models = [
            NoiseModel::gaussian(vec![1.0, 2.0]).unwrap(),
            NoiseModel::uniform(vec![1.0, 3.0]).unwrap(),
            NoiseModel::rademacher(vec![0.5, 1.5]).unwrap(),
            NoiseModel::student_t(5.0, vec![1.0, 1.0]).unwrap(),
        ];
        for model in &models {
            let emp = sample_var(model, 200_000);
            for (e, c) in emp.iter().zip(model.covariance_diag()) {
                // 200k draws: relative standard error of a variance ≲ 1.5% for
                // these (Student-t ν = 5 has kurtosis 9 → ≈ 0.7%·√(8)…); 5% is > 3σ.
                assert!((e - c).abs() <= 0.05 * c, "{model:?}: empirical {e} vs {c}");
            }
        }
    }

    #[test]
    fn student_t_is_not_sub_gaussian_and_the_others_are() {
        assert_eq!(NoiseModel::student_t(3.0, vec![1.0]).unwrap().sub_gaussian_sigma(), None);
        assert_eq!(NoiseModel::gaussian(vec![0.5, 2.0]).unwrap().sub_gaussian_sigma(), Some(2.0));
        assert!(NoiseModel::student_t(1.5, vec![1.0]).unwrap().covariance_diag()[0].is_infinite());
    }

    #[test]
    fn bad_parameters_are_named() {
        let err = NoiseModel::gaussian(vec![1.0, -1.0]).unwrap_err();
        assert!(err.to_string().contains("noise.std[1]"), "{err}");
        let err = NoiseModel::student_t(0.0, vec![1.0]).unwrap_err();
        assert!(err.to_string().contains("noise.dof"), "{err}");
        assert!(NoiseModel::uniform(vec![]).is_err());
    }
}
