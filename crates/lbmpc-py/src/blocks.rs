//! The building blocks, one class each: `Noise`, `Plant`, `Rls`,
//! `Deadbeat`, `Mpc` (and its `MpcSolution`).

use faer::Mat;
use lbmpc_mpc::{MpcCost, MpcProblem, MpcSolver, Solver, SolverKind};
use lbmpc_plant::{LinearPlant, Noise as _, NoiseModel};
use lbmpc_sim::{Stream, episode_rng};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use rand_chacha::ChaCha8Rng;

use lbmpc_sim::limits;

use crate::convert::{
    IntArg, check_dim, mat_out, opt_u64, opt_usize, read_mat, read_vec, read_vec_into, rows_out, vec_out,
};
use crate::errors::{crate_error, value_error};
use crate::runs::{ConfigSource, load};
use crate::work::guarded;

/// A process-noise model w_t (docs/spec.md §1): `Noise.gaussian(std)`,
/// `Noise.uniform(half_width)`, `Noise.rademacher(scale)`,
/// `Noise.student_t(dof, scale)`; per-component parameters of length n.
#[pyclass(module = "lbmpc._lbmpc", frozen)]
#[derive(Debug, Clone)]
pub struct Noise {
    pub(crate) model: NoiseModel,
}

#[pymethods]
impl Noise {
    /// w_i ~ N(0, std_i²).
    #[staticmethod]
    fn gaussian(std: &Bound<'_, PyAny>) -> PyResult<Self> {
        Ok(Self { model: NoiseModel::gaussian(read_vec(std, "std", None)?).map_err(crate_error)? })
    }

    /// w_i ~ Uniform[−h_i, h_i].
    #[staticmethod]
    fn uniform(half_width: &Bound<'_, PyAny>) -> PyResult<Self> {
        Ok(Self { model: NoiseModel::uniform(read_vec(half_width, "half_width", None)?).map_err(crate_error)? })
    }

    /// w_i = ±s_i with equal probability.
    #[staticmethod]
    fn rademacher(scale: &Bound<'_, PyAny>) -> PyResult<Self> {
        Ok(Self { model: NoiseModel::rademacher(read_vec(scale, "scale", None)?).map_err(crate_error)? })
    }

    /// w_i = s_i·T_i with T_i Student-t(ν = dof): heavy-tailed.
    #[staticmethod]
    fn student_t(dof: f64, scale: &Bound<'_, PyAny>) -> PyResult<Self> {
        Ok(Self { model: NoiseModel::student_t(dof, read_vec(scale, "scale", None)?).map_err(crate_error)? })
    }

    /// The dimension n.
    #[getter]
    fn dim(&self) -> usize {
        self.model.dim()
    }

    /// The diagonal of Cov(w) (inf where it does not exist).
    fn covariance_diag<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.model.covariance_diag())
    }

    /// A sub-Gaussian parameter σ_w, or None (Student-t).
    fn sub_gaussian_sigma(&self) -> Option<f64> {
        self.model.sub_gaussian_sigma()
    }

    fn __repr__(&self) -> String {
        format!("Noise({:?})", self.model)
    }
}

/// The plant x⁺ = A x + B u + w with its own noise stream.
///
/// `Plant(A, B, noise=None, x0=None, seed=0, episode=0)` or `Plant(sys,
/// ...)` with a discrete-time system (python-control's `StateSpace`, or
/// anything with `A`, `B`, `dt`; a `C` other than the identity or a
/// nonzero `D` is refused, the controller measures the full state). `step(u)`
/// draws w from `noise` (none: w = 0, or pass `w=`) and returns the new
/// state; `state` is the current one. `reset(x0=...)` starts that one
/// episode from another state; the next `reset()` returns to the plant's
/// own x0. `Plant.from_config(config, episode=e)` is the config's true plant
/// with the noise stream of episode e, as lbmpc-sim's runner draws it.
#[pyclass(module = "lbmpc._lbmpc")]
#[derive(Debug)]
pub struct Plant {
    plant: LinearPlant,
    noise: Option<NoiseModel>,
    rng: ChaCha8Rng,
    x0: Vec<f64>,
    x: Vec<f64>,
    x_next: Vec<f64>,
    u: Vec<f64>,
    w: Vec<f64>,
    seed: u64,
    episode: usize,
}

