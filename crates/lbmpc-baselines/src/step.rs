//! The input/observe alternation every baseline shares: order and input
//! checks, the pending sample (x_t, u_t) for the estimator, the time t.

use lbmpc_plant::InputError;
use lbmpc_plant::matrix::{check_finite_vec, check_len};
use lbmpc_rls::Rls;

use crate::error::Result;

/// The step bookkeeping of a policy with n states and m inputs.
#[derive(Debug, Clone)]
pub(crate) struct Alternation {
    x_prev: Vec<f64>,
    u_prev: Vec<f64>,
    pending: bool,
    t: usize,
}

impl Alternation {
    pub(crate) fn new(n: usize, m: usize) -> Self {
        Self { x_prev: vec![0.0; n], u_prev: vec![0.0; m], pending: false, t: 0 }
    }

    /// The time t of the next input.
    pub(crate) fn t(&self) -> usize {
        self.t
    }

    /// Checks an `input(x, u)` call: order, lengths, a finite x.
    pub(crate) fn check_input(&self, x: &[f64], u: &[f64]) -> Result<()> {
        if self.pending {
            return Err(InputError::order("input", "observe() must report x_{t+1} first").into());
        }
        check_len("x", x, self.x_prev.len())?;
        check_finite_vec("x", x)?;
        Ok(check_len("u", u, self.u_prev.len())?)
    }

    /// The last applied (x_t, u_t) (still held after `observe`).
    pub(crate) fn last(&self) -> (&[f64], &[f64]) {
        (&self.x_prev, &self.u_prev)
    }

    /// Records the applied (x_t, u_t).
    pub(crate) fn applied(&mut self, x: &[f64], u: &[f64]) {
        self.x_prev.copy_from_slice(x);
        self.u_prev.copy_from_slice(u);
        self.pending = true;
    }

    /// An `observe(x_next)` call: checks it, feeds (x_t, u_t, x_{t+1}) to the
    /// estimator if there is one, advances t.
    pub(crate) fn observe(&mut self, x_next: &[f64], rls: Option<&mut Rls>) -> Result<()> {
        if !self.pending {
            return Err(InputError::order("observe", "input() must come first").into());
        }
        check_len("x_next", x_next, self.x_prev.len())?;
        check_finite_vec("x_next", x_next)?;
        if let Some(rls) = rls {
            rls.update(&self.x_prev, &self.u_prev, x_next)?;
        }
        self.pending = false;
        self.t += 1;
        Ok(())
    }

    /// Back to t = 0 with nothing pending.
    pub(crate) fn reset(&mut self) {
        self.pending = false;
        self.t = 0;
    }
}
