//! The closed-loop episodes of `lbmpc check` (items `non_asymp_bound` and
//! `slya1` of lbmpc-bounds): Algorithm 1 through the one closed loop
//! ([`lbmpc_sim::closed_loop::drive`]) with the episode's noise and
//! excitation streams, so episode e of a check is episode e of `lbmpc run`
//! for the same plant, controller, x_0 and seed.

use lbmpc_bounds::{BoundsError, CheckSettings, EpisodeState, Episodes, TheoremInputs};
use lbmpc_mpc::SolverSettings;
use lbmpc_plant::{LinearPlant, NoiseModel, mat_from_rows};
use lbmpc_rls::RlsSettings;
use lbmpc_sim::closed_loop::{Ended, EpisodeSetup, Flow, Recorder, drive};
use lbmpc_switch::{Controller, ControllerConfig, Mode, SwitchSettings};

/// Episodes of Algorithm 1 (a fresh controller each) on a true plant from
/// x_0, episode e with the streams `episode_rng(seed, e, ·)`.
pub struct Algorithm1Episodes<'a> {
    plant: &'a LinearPlant,
    noise: &'a NoiseModel,
    x0: &'a [f64],
    seed: u64,
    controller: ControllerConfig,
}

impl<'a> Algorithm1Episodes<'a> {
    /// The episodes of `controller` on `plant` with `noise` from `x0`, with
    /// base seed `seed`. A `controller` that [`Controller::new`] refuses is
    /// the error of the first [`Episodes::run`].
    pub fn new(
        plant: &'a LinearPlant,
        noise: &'a NoiseModel,
        x0: &'a [f64],
        seed: u64,
        controller: ControllerConfig,
    ) -> Self {
        Self { plant, noise, x0, seed, controller }
    }
}

impl Episodes for Algorithm1Episodes<'_> {
    fn run(
        &mut self,
        episode: usize,
        steps: u64,
        visit: &mut dyn FnMut(&EpisodeState<'_>),
    ) -> lbmpc_bounds::Result<Option<u64>> {
        let policy_error = |e: lbmpc_switch::SwitchError| BoundsError::Policy(e.to_policy_error("algorithm1"));
        let mut controller = Controller::new(self.controller.clone()).map_err(policy_error)?;
        let steps = usize::try_from(steps).map_err(|_| {
            BoundsError::Input(lbmpc_plant::InputError::invalid("steps", steps as f64, "exceeds the platform's usize"))
        })?;
        let setup = EpisodeSetup { plant: self.plant, noise: self.noise, x0: self.x0, steps, seed: self.seed, episode };
        let ended = drive(&setup, &mut controller, &mut Visit(visit), &|_| {})?;
        Ok(match ended {
            Ended::Completed | Ended::Stopped(_) => None,
            Ended::BrokeDown(t) => Some(t as u64),
        })
    }
}

/// Shows every state to the check.
struct Visit<'v, 's>(&'v mut (dyn FnMut(&EpisodeState<'_>) + 's));

impl Recorder<Controller> for Visit<'_, '_> {
    fn state(&mut self, t: usize, x: &[f64], controller: &Controller) -> Flow {
        let mpc = controller.mode() == Mode::Mpc;
        (self.0)(&EpisodeState { t: t as u64, x, mpc, theta_hat: controller.theta_hat() });
        Flow::Continue
    }

    fn input(&mut self, _t: usize, _x: &[f64], _u: &[f64], _controller: &Controller) {}
}

/// Algorithm 1 as the check settings describe it when no experiment does:
/// the fast solver, ψ and θ̂_0 = (`a0`, `b0`) of `settings` (defaults I, 0).
pub fn controller_config(inputs: &TheoremInputs, settings: &CheckSettings) -> lbmpc_bounds::Result<ControllerConfig> {
    let (n, m) = (inputs.n(), inputs.m());
    let a0 = settings.a0.as_ref().map_or_else(|| Ok(faer::Mat::identity(n, n)), |rows| mat_from_rows("a0", rows))?;
    let b0 = settings.b0.as_ref().map_or_else(|| Ok(faer::Mat::zeros(n, m)), |rows| mat_from_rows("b0", rows))?;
    Ok(ControllerConfig {
        kappa: inputs.kappa,
        switch: SwitchSettings {
            u_max: inputs.u_max,
            c: inputs.c,
            c_mpc: inputs.c_mpc,
            c_db: inputs.c_db,
            c3: inputs.c3,
        },
        q: inputs.q,
        r: inputs.r.clone(),
        horizon: inputs.horizon,
        solver: SolverSettings::default(),
        rls: RlsSettings { psi: settings.psi, ..RlsSettings::default() },
        a0,
        b0,
    })
}
