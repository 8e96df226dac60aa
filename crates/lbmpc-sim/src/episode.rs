//! One closed-loop episode of Algorithm 1 on the true plant, recorded step
//! by step.

use faer::{Mat, MatRef, Side};
use lbmpc_plant::matrix::{norm_inf, norm2};
use lbmpc_switch::{Controller, ControllerStats, Mode};
use serde::{Deserialize, Serialize};

use crate::closed_loop::{Ended, Flow, Recorder, drive};
use crate::error::{Result, SimError};
use crate::experiment::Experiment;

/// The per-episode numbers of `summary.json`.
///
/// An episode that diverged at step 0 recorded no step: its
/// `final_state_norm`, `mean_state_norm_second_half` and
/// `final_estimation_error` are undefined, NaN here and `null` in JSON
/// (beside `"diverged_at": 0`); a shard manifest reads them back as NaN.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EpisodeSummary {
    /// |x_T|.
    #[serde(deserialize_with = "f64_or_null")]
    pub final_state_norm: f64,
    /// The mean of |x_t| over t = ⌊T/2⌋, …, T.
    #[serde(deserialize_with = "f64_or_null")]
    pub mean_state_norm_second_half: f64,
    /// ‖θ̂_T − θ*‖₂.
    #[serde(deserialize_with = "f64_or_null")]
    pub final_estimation_error: f64,
    /// The fraction of the T inputs computed in MPC mode.
    #[serde(deserialize_with = "f64_or_null")]
    pub mpc_fraction: f64,
    /// Mode switches (decisions with s_{τ+1} ≠ s_τ).
    pub switches: usize,
    /// max_t ‖u_t‖∞ (≤ u_max by construction).
    #[serde(deserialize_with = "f64_or_null")]
    pub max_abs_input: f64,
    /// The step t at which the episode diverged (|x_t| above
    /// `run.divergence_threshold`, or a non-finite state or estimate), or
    /// `None`. A diverged episode ends there: its numbers above are over the
    /// steps 0, …, t−1 it recorded, and it leaves the per-step statistics
    /// from t on (see `ensemble.csv`'s `episodes_running`).
    pub diverged_at: Option<usize>,
}

/// A number that serde_json wrote as `null` because it was NaN (how
/// [`EpisodeSummary`] marks an undefined value) reads back as NaN.
fn f64_or_null<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// One episode, recorded at t = 0, …, T (or up to the step before it
/// diverged).
#[derive(Debug, Clone)]
pub struct EpisodeTrace {
    /// n.
    pub n: usize,
    /// x_t, time-major ((T+1)·n).
    pub x: Vec<f64>,
    /// |x_t| (T+1).
    pub x_norm: Vec<f64>,
    /// ‖θ̂_t − θ*‖₂ (T+1).
    pub est_err: Vec<f64>,
    /// Whether u_t was computed in MPC mode (T+1; entry T repeats the mode
    /// in force after the last decision).
    pub mpc: Vec<bool>,
    /// u_t, time-major (T·m), when the episode was run with
    /// [`run_episode_with_inputs`]; empty otherwise (the ensemble statistics
    /// do not need it).
    pub u: Vec<f64>,
    /// The summary numbers.
    pub summary: EpisodeSummary,
    /// The controller's counters.
    pub stats: ControllerStats,
}

