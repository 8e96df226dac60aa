//! Errors of the simulator. Every message is one line that names the file
//! and, for configuration errors, the key path (`controller.r`, `run.x0`, …).

use std::path::{Path, PathBuf};

/// Everything that can go wrong between reading a config and writing the
/// outputs of a run.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A configuration value is missing, malformed or violates a constraint.
    /// Displayed as `FILE: KEY = VALUE: REASON` (without ` = VALUE` when
    /// there is no single value to show).
    #[error("{}: {key}{}: {reason}", file.display(), value.as_ref().map(|v| format!(" = {v}")).unwrap_or_default())]
    Config {
        /// The config file.
        file: PathBuf,
        /// The key path, e.g. `controller.c`; for syntax errors `line L, column C`.
        key: String,
        /// The offending value as written, if there is one.
        value: Option<String>,
        /// What is wrong or what the value must satisfy.
        reason: String,
    },
    /// A file could not be read or written.
    #[error("{}: {action}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// What was attempted (`cannot read`, `cannot write`, …).
        action: &'static str,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// An output (a figure, the JSON summary) could not be rendered.
    #[error("{}: cannot render: {message}", path.display())]
    Render {
        /// The output file.
        path: PathBuf,
        /// The plotting or encoding library's message.
        message: String,
    },
    /// The controller or plant rejected its input during a run (after a
    /// validated config this indicates a bug, not bad input).
    #[error("{}: episode {episode}: {message}", file.display())]
    Run {
        /// The config file of the run.
        file: PathBuf,
        /// The episode index.
        episode: usize,
        /// The underlying error.
        message: String,
    },
    /// One combination of a `[sweep]` grid is invalid (an unknown key path,
    /// a value of the wrong type, a violated constraint, or theorem inputs
    /// that lbmpc-bounds rejects). Displayed as
    /// `FILE: sweep combination I (PATH = VALUE, …): REASON`, where REASON is
    /// the message of the underlying error without the file name.
    #[error("{}: sweep combination {index} ({assignment}): {reason}", file.display())]
    SweepCombination {
        /// The sweep config file.
        file: PathBuf,
        /// The combination's index in the grid.
        index: usize,
        /// The overridden values, `path = value` joined by `, `.
        assignment: String,
        /// What is wrong, e.g. `controller.c = 7: must satisfy 0 < C < u_max = 6`.
        reason: String,
    },
    /// A sweep output directory cannot be used: it holds a different sweep,
    /// or (for `merge`) combinations are missing.
    #[error("{}: {reason}", dir.display())]
    SweepDir {
        /// The directory (or the file in it) at fault.
        dir: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// An output folder lbmpc would replace or write into holds something it
    /// did not write (files of its own, another command's outputs, a link),
    /// or is one of the inputs of the same command. Refused before anything
    /// runs; the reason names the entries at fault and what to do.
    #[error("{}: {reason}", dir.display())]
    OutputFolder {
        /// The output folder.
        dir: PathBuf,
        /// What is in the way.
        reason: String,
    },
    /// A folder name taken from data (a config's `name`, its file stem, the
    /// `name` of a shard's `shard.json`) is not one plain folder name.
    /// Displayed as `FILE: FIELD = "VALUE": REASON`.
    #[error("{}: {field} = {value:?}: {reason}", file.display())]
    FolderName {
        /// The file the name comes from.
        file: PathBuf,
        /// The field, e.g. `name` or `file stem`.
        field: String,
        /// The name as found.
        value: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A command-line argument is malformed (e.g. `--state` of the wrong length).
    #[error("{option}: {reason}")]
    Usage {
        /// The option, e.g. `--state`.
        option: String,
        /// What is wrong.
        reason: String,
    },
}

/// Result with [`SimError`].
pub type Result<T> = std::result::Result<T, SimError>;

impl SimError {
    /// A configuration error at `key` with the offending `value`.
    pub fn config(file: &Path, key: impl Into<String>, value: impl ToString, reason: impl Into<String>) -> Self {
        Self::Config { file: file.to_owned(), key: key.into(), value: Some(value.to_string()), reason: reason.into() }
    }

    /// A configuration error at `key` without a single value to show.
    pub fn config_key(file: &Path, key: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::Config { file: file.to_owned(), key: key.into(), value: None, reason: reason.into() }
    }

    /// The message without the leading `FILE: ` of configuration errors, for
    /// embedding in a message that already names the file.
    pub fn without_file(&self) -> String {
        match self {
            Self::Config { key, value, reason, .. } => match value {
                Some(v) => format!("{key} = {v}: {reason}"),
                None => format!("{key}: {reason}"),
            },
            Self::Run { episode, message, .. } => format!("episode {episode}: {message}"),
            other => other.to_string(),
        }
    }

    /// An I/O error on `path`.
    pub fn io(path: &Path, action: &'static str, source: std::io::Error) -> Self {
        Self::Io { path: path.to_owned(), action, source }
    }
}