impl Plant {
    pub(crate) fn build(
        plant: LinearPlant,
        noise: Option<NoiseModel>,
        x0: Vec<f64>,
        seed: u64,
        episode: usize,
    ) -> PyResult<Self> {
        let (n, m) = (plant.n(), plant.m());
        if let Some(noise) = &noise {
            if noise.dim() != n {
                return Err(value_error(format!("noise: has dimension {}, the plant has n = {n}", noise.dim())));
            }
        }
        Ok(Self {
            plant,
            noise,
            rng: episode_rng(seed, episode, Stream::Noise),
            x: x0.clone(),
            x0,
            x_next: vec![0.0; n],
            u: vec![0.0; m],
            w: vec![0.0; n],
            seed,
            episode,
        })
    }
}

#[pymethods]
impl Plant {
    /// `Plant(A, B, noise=None, x0=None, seed=0, episode=0)`, or
    /// `Plant(sys, ...)` with a discrete-time system `sys` (any object with
    /// `A`, `B` and `dt`, e.g. python-control's `StateSpace`). The noise
    /// stream is the one lbmpc-sim uses for episode `episode` of seed
    /// `seed`; without `noise` the plant is noise-free.
    #[new]
    #[pyo3(signature = (a, b = None, noise = None, x0 = None, seed = IntArg::from(0), episode = IntArg::from(0)),
           text_signature = "(a, b=None, noise=None, x0=None, seed=0, episode=0)")]
    fn new(
        a: &Bound<'_, PyAny>,
        b: Option<&Bound<'_, PyAny>>,
        noise: Option<PyRef<'_, Noise>>,
        x0: Option<&Bound<'_, PyAny>>,
        seed: IntArg,
        episode: IntArg,
    ) -> PyResult<Self> {
        let seed = seed.check("seed", limits::SEED)?;
        let episode = episode.check_usize("episode", limits::EPISODE_INDEX)?;
        let (a, b) = match b {
            Some(b) => (a.clone(), b.clone()),
            None => a.py().import("lbmpc._interop")?.call_method1("system_matrices", (a,))?.extract()?,
        };
        let a = read_mat(&a, "A", None, None)?;
        if a.nrows() != a.ncols() {
            return Err(value_error(format!("A: expected a square array, got shape ({}, {})", a.nrows(), a.ncols())));
        }
        let n = a.nrows();
        check_dim("A", "n", n)?;
        let b = read_mat(&b, "B", Some(n), None)?;
        check_dim("B", "m", b.ncols())?;
        let x0 = match x0 {
            Some(x0) => read_vec(x0, "x0", Some(n))?,
            None => vec![0.0; n],
        };
        let plant = LinearPlant::new(a, b).map_err(crate_error)?;
        Self::build(plant, noise.map(|n| n.model.clone()), x0, seed, episode)
    }

    /// The true plant, noise and x0 of a config (TOML path or dict), with
    /// the noise stream of episode `episode` of the config's `run.seed` (or
    /// `seed`): the stream lbmpc-sim's runner uses for that episode.
    #[staticmethod]
    #[pyo3(signature = (config, episode = IntArg::from(0), seed = None), text_signature = "(config, episode=0, seed=None)")]
    fn from_config(config: &Bound<'_, PyAny>, episode: IntArg, seed: Option<IntArg>) -> PyResult<Self> {
        let episode = episode.check_usize("episode", limits::EPISODE_INDEX)?;
        let seed = opt_u64(seed.as_ref(), "seed", limits::SEED)?;
        let exp = load(&ConfigSource::of(config)?)?;
        let seed = seed.unwrap_or(exp.run.seed);
        Self::build(exp.plant.clone(), Some(exp.noise.clone()), exp.run.x0.clone(), seed, episode)
    }

    /// One step: x ← A x + B u + w (w drawn from the noise stream, or the
    /// given `w`); returns the new state.
    #[pyo3(signature = (u, w = None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        u: &Bound<'py, PyAny>,
        w: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (n, m) = (self.plant.n(), self.plant.m());
        read_vec_into(u, "u", &mut self.u, Some(m))?;
        match (w, &self.noise) {
            (Some(w), _) => read_vec_into(w, "w", &mut self.w, Some(n))?,
            (None, Some(noise)) => noise.sample(&mut self.rng, &mut self.w),
            (None, None) => self.w.fill(0.0),
        }
        self.plant.step(&self.x, &self.u, &self.w, &mut self.x_next).map_err(crate_error)?;
        std::mem::swap(&mut self.x, &mut self.x_next);
        Ok(vec_out(py, &self.x))
    }

    /// Back to the plant's x0 (or, for this episode only, the given `x0`)
    /// and the start of the noise stream (of a new `seed` / `episode` if
    /// given; those are kept for later resets). Returns the state.
    #[pyo3(signature = (x0 = None, seed = None, episode = None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        x0: Option<&Bound<'py, PyAny>>,
        seed: Option<IntArg>,
        episode: Option<IntArg>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let seed = opt_u64(seed.as_ref(), "seed", limits::SEED)?;
        let episode = opt_usize(episode.as_ref(), "episode", limits::EPISODE_INDEX)?;
        match x0 {
            // The state only: the plant's own x0 stays for the next reset.
            // (Read first, so that a refused x0 leaves the state as it was.)
            Some(x0) => {
                let x0 = read_vec(x0, "x0", Some(self.plant.n()))?;
                self.x.copy_from_slice(&x0);
            }
            None => self.x.copy_from_slice(&self.x0),
        }
        self.seed = seed.unwrap_or(self.seed);
        self.episode = episode.unwrap_or(self.episode);
        self.rng = episode_rng(self.seed, self.episode, Stream::Noise);
        Ok(vec_out(py, &self.x))
    }

    /// The current state x.
    #[getter]
    fn get_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.x)
    }

    /// Sets the current state (the noise stream continues).
    #[setter]
    fn set_state(&mut self, x: &Bound<'_, PyAny>) -> PyResult<()> {
        // Read first, so that a refused state leaves the plant as it was.
        let x = read_vec(x, "state", Some(self.plant.n()))?;
        self.x.copy_from_slice(&x);
        Ok(())
    }

    /// A (n×n).
    #[getter(A)]
    fn a<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        mat_out(py, self.plant.a())
    }

    /// B (n×m).
    #[getter(B)]
    fn b<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        mat_out(py, self.plant.b())
    }

    /// θ* = [A B] (n×(n+m)).
    #[getter]
    fn theta<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        mat_out(py, self.plant.theta().as_ref())
    }

    /// The state dimension n.
    #[getter]
    fn n(&self) -> usize {
        self.plant.n()
    }

    /// The input dimension m.
    #[getter]
    fn m(&self) -> usize {
        self.plant.m()
    }

    /// The noise model, if any.
    #[getter]
    fn noise(&self) -> Option<Noise> {
        self.noise.clone().map(|model| Noise { model })
    }

    /// The reachability index (smallest κ with rank R_κ(A, B) = n), or None.
    fn reachability_index(&self) -> PyResult<Option<usize>> {
        lbmpc_plant::reachability_index(self.plant.a(), self.plant.b()).map_err(crate_error)
    }

    fn __repr__(&self) -> String {
        format!("Plant(n={}, m={}, seed={}, episode={})", self.plant.n(), self.plant.m(), self.seed, self.episode)
    }
}