impl EpisodeSummary {
    /// Each number in its range for an episode of `steps` steps (the
    /// norms and the largest input ≥ 0, the MPC fraction in [0, 1], NaN
    /// allowed where nothing was recorded; the switches and the divergence
    /// step at most `steps`), or `FIELD = VALUE: REASON` of the first that
    /// is not. For the per-episode numbers read back from a shard.
    pub fn check(&self, steps: usize) -> std::result::Result<(), String> {
        let non_negative = [
            ("final_state_norm", self.final_state_norm),
            ("mean_state_norm_second_half", self.mean_state_norm_second_half),
            ("final_estimation_error", self.final_estimation_error),
            ("max_abs_input", self.max_abs_input),
        ];
        if let Some((field, v)) = non_negative.iter().find(|(_, v)| *v < 0.0) {
            return Err(format!("{field} = {v}: must be ≥ 0"));
        }
        if self.mpc_fraction < 0.0 || self.mpc_fraction > 1.0 {
            return Err(format!("mpc_fraction = {}: must be in [0, 1]", self.mpc_fraction));
        }
        if self.switches > steps {
            return Err(format!("switches = {}: must be at most steps = {steps}", self.switches));
        }
        if let Some(t) = self.diverged_at.filter(|&t| t > steps) {
            return Err(format!("diverged_at = {t}: must be at most steps = {steps}"));
        }
        Ok(())
    }
}

/// Runs episode `episode` of `exp` for `exp.run.steps` steps with
/// Algorithm 1 in the closed loop ([`crate::closed_loop`]); `progress` is
/// called with the number of steps done since its last call.
pub fn run_episode(exp: &Experiment, episode: usize, progress: &(dyn Fn(usize) + Sync)) -> Result<EpisodeTrace> {
    record_episode(exp, episode, progress, false)
}

/// [`run_episode`], also recording every input u_t in [`EpisodeTrace::u`]
/// (the same episode: recording changes no number).
pub fn run_episode_with_inputs(
    exp: &Experiment,
    episode: usize,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<EpisodeTrace> {
    record_episode(exp, episode, progress, true)
}

/// The episode, with its inputs recorded if `inputs`.
pub(crate) fn record_episode(
    exp: &Experiment,
    episode: usize,
    progress: &(dyn Fn(usize) + Sync),
    inputs: bool,
) -> Result<EpisodeTrace> {
    let fail = |message: String| SimError::Run { file: exp.file.clone(), episode, message };
    let (n, m, steps) = (exp.n(), exp.m(), exp.run.steps);
    let mut controller = Controller::new(exp.controller.clone()).map_err(|e| fail(e.to_string()))?;
    let theta = exp.plant.theta();
    let mut recorder = RunRecorder {
        theta: theta.as_ref(),
        err_norm: ErrorNorm::new(n, n + m),
        threshold: exp.run.divergence_threshold,
        steps,
        trace: EpisodeTrace {
            n,
            x: Vec::with_capacity((steps + 1) * n),
            x_norm: Vec::with_capacity(steps + 1),
            est_err: Vec::with_capacity(steps + 1),
            mpc: Vec::with_capacity(steps + 1),
            u: Vec::with_capacity(if inputs { steps * m } else { 0 }),
            summary: EpisodeSummary {
                final_state_norm: 0.0,
                mean_state_norm_second_half: 0.0,
                final_estimation_error: 0.0,
                mpc_fraction: 0.0,
                switches: 0,
                max_abs_input: 0.0,
                diverged_at: None,
            },
            stats: ControllerStats::default(),
        },
        pending: (0.0, 0.0),
        inputs,
        max_abs_input: 0.0,
        mpc_steps: 0,
    };
    let ended =
        drive(&exp.episode_setup(episode), &mut controller, &mut recorder, progress).map_err(|e| fail(e.message))?;
    let diverged_at = match ended {
        Ended::Completed => None,
        Ended::Stopped(t) | Ended::BrokeDown(t) => Some(t),
    };
    let RunRecorder { mut trace, max_abs_input, mpc_steps, .. } = recorder;
    let recorded = trace.x_norm.len();
    let decisions = recorded.min(steps).max(1);
    let second_half = &trace.x_norm[recorded.saturating_sub(1) / 2..];
    let last = |v: &[f64]| v.last().copied().unwrap_or(f64::NAN);
    trace.stats = *controller.stats();
    trace.summary = EpisodeSummary {
        final_state_norm: last(&trace.x_norm),
        // Undefined (NaN) when nothing was recorded, not the −0.0 of an empty sum.
        mean_state_norm_second_half: if second_half.is_empty() {
            f64::NAN
        } else {
            second_half.iter().sum::<f64>() / second_half.len() as f64
        },
        final_estimation_error: last(&trace.est_err),
        mpc_fraction: mpc_steps as f64 / decisions as f64,
        switches: trace.stats.switches,
        max_abs_input,
        diverged_at,
    };
    Ok(trace)
}

/// What `lbmpc run` records of an episode of Algorithm 1: every x_t, |x_t|,
/// ‖θ̂_t − θ*‖₂ and the mode of u_t; the episode stops at the first state
/// above the divergence threshold or with a non-finite estimate.
struct RunRecorder<'a> {
    theta: MatRef<'a, f64>,
    err_norm: ErrorNorm,
    threshold: f64,
    steps: usize,
    trace: EpisodeTrace,
    /// |x_t| and ‖θ̂_t − θ*‖₂ of the state awaiting its input.
    pending: (f64, f64),
    /// Whether u_t is recorded.
    inputs: bool,
    max_abs_input: f64,
    mpc_steps: usize,
}

