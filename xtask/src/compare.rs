//! `cargo xtask compare [CONFIG…]`: runs `lbmpc compare` on each config
//! (default: the paper config, the two Dean et al. presets and every
//! `configs/compare/*.toml`) with the release binary into
//! `runs/<name>/compare/` and refreshes `docs/figures/compare/<name>/`: the
//! figures and `compare.md`, or for a config with `[compare] c_sweep` the
//! `c_sweep.*` files.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Runs the task (see the module docs).
pub fn compare(
    args: &[String],
    root: &Path,
    cargo: &dyn Fn() -> Command,
    run: &dyn Fn(&mut Command) -> Result<(), String>,
) -> Result<(), String> {
    let configs: Vec<PathBuf> = if args.is_empty() {
        let mut c: Vec<PathBuf> = ["paper", "dean_laplacian", "dean_marginal"]
            .iter()
            .map(|n| root.join("configs").join(format!("{n}.toml")))
            .collect();
        c.extend(crate::configs_in(&[], &root.join("configs/compare"))?);
        c
    } else {
        crate::configs_in(args, root)?
    };
    // Validate every config (and learn its name) before the long part.
    let mut jobs = Vec::new();
    for config in configs {
        let exp = lbmpc_sim::Experiment::load(&config).map_err(|e| e.to_string())?;
        let sweep = exp.config.compare.as_ref().is_some_and(|c| c.c_sweep.is_some());
        jobs.push((config, exp.name, sweep));
    }
    run(cargo().args(["build", "--release", "-p", "lbmpc-cli"]))?;
    for (config, name, sweep) in jobs {
        let out = root.join("runs").join(&name).join("compare");
        eprintln!("xtask compare: {} → {}", config.display(), out.display());
        run(cargo()
            .args(["run", "--quiet", "--release", "-p", "lbmpc-cli", "--", "compare", "--quiet"])
            .arg(&config)
            .arg("--out")
            .arg(&out))?;
        let files: &[&str] = if sweep {
            &["c_sweep.csv", "c_sweep.md", "c_sweep.svg"]
        } else {
            &["compare.md", "regret.svg", "states.svg", "estimation_error.svg"]
        };
        let docs = root.join("docs/figures/compare").join(&name);
        std::fs::create_dir_all(&docs).map_err(|e| format!("{}: {e}", docs.display()))?;
        for file in files {
            let (from, to) = (out.join(file), docs.join(file));
            std::fs::copy(&from, &to)
                .map_err(|e| format!("cannot copy {} to {}: {e}", from.display(), to.display()))?;
            println!("refreshed {}", to.strip_prefix(root).unwrap_or(&to).display());
        }
    }
    Ok(())
}
