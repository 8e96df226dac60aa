//! Helpers shared by the CLI integration tests (each test file uses a subset).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the `lbmpc` binary with `args` from the crate directory.
pub fn lbmpc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lbmpc"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the lbmpc binary runs")
}

/// The path of the shipped paper config.
pub fn paper_config() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/paper.toml").display().to_string()
}

/// A fresh directory `group/name` under cargo's per-target scratch space.
pub fn scratch(group: &str, name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(group).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The process's stdout as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The process's stderr as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Writes `value` (a manifest or result lbmpc wrote, edited) to `path` as
/// lbmpc writes such files: pretty JSON with a fresh checksum
/// (`lbmpc_sim::checksum`), so that what is checked is the edit itself.
pub fn write_sealed(path: &Path, value: &serde_json::Value) {
    let mut value = value.clone();
    if let Some(object) = value.as_object_mut() {
        object.remove(lbmpc_sim::checksum::KEY);
    }
    std::fs::write(path, lbmpc_sim::checksum::seal(&serde_json::to_string_pretty(&value).unwrap())).unwrap();
}

/// Runs `lbmpc` with `args`, which must succeed; its stdout.
pub fn ok(args: &[&str]) -> String {
    let out = lbmpc(args);
    assert!(out.status.success(), "{args:?}: {}", stderr(&out));
    stdout(&out)
}

/// Runs `lbmpc` with `args`, which must fail with exit code 2 and a
/// one-line `error: …` on stderr; that line.
pub fn fails(args: &[&str]) -> String {
    let out = lbmpc(args);
    assert_eq!(out.status.code(), Some(2), "{args:?} did not exit 2: {}", stdout(&out));
    let err = stderr(&out);
    assert!(err.starts_with("error: ") && err.lines().count() == 1, "{args:?}: {err}");
    err
}