/// Regularized least squares θ̂_t (eq. `RLS`), recursive.
#[pyclass(module = "lbmpc._lbmpc")]
#[derive(Debug)]
pub struct Rls {
    rls: lbmpc_rls::Rls,
    buf: [Vec<f64>; 3],
}

#[pymethods]
impl Rls {
    /// `Rls(a0, b0, psi=0.1, refactor_every=256)`: θ̂_0 = [a0 b0].
    #[new]
    #[pyo3(signature = (a0, b0, psi = 0.1, refactor_every = IntArg::from(256)),
           text_signature = "(a0, b0, psi=0.1, refactor_every=256)")]
    fn new(a0: &Bound<'_, PyAny>, b0: &Bound<'_, PyAny>, psi: f64, refactor_every: IntArg) -> PyResult<Self> {
        let refactor_every = refactor_every.check_usize("refactor_every", limits::REFACTOR_EVERY)?;
        let a0 = read_mat(a0, "a0", None, None)?;
        check_dim("a0", "n", a0.nrows())?;
        let b0 = read_mat(b0, "b0", Some(a0.nrows()), None)?;
        check_dim("b0", "m", b0.ncols())?;
        let settings = lbmpc_rls::RlsSettings { psi, refactor_every };
        let rls = lbmpc_rls::Rls::from_ab(a0.as_ref(), b0.as_ref(), settings).map_err(crate_error)?;
        Ok(Self { rls, buf: Default::default() })
    }

    /// Adds the sample (x, u) → x_next.
    fn update(&mut self, x: &Bound<'_, PyAny>, u: &Bound<'_, PyAny>, x_next: &Bound<'_, PyAny>) -> PyResult<()> {
        let (n, m) = (self.rls.n(), self.rls.m());
        let [bx, bu, bn] = &mut self.buf;
        read_vec_into(x, "x", bx, Some(n))?;
        read_vec_into(u, "u", bu, Some(m))?;
        read_vec_into(x_next, "x_next", bn, Some(n))?;
        self.rls.update(bx, bu, bn).map_err(crate_error)
    }

    /// Back to θ̂_0 without samples.
    fn reset(&mut self) {
        self.rls.reset();
    }

    /// θ̂ = [Â B̂] (n×(n+m)).
    #[getter]
    fn theta<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        mat_out(py, self.rls.theta())
    }

    /// Â (n×n).
    #[getter]
    fn a_hat<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        mat_out(py, self.rls.a_hat())
    }

    /// B̂ (n×m).
    #[getter]
    fn b_hat<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        mat_out(py, self.rls.b_hat())
    }

    /// The regularized Gram matrix ψI + Σ z zᵀ.
    #[getter]
    fn gram<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        mat_out(py, self.rls.gram().as_ref())
    }

    /// Samples added.
    #[getter]
    fn samples(&self) -> usize {
        self.rls.samples()
    }

    fn __repr__(&self) -> String {
        format!("Rls(n={}, m={}, samples={})", self.rls.n(), self.rls.m(), self.rls.samples())
    }
}

