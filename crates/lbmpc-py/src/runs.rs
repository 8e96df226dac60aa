//! Configs, ensembles, bounds, checks, sweeps and evaluation: each calls
//! the public function of `lbmpc-sim` that the CLI command calls, and
//! returns what the command writes (JSON as text, parsed by the Python
//! package; `ensemble.csv` / `sweep.csv` as columns). The long calls
//! release the GIL and stop on Ctrl-C ([`crate::work`]).

use std::path::{Path, PathBuf};

use lbmpc_sim::shard::Shard;
use lbmpc_sim::{Ensemble, Experiment, Overrides, RunOptions, SimError, Summary, limits, resources, run_ensemble};
use lbmpc_studies::sweep::{Metric, SweepGrid, SweepOptions};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

use crate::convert::{IntArg, opt_u64, opt_usize, read_vec, rows_out};
use crate::errors::{config_error, sim_error, value_error};
use crate::work::interruptible;

/// The file name shown in messages about a config given as a dict.
const DICT_FILE: &str = "<dict>";

/// Where a config comes from: a TOML file, or a dict in the config schema
/// (converted value by value into a TOML table, so that it is validated
/// exactly as the same values in a file, NaN and ±inf included).
#[derive(Debug, Clone)]
pub enum ConfigSource {
    /// A TOML file.
    File(PathBuf),
    /// The table of a dict.
    Table(toml::Table),
}

impl ConfigSource {
    /// A config given from Python: a path (str or `os.PathLike`) or a dict,
    /// normalized by `lbmpc._config.source` (numpy arrays and scalars in a
    /// dict become lists and numbers).
    pub fn of(config: &Bound<'_, PyAny>) -> PyResult<Self> {
        let (path, plain): (Option<String>, Option<Bound<'_, PyAny>>) =
            config.py().import("lbmpc._config")?.call_method1("source", (config,))?.extract()?;
        match (path, plain) {
            (Some(p), None) => Ok(Self::File(PathBuf::from(p))),
            (None, Some(dict)) => match toml_value(&dict, "")? {
                toml::Value::Table(t) => Ok(Self::Table(t)),
                _ => Err(dict_error("", "the config must be a dict".into())),
            },
            _ => Err(value_error("config: give a TOML file path or a dict")),
        }
    }

    /// The config as a TOML table, with the file name for messages.
    fn table(&self) -> PyResult<(toml::Table, PathBuf)> {
        match self {
            Self::File(path) => {
                // The CLI's reader: at most its size cap is read.
                let text = lbmpc_sim::load::read_config_text(path).map_err(sim_error)?;
                Ok((lbmpc_sim::load::parse_table(&text, path).map_err(sim_error)?, path.clone()))
            }
            Self::Table(table) => Ok((table.clone(), PathBuf::from(DICT_FILE))),
        }
    }
}

/// A [`ConfigError`](crate::errors::ConfigError) about the dict value at `key`.
fn dict_error(key: &str, reason: String) -> PyErr {
    let shown = if key.is_empty() { "(top level)" } else { key };
    Python::attach(|py| config_error(py, format!("{DICT_FILE}: {shown}: {reason}"), Some(shown), DICT_FILE))
}

/// A Python value of a config dict as a TOML value; `key` is its key path
/// (`controller.r`, `noise.std[1]`) for messages.
fn toml_value(obj: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
    if obj.is_none() {
        return Err(dict_error(key, "None is not a config value (leave the key out to get its default)".into()));
    }
    if let Ok(b) = obj.cast::<PyBool>() {
        return Ok(toml::Value::Boolean(b.is_true()));
    }
    if obj.is_instance_of::<PyInt>() {
        return obj
            .extract::<i64>()
            .map(toml::Value::Integer)
            .map_err(|_| dict_error(key, format!("{obj} is beyond the 64-bit integers a config holds")));
    }
    if let Ok(f) = obj.cast::<PyFloat>() {
        return Ok(toml::Value::Float(f.value()));
    }
    if let Ok(text) = obj.cast::<PyString>() {
        return Ok(toml::Value::String(text.extract::<String>()?));
    }
    if let Ok(dict) = obj.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, v) in dict.iter() {
            let Ok(name) = k.extract::<String>() else {
                return Err(dict_error(key, format!("the key {} is not a str", k.repr()?)));
            };
            let path = if key.is_empty() { name.clone() } else { format!("{key}.{name}") };
            table.insert(name, toml_value(&v, &path)?);
        }
        return Ok(toml::Value::Table(table));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let items = obj.try_iter()?.enumerate().map(|(i, item)| toml_value(&item?, &format!("{key}[{i}]")));
        return items.collect::<PyResult<Vec<_>>>().map(toml::Value::Array);
    }
    let type_name = obj.get_type().name().map_or_else(|_| "?".to_owned(), |n| n.to_string());
    Err(dict_error(key, format!("a value of type {type_name} cannot be in a config")))
}

