//! Settings of the numerical verification ([`run_checks`](crate::run_checks)).

use faer::Mat;
use lbmpc_plant::{InputError, mat_from_rows};
use serde::{Deserialize, Serialize};

use crate::error::{BoundsError, Result, check_open, check_positive};
use crate::inputs::TheoremInputs;

/// How much to sample, and the closed-loop data that [`TheoremInputs`] does
/// not carry (ψ, θ̂_0, x_0, δ; c_PE and p_PE of Lemma `lemma_BMSB`).
///
/// Users write `CheckSettings { samples: 8, seed: 3, ..Default::default() }`.
/// The defaults make `run_checks` take a few seconds on the paper's
/// configuration in release mode.
///
/// Mapping from an experiment config (docs/spec.md §8): `[bounds] samples, seed,
/// delta, c_pe, p_pe`; `[estimator] psi, a0, b0`; `[run] x0`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CheckSettings {
    /// States sampled per scale (> 0); each state-based item evaluates
    /// `samples × scales.len()` states.
    pub samples: usize,
    /// Master seed. Sample k of item i uses the RNG
    /// `ChaCha8Rng::seed_from_u64(sample_seed(seed, i, k))`
    /// ([`sample_seed`](crate::sample_seed)), so every reported worst case is
    /// reproducible from this seed and its `sample` index. It is also the
    /// base seed of the closed-loop episodes ([`Episodes`](crate::Episodes)):
    /// episode e has the noise and excitation streams of `lbmpc run`'s
    /// episode e with `run.seed` = this seed.
    pub seed: u64,
    /// The norms |x| at which states are drawn (directions uniform on the
    /// sphere); finite and > 0.
    pub scales: Vec<f64>,
    /// Perturbation sizes ‖θ̂ − θ*‖₂ of the Lipschitz items (finite, > 0).
    pub perturbations: Vec<f64>,
    /// Draws of (w, v) per case of Lemma `lemma_BMSB` (≥ 2). The worst case
    /// found is re-estimated with 4× as many independent draws.
    pub bmsb_draws: usize,
    /// c_PE of Lemma `lemma_BMSB`. `None`: the level on the grid
    /// $c_k = c_0 2^{k}$, $k = -16..4$, $c_0 = \max(\min_i \Sigma_{W,ii}, C^2/3)$,
    /// that maximizes $c\,\hat p_{\mathrm{PE}}(c)$ (the tightest estimation bound).
    pub c_pe: Option<f64>,
    /// p_PE ∈ (0, 1] of Lemma `lemma_BMSB` (needs `c_pe`). `None`: the
    /// Monte Carlo estimate is used.
    pub p_pe: Option<f64>,
    /// Confidence δ ∈ (0, 1) of Proposition `non-asymp bound`.
    pub delta: f64,
    /// RLS regularization ψ > 0 (eq. `RLS`).
    pub psi: f64,
    /// Â_0 (n×n rows); `None`: the identity.
    pub a0: Option<Vec<Vec<f64>>>,
    /// B̂_0 (n×m rows); `None`: zeros.
    pub b0: Option<Vec<Vec<f64>>>,
    /// Initial state of the closed-loop episodes; `None`: the origin.
    pub x0: Option<Vec<f64>>,
    /// Closed-loop episodes of the estimation-bound item (≥ 1): episodes
    /// 0, …, `episodes` − 1 of the closed loop.
    pub episodes: usize,
    /// Steps per episode (≥ 2); `None`: 2·T_burn-in.
    pub steps: Option<u64>,
    /// The largest T_burn-in searched and the largest episode length (≥ 2).
    pub max_steps: u64,
    /// The sampling of item `slya1` (Proposition `SLya1`).
    pub slya1: Slya1Settings,
}

impl Default for CheckSettings {
    fn default() -> Self {
        Self {
            samples: 64,
            seed: 1,
            scales: vec![0.01, 0.1, 1.0, 3.0, 10.0, 30.0, 100.0, 1000.0],
            perturbations: vec![1e-2, 1e-4],
            bmsb_draws: 256,
            c_pe: None,
            p_pe: None,
            delta: 0.05,
            psi: 0.1,
            a0: None,
            b0: None,
            x0: None,
            episodes: 20,
            steps: None,
            max_steps: 20_000,
            slya1: Slya1Settings::default(),
        }
    }
}

fn check_list(name: &str, values: &[f64]) -> Result<()> {
    if values.is_empty() {
        return Err(BoundsError::invalid(&format!("{name} (length)"), 0.0, "needs at least one value"));
    }
    for (i, &v) in values.iter().enumerate() {
        check_positive(&format!("{name}[{i}]"), v)?;
    }
    Ok(())
}

