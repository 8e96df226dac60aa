//! `cargo xtask sweeps [CONFIG…]`: runs each sweep config (default: every
//! `configs/sweeps/*.toml`) from scratch with the release binary into
//! `runs/<name>/` and copies its `sweep.csv` and figure into
//! `docs/figures/sweeps/<name>/`.

use std::path::Path;
use std::process::Command;

/// Runs the task; `cargo` makes a `cargo` command in the workspace root and
/// `run` runs a command, failing on a non-zero exit.
pub fn sweeps(
    args: &[String],
    root: &Path,
    cargo: &dyn Fn() -> Command,
    run: &dyn Fn(&mut Command) -> Result<(), String>,
) -> Result<(), String> {
    // Validate every grid (and learn its name) before the long part.
    let mut jobs = Vec::new();
    for config in crate::configs_in(args, &root.join("configs/sweeps"))? {
        let grid = lbmpc_studies::sweep::SweepGrid::load(&config).map_err(|e| e.to_string())?;
        jobs.push((config, grid.name()));
    }
    run(cargo().args(["build", "--release", "-p", "lbmpc-cli"]))?;
    for (config, name) in jobs {
        let out = root.join("runs").join(&name);
        // From scratch: a resumed directory would keep results of older code.
        if out.exists() {
            std::fs::remove_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
        }
        eprintln!("xtask sweeps: {} → {}", config.display(), out.display());
        run(cargo()
            .args(["run", "--quiet", "--release", "-p", "lbmpc-cli", "--", "sweep"])
            .arg(&config)
            .arg("--out")
            .arg(&out))?;
        let docs = root.join("docs/figures/sweeps").join(&name);
        std::fs::create_dir_all(&docs).map_err(|e| format!("{}: {e}", docs.display()))?;
        let entries = std::fs::read_dir(&out).map_err(|e| format!("{}: {e}", out.display()))?;
        for entry in entries.filter_map(|e| e.ok()) {
            let file = entry.file_name().to_string_lossy().into_owned();
            if file == "sweep.csv" || (file.ends_with(".svg") && !file.contains(".tmp")) {
                let to = docs.join(&file);
                std::fs::copy(entry.path(), &to).map_err(|e| format!("cannot copy to {}: {e}", to.display()))?;
                println!("refreshed {}", to.strip_prefix(root).unwrap_or(&to).display());
            }
        }
    }
    Ok(())
}