/// Loads and validates an experiment.
pub fn load(source: &ConfigSource) -> PyResult<Experiment> {
    match source {
        ConfigSource::File(path) => Experiment::load(path).map_err(sim_error),
        ConfigSource::Table(_) => {
            let (table, file) = source.table()?;
            let config = lbmpc_sim::load::config_from_table(table, &file).map_err(sim_error)?;
            Experiment::from_config(config, &file).map_err(sim_error)
        }
    }
}

fn json_text(value: &impl serde::Serialize) -> PyResult<String> {
    let mut text = serde_json::to_string_pretty(value).map_err(|e| value_error(format!("cannot encode JSON: {e}")))?;
    text.push('\n');
    Ok(text)
}

/// This machine's platform, as `lbmpc platform` prints it and shards and
/// sweep results record it: the architecture, the OS, the SIMD features of
/// the run-time dispatch and a digest of the math results they give here.
/// Machines with the same string give the same bytes for the same build,
/// config and seed (docs/architecture.md, "Reproducibility across machines").
#[pyfunction]
pub fn platform() -> &'static str {
    lbmpc_sim::platform::platform()
}

/// Validates a config; returns the effective config as JSON (what
/// `summary.json` echoes) and the experiment's name.
#[pyfunction]
#[pyo3(signature = (config))]
pub fn validate(config: &Bound<'_, PyAny>) -> PyResult<(String, String)> {
    let exp = load(&ConfigSource::of(config)?)?;
    Ok((json_text(&exp.config)?, exp.name))
}

/// The columns of `ensemble.csv` (same names, same order, same numbers:
/// [`lbmpc_sim::ensemble_columns`] and [`lbmpc_sim::ensemble_row`]), as
/// names and a row-major (T+1)×k matrix, straight from the ensemble's
/// series rather than through the CSV text.
fn ensemble_columns(ens: &Ensemble) -> (Vec<String>, Vec<f64>) {
    let names = lbmpc_sim::ensemble_columns(ens.series.x.len());
    let mut data = Vec::with_capacity((ens.steps + 1) * names.len());
    for t in 0..=ens.steps {
        lbmpc_sim::ensemble_row(&ens.series, t, &mut data);
    }
    (names, data)
}

/// `episodes`, `steps` and `seed` of a Python call, checked against the
/// ranges of `lbmpc_sim::limits` (the ones config files and the CLI use).
fn overrides(episodes: Option<&IntArg>, steps: Option<&IntArg>, seed: Option<&IntArg>) -> PyResult<Overrides> {
    Ok(Overrides {
        episodes: opt_usize(episodes, "episodes", limits::EPISODES)?,
        steps: opt_usize(steps, "steps", limits::STEPS)?,
        seed: opt_u64(seed, "seed", limits::SEED)?,
    })
}

