//! Configs, ensembles, bounds, checks, sweeps and evaluation: each calls
//! the public function of `lbmpc-sim` that the CLI command calls, and
//! returns what the command writes (JSON as text, parsed by the Python
//! package; `ensemble.csv` / `sweep.csv` as columns). The long calls
//! release the GIL.

use std::path::{Path, PathBuf};

use lbmpc_sim::shard::Shard;
use lbmpc_sim::{Ensemble, Experiment, Overrides, RunOptions, SimError, Summary, run_ensemble};
use lbmpc_studies::sweep::{Metric, SweepGrid, SweepOptions};
use numpy::PyArray2;
use pyo3::prelude::*;

use crate::convert::{read_vec, rows_out};
use crate::errors::{config_error, sim_error, value_error};

/// The file name shown in messages about a config given as a dict.
const DICT_FILE: &str = "<dict>";

/// Where a config comes from: a TOML file, or a dict in the config schema
/// (passed from Python as JSON text).
#[derive(Debug, Clone)]
pub enum ConfigSource {
    /// A TOML file.
    File(PathBuf),
    /// JSON text of a dict.
    Json(String),
}

impl ConfigSource {
    /// A config given from Python: a path (str or `os.PathLike`) or a dict,
    /// normalized by `lbmpc._config.source` (numpy arrays in a dict become
    /// lists).
    pub fn of(config: &Bound<'_, PyAny>) -> PyResult<Self> {
        let (path, json): (Option<String>, Option<String>) =
            config.py().import("lbmpc._config")?.call_method1("source", (config,))?.extract()?;
        match (path, json) {
            (Some(p), None) => Ok(Self::File(PathBuf::from(p))),
            (None, Some(j)) => Ok(Self::Json(j)),
            _ => Err(value_error("config: give a TOML file path or a dict")),
        }
    }

    /// The config as a TOML table, with the file name for messages.
    fn table(&self) -> PyResult<(toml::Table, PathBuf)> {
        match self {
            Self::File(path) => {
                let text = std::fs::read_to_string(path).map_err(|e| {
                    sim_error(SimError::Io { path: path.clone(), action: "cannot read the config", source: e })
                })?;
                Ok((lbmpc_sim::load::parse_table(&text, path).map_err(sim_error)?, path.clone()))
            }
            Self::Json(text) => {
                let file = PathBuf::from(DICT_FILE);
                let bad = |reason: String| {
                    Python::attach(|py| config_error(py, format!("{DICT_FILE}: {reason}"), None, DICT_FILE))
                };
                let json: serde_json::Value = serde_json::from_str(text).map_err(|e| bad(e.to_string()))?;
                match toml::Value::try_from(json) {
                    Ok(toml::Value::Table(t)) => Ok((t, file)),
                    Ok(_) => Err(bad("the config must be a dict".into())),
                    Err(e) => Err(bad(format!("not representable in TOML (None values are not allowed): {e}"))),
                }
            }
        }
    }
}

