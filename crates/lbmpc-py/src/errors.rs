//! Python exceptions for the crates' errors. Every message is the crate's
//! own one-line message, which names the quantity (or the TOML key path)
//! and the expected shape or range.

use lbmpc_sim::SimError;
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(
    lbmpc,
    ConfigError,
    PyValueError,
    "A configuration value is missing, malformed or out of range. `.key` is the \
     key path (`controller.c`, `run.x0`, …), `.file` the config file or `<dict>`."
);

/// A `ValueError` naming an argument.
pub fn value_error(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

/// A [`ConfigError`] with `.key` and `.file` set.
pub fn config_error(py: Python<'_>, message: String, key: Option<&str>, file: &str) -> PyErr {
    let err = ConfigError::new_err(message);
    let value = err.value(py);
    // Setting attributes on a fresh exception instance cannot fail in practice;
    // if it did, the exception would still carry the message.
    let _ = value.setattr("key", key);
    let _ = value.setattr("file", file);
    err
}

/// Maps a simulator error: configuration errors (and folder names from a
/// config that are not one plain name) become [`ConfigError`], I/O errors
/// and refused output folders `OSError` (`FileNotFoundError` for a missing file), bad
/// options `ValueError` naming the Python argument, run failures
/// `RuntimeError`.
pub fn sim_error(e: SimError) -> PyErr {
    Python::attach(|py| match &e {
        SimError::Config { file, key, .. } => config_error(py, e.to_string(), Some(key), &file.display().to_string()),
        SimError::SweepCombination { file, .. } => {
            config_error(py, e.to_string(), Some("sweep"), &file.display().to_string())
        }
        SimError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
            PyFileNotFoundError::new_err(e.to_string())
        }
        SimError::FolderName { file, field, .. } => {
            config_error(py, e.to_string(), Some(field), &file.display().to_string())
        }
        SimError::Io { .. } | SimError::Render { .. } | SimError::SweepDir { .. } | SimError::OutputFolder { .. } => {
            PyOSError::new_err(e.to_string())
        }
        SimError::Usage { option, reason } => value_error(format!("{}: {}", python_name(option), python_names(reason))),
        SimError::Run { .. } => PyRuntimeError::new_err(e.to_string()),
    })
}

/// A CLI flag as the Python argument: `--ew-samples` → `ew_samples`.
fn python_name(flag: &str) -> String {
    flag.trim_start_matches('-').replace('-', "_")
}

/// `text` with every CLI flag in it (`--threads`, `--steps`) written as the
/// Python argument (`threads`, `steps`).
fn python_names(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(at) = rest.find("--") {
        out.push_str(&rest[..at]);
        let tail = &rest[at + 2..];
        let len = tail.find(|c: char| !(c.is_ascii_alphanumeric() || c == '-')).unwrap_or(tail.len());
        if len == 0 {
            out.push_str("--");
        } else {
            out.push_str(&python_name(&tail[..len]));
        }
        rest = &tail[len..];
    }
    out.push_str(rest);
    out
}

/// Maps an error of an algorithm crate (bad input: shapes, non-finite
/// numbers, out-of-range settings) to `ValueError` with the crate's message.
pub fn crate_error(e: impl std::fmt::Display) -> PyErr {
    value_error(e.to_string())
}
