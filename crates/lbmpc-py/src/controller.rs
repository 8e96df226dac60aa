//! Algorithm 1 step by step: `u = ctrl.input(x)`, then
//! `ctrl.observe(x_next)` (crate `lbmpc-switch`).

use faer::Mat;
use lbmpc_mpc::{CostValue, SolverSettings};
use lbmpc_rls::RlsSettings;
use lbmpc_sim::{Stream, episode_rng};
use lbmpc_switch::{ControllerConfig, Mode, SwitchSettings};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rand_chacha::ChaCha8Rng;

use lbmpc_sim::limits;

use crate::convert::{IntArg, check_dim, mat_out, opt_u64, opt_usize, read_mat, read_vec_into, rows_out, vec_out};
use crate::errors::{crate_error, value_error};
use crate::runs::{ConfigSource, load};
use crate::work::guarded;

/// The learning-based MPC/deadbeat switching controller (Algorithm 1 of the
/// paper), with its own excitation stream.
///
/// `Controller(a0, b0, *, kappa=1, u_max=6.0, c=3.0, q=1.0, r=None,
/// horizon=5, c_mpc=200.0, c_db=100.0, c3=50.0, psi=0.1, refactor_every=256,
/// solver="fast", seed=0, episode=0)`
///
/// - `a0`, `b0`: the initial estimate θ̂_0 = [Â_0 B̂_0] (n×n, n×m with n, m
///   in 1..=64; the paper: I and 0). The controller never sees the true
///   model; it learns it by RLS.
/// - `kappa`: the decision period κ in 1..=64 (one decision every κ steps),
///   or `"auto"`: the reachability index of (a0, b0) (which must then be
///   reachable; a config's `kappa = "auto"` uses the true system instead);
///   `u_max`: the hard input bound ‖u_t‖∞ ≤ u_max; `c`: the excitation
///   level C, v̄ ~ U[−C, C]^{κm}; `q`, `r`: the MPC weights (`r` a scalar, a
///   diagonal or a κm×κm matrix; None: 0.1·I); `horizon`: N in 2..=1000;
///   `c_mpc`, `c_db`, `c3`: the switching levels (c_mpc − c3 ≥ c_db);
///   `psi`: the RLS regularization ψ; `refactor_every` ≥ 1; `solver`:
///   "fast" or "clarabel".
/// - `seed` (0..=2⁶⁴−1), `episode` (0..=99999999): the excitation stream
///   (the one lbmpc-sim uses for that episode of that seed).
///
/// The ranges are those of a config file (`controller.kappa`,
/// `controller.horizon`, …); an integer outside its range, a float or a
/// bool raises `ValueError` naming the argument.
///
/// Use: `u = ctrl.input(x)`, apply u, `ctrl.observe(x_next)`; repeat.
/// `Controller.from_config(config, episode=0)` builds it from a config.
#[pyclass(module = "lbmpc._lbmpc")]
#[derive(Debug)]
pub struct Controller {
    inner: lbmpc_switch::Controller,
    rng: ChaCha8Rng,
    seed: u64,
    episode: usize,
    x: Vec<f64>,
    u: Vec<f64>,
    /// x̄_τ, the state of the last decision (for [`Controller::plan`]).
    decision_x: Vec<f64>,
}

impl Controller {
    fn build(config: ControllerConfig, seed: u64, episode: usize) -> PyResult<Self> {
        let m = config.m();
        crate::blocks::check_mpc_memory(config.a0.nrows(), config.kappa * m, config.horizon)?;
        let inner = guarded(|| lbmpc_switch::Controller::new(config).map_err(crate_error))?;
        let n = inner.n();
        Ok(Self {
            inner,
            rng: episode_rng(seed, episode, Stream::Excitation),
            seed,
            episode,
            x: Vec::with_capacity(n),
            u: vec![0.0; m],
            decision_x: vec![0.0; n],
        })
    }
}