/// The saturated deadbeat law π_DB(x̄) = sat_radius(−R_κ(Â,B̂)^† Â^κ x̄)
/// (eq. `controllaw_sat`).
#[pyclass(module = "lbmpc._lbmpc")]
#[derive(Debug)]
pub struct Deadbeat {
    law: lbmpc_deadbeat::DeadbeatLaw,
    x: Vec<f64>,
}

#[pymethods]
impl Deadbeat {
    /// `Deadbeat(a_hat, b_hat, kappa=1, radius=3.0)`; radius = u_max − C.
    #[new]
    #[pyo3(signature = (a_hat, b_hat, kappa = IntArg::from(1), radius = 3.0),
           text_signature = "(a_hat, b_hat, kappa=1, radius=3.0)")]
    fn new(a_hat: &Bound<'_, PyAny>, b_hat: &Bound<'_, PyAny>, kappa: IntArg, radius: f64) -> PyResult<Self> {
        let kappa = kappa.check_usize("kappa", limits::KAPPA)?;
        let a = read_mat(a_hat, "a_hat", None, None)?;
        check_dim("a_hat", "n", a.nrows())?;
        let b = read_mat(b_hat, "b_hat", Some(a.nrows()), None)?;
        check_dim("b_hat", "m", b.ncols())?;
        let law = guarded(|| {
            lbmpc_deadbeat::DeadbeatLaw::from_model(a.as_ref(), b.as_ref(), kappa, radius).map_err(crate_error)
        })?;
        Ok(Self { law, x: Vec::new() })
    }

    /// π_DB(x) (length κm).
    fn input<'py>(&mut self, py: Python<'py>, x: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        read_vec_into(x, "x", &mut self.x, Some(self.law.n()))?;
        let mut u = vec![0.0; self.law.input_dim()];
        self.law.input(&self.x, &mut u).map_err(crate_error)?;
        Ok(vec_out(py, &u))
    }

    /// The gain K = R_κ(Â,B̂)^† Â^κ (κm×n).
    #[getter]
    fn gain<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        mat_out(py, self.law.gain())
    }

    /// The saturation radius.
    #[getter]
    fn radius(&self) -> f64 {
        self.law.radius()
    }
}