impl CheckSettings {
    /// Checks the ranges of every field, naming the first bad one. Shapes of
    /// `a0`, `b0`, `x0` are checked against the model by
    /// [`run_checks`](crate::run_checks).
    pub fn validate(&self) -> Result<()> {
        if self.samples == 0 {
            return Err(BoundsError::invalid("samples", 0.0, "must be > 0"));
        }
        check_list("scales", &self.scales)?;
        check_list("perturbations", &self.perturbations)?;
        if self.bmsb_draws < 2 {
            return Err(BoundsError::invalid("bmsb_draws", self.bmsb_draws as f64, "must be ≥ 2"));
        }
        if let Some(c_pe) = self.c_pe {
            check_positive("c_pe", c_pe)?;
        }
        if let Some(p_pe) = self.p_pe {
            if !p_pe.is_finite() || p_pe <= 0.0 || p_pe > 1.0 {
                return Err(BoundsError::invalid("p_pe", p_pe, "must be in (0, 1] (a probability)"));
            }
            if self.c_pe.is_none() {
                return Err(BoundsError::invalid("p_pe", p_pe, "needs c_pe: p_PE is the probability for a given c_PE"));
            }
        }
        check_open("delta", self.delta, 0.0, 1.0)?;
        check_positive("psi", self.psi)?;
        if self.episodes == 0 {
            return Err(BoundsError::invalid("episodes", 0.0, "must be ≥ 1"));
        }
        if let Some(steps) = self.steps.filter(|&s| s < 2) {
            return Err(BoundsError::invalid("steps", steps as f64, "must be ≥ 2"));
        }
        if self.max_steps < 2 {
            return Err(BoundsError::invalid("max_steps", self.max_steps as f64, "must be ≥ 2"));
        }
        self.slya1.validate()
    }

    /// θ̂_0 = (Â_0, B̂_0) for the model of `inputs` (defaults: I, 0), checked.
    pub(crate) fn theta0(&self, inputs: &TheoremInputs) -> Result<(Mat<f64>, Mat<f64>)> {
        let (n, m) = (inputs.n(), inputs.m());
        let a0 = match &self.a0 {
            Some(rows) => mat_from_rows("a0", rows)?,
            None => Mat::identity(n, n),
        };
        let b0 = match &self.b0 {
            Some(rows) => mat_from_rows("b0", rows)?,
            None => Mat::zeros(n, m),
        };
        for (what, mat, rows, cols) in [("a0", &a0, n, n), ("b0", &b0, n, m)] {
            if mat.nrows() != rows || mat.ncols() != cols {
                return Err(InputError::Shape {
                    what: what.to_owned(),
                    expected: format!("{rows}×{cols}"),
                    got: format!("{}×{}", mat.nrows(), mat.ncols()),
                }
                .into());
            }
        }
        Ok((a0, b0))
    }

    /// x_0 for the model of `inputs` (default: the origin), checked.
    pub(crate) fn initial_state(&self, inputs: &TheoremInputs) -> Result<Vec<f64>> {
        let n = inputs.n();
        let x0 = self.x0.clone().unwrap_or_else(|| vec![0.0; n]);
        lbmpc_plant::matrix::check_len("x0", &x0, n)?;
        lbmpc_plant::matrix::check_finite_vec("x0", &x0)?;
        Ok(x0)
    }
}

/// How the `slya1` item samples. Users write
/// `Slya1Settings { episodes: 8, ..Default::default() }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Slya1Settings {
    /// Closed-loop episodes whose histories supply the points (≥ 1).
    pub episodes: usize,
    /// Steps per episode (≥ 1); the points are decision times in it.
    pub steps: u64,
    /// Points per episode (≥ 1): decision indices τ_j = ⌊(D−1)(j/(P−1))²⌋
    /// (D decisions, P points, duplicates dropped), dense in the transient.
    pub points: usize,
    /// Draws of (v̄, w̄) per point (≥ 2).
    pub noise_draws: usize,
    /// The threshold c₄ ∈ (0, c₃/2) of ρ (eq. `eq:rhodefinition`); `None`:
    /// c₃/16 (small enough that ρ meets eq. `eq:lemma2_2` on the shipped
    /// configs; c₃/4 does not, docs/errata.md T-3).
    pub c4: Option<f64>,
    /// Monte Carlo draws of Ē_w (≥ 2; seed = the check's seed).
    pub ew_samples: usize,
}

impl Default for Slya1Settings {
    fn default() -> Self {
        Self { episodes: 4, steps: 2000, points: 24, noise_draws: 400, c4: None, ew_samples: 100_000 }
    }
}

impl Slya1Settings {
    /// Checks the counts (c₄ needs c₃ and is checked by the item).
    pub fn validate(&self) -> Result<()> {
        for (name, value, min) in [
            ("slya1.episodes", self.episodes as u64, 1),
            ("slya1.steps", self.steps, 1),
            ("slya1.points", self.points as u64, 1),
            ("slya1.noise_draws", self.noise_draws as u64, 2),
            ("slya1.ew_samples", self.ew_samples as u64, 2),
        ] {
            if value < min {
                return Err(BoundsError::invalid(name, value as f64, &format!("must be ≥ {min}")));
            }
        }
        if let Some(c4) = self.c4 {
            check_positive("slya1.c4", c4)?;
        }
        Ok(())
    }
}