/// `kappa="auto"`: the reachability index of the initial estimate (a0, b0),
/// as `controller.kappa = "auto"` is that of a config's `[system]`.
fn auto_kappa(a0: &Mat<f64>, b0: &Mat<f64>) -> PyResult<usize> {
    lbmpc_plant::reachability_index(a0.as_ref(), b0.as_ref()).map_err(crate_error)?.ok_or_else(|| {
        value_error(
            "kappa = 'auto': (a0, b0) is not reachable, so it has no reachability index; \
             give kappa as an integer in 1..=64 (a config's kappa = \"auto\" uses its [system])",
        )
    })
}

#[pymethods]
impl Controller {
    /// Keyword construction; see the Python class `lbmpc.Controller`.
    #[new]
    #[pyo3(signature = (
        a0, b0, *, kappa = IntArg::from(1), u_max = 6.0, c = 3.0, q = 1.0, r = None, horizon = IntArg::from(5),
        c_mpc = 200.0, c_db = 100.0, c3 = 50.0, psi = 0.1, refactor_every = IntArg::from(256),
        solver = "fast", seed = IntArg::from(0), episode = IntArg::from(0)
    ), text_signature = "(a0, b0, *, kappa=1, u_max=6.0, c=3.0, q=1.0, r=None, horizon=5, c_mpc=200.0, \
        c_db=100.0, c3=50.0, psi=0.1, refactor_every=256, solver='fast', seed=0, episode=0)")]
    #[allow(clippy::too_many_arguments)] // keyword arguments of the Python API (named at every call site)
    fn new(
        a0: &Bound<'_, PyAny>,
        b0: &Bound<'_, PyAny>,
        kappa: IntArg,
        u_max: f64,
        c: f64,
        q: f64,
        r: Option<&Bound<'_, PyAny>>,
        horizon: IntArg,
        c_mpc: f64,
        c_db: f64,
        c3: f64,
        psi: f64,
        refactor_every: IntArg,
        solver: &str,
        seed: IntArg,
        episode: IntArg,
    ) -> PyResult<Self> {
        // "auto" arrives as a non-integer (its repr); resolved below, once (a0, b0) are read.
        let auto = matches!(&kappa, IntArg::NotInt(r) if r == "'auto'");
        let kappa = if auto { 1 } else { kappa.check_usize("kappa", limits::KAPPA)? };
        let horizon = horizon.check_usize("horizon", limits::HORIZON)?;
        let refactor_every = refactor_every.check_usize("refactor_every", limits::REFACTOR_EVERY)?;
        let seed = seed.check("seed", limits::SEED)?;
        let episode = episode.check_usize("episode", limits::EPISODE_INDEX)?;
        let a0 = read_mat(a0, "a0", None, None)?;
        let n = a0.nrows();
        if a0.ncols() != n {
            return Err(value_error(format!("a0: expected a square array, got shape ({n}, {})", a0.ncols())));
        }
        check_dim("a0", "n", n)?;
        let b0 = read_mat(b0, "b0", Some(n), None)?;
        check_dim("b0", "m", b0.ncols())?;
        let kappa = if auto { auto_kappa(&a0, &b0)? } else { kappa };
        let p = kappa * b0.ncols();
        let r = match r {
            Some(r) => crate::blocks::weight(r, p)?,
            None => Mat::from_fn(p, p, |i, j| if i == j { 0.1 } else { 0.0 }),
        };
        let config = ControllerConfig {
            kappa,
            switch: SwitchSettings { u_max, c, c_mpc, c_db, c3 },
            q,
            r,
            horizon,
            solver: SolverSettings {
                kind: solver.parse().map_err(|e: String| value_error(format!("solver: {e}")))?,
                ..SolverSettings::default()
            },
            rls: RlsSettings { psi, refactor_every },
            a0,
            b0,
        };
        Self::build(config, seed, episode)
    }

    /// The controller of a config (TOML path or dict), with the excitation
    /// stream of episode `episode` of the config's `run.seed` (or `seed`):
    /// the stream lbmpc-sim's runner uses for that episode.
    #[staticmethod]
    #[pyo3(signature = (config, episode = IntArg::from(0), seed = None), text_signature = "(config, episode=0, seed=None)")]
    fn from_config(config: &Bound<'_, PyAny>, episode: IntArg, seed: Option<IntArg>) -> PyResult<Self> {
        let episode = episode.check_usize("episode", limits::EPISODE_INDEX)?;
        let seed = opt_u64(seed.as_ref(), "seed", limits::SEED)?;
        let exp = load(&ConfigSource::of(config)?)?;
        Self::build(exp.controller.clone(), seed.unwrap_or(exp.run.seed), episode)
    }

    /// u_t (length m) at the measured x_t; ‖u_t‖∞ ≤ u_max always.
    fn input<'py>(&mut self, py: Python<'py>, x: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.inner.n();
        read_vec_into(x, "x", &mut self.x, Some(n))?;
        let decides = self.inner.time() % self.inner.kappa() == 0;
        self.inner.input(&self.x, &mut self.rng, &mut self.u).map_err(crate_error)?;
        if decides {
            self.decision_x.copy_from_slice(&self.x);
        }
        Ok(vec_out(py, &self.u))
    }

    /// Reports x_{t+1} after `input` (the RLS update).
    fn observe(&mut self, x_next: &Bound<'_, PyAny>) -> PyResult<()> {
        let n = self.inner.n();
        read_vec_into(x_next, "x_next", &mut self.x, Some(n))?;
        self.inner.observe(&self.x).map_err(crate_error)
    }

    /// Back to t = 0, θ̂_0, s = DB, zero counters, and the start of the
    /// excitation stream (of a new `seed` / `episode` if given).
    #[pyo3(signature = (seed = None, episode = None))]
    fn reset(&mut self, seed: Option<IntArg>, episode: Option<IntArg>) -> PyResult<()> {
        let seed = opt_u64(seed.as_ref(), "seed", limits::SEED)?;
        let episode = opt_usize(episode.as_ref(), "episode", limits::EPISODE_INDEX)?;
        self.seed = seed.unwrap_or(self.seed);
        self.episode = episode.unwrap_or(self.episode);
        self.rng = episode_rng(self.seed, self.episode, Stream::Excitation);
        self.inner.reset();
        Ok(())
    }

    /// None (Algorithm 1's switch, the default), or `"mpc"` / `"deadbeat"`:
    /// every later decision takes that mode, for experiments (`"mpc"` solves
    /// at each decision and still falls back to the deadbeat law, counted,
    /// when a solve fails). Settable; kept by `reset`.
    #[getter]
    fn get_forced_mode(&self) -> Option<&'static str> {
        self.inner.forced_mode().map(Mode::as_str)
    }

    #[setter]
    fn set_forced_mode(&mut self, mode: Option<&str>) -> PyResult<()> {
        let mode = match mode {
            None => None,
            Some("mpc") => Some(Mode::Mpc),
            Some("deadbeat") => Some(Mode::Deadbeat),
            Some(other) => {
                return Err(value_error(format!("forced_mode: {other:?} is none of \"mpc\", \"deadbeat\", None")));
            }
        };
        self.inner.force_mode(mode);
        Ok(())
    }

    /// `"deadbeat"` or `"mpc"`.
    #[getter]
    fn mode(&self) -> &'static str {
        self.inner.mode().as_str()
    }

    /// θ̂_t = [Â B̂] (n×(n+m)).
    #[getter]
    fn theta<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        mat_out(py, self.inner.theta_hat())
    }

    /// Â_t.
    #[getter]
    fn a_hat<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        mat_out(py, self.inner.rls().a_hat())
    }

    /// B̂_t.
    #[getter]
    fn b_hat<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        mat_out(py, self.inner.rls().b_hat())
    }

    /// The lifted input ū_τ of the last decision (κm).
    #[getter]
    fn lifted_input<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.lifted_input())
    }

    /// The time t of the next input.
    #[getter]
    fn time(&self) -> usize {
        self.inner.time()
    }

    /// n.
    #[getter]
    fn n(&self) -> usize {
        self.inner.n()
    }

    /// m.
    #[getter]
    fn m(&self) -> usize {
        self.inner.m()
    }

    /// κ.
    #[getter]
    fn kappa(&self) -> usize {
        self.inner.kappa()
    }

    /// The last decision as a dict, or None before the first. Keys:
    /// `tau` (the decision index τ), `mode` (`"deadbeat"` or `"mpc"`: the
    /// mode whose law was applied), `y_db` and `log_y_db` (Y_DB(θ̂, x̄) and
    /// its logarithm; NaN for a non-finite rollout), `y_mpc` and `log_y_mpc`
    /// (Y_MPC of the returned inputs and its logarithm, None without a
    /// solve), `status` and `iterations` (the solver's report, None without
    /// a solve), `fallback` (a solve failed and the deadbeat law was
    /// applied) and `shortcut` (DB was decided from the lower bound
    /// Qσ(x̄) ≥ c_MPC, without a solve).
    #[getter]
    fn last_decision<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(d) = self.inner.last_decision() else { return Ok(None) };
        let dict = PyDict::new(py);
        dict.set_item("tau", d.tau)?;
        dict.set_item("mode", d.mode.as_str())?;
        dict.set_item("y_db", d.y_db.value())?;
        dict.set_item("log_y_db", d.y_db.log_value)?;
        dict.set_item("y_mpc", d.y_mpc.map(CostValue::value))?;
        dict.set_item("log_y_mpc", d.y_mpc.map(|c| c.log_value))?;
        dict.set_item("status", d.solve.map(|s| s.status.as_str()))?;
        dict.set_item("iterations", d.solve.map(|s| s.iterations))?;
        dict.set_item("fallback", d.fallback)?;
        dict.set_item("shortcut", d.shortcut)?;
        Ok(Some(dict))
    }

    /// The MPC plan of the last decision, or None before the first and
    /// after a deadbeat one: a dict with `u` (N, κm), the predicted lifted
    /// inputs û_0, …, û_{N−1} (û_0 = π_MPC(x̄_τ), the applied ū_τ before the
    /// excitation); `x` (N+1, n), the predicted states x̂_0 = x̄_τ, …, x̂_N of
    /// the lifted model under θ̂ of that decision (x̂_{i+1} = Â^κ x̂_i +
    /// R_κ(Â, B̂) û_i); `value` and `log_value`, Y_MPC of `u` and its
    /// logarithm.
    #[getter]
    fn plan<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let (Some(u), Some(d)) = (self.inner.planned_inputs(), self.inner.last_decision()) else { return Ok(None) };
        let lifted = self.inner.problem().lifted();
        let (n, p) = (self.inner.n(), lifted.input_dim());
        let horizon = u.len() / p;
        let zero = vec![0.0; lifted.kappa() * n];
        let mut xs = vec![0.0; (horizon + 1) * n];
        xs[..n].copy_from_slice(&self.decision_x);
        for i in 0..horizon {
            let (done, next) = xs.split_at_mut((i + 1) * n);
            lifted.step_unchecked(&done[i * n..], &u[i * p..(i + 1) * p], &zero, &mut next[..n]);
        }
        let dict = PyDict::new(py);
        dict.set_item("u", rows_out(py, u.to_vec(), p)?)?;
        dict.set_item("x", rows_out(py, xs, n)?)?;
        dict.set_item("value", d.y_mpc.map(CostValue::value))?;
        dict.set_item("log_value", d.y_mpc.map(|c| c.log_value))?;
        Ok(Some(dict))
    }

    /// The counters (steps, decisions, mpc_decisions, switches, solves,
    /// solver_iterations, solver_failures, shortcut_skips).
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.inner.stats();
        let dict = PyDict::new(py);
        for (k, v) in [
            ("steps", s.steps),
            ("decisions", s.decisions),
            ("mpc_decisions", s.mpc_decisions),
            ("switches", s.switches),
            ("solves", s.solves),
            ("solver_iterations", s.solver_iterations),
            ("solver_failures", s.solver_failures),
            ("shortcut_skips", s.shortcut_skips),
        ] {
            dict.set_item(k, v)?;
        }
        Ok(dict)
    }

    fn __repr__(&self) -> String {
        format!(
            "Controller(n={}, m={}, kappa={}, t={}, mode={:?})",
            self.inner.n(),
            self.inner.m(),
            self.inner.kappa(),
            self.inner.time(),
            self.inner.mode().as_str()
        )
    }
}