/// Refuses an MPC problem whose workspace (`lbmpc_sim::resources::mpc_workspace`)
/// exceeds the machine's available memory, before anything is allocated.
pub(crate) fn check_mpc_memory(n: usize, p: usize, horizon: usize) -> PyResult<()> {
    let what = format!("the MPC problem of n = {n}, κm = {p}, N = {horizon} (lower horizon or kappa)");
    lbmpc_sim::resources::check_workspace_memory("horizon", &what, lbmpc_sim::resources::mpc_workspace(n, p, horizon))
        .map_err(crate::errors::sim_error)
}

/// The input weight R from a scalar (×I), a vector (diagonal) or a p×p array.
pub(crate) fn weight(r: &Bound<'_, PyAny>, p: usize) -> PyResult<Mat<f64>> {
    if let Ok(s) = r.extract::<f64>() {
        return Ok(Mat::from_fn(p, p, |i, j| if i == j { s } else { 0.0 }));
    }
    let ndim: usize = r.py().import("numpy")?.call_method1("ndim", (r,))?.extract()?;
    if ndim == 1 {
        let d = read_vec(r, "r", Some(p))?;
        return Ok(Mat::from_fn(p, p, |i, j| if i == j { d[i] } else { 0.0 }));
    }
    read_mat(r, "r", Some(p), Some(p))
}

/// The MPC problem P_N (eq. `MPCProblem`) at a fixed model, with the fast
/// or the Clarabel solver (warm-started across solves).
///
/// `Mpc(a_hat, b_hat, kappa=1, q=1.0, r=None, horizon=5, bound=3.0,
/// solver="fast")` (`r` None: 0.1·I; κ in 1..=64, N in 2..=1000, the
/// ranges of a config): minimizes Σ Qσ(x̂_i) + û_iᵀRû_i + Qσ(x̂_N), σ(x) =
/// (e^{|x|} − 1)², over ‖û_i‖∞ ≤ bound (= u_max − C) for the lifted model
/// (Â^κ, R_κ(Â, B̂)). `solve(x)` returns an `MpcSolution` (`u` as an (N, κm)
/// array, `value` = Y_MPC, `y_db`, `status`, `iterations`).
#[pyclass(module = "lbmpc._lbmpc")]
#[derive(Debug)]
pub struct Mpc {
    problem: MpcProblem,
    solver: Solver,
    x: Vec<f64>,
}

/// One solve of `Mpc` (read-only).
#[pyclass(module = "lbmpc._lbmpc", frozen)]
#[derive(Debug)]
pub struct MpcSolution {
    u: Vec<f64>,
    input_dim: usize,
    /// Y_MPC (inf where it exceeds f64; see `log_value`).
    #[pyo3(get)]
    value: f64,
    /// ln Y_MPC.
    #[pyo3(get)]
    log_value: f64,
    /// Y_DB(θ̂, x) (eq. `eq:Y2hat`).
    #[pyo3(get)]
    y_db: f64,
    /// ln Y_DB.
    #[pyo3(get)]
    log_y_db: f64,
    /// `"solved"`, `"value_overflow"`, `"max_iterations"`, …
    #[pyo3(get)]
    status: &'static str,
    /// Newton or interior-point iterations.
    #[pyo3(get)]
    iterations: usize,
}

#[pymethods]
impl MpcSolution {
    /// û_0, …, û_{N−1} as an (N, κm) array.
    #[getter]
    fn u<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        rows_out(py, self.u.clone(), self.input_dim)
    }

    /// Whether the status certifies the optimum.
    #[getter]
    fn ok(&self) -> bool {
        matches!(self.status, "solved" | "value_overflow")
    }

    fn __repr__(&self) -> String {
        format!(
            "MpcSolution(status={:?}, value={}, y_db={}, iterations={})",
            self.status, self.value, self.y_db, self.iterations
        )
    }
}

fn solver_kind(name: &str) -> PyResult<SolverKind> {
    name.parse().map_err(|e: String| value_error(format!("solver: {e}")))
}