/// Refuses a run whose memory estimate (the CLI's, `lbmpc_sim::resources`)
/// exceeds what the machine has available. Python's `run` writes no files,
/// so only memory is checked.
/// With `traces`, the traces held in memory are added to the estimate
/// (what `--traces` writes, plus the inputs: [`resources::held_traces`]).
fn check_memory(exp: &Experiment, threads: Option<usize>, traces: bool) -> PyResult<()> {
    use resources::{Knob, Size, ensemble_estimate};
    let workers = threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let size = Size::of(exp);
    // What the run holds: the CLI's estimate without files, plus the traces
    // when they are returned.
    let need = |size: &Size, workers: usize| {
        let memory = ensemble_estimate(size, size.episodes, workers, false, false).memory;
        let held = if traces {
            let inputs = (size.steps as u64).saturating_mul(exp.m() as u64 * 8);
            (size.episodes as u64).saturating_mul(size.trace_bytes().saturating_add(inputs))
        } else {
            0
        };
        memory.saturating_add(held)
    };
    let by_threads = |v: u64| need(&size, v as usize);
    let by_steps = |v: u64| need(&Size { steps: v as usize, ..size }, workers);
    let by_episodes = |v: u64| need(&Size { episodes: v as usize, ..size }, workers);
    // The hints name the Python arguments (the CLI's name its flags).
    let knobs = [
        Knob { flag: "threads", value: workers as u64, best: 1, need: &by_threads },
        Knob { flag: "steps", value: size.steps as u64, best: 1, need: &by_steps },
        Knob { flag: "episodes", value: size.episodes as u64, best: 1, need: &by_episodes },
    ];
    let what = if traces { "the run with every episode's trace" } else { "the run" };
    resources::check_memory(what, need(&size, workers), &knobs).map_err(sim_error)
}

/// Every episode's trace, filled episode by episode as the ensemble folds
/// them in: the numbers of the CLI's `--traces` files (NaN, and `false` for
/// the mode, from a diverged episode's divergence on) and the inputs.
struct HeldTraces {
    /// Episodes filled so far.
    filled: usize,
    steps: usize,
    n: usize,
    m: usize,
    /// (E, T+1, n).
    x: Vec<f64>,
    /// (E, T, m).
    u: Vec<f64>,
    /// (E, T+1).
    x_norm: Vec<f64>,
    /// (E, T+1).
    est_err: Vec<f64>,
    /// (E, T): whether u_t came from the MPC law.
    mpc: Vec<bool>,
}

impl HeldTraces {
    fn new(exp: &Experiment) -> Self {
        let (e, steps, n, m) = (exp.run.episodes, exp.run.steps, exp.n(), exp.m());
        Self {
            filled: 0,
            steps,
            n,
            m,
            x: vec![f64::NAN; e * (steps + 1) * n],
            u: vec![f64::NAN; e * steps * m],
            x_norm: vec![f64::NAN; e * (steps + 1)],
            est_err: vec![f64::NAN; e * (steps + 1)],
            mpc: vec![false; e * steps],
        }
    }

    /// Copies the next episode's trace in.
    fn append(&mut self, trace: &lbmpc_sim::EpisodeTrace) {
        let (e, t1, t) = (self.filled, self.steps + 1, self.steps);
        let put = |dst: &mut [f64], len: usize, src: &[f64]| dst[e * len..e * len + src.len()].copy_from_slice(src);
        put(&mut self.x, t1 * self.n, &trace.x);
        put(&mut self.u, t * self.m, &trace.u);
        put(&mut self.x_norm, t1, &trace.x_norm);
        put(&mut self.est_err, t1, &trace.est_err);
        let flags = &trace.mpc[..trace.mpc.len().min(t)];
        self.mpc[e * t..e * t + flags.len()].copy_from_slice(flags);
        self.filled += 1;
    }

    /// The arrays by name, shaped.
    fn into_dict(self, py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        let episodes = self.filled;
        let (t1, t) = (self.steps + 1, self.steps);
        let dict = PyDict::new(py);
        dict.set_item("x", PyArray1::from_vec(py, self.x).reshape([episodes, t1, self.n])?)?;
        dict.set_item("u", PyArray1::from_vec(py, self.u).reshape([episodes, t, self.m])?)?;
        dict.set_item("x_norm", PyArray1::from_vec(py, self.x_norm).reshape([episodes, t1])?)?;
        dict.set_item("est_err", PyArray1::from_vec(py, self.est_err).reshape([episodes, t1])?)?;
        dict.set_item("mpc", PyArray1::from_vec(py, self.mpc).reshape([episodes, t])?)?;
        Ok(dict)
    }
}

