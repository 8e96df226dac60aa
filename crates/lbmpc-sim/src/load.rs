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

/// The largest config file lbmpc reads (4 MiB: the shipped configs are a
/// few KiB, a 64 × 64 matrix swept over ten values is under 1 MiB).
pub const MAX_CONFIG_BYTES: u64 = 4 << 20;

/// Reads `path` and parses it; a file larger than [`MAX_CONFIG_BYTES`] is
/// refused without being read whole.
pub fn read_config(path: &Path) -> Result<Config> {
    let text = read_config_text(path)?;
    parse_config(&text, path)
}

/// The text of the config file `path`, at most [`MAX_CONFIG_BYTES`].
pub fn read_config_text(path: &Path) -> Result<String> {
    read_capped(path, "cannot read the config", MAX_CONFIG_BYTES)
}

/// Reads the UTF-8 text of `path`, refusing a file of more than `cap`
/// bytes: at most `cap + 1` bytes are read, so `/dev/zero` or a huge file
/// costs nothing. Errors are [`SimError::Io`] with `action` (e.g. "cannot
/// read the config"); a file too large has kind
/// [`std::io::ErrorKind::FileTooLarge`] and a reason that names the cap.
pub fn read_capped(path: &Path, action: &'static str, cap: u64) -> Result<String> {
    use std::io::Read;
    let file = std::fs::File::open(path).map_err(|e| SimError::io(path, action, e))?;
    let mut bytes = Vec::new();
    file.take(cap.saturating_add(1)).read_to_end(&mut bytes).map_err(|e| SimError::io(path, action, e))?;
    if bytes.len() as u64 > cap {
        let reason = format!("larger than {} ({cap} bytes), the most lbmpc reads of such a file", size_text(cap));
        return Err(SimError::io(path, action, std::io::Error::new(std::io::ErrorKind::FileTooLarge, reason)));
    }
    String::from_utf8(bytes).map_err(|e| {
        let reason = format!("is not UTF-8 text (byte {})", e.utf8_error().valid_up_to());
        SimError::io(path, action, std::io::Error::new(std::io::ErrorKind::InvalidData, reason))
    })
}

/// `4 MiB`, `1 GiB`, or bytes.
fn size_text(bytes: u64) -> String {
    match bytes {
        b if b >= 1 << 30 && b % (1 << 30) == 0 => format!("{} GiB", b >> 30),
        b if b >= 1 << 20 && b % (1 << 20) == 0 => format!("{} MiB", b >> 20),
        b => format!("{b} bytes"),
    }
}