#[pymethods]
impl Mpc {
    /// `Mpc(a_hat, b_hat, kappa=1, q=1.0, r=None, horizon=5, bound=3.0,
    /// solver="fast")`; bound = u_max − C is the box on every û_i.
    #[new]
    #[pyo3(signature = (a_hat, b_hat, kappa = IntArg::from(1), q = 1.0, r = None, horizon = IntArg::from(5),
                        bound = 3.0, solver = "fast"),
           text_signature = "(a_hat, b_hat, kappa=1, q=1.0, r=None, horizon=5, bound=3.0, solver='fast')")]
    #[allow(clippy::too_many_arguments)] // keyword arguments of the Python API (named at every call site)
    fn new(
        a_hat: &Bound<'_, PyAny>,
        b_hat: &Bound<'_, PyAny>,
        kappa: IntArg,
        q: f64,
        r: Option<&Bound<'_, PyAny>>,
        horizon: IntArg,
        bound: f64,
        solver: &str,
    ) -> PyResult<Self> {
        let kappa = kappa.check_usize("kappa", limits::KAPPA)?;
        let horizon = horizon.check_usize("horizon", limits::HORIZON)?;
        let a = read_mat(a_hat, "a_hat", None, None)?;
        check_dim("a_hat", "n", a.nrows())?;
        let b = read_mat(b_hat, "b_hat", Some(a.nrows()), None)?;
        check_dim("b_hat", "m", b.ncols())?;
        let p = kappa * b.ncols();
        check_mpc_memory(a.nrows(), p, horizon)?;
        let r = match r {
            Some(r) => weight(r, p)?,
            None => Mat::from_fn(p, p, |i, j| if i == j { 0.1 } else { 0.0 }),
        };
        let cost = MpcCost::builder(r).q(q).horizon(horizon).bound(bound).build().map_err(crate_error)?;
        let problem = guarded(|| MpcProblem::new(a.as_ref(), b.as_ref(), kappa, cost).map_err(crate_error))?;
        let solver = Solver::of_kind(solver_kind(solver)?).map_err(crate_error)?;
        Ok(Self { problem, solver, x: Vec::new() })
    }

    /// Replaces the model (Â, B̂); the warm start is kept.
    fn set_model(&mut self, a_hat: &Bound<'_, PyAny>, b_hat: &Bound<'_, PyAny>) -> PyResult<()> {
        let n = self.problem.n();
        let a = read_mat(a_hat, "a_hat", Some(n), Some(n))?;
        let b = read_mat(b_hat, "b_hat", Some(n), None)?;
        self.problem.set_model(a.as_ref(), b.as_ref()).map_err(crate_error)
    }

    /// Solves P_N(x) and reports û, Y_MPC, Y_DB, status and iterations.
    fn solve(&mut self, x: &Bound<'_, PyAny>) -> PyResult<MpcSolution> {
        read_vec_into(x, "x", &mut self.x, Some(self.problem.n()))?;
        let info = guarded(|| self.solver.solve(&self.problem, &self.x).map_err(crate_error))?;
        let y_db = self.problem.deadbeat_cost(&self.x).map_err(crate_error)?;
        Ok(MpcSolution {
            u: self.solver.inputs().to_vec(),
            input_dim: self.problem.input_dim(),
            value: info.value(),
            log_value: info.log_value,
            y_db: y_db.value(),
            log_y_db: y_db.log_value,
            status: info.status.as_str(),
            iterations: info.iterations,
        })
    }

    /// Y_DB(θ̂, x), the cost of the deadbeat rollout.
    fn deadbeat_cost(&mut self, x: &Bound<'_, PyAny>) -> PyResult<f64> {
        read_vec_into(x, "x", &mut self.x, Some(self.problem.n()))?;
        Ok(self.problem.deadbeat_cost(&self.x).map_err(crate_error)?.value())
    }

    /// The exact lower bound Qσ(x) ≤ Y_MPC.
    fn lower_bound(&mut self, x: &Bound<'_, PyAny>) -> PyResult<f64> {
        read_vec_into(x, "x", &mut self.x, Some(self.problem.n()))?;
        Ok(self.problem.lower_bound(&self.x).map_err(crate_error)?.value())
    }

    /// Forgets the warm start.
    fn reset(&mut self) {
        self.solver.reset();
    }

    /// The horizon N.
    #[getter]
    fn horizon(&self) -> usize {
        self.problem.horizon()
    }

    /// κm, the length of each û_i.
    #[getter]
    fn input_dim(&self) -> usize {
        self.problem.input_dim()
    }

    /// `"fast"` or `"clarabel"`.
    #[getter]
    fn solver(&self) -> &'static str {
        match self.solver.kind() {
            SolverKind::Fast => "fast",
            SolverKind::Clarabel => "clarabel",
        }
    }
}