/// What [`run`] returns: `summary.json`'s text, the names and rows of
/// `ensemble.csv`'s columns and, with `traces`, the traces' arrays by name.
type RunOutput<'py> = (String, Vec<String>, Bound<'py, PyArray2<f64>>, Option<Bound<'py, PyDict>>);

/// The ensemble of a config (the CLI's `lbmpc run` without writing files):
/// returns `summary.json`'s text and the columns of `ensemble.csv`, and
/// with `traces` every episode's trace (the numbers of `--traces`, plus
/// the inputs). The GIL is released for the ensemble; Ctrl-C stops it.
#[pyfunction]
#[pyo3(signature = (config, episodes = None, steps = None, seed = None, threads = None, progress = false,
                    traces = false))]
#[allow(clippy::too_many_arguments)] // keyword arguments of the Python API (named at every call site)
pub fn run<'py>(
    py: Python<'py>,
    config: &Bound<'_, PyAny>,
    episodes: Option<IntArg>,
    steps: Option<IntArg>,
    seed: Option<IntArg>,
    threads: Option<IntArg>,
    progress: bool,
    traces: bool,
) -> PyResult<RunOutput<'py>> {
    let overrides = overrides(episodes.as_ref(), steps.as_ref(), seed.as_ref())?;
    let threads = opt_usize(threads.as_ref(), "threads", limits::THREADS)?;
    let mut exp = load(&ConfigSource::of(config)?)?;
    exp.apply(&overrides).map_err(sim_error)?;
    check_memory(&exp, threads, traces)?;
    premise_warning(py, &exp)?;
    let options = RunOptions { threads, progress };
    type Done = (String, Vec<String>, Vec<f64>, Option<HeldTraces>);
    let (summary, names, data, held) = interruptible(py, || -> Result<Done, SimError> {
        let (ens, held) = if traces {
            let mut held = HeldTraces::new(&exp);
            let ens = lbmpc_sim::run_ensemble_with_each(&exp, &options, true, &mut |t| {
                held.append(t);
                Ok(())
            })?;
            (ens, Some(held))
        } else {
            (run_ensemble(&exp, &options)?, None)
        };
        let summary = serde_json::to_string_pretty(&Summary::new(&exp, &ens))
            .map_err(|e| SimError::Render { path: "summary.json".into(), message: e.to_string() })?;
        let (names, data) = ensemble_columns(&ens);
        Ok((summary + "\n", names, data, held))
    })?
    .map_err(sim_error)?;
    let cols = names.len();
    let held = held.map(|h| h.into_dict(py)).transpose()?;
    Ok((summary, names, rows_out(py, data, cols)?, held))
}

/// A `UserWarning` (shown once per call site, as Python shows warnings)
/// when the config breaks Assumption 2, with the line `lbmpc run` prints.
fn premise_warning(py: Python<'_>, exp: &Experiment) -> PyResult<()> {
    let report = lbmpc_plant::assumption2(exp.plant.a(), exp.plant.b(), exp.controller.kappa)
        .map_err(|e| value_error(e.to_string()))?;
    if let Some(line) = report.warning() {
        let text = std::ffi::CString::new(line).map_err(|e| value_error(e.to_string()))?;
        // stacklevel 2: the caller of `lbmpc.run`, not the package's wrapper.
        PyErr::warn(py, &py.get_type::<pyo3::exceptions::PyUserWarning>(), &text, 2)?;
    }
    Ok(())
}

/// `lbmpc bounds --json` of a config.
#[pyfunction]
#[pyo3(signature = (config))]
pub fn bounds(py: Python<'_>, config: &Bound<'_, PyAny>) -> PyResult<String> {
    let exp = load(&ConfigSource::of(config)?)?;
    let text = interruptible(py, || {
        let report = lbmpc_studies::theorem::bounds_report(&exp)?;
        lbmpc_studies::theorem::bounds_json(&exp, &report)
    })?
    .map_err(sim_error)?;
    Ok(text + "\n")
}

