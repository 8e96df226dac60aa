//! # lbmpc-py — the Python extension `lbmpc._lbmpc`
//!
//! A thin binding of the lbmpc crates for the Python package `lbmpc`
//! (docs/python.md): conversion between numpy float64 arrays and the crates'
//! `&[f64]` / `faer::Mat`, and the mapping of their typed errors to Python
//! exceptions. No algorithm lives here: every result comes from the crates
//! (`lbmpc-plant`, `-rls`, `-deadbeat`, `-mpc`, `-switch`, `-bounds`) and the
//! experiment runner `lbmpc-sim`, so `lbmpc.run` writes the same numbers as
//! `lbmpc run`.
//!
//! - [`blocks`]: the building blocks (plant and noise, RLS, deadbeat law,
//!   MPC problem and solvers).
//! - [`controller`]: Algorithm 1 step by step (`input` / `observe`).
//! - [`runs`]: configs, ensembles, bounds, checks, sweeps, evaluation; the
//!   long calls release the GIL and stop on Ctrl-C.
//! - [`work`]: long work off the calling thread, polling for signals, and
//!   panics turned into Python exceptions.
//! - [`errors`]: `ConfigError` (a `ValueError` carrying `.key`) and the
//!   mapping of every crate error.
//!
//! The pure-Python package (`python/lbmpc`) adds docstrings, stubs, the
//! python-control and Gymnasium interop and the config normalization.

use pyo3::prelude::*;

pub mod blocks;
pub mod controller;
pub mod convert;
pub mod errors;
pub mod runs;
pub mod work;

/// The module `lbmpc._lbmpc`.
#[pymodule]
fn _lbmpc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    // NumPy's C API capsule is fetched now, at import, rather than by the
    // first array a call returns: a pending KeyboardInterrupt (or any
    // error) at that point would otherwise surface as a panic.
    let _ = numpy::PyArray1::<f64>::zeros(py, [0], false);
    m.add("ConfigError", py.get_type::<errors::ConfigError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<blocks::Noise>()?;
    m.add_class::<blocks::Plant>()?;
    m.add_class::<blocks::Rls>()?;
    m.add_class::<blocks::Deadbeat>()?;
    m.add_class::<blocks::Mpc>()?;
    m.add_class::<blocks::MpcSolution>()?;
    m.add_class::<controller::Controller>()?;
    m.add_function(wrap_pyfunction!(runs::validate, m)?)?;
    m.add_function(wrap_pyfunction!(runs::run, m)?)?;
    m.add_function(wrap_pyfunction!(runs::bounds, m)?)?;
    m.add_function(wrap_pyfunction!(runs::check, m)?)?;
    m.add_function(wrap_pyfunction!(runs::evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(runs::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(runs::platform, m)?)?;
    Ok(())
}
