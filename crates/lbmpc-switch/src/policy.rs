//! Algorithm 1 behind the runner-facing [`Policy`] interface of
//! `lbmpc-plant`, so that `lbmpc compare` drives it like every baseline.

use faer::MatRef;
use lbmpc_plant::{Policy, PolicyError, PolicyStats};
use rand::Rng;

use crate::controller::Controller;

/// The name of Algorithm 1 in comparisons.
const NAME: &str = "algorithm1";

impl Policy for Controller {
    fn name(&self) -> &str {
        NAME
    }

    fn input(&mut self, x: &[f64], rng: &mut dyn Rng, u: &mut [f64]) -> Result<(), PolicyError> {
        Controller::input(self, x, rng, u).map_err(|e| e.to_policy_error(NAME))
    }

    fn observe(&mut self, x_next: &[f64]) -> Result<(), PolicyError> {
        Controller::observe(self, x_next).map_err(|e| e.to_policy_error(NAME))
    }

    fn theta_hat(&self) -> Option<MatRef<'_, f64>> {
        Some(Controller::theta_hat(self))
    }

    fn stats(&self) -> PolicyStats {
        let s = Controller::stats(self);
        PolicyStats {
            steps: s.steps,
            saturated_steps: self.saturated_steps(),
            mpc_steps: self.mpc_steps(),
            solves: s.solves,
            solver_failures: s.solver_failures,
            gain_updates: 0,
            gain_failures: 0,
            switches: s.switches,
        }
    }

    fn reset(&mut self) {
        Controller::reset(self);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ControllerConfig;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// Through `dyn Policy` the controller draws the same excitation and
    /// returns the same inputs as when called directly.
    #[test]
    fn the_policy_object_reproduces_the_direct_calls() {
        let mut direct = Controller::new(ControllerConfig::paper()).unwrap();
        let mut boxed: Box<dyn Policy> = Box::new(Controller::new(ControllerConfig::paper()).unwrap());
        let (mut r1, mut r2) = (ChaCha8Rng::seed_from_u64(5), ChaCha8Rng::seed_from_u64(5));
        let (mut u1, mut u2) = ([0.0; 2], [0.0; 2]);
        let mut x = [20.0, -20.0];
        for t in 0..200 {
            direct.input(&x, &mut r1, &mut u1).unwrap();
            boxed.input(&x, &mut r2, &mut u2).unwrap();
            assert_eq!(u1.map(f64::to_bits), u2.map(f64::to_bits), "t = {t}");
            // A deterministic stand-in for the plant: x⁺ = 0.5 x + u.
            x = [0.5 * x[0] + u1[0], 0.5 * x[1] + u1[1]];
            direct.observe(&x).unwrap();
            boxed.observe(&x).unwrap();
        }
        let stats = boxed.stats();
        assert_eq!((stats.steps, stats.switches), (200, direct.stats().switches));
        assert_eq!(stats.mpc_steps, direct.mpc_steps());
        assert!(stats.saturated_steps > 0, "from |x_0| = 28 the deadbeat law saturates");
        assert_eq!(boxed.name(), "algorithm1");
        boxed.reset();
        assert_eq!(boxed.stats(), PolicyStats::default());
    }
}