/// Loads and validates an experiment.
pub fn load(source: &ConfigSource) -> PyResult<Experiment> {
    match source {
        ConfigSource::File(path) => Experiment::load(path).map_err(sim_error),
        ConfigSource::Json(_) => {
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

/// The ensemble of a config (the CLI's `lbmpc run` without writing files):
/// returns `summary.json`'s text and the columns of `ensemble.csv`.
/// The GIL is released for the ensemble.
#[pyfunction]
#[pyo3(signature = (config, episodes = None, steps = None, seed = None, threads = None, progress = false))]
pub fn run<'py>(
    py: Python<'py>,
    config: &Bound<'_, PyAny>,
    episodes: Option<usize>,
    steps: Option<usize>,
    seed: Option<u64>,
    threads: Option<usize>,
    progress: bool,
) -> PyResult<(String, Vec<String>, Bound<'py, PyArray2<f64>>)> {
    let mut exp = load(&ConfigSource::of(config)?)?;
    exp.apply(&Overrides { episodes, steps, seed }).map_err(sim_error)?;
    if threads == Some(0) {
        return Err(value_error("threads = 0: must be ≥ 1"));
    }
    premise_warning(py, &exp)?;
    let options = RunOptions { threads, progress };
    let (summary, names, data) = py
        .detach(|| -> Result<(String, Vec<String>, Vec<f64>), SimError> {
            let ens = run_ensemble(&exp, &options)?;
            let summary = serde_json::to_string_pretty(&Summary::new(&exp, &ens))
                .map_err(|e| SimError::Render { path: "summary.json".into(), message: e.to_string() })?;
            let (names, data) = ensemble_columns(&ens);
            Ok((summary + "\n", names, data))
        })
        .map_err(sim_error)?;
    let cols = names.len();
    Ok((summary, names, rows_out(py, data, cols)?))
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
    py.detach(|| {
        let report = lbmpc_studies::theorem::bounds_report(&exp)?;
        lbmpc_studies::theorem::bounds_json(&exp, &report)
    })
    .map(|text| text + "\n")
    .map_err(sim_error)
}

/// `lbmpc check --json` of a config.
#[pyfunction]
#[pyo3(signature = (config, samples = None, seed = None))]
pub fn check(py: Python<'_>, config: &Bound<'_, PyAny>, samples: Option<usize>, seed: Option<u64>) -> PyResult<String> {
    let exp = load(&ConfigSource::of(config)?)?;
    let report = py.detach(|| lbmpc_studies::theorem::check_report(&exp, samples, seed)).map_err(sim_error)?;
    json_text(&report)
}

/// `lbmpc evaluate --json` of a config at `state`.
#[pyfunction]
#[pyo3(signature = (config, state, solver = None))]
pub fn evaluate(config: &Bound<'_, PyAny>, state: &Bound<'_, PyAny>, solver: Option<&str>) -> PyResult<String> {
    let exp = load(&ConfigSource::of(config)?)?;
    let state = read_vec(state, "state", Some(exp.n()))?;
    let solver = solver.map(|s| s.parse().map_err(|e: String| value_error(format!("solver: {e}")))).transpose()?;
    json_text(&lbmpc_studies::evaluate(&exp, &state, solver).map_err(sim_error)?)
}

/// `lbmpc sweep CONFIG --out DIR …`: returns the CLI's report text, the
/// output directory and, once the grid is complete, `sweep.csv` as
/// columns.
#[pyfunction]
#[pyo3(signature = (config, out, shard = None, episodes = None, steps = None, threads = None,
                    metric = "mean_state_norm_second_half", progress = false))]
#[allow(clippy::too_many_arguments)] // keyword arguments of the Python API (named at every call site)
pub fn sweep<'py>(
    py: Python<'py>,
    config: &Bound<'_, PyAny>,
    out: Option<String>,
    shard: Option<&str>,
    episodes: Option<usize>,
    steps: Option<usize>,
    threads: Option<usize>,
    metric: &str,
    progress: bool,
) -> PyResult<(String, String, Option<String>)> {
    let source = ConfigSource::of(config)?;
    let grid = match &source {
        ConfigSource::File(path) => SweepGrid::load(path).map_err(sim_error)?,
        ConfigSource::Json(_) => {
            let (table, file) = source.table()?;
            SweepGrid::from_table(table, &file).map_err(sim_error)?
        }
    };
    let shard = shard.map(|s| s.parse::<Shard>().map_err(|e| value_error(format!("shard: {e}")))).transpose()?;
    let metric = metric.parse::<Metric>().map_err(|e| value_error(format!("metric: {e}")))?;
    for (name, v) in [("episodes", episodes), ("steps", steps), ("threads", threads)] {
        if v == Some(0) {
            return Err(value_error(format!("{name} = 0: must be ≥ 1")));
        }
    }
    let dir = out.map_or_else(|| PathBuf::from("runs").join(grid.name()), PathBuf::from);
    let options =
        SweepOptions { shard, threads, progress, overrides: Overrides { episodes, steps, seed: None }, metric };
    let report =
        py.detach(|| lbmpc_studies::sweep::run_sweep(&grid, &dir, &options, &lbmpc_plots::Svg)).map_err(sim_error)?;
    let csv_path = dir.join("sweep.csv");
    let csv = matches!(report.completion, lbmpc_studies::sweep::Completion::Complete { .. })
        .then(|| std::fs::read_to_string(Path::new(&csv_path)))
        .transpose()
        .map_err(|e| sim_error(SimError::Io { path: csv_path.clone(), action: "cannot read", source: e }))?;
    Ok((report.text(true), dir.display().to_string(), csv))
}
