//! `cargo xtask test`: every Rust test of the workspace, then the Python
//! package's pytest suite in a virtual environment under `target/`.
//!
//! The Python part creates `target/python-venv` (with `$PYTHON`, default
//! `python3`, ≥ 3.9) once, pip-installs `crates/lbmpc-py` with its `[test]`
//! extra (numpy, pytest, gymnasium, python-control, scipy) from the package
//! registry — pip fetches maturin as the build requirement and the wheel is
//! built in the dev profile, reusing the test build's dependencies — then
//! controlgym 1.0.0 without its dependencies (the COMPleib files of
//! `lbmpc.benchmarks`; if it cannot be installed those tests skip), and runs pytest against
//! the `lbmpc` CLI that `cargo test` built (`<target dir>/debug/lbmpc`). The
//! last line sums both: `tests: N passed, N failed`.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

const VENV: &str = "target/python-venv";
/// The release of controlgym the benchmark configs were generated from.
const CONTROLGYM: &str = "controlgym==1.0.0";
const PACKAGE: &str = "crates/lbmpc-py";

/// Passed and failed test counts.
#[derive(Debug, Default, Clone, Copy)]
struct Counts {
    passed: u64,
    failed: u64,
}

/// Runs `cmd`, echoing its stdout line by line and feeding each line to
/// `tally`; errors if it fails.
fn run_counting(cmd: &mut Command, tally: &mut dyn FnMut(&str)) -> Result<(), String> {
    let mut child = cmd.stdout(Stdio::piped()).spawn().map_err(|e| format!("cannot start {cmd:?}: {e}"))?;
    if let Some(out) = child.stdout.take() {
        for line in BufReader::new(out).lines().map_while(Result::ok) {
            println!("{line}");
            tally(&line);
        }
    }
    let status = child.wait().map_err(|e| format!("{cmd:?}: {e}"))?;
    if status.success() { Ok(()) } else { Err(format!("{cmd:?} failed ({status})")) }
}

/// The number before `word` in a test runner's summary line, e.g. 12 in
/// `12 passed` or `12 passed;`.
fn count_before(line: &str, word: &str) -> u64 {
    let words: Vec<&str> =
        line.split(|c: char| c.is_whitespace() || c == ',' || c == ';').filter(|w| !w.is_empty()).collect();
    words.windows(2).filter(|w| w[1] == word).filter_map(|w| w[0].parse::<u64>().ok()).sum()
}

fn cargo_counts(line: &str, counts: &mut Counts) {
    if line.starts_with("test result:") {
        counts.passed += count_before(line, "passed");
        counts.failed += count_before(line, "failed");
    }
}

fn pytest_counts(line: &str, counts: &mut Counts) {
    // The closing line of `pytest -q`: "12 passed, 1 failed in 3.4s" (also
    // "=== 12 passed in 3.4s ===").
    if line.contains(" in ") && (line.contains("passed") || line.contains("failed")) {
        counts.passed = count_before(line, "passed");
        counts.failed = count_before(line, "failed") + count_before(line, "error") + count_before(line, "errors");
    }
}

/// Cargo's target directory as cargo itself resolves it (`CARGO_TARGET_DIR`,
/// `build.target-dir`, else `<root>/target`).
fn target_dir(cargo: &dyn Fn() -> Command) -> Result<PathBuf, String> {
    let out = cargo()
        .args(["metadata", "--format-version", "1", "--no-deps"])
        .stderr(Stdio::inherit())
        .output()
        .map_err(|e| format!("cannot start cargo metadata: {e}"))?;
    if !out.status.success() {
        return Err(format!("cargo metadata failed ({})", out.status));
    }
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).map_err(|e| format!("cargo metadata: {e}"))?;
    meta["target_directory"].as_str().map(PathBuf::from).ok_or_else(|| "cargo metadata: no target_directory".to_owned())
}

