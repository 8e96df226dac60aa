//! The closed loop: one episode of any [`Policy`] on the true plant.
//!
//! Every runner of the workspace steps plant, noise and controller here and
//! only here — `lbmpc run` ([`crate::run_episode`]), `lbmpc compare`, the
//! tube and the Python package — so a change to the loop (a new plant
//! feature, a new stopping rule) is made once and every command sees the
//! same episodes. Per step t = 0, 1, …, T:
//!
//! 1. [`Recorder::state`] sees x_t (at t = T the last state; the episode
//!    then ends). It may stop the episode here, e.g. at a divergence
//!    threshold.
//! 2. The policy computes u_t from x_t, drawing its excitation from the
//!    episode's [`Stream::Excitation`]; [`Recorder::input`] sees u_t.
//! 3. w_t is drawn from the episode's [`Stream::Noise`] and
//!    x_{t+1} = A x_t + B u_t + w_t.
//! 4. The policy observes x_{t+1}.
//!
//! A numerical breakdown ([`PolicyFailure::Numerical`](lbmpc_plant::PolicyFailure),
//! or a non-finite x_{t+1}) ends the episode with [`Ended::BrokeDown`]; a
//! misuse of the policy is an error. The two streams depend only on
//! (seed, episode) ([`episode_rng`]), so episode e is the same episode in
//! every command.

use lbmpc_plant::{LinearPlant, Noise, NoiseModel, Policy, PolicyError};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The purpose of a random stream: each episode draws its plant noise and
/// its excitation from separate streams.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// The process noise w_t.
    Noise = 0,
    /// The controller's excitation v̄_τ.
    Excitation = 1,
}

/// The random stream of episode `episode` for `purpose`: ChaCha8 keyed by
/// `seed`, with stream number 2·episode + purpose, so it depends only on
/// (seed, episode, purpose) — not on threads or on the other episodes.
pub fn episode_rng(seed: u64, episode: usize, purpose: Stream) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(2 * episode as u64 + purpose as u64);
    rng
}

/// Steps between two progress reports of an episode.
pub const PROGRESS_CHUNK: usize = 250;

/// Whether the episode goes on after [`Recorder::state`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Compute the input and step the plant.
    Continue,
    /// End the episode at this state ([`Ended::Stopped`]).
    Stop,
}

/// How an episode of [`drive`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ended {
    /// All T steps ran; the recorder saw x_T.
    Completed,
    /// [`Recorder::state`] stopped it at x_t (t given).
    Stopped(usize),
    /// The loop broke down numerically at step t: the policy refused x_t
    /// (input) or x_t (observe, with t the step of the observed state), or
    /// the plant produced a non-finite x_t.
    BrokeDown(usize),
}

/// What a runner records of an episode; the loop calls it at every step.
pub trait Recorder<P: ?Sized> {
    /// x_t, before its input (t = 0, …, T). At t = T the episode ends after
    /// this call ([`Ended::Completed`], or [`Ended::Stopped`] at T if it
    /// returns [`Flow::Stop`]).
    fn state(&mut self, t: usize, x: &[f64], policy: &P) -> Flow;

    /// u_t, just computed by `policy` for x_t (t < T).
    fn input(&mut self, t: usize, x: &[f64], u: &[f64], policy: &P);
}

/// One episode of the closed loop: the true plant, its noise, x_0, the
/// number of steps T, and the episode's index and seed, which fix its two
/// random streams.
#[derive(Debug, Clone, Copy)]
pub struct EpisodeSetup<'a> {
    /// The true plant x⁺ = A x + B u + w.
    pub plant: &'a LinearPlant,
    /// The distribution of w_t.
    pub noise: &'a NoiseModel,
    /// x_0 (length n).
    pub x0: &'a [f64],
    /// T.
    pub steps: usize,
    /// The base seed of the ensemble.
    pub seed: u64,
    /// The episode's index e.
    pub episode: usize,
}