impl RunRecorder<'_> {
    /// Records x_t with the numbers of [`RunRecorder::pending`].
    fn record(&mut self, x: &[f64], mpc: bool) {
        let (x_norm, est_err) = self.pending;
        self.trace.x.extend_from_slice(x);
        self.trace.x_norm.push(x_norm);
        self.trace.est_err.push(est_err);
        self.trace.mpc.push(mpc);
    }
}

impl Recorder<Controller> for RunRecorder<'_> {
    fn state(&mut self, t: usize, x: &[f64], controller: &Controller) -> Flow {
        let x_norm = norm2(x);
        let est_err = self.err_norm.of(controller.theta_hat(), self.theta);
        if x_norm.is_nan() || x_norm > self.threshold || !est_err.is_finite() {
            return Flow::Stop;
        }
        self.pending = (x_norm, est_err);
        if t == self.steps {
            // The mode in force after the last decision.
            self.record(x, controller.mode() == Mode::Mpc);
        }
        Flow::Continue
    }

    fn input(&mut self, _t: usize, x: &[f64], u: &[f64], controller: &Controller) {
        let mpc = controller.mode() == Mode::Mpc;
        self.record(x, mpc);
        if self.inputs {
            self.trace.u.extend_from_slice(u);
        }
        self.mpc_steps += usize::from(mpc);
        self.max_abs_input = self.max_abs_input.max(norm_inf(u));
    }
}

/// ‖θ̂ − θ*‖₂ every step, cheaply: the square root of the largest
/// eigenvalue of the n × n Gram matrix D Dᵀ of D = θ̂ − θ*, in closed form
/// for n ≤ 2 and by faer's symmetric eigensolver otherwise. Exact up to
/// round-off (relative ~ε for the largest eigenvalue), unlike an SVD it
/// costs O(n²(n+m)) flops for small n.
pub struct ErrorNorm {
    n: usize,
    cols: usize,
    /// D/s, row-major (n × cols), s the largest |D_ij|.
    d: Vec<f64>,
    gram: Mat<f64>,
}

impl ErrorNorm {
    /// The workspace for θ of `n` rows and `cols` = n + m columns.
    pub fn new(n: usize, cols: usize) -> Self {
        Self { n, cols, d: vec![0.0; n * cols], gram: Mat::zeros(n, n) }
    }