/// `lbmpc check --json` of a config; Ctrl-C stops it.
#[pyfunction]
#[pyo3(signature = (config, samples = None, seed = None))]
pub fn check(
    py: Python<'_>,
    config: &Bound<'_, PyAny>,
    samples: Option<IntArg>,
    seed: Option<IntArg>,
) -> PyResult<String> {
    let samples = opt_usize(samples.as_ref(), "samples", limits::SAMPLES)?;
    let seed = opt_u64(seed.as_ref(), "seed", limits::SEED)?;
    let exp = load(&ConfigSource::of(config)?)?;
    let report = interruptible(py, || lbmpc_studies::theorem::check_report(&exp, samples, seed))?.map_err(sim_error)?;
    json_text(&report)
}

/// `lbmpc evaluate --json` of a config at `state`.
#[pyfunction]
#[pyo3(signature = (config, state, solver = None))]
pub fn evaluate(
    py: Python<'_>,
    config: &Bound<'_, PyAny>,
    state: &Bound<'_, PyAny>,
    solver: Option<&str>,
) -> PyResult<String> {
    let exp = load(&ConfigSource::of(config)?)?;
    let state = read_vec(state, "state", Some(exp.n()))?;
    let solver = solver.map(|s| s.parse().map_err(|e: String| value_error(format!("solver: {e}")))).transpose()?;
    let report = interruptible(py, || lbmpc_studies::evaluate(&exp, &state, solver))?.map_err(sim_error)?;
    json_text(&report)
}

/// `lbmpc sweep CONFIG --out DIR …`: returns the CLI's report text, the
/// output directory and, once the grid is complete, `sweep.csv` as
/// columns. Ctrl-C stops it; the combinations completed stay complete
/// (a later call resumes), the one in flight leaves nothing behind.
#[pyfunction]
#[pyo3(signature = (config, out, shard = None, episodes = None, steps = None, threads = None,
                    metric = "mean_state_norm_second_half", progress = false))]
#[allow(clippy::too_many_arguments)] // keyword arguments of the Python API (named at every call site)
pub fn sweep<'py>(
    py: Python<'py>,
    config: &Bound<'_, PyAny>,
    out: Option<String>,
    shard: Option<&str>,
    episodes: Option<IntArg>,
    steps: Option<IntArg>,
    threads: Option<IntArg>,
    metric: &str,
    progress: bool,
) -> PyResult<(String, String, Option<String>)> {
    let overrides = overrides(episodes.as_ref(), steps.as_ref(), None)?;
    let threads = opt_usize(threads.as_ref(), "threads", limits::THREADS)?;
    let source = ConfigSource::of(config)?;
    let grid = match &source {
        ConfigSource::File(path) => SweepGrid::load(path).map_err(sim_error)?,
        ConfigSource::Table(_) => {
            let (table, file) = source.table()?;
            SweepGrid::from_table(table, &file).map_err(sim_error)?
        }
    };
    let shard = shard.map(|s| s.parse::<Shard>().map_err(|e| value_error(format!("shard: {e}")))).transpose()?;
    let metric = metric.parse::<Metric>().map_err(|e| value_error(format!("metric: {e}")))?;
    let dir = out.map_or_else(|| PathBuf::from("runs").join(grid.name()), PathBuf::from);
    let options = SweepOptions { shard, threads, progress, overrides, metric };
    let report = interruptible(py, || lbmpc_studies::sweep::run_sweep(&grid, &dir, &options, &lbmpc_plots::Svg))?
        .map_err(sim_error)?;
    let csv_path = dir.join("sweep.csv");
    let csv = matches!(report.completion, lbmpc_studies::sweep::Completion::Complete { .. })
        .then(|| std::fs::read_to_string(Path::new(&csv_path)))
        .transpose()
        .map_err(|e| sim_error(SimError::Io { path: csv_path.clone(), action: "cannot read", source: e }))?;
    Ok((report.text(true), dir.display().to_string(), csv))
}
