//! The range of every count lbmpc accepts, in one place: config loading
//! ([`crate::Experiment::from_config`]), the CLI's flags and the Python
//! package check their integers against these, so a value refused in a
//! config is refused as a flag or a keyword argument too, with the same
//! range in the message.
//!
//! Each limit is one [`Limit`] constant; [`Limit::check`] turns a value
//! into a `u64` or a [`LimitError`] that names the argument (`run.steps`,
//! `--steps`, `steps`) and the range.

/// The inclusive range `min..=max` a count must lie in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limit {
    /// The smallest accepted value.
    pub min: u64,
    /// The largest accepted value.
    pub max: u64,
}

/// A count outside its [`Limit`]. Displayed as `ARGUMENT = VALUE: must be
/// in MIN..=MAX`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{argument} = {value}: must be in {}..={}", limit.min, limit.max)]
pub struct LimitError {
    /// The argument as the caller knows it (`steps`, `--steps`, `run.steps`).
    pub argument: String,
    /// The value as given.
    pub value: String,
    /// The range it violates.
    pub limit: Limit,
}

impl Limit {
    /// `value` as a `u64` if it lies in the range; otherwise the error
    /// naming `argument`.
    ///
    /// # Errors
    /// [`LimitError`] when `value < min` or `value > max`.
    pub fn check(&self, argument: &str, value: i128) -> Result<u64, LimitError> {
        if value < i128::from(self.min) || value > i128::from(self.max) {
            return Err(self.error(argument, value));
        }
        // In range, so within u64.
        u64::try_from(value).map_err(|_| self.error(argument, value))
    }

    /// [`Limit::check`] for a `usize` count (flags, options).
    ///
    /// # Errors
    /// As [`Limit::check`].
    pub fn check_usize(&self, argument: &str, value: usize) -> Result<usize, LimitError> {
        self.check(argument, value as i128).map(|_| value)
    }

    /// The error for `value` (any text, e.g. an integer too large for
    /// `i128`) at `argument`.
    pub fn error(&self, argument: &str, value: impl ToString) -> LimitError {
        LimitError { argument: argument.to_owned(), value: value.to_string(), limit: *self }
    }

    /// Whether `value` lies in the range.
    pub fn contains(&self, value: u64) -> bool {
        (self.min..=self.max).contains(&value)
    }
}

/// Episodes of an ensemble (`run.episodes`, `--episodes`, `episodes=`).
pub const EPISODES: Limit = Limit { min: 1, max: 100_000_000 };
/// An episode index (`episode=` of the Python blocks): one of the
/// [`EPISODES`] an ensemble can have.
pub const EPISODE_INDEX: Limit = Limit { min: 0, max: EPISODES.max - 1 };
/// Steps per episode T (`run.steps`, `--steps`, `steps=`).
pub const STEPS: Limit = Limit { min: 1, max: 1_000_000_000 };
/// The MPC horizon N (`controller.horizon`, `horizon=`): the MPC problem
/// has N·κm variables; beyond this its workspace and solve time are
/// unreasonable.
pub const HORIZON: Limit = Limit { min: 2, max: 1000 };
/// A fixed decision period κ (`controller.kappa`, `kappa=`).
pub const KAPPA: Limit = Limit { min: 1, max: 64 };
/// The state dimension n and the input dimension m (`system.a`,
/// `system.b`, the arrays given to the Python blocks).
pub const DIMENSION: Limit = Limit { min: 1, max: 64 };
/// A base seed (`run.seed`, `--seed`, `seed=`): any 64-bit unsigned value.
pub const SEED: Limit = Limit { min: 0, max: u64::MAX };
/// Sample counts of the checks (`bounds.samples`, `bounds.ew_samples`,
/// `--samples`, `samples=`).
pub const SAMPLES: Limit = Limit { min: 1, max: 100_000_000 };
/// Worker threads (`--threads`, `threads=`): more than this only load a
/// shared machine.
pub const THREADS: Limit = Limit { min: 1, max: 1024 };
/// Steps between two refactorizations of the RLS Gram matrix
/// (`estimator.refactor_every`, `refactor_every=`).
pub const REFACTOR_EVERY: Limit = Limit { min: 1, max: i64::MAX as u64 };

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_outside_the_range_name_the_argument_and_the_range() {
        assert_eq!(STEPS.check("steps", 10).unwrap(), 10);
        let err = STEPS.check("steps", -1).unwrap_err();
        assert_eq!(err.to_string(), "steps = -1: must be in 1..=1000000000");
        let err = KAPPA.check("kappa", i128::from(u64::MAX) + 1).unwrap_err();
        assert_eq!(err.to_string(), "kappa = 18446744073709551616: must be in 1..=64");
        assert_eq!(SEED.check("seed", i128::from(u64::MAX)).unwrap(), u64::MAX);
        assert!(SEED.check("seed", -1).is_err());
        assert_eq!(THREADS.check_usize("threads", 0).unwrap_err().to_string(), "threads = 0: must be in 1..=1024");
        assert!(EPISODE_INDEX.contains(0) && !EPISODE_INDEX.contains(EPISODES.max));
    }
}