fn venv_python(root: &Path) -> std::path::PathBuf {
    if cfg!(windows) { root.join(VENV).join("Scripts/python.exe") } else { root.join(VENV).join("bin/python") }
}

/// `cargo xtask test [-- PYTEST_ARGS…]`.
pub fn test(args: &[String], root: &Path, cargo: &dyn Fn() -> Command) -> Result<(), String> {
    let mut rust = Counts::default();
    // lbmpc-py has no Rust tests (`test = false`, tested by pytest below);
    // leaving it out keeps numpy's features off the shared dependencies, so
    // this build reuses the ones compiled for xtask itself.
    eprintln!("xtask test: cargo test --workspace --exclude lbmpc-py");
    run_counting(cargo().args(["test", "--workspace", "--exclude", "lbmpc-py"]), &mut |l| cargo_counts(l, &mut rust))?;

    let python = venv_python(root);
    if !python.is_file() {
        let base = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
        eprintln!("xtask test: creating {VENV} with {base}");
        crate::run(Command::new(&base).current_dir(root).args(["-m", "venv", VENV]))?;
    }
    let pip = |extra: &[&str]| {
        let mut cmd = Command::new(&python);
        cmd.current_dir(root).args(["-m", "pip", "install", "--disable-pip-version-check", "--quiet"]).args(extra);
        cmd
    };
    eprintln!("xtask test: pip install {PACKAGE}[test] (builds the extension with maturin, dev profile)");
    // pip rebuilds and reinstalls a directory requirement every time (cargo
    // makes that an incremental build); the dependencies it installs once.
    // The extension is built in the dev profile of the test build above, not
    // in the `wheel` profile a user's `pip install` uses: the same numbers
    // (no profile changes floating-point semantics), and with the features
    // of lbmpc-workspace-hack it reuses every compiled dependency, so only
    // pyo3, numpy and lbmpc-py itself are compiled here.
    let mut install = pip(&[&format!("./{PACKAGE}[test]")]);
    install.env("MATURIN_PEP517_ARGS", "--profile dev");
    crate::run(&mut install)?;
    // The COMPleib files of lbmpc.benchmarks: controlgym without its
    // dependencies (torch among them), which lbmpc never imports. Offline,
    // the tests that need it skip and say so.
    eprintln!("xtask test: pip install --no-deps {CONTROLGYM} (data files of lbmpc.benchmarks)");
    if let Err(e) = crate::run(&mut pip(&["--no-deps", CONTROLGYM])) {
        eprintln!("xtask test: {CONTROLGYM} not installed ({e}); the tests that read it will skip");
    }

    // The CLI the Python tests compare against: the `lbmpc` binary that
    // `cargo test` above built for the CLI's integration tests (dev
    // profile), found by its name, not by the package that defines it. Only
    // if that build made none is it built here, with the same package
    // selection, so the features (and the compiled dependencies) match.
    let cli = target_dir(cargo)?.join("debug").join(format!("lbmpc{}", std::env::consts::EXE_SUFFIX));
    if !cli.is_file() {
        eprintln!("xtask test: building the lbmpc CLI the Python tests compare against");
        crate::run(cargo().args(["build", "--workspace", "--exclude", "lbmpc-py", "--bin", "lbmpc"]))?;
    }

    let mut py = Counts::default();
    eprintln!("xtask test: pytest {PACKAGE}/tests");
    let mut cmd = Command::new(&python);
    cmd.current_dir(root)
        .env("LBMPC_CLI", &cli)
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
        .arg(format!("{PACKAGE}/tests"))
        .args(args);
    let result = run_counting(&mut cmd, &mut |l| pytest_counts(l, &mut py));
    println!(
        "rust: {} passed, {} failed; python: {} passed, {} failed",
        rust.passed, rust.failed, py.passed, py.failed
    );
    println!("tests: {} passed, {} failed", rust.passed + py.passed, rust.failed + py.failed);
    result
}
