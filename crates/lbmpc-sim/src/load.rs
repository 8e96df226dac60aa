//! Reading a config file: TOML syntax and schema errors as one-line
//! messages with the file and the key path.

use std::path::Path;

use crate::config::Config;
use crate::error::{Result, SimError};

/// Parses `text` (the contents of `file`) into a [`Config`] without
/// validating values.
pub fn parse_config(text: &str, file: &Path) -> Result<Config> {
    // Two stages: the syntax (with line and column), then the schema from the
    // parsed table, whose errors carry the key path (toml adds "in `a.b`").
    config_from_table(parse_table(text, file)?, file)
}

/// Parses `text` (the contents of `file`) into a TOML table, checking only
/// the syntax. Sweeps edit this value tree before [`config_from_table`].
pub fn parse_table(text: &str, file: &Path) -> Result<toml::Table> {
    toml::from_str(text).map_err(|e| syntax_error(text, file, &e))
}

/// Deserializes a TOML table into a [`Config`] (the schema: unknown keys,
/// missing keys and wrong types, each error naming the key path).
pub fn config_from_table(table: toml::Table, file: &Path) -> Result<Config> {
    toml::Value::Table(table).try_into().map_err(|e: toml::de::Error| schema_error(file, &e))
}

fn syntax_error(text: &str, file: &Path, e: &toml::de::Error) -> SimError {
    let key = match e.span() {
        Some(span) => {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
            format!("line {line}, column {column}")
        }
        None => "syntax".to_owned(),
    };
    SimError::config_key(file, key, one_line(e.message()))
}

/// The key path of a schema error: toml's Display ends with "in `a.b`"
/// when the error is below the top level; unknown and missing fields name
/// the field in the message.
fn schema_error(file: &Path, e: &toml::de::Error) -> SimError {
    let shown = e.to_string();
    let mut path: Vec<String> = shown
        .lines()
        .rev()
        .find_map(|l| l.strip_prefix("in `").and_then(|l| l.strip_suffix('`')))
        .map(|p| p.split('.').map(str::to_owned).collect())
        .unwrap_or_default();
    let message = one_line(e.message());
    let field = ["unknown field `", "missing field `"]
        .iter()
        .find_map(|prefix| message.strip_prefix(prefix))
        .and_then(|rest| rest.split('`').next())
        .map(str::to_owned);
    let reason = if let Some(field) = field {
        path.push(field);
        if message.starts_with("unknown") {
            message
                .split_once(", ")
                .map_or("unknown key".to_owned(), |(_, expected)| format!("unknown key, {expected}"))
        } else {
            "required key is missing".to_owned()
        }
    } else {
        message
    };
    let key = if path.is_empty() { "(top level)".to_owned() } else { path.join(".") };
    SimError::config_key(file, key, reason)
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Reads `path` and parses it.
pub fn read_config(path: &Path) -> Result<Config> {
    let text = std::fs::read_to_string(path).map_err(|e| SimError::io(path, "cannot read the config", e))?;
    parse_config(&text, path)
}