    /// ‖θ̂ − θ*‖₂ (the largest singular value of the difference).
    pub fn of(&mut self, theta_hat: MatRef<'_, f64>, theta: MatRef<'_, f64>) -> f64 {
        let (n, cols) = (self.n, self.cols);
        for i in 0..n {
            for j in 0..cols {
                self.d[i * cols + j] = theta_hat[(i, j)] - theta[(i, j)];
            }
        }
        // Scale by the largest entry so the squares neither overflow nor underflow.
        let scale = self.d.iter().fold(0.0_f64, |s, v| s.max(v.abs()));
        if scale == 0.0 || !scale.is_finite() {
            return scale;
        }
        self.d.iter_mut().for_each(|v| *v /= scale);
        let d = &self.d;
        for i in 0..n {
            for k in 0..=i {
                let s: f64 =
                    d[i * cols..(i + 1) * cols].iter().zip(&d[k * cols..(k + 1) * cols]).map(|(a, b)| a * b).sum();
                self.gram[(i, k)] = s;
                self.gram[(k, i)] = s;
            }
        }
        let lambda_max = match n {
            1 => self.gram[(0, 0)],
            2 => {
                let (a, b, c) = (self.gram[(0, 0)], self.gram[(0, 1)], self.gram[(1, 1)]);
                let half = 0.5 * (a - c);
                0.5 * (a + c) + half.hypot(b)
            }
            _ => self
                .gram
                .self_adjoint_eigenvalues(Side::Lower)
                .ok()
                .and_then(|ev| ev.last().copied())
                .unwrap_or(f64::NAN),
        };
        scale * lambda_max.max(0.0).sqrt()
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // exact values compared exactly
mod tests {
    use super::*;
    use lbmpc_plant::matrix::spectral_norm;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn the_cheap_error_norm_matches_the_svd() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for (n, cols) in [(1, 2), (2, 4), (3, 4), (4, 7)] {
            for _ in 0..50 {
                let scale = 10f64.powi(rng.random_range(-8..8));
                let a = Mat::from_fn(n, cols, |_, _| scale * (2.0 * rng.random::<f64>() - 1.0));
                let zero = Mat::<f64>::zeros(n, cols);
                let exact = spectral_norm(a.as_ref());
                let cheap = ErrorNorm::new(n, cols).of(a.as_ref(), zero.as_ref());
                assert!((cheap - exact).abs() <= 1e-12 * exact, "{n}×{cols}: {cheap} vs {exact}");
            }
        }
        let zero = Mat::<f64>::zeros(2, 4);
        assert!(ErrorNorm::new(2, 4).of(zero.as_ref(), zero.as_ref()) == 0.0);
    }

    /// Divergence is a non-finite number, an estimator or MPC failure (and an
    /// out-of-range setting, as before the controller errors were merged
    /// into `InputError`); a wrong length or an out-of-order call is a misuse.
    #[test]
    fn only_numerical_breakdowns_count_as_divergence() {
        use lbmpc_plant::InputError;
        use lbmpc_switch::SwitchError;
        let non_finite = InputError::NonFinite { what: "x".into(), index: "0".into(), value: f64::NAN };
        let numerical = |e: SwitchError| e.to_policy_error("algorithm1").is_numerical();
        assert!(numerical(SwitchError::Input(non_finite)));
        assert!(numerical(SwitchError::Input(InputError::invalid("c", 7.0, "must be < u_max"))));
        let mpc = lbmpc_mpc::MpcError::Input(InputError::invalid("kappa", 0.0, "must be ≥ 1"));
        assert!(numerical(SwitchError::Mpc(mpc)));
        let length = InputError::Length { what: "x".into(), expected: 2, got: 3 };
        assert!(!numerical(SwitchError::Input(length)));
        assert!(!numerical(SwitchError::Input(InputError::order("observe", "input() must come first"))));
        assert!(!numerical(SwitchError::Input(InputError::shape("r", "2×2", "3×3"))));
    }

    #[test]
    fn episode_streams_depend_only_on_seed_episode_and_purpose() {
        use crate::closed_loop::{Stream, episode_rng};
        use rand::Rng;
        let draw = |seed, e, p| episode_rng(seed, e, p).next_u64();
        assert_eq!(draw(1, 3, Stream::Noise), draw(1, 3, Stream::Noise));
        assert_ne!(draw(1, 3, Stream::Noise), draw(1, 3, Stream::Excitation));
        assert_ne!(draw(1, 3, Stream::Noise), draw(1, 4, Stream::Noise));
        assert_ne!(draw(1, 3, Stream::Noise), draw(2, 3, Stream::Noise));
    }
}