/// Runs the episode `setup` with `policy` (fresh or reset), calling
/// `recorder` at every step and `progress` with the steps done since its
/// last call (every [`PROGRESS_CHUNK`] steps, and the rest of the T steps
/// at the end, diverged or not).
///
/// # Errors
/// The policy's [`PolicyError`] when it reports a misuse (a wrong length,
/// an out-of-order call); numerical breakdowns end the episode instead.
pub fn drive<P, R>(
    setup: &EpisodeSetup<'_>,
    policy: &mut P,
    recorder: &mut R,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Ended, PolicyError>
where
    P: Policy + ?Sized,
    R: Recorder<P> + ?Sized,
{
    let (n, m, steps) = (setup.plant.n(), setup.plant.m(), setup.steps);
    let mut noise_rng = episode_rng(setup.seed, setup.episode, Stream::Noise);
    let mut excitation_rng = episode_rng(setup.seed, setup.episode, Stream::Excitation);
    let mut x = setup.x0.to_vec();
    let (mut x_next, mut u, mut w) = (vec![0.0; n], vec![0.0; m], vec![0.0; n]);
    let mut reported = 0;
    let mut ended = Ended::Completed;
    for t in 0..=steps {
        if recorder.state(t, &x, policy) == Flow::Stop {
            ended = Ended::Stopped(t);
            break;
        }
        if t == steps {
            break;
        }
        match policy.input(&x, &mut excitation_rng, &mut u) {
            Ok(()) => {}
            Err(e) if e.is_numerical() => {
                ended = Ended::BrokeDown(t);
                break;
            }
            Err(e) => return Err(e),
        }
        recorder.input(t, &x, &u, policy);
        setup.noise.sample(&mut noise_rng, &mut w);
        setup.plant.step_unchecked(&x, &u, &w, &mut x_next);
        if x_next.iter().any(|v| !v.is_finite()) {
            ended = Ended::BrokeDown(t + 1);
            break;
        }
        match policy.observe(&x_next) {
            Ok(()) => {}
            Err(e) if e.is_numerical() => {
                ended = Ended::BrokeDown(t + 1);
                break;
            }
            Err(e) => return Err(e),
        }
        std::mem::swap(&mut x, &mut x_next);
        if (t + 1) % PROGRESS_CHUNK == 0 {
            progress(PROGRESS_CHUNK);
            reported += PROGRESS_CHUNK;
            crate::interrupt::poll();
        }
    }
    progress(steps - reported);
    Ok(ended)
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::{Mat, MatRef};
    use lbmpc_plant::{PolicyFailure, PolicyStats};
    use rand::Rng;

    /// u = −gain·x with no estimate; fails as told at a given step.
    struct Gain {
        gain: f64,
        steps: usize,
        fail_at: Option<(usize, PolicyFailure)>,
    }

    impl Policy for Gain {
        fn name(&self) -> &str {
            "gain"
        }

        fn input(&mut self, x: &[f64], _rng: &mut dyn Rng, u: &mut [f64]) -> Result<(), PolicyError> {
            if let Some((t, failure)) = self.fail_at
                && t == self.steps
            {
                return Err(PolicyError::with("gain", failure, "told to"));
            }
            u[0] = -self.gain * x[0];
            self.steps += 1;
            Ok(())
        }

        fn observe(&mut self, _x_next: &[f64]) -> Result<(), PolicyError> {
            Ok(())
        }

        fn theta_hat(&self) -> Option<MatRef<'_, f64>> {
            None
        }

        fn stats(&self) -> PolicyStats {
            PolicyStats { steps: self.steps, ..PolicyStats::default() }
        }

        fn reset(&mut self) {
            self.steps = 0;
        }
    }

    /// Records |x_t| and stops above `stop`.
    struct Norms {
        x: Vec<f64>,
        u: Vec<f64>,
        stop: f64,
    }

    impl<P: ?Sized> Recorder<P> for Norms {
        fn state(&mut self, _t: usize, x: &[f64], _policy: &P) -> Flow {
            self.x.push(x[0]);
            if x[0].abs() > self.stop { Flow::Stop } else { Flow::Continue }
        }

        fn input(&mut self, _t: usize, _x: &[f64], u: &[f64], _policy: &P) {
            self.u.push(u[0]);
        }
    }

    fn setup<'a>(plant: &'a LinearPlant, noise: &'a NoiseModel, x0: &'a [f64]) -> EpisodeSetup<'a> {
        EpisodeSetup { plant, noise, x0, steps: 600, seed: 7, episode: 3 }
    }

    #[test]
    fn the_loop_steps_the_plant_with_the_episodes_noise_stream() {
        let plant = LinearPlant::new(Mat::from_fn(1, 1, |_, _| 0.5), Mat::from_fn(1, 1, |_, _| 1.0)).unwrap();
        let noise = NoiseModel::Gaussian { std: vec![0.1] };
        let x0 = [2.0];
        let mut policy = Gain { gain: 0.25, steps: 0, fail_at: None };
        let mut rec = Norms { x: Vec::new(), u: Vec::new(), stop: f64::INFINITY };
        let reported = std::sync::atomic::AtomicUsize::new(0);
        let progress = |k: usize| {
            reported.fetch_add(k, std::sync::atomic::Ordering::Relaxed);
        };
        let ended = drive(&setup(&plant, &noise, &x0), &mut policy, &mut rec, &progress).unwrap();
        assert_eq!(ended, Ended::Completed);
        assert_eq!((rec.x.len(), rec.u.len()), (601, 600));
        assert_eq!(reported.into_inner(), 600);
        // x_{t+1} = A x_t + B u_t + w_t with w_t from the episode's noise stream.
        let mut rng = episode_rng(7, 3, Stream::Noise);
        let (mut w, mut next) = ([0.0], [0.0]);
        for t in 0..600 {
            noise.sample(&mut rng, &mut w);
            plant.step_unchecked(&rec.x[t..=t], &rec.u[t..=t], &w, &mut next);
            assert_eq!(rec.x[t + 1].to_bits(), next[0].to_bits(), "t = {t}");
            assert!((next[0] - (0.5 * rec.x[t] + rec.u[t] + w[0])).abs() <= 1e-15 * (1.0 + next[0].abs()));
        }
    }

    #[test]
    fn a_stop_a_breakdown_and_a_misuse_end_the_episode_as_documented() {
        let plant = LinearPlant::new(Mat::from_fn(1, 1, |_, _| 2.0), Mat::from_fn(1, 1, |_, _| 1.0)).unwrap();
        let noise = NoiseModel::Gaussian { std: vec![0.0] };
        let x0 = [1.0];
        // Unstable: x_t = 2^t, stopped at the first |x| > 100 (t = 7).
        let mut rec = Norms { x: Vec::new(), u: Vec::new(), stop: 100.0 };
        let mut policy = Gain { gain: 0.0, steps: 0, fail_at: None };
        let ended = drive(&setup(&plant, &noise, &x0), &mut policy, &mut rec, &|_| {}).unwrap();
        assert_eq!(ended, Ended::Stopped(7));
        // Without the stop, 2^t overflows to +∞ at t = 1024 > T; with T = 600 it
        // completes; a numerical refusal at step 5 ends it there.
        let mut rec = Norms { x: Vec::new(), u: Vec::new(), stop: f64::INFINITY };
        let mut policy = Gain { gain: 0.0, steps: 0, fail_at: Some((5, PolicyFailure::Numerical)) };
        let ended = drive(&setup(&plant, &noise, &x0), &mut policy, &mut rec, &|_| {}).unwrap();
        assert_eq!((ended, rec.u.len()), (Ended::BrokeDown(5), 5));
        // A misuse is the caller's error, not an end of the episode.
        let mut policy = Gain { gain: 0.0, steps: 0, fail_at: Some((2, PolicyFailure::Misuse)) };
        let err = drive(&setup(&plant, &noise, &x0), &mut policy, &mut rec, &|_| {}).unwrap_err();
        assert_eq!((err.failure, err.to_string()), (PolicyFailure::Misuse, "gain: told to".to_owned()));
        // A non-finite x_{t+1} ends it at t + 1.
        let big = [f64::MAX];
        let mut policy = Gain { gain: 0.0, steps: 0, fail_at: None };
        let mut rec = Norms { x: Vec::new(), u: Vec::new(), stop: f64::INFINITY };
        let ended = drive(&setup(&plant, &noise, &big), &mut policy, &mut rec, &|_| {}).unwrap();
        assert_eq!(ended, Ended::BrokeDown(1));
    }
}
