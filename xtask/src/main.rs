//! Project automation for lbmpc (matklad's xtask pattern): `cargo xtask`.
//!
//! Without arguments it prints the list of tasks.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

mod compare;
mod sweeps;
mod test;
mod theorem;

const HELP: &str = "\
cargo xtask <TASK>

Tasks:
  help                  print this message
  ensemble [CONFIG…]    build in release mode, run each config's ensemble
                        (`lbmpc run CONFIG --out runs/<name>`) and refresh its
                        figure docs/figures/<name>/figure.svg; without CONFIG,
                        every configs/*.toml
  theorem [CONFIG…]     build in release mode, run `lbmpc bounds` and
                        `lbmpc check` on each config and write
                        docs/theorem/<name>.md (constants, conditions,
                        verdicts, what to change to meet the corollary);
                        without CONFIG, every configs/*.toml
  sweeps [CONFIG…]      build in release mode, run each sweep from scratch
                        (`lbmpc sweep CONFIG --out runs/<name>`) and copy its
                        sweep.csv and figures to docs/figures/sweeps/<name>/;
                        without CONFIG, every configs/sweeps/*.toml
  compare [CONFIG…]     build in release mode, run `lbmpc compare` on each
                        config into runs/<name>/compare and refresh
                        docs/figures/compare/<name>/ (figures, compare.md or
                        c_sweep.*); without CONFIG, configs/paper.toml, the
                        two Dean et al. presets and configs/compare/*.toml
  test [PYTEST_ARGS…]   every Rust test (`cargo test --workspace --exclude
                        lbmpc-py`: the binding has no Rust tests), then the
                        Python package: a venv in target/python-venv, `pip
                        install crates/lbmpc-py[test]` (maturin builds the
                        extension), pytest; ends with `tests: N passed, N
                        failed`
";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        None | Some("help" | "--help" | "-h") => {
            print!("{HELP}");
            Ok(())
        }
        Some("ensemble") => ensemble(&args[1..]),
        Some("sweeps") => sweeps::sweeps(&args[1..], &root(), &cargo, &run),
        Some("compare") => compare::compare(&args[1..], &root(), &cargo, &run),
        Some("test") => test::test(&args[1..], &root(), &cargo),
        Some("theorem") => configs(&args[1..]).and_then(|c| theorem::theorem(&c, &root(), &cargo)),
        Some(other) => Err(format!("unknown task {other:?}\n\n{HELP}")),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}

/// The workspace root (xtask lives in `<root>/xtask`).
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().map_or_else(|| PathBuf::from("."), Path::to_owned)
}

fn cargo() -> Command {
    let mut cmd = Command::new(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()));
    cmd.current_dir(root());
    cmd
}

fn run(cmd: &mut Command) -> Result<(), String> {
    let status = cmd.status().map_err(|e| format!("cannot start {cmd:?}: {e}"))?;
    if status.success() { Ok(()) } else { Err(format!("{cmd:?} failed ({status})")) }
}

/// The configs named on the command line (relative to the current
/// directory), or every `configs/*.toml`.
fn configs(args: &[String]) -> Result<Vec<PathBuf>, String> {
    configs_in(args, &root().join("configs"))
}

/// The configs named on the command line (relative to the current
/// directory), or every `*.toml` directly in `dir`, sorted.
pub(crate) fn configs_in(args: &[String], dir: &Path) -> Result<Vec<PathBuf>, String> {
    if !args.is_empty() {
        let cwd = std::env::current_dir().map_err(|e| e.to_string())?;
        return Ok(args.iter().map(|a| cwd.join(a)).collect());
    }
    let mut found: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    found.sort();
    Ok(found)
}

/// `cargo xtask ensemble [CONFIG…]`.
fn ensemble(args: &[String]) -> Result<(), String> {
    let configs = configs(args)?;
    // Validate every config (and learn its name) before the long part.
    let mut jobs = Vec::new();
    for config in &configs {
        let exp = lbmpc_sim::Experiment::load(config).map_err(|e| e.to_string())?;
        jobs.push((config.clone(), exp.name));
    }
    run(cargo().args(["build", "--release", "-p", "lbmpc-cli"]))?;
    for (config, name) in jobs {
        let out = PathBuf::from("runs").join(&name);
        eprintln!("xtask ensemble: {} → {}", config.display(), out.display());
        run(cargo()
            .args(["run", "--quiet", "--release", "-p", "lbmpc-cli", "--", "run"])
            .arg(&config)
            .arg("--out")
            .arg(&out))?;
        let figures = root().join("docs/figures").join(&name);
        std::fs::create_dir_all(&figures).map_err(|e| format!("{}: {e}", figures.display()))?;
        let (from, to) = (root().join(&out).join("figure.svg"), figures.join("figure.svg"));
        std::fs::copy(&from, &to).map_err(|e| format!("cannot copy {} to {}: {e}", from.display(), to.display()))?;
        println!("refreshed {}", to.strip_prefix(root()).unwrap_or(&to).display());
    }
    Ok(())
}
