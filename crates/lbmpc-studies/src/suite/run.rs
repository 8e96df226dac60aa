//! Running a suite: every config loaded and checked before the first run,
//! the shard's systems that are not complete run one after the other (each
//! comparison's episodes in parallel), each system's `result.json` written
//! last and atomically.

use std::path::{Path, PathBuf};
use std::time::Instant;

use lbmpc_sim::progress::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use lbmpc_sim::shard::Shard;
use lbmpc_sim::{Experiment, Overrides, Result, SimError, write_atomic};

use crate::compare::{CompareSettings, ControllerKind, run_compare_reporting};
use crate::figures::StudyFigures;
use crate::suite::leaderboard::{Completion, finish};
use crate::suite::premises::{Premises, premises};
use crate::suite::record::{Cell, MANIFEST, Manifest, ManifestSystem, SystemResult, read_result, result_path};
use crate::sweep::record::claim_shared_dir;

/// How to run a suite. Only `overrides` changes results.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SuiteOptions {
    /// Run only the systems with index ≡ i (mod K) (default: all).
    pub shard: Option<Shard>,
    /// Worker threads (default: the available parallelism).
    pub threads: Option<usize>,
    /// One progress bar on stderr over the episodes of all systems run.
    pub progress: bool,
    /// `--episodes`, `--steps` for every system (`seed` is not used: each
    /// system runs with its config's `run.seed`).
    pub overrides: Overrides,
}

/// What [`run_suite`] did.
#[derive(Debug, Clone)]
pub struct SuiteRun {
    /// The output folder.
    pub dir: PathBuf,
    /// The systems of the suite.
    pub systems: usize,
    /// The shard run, if any.
    pub shard: Option<Shard>,
    /// Those in the shard.
    pub selected: usize,
    /// Those found complete and skipped.
    pub skipped: usize,
    /// Those run now.
    pub ran: usize,
    /// Wall-clock seconds of running them.
    pub wall_s: f64,
    /// The leaderboard's files, or what is missing.
    pub completion: Completion,
}

impl SuiteRun {
    /// What `lbmpc suite` prints: a summary line (unless `quiet`), then the
    /// files written or what is still missing.
    pub fn text(&self, quiet: bool) -> String {
        let mut out = String::new();
        if !quiet {
            let shard = self.shard.map(|s| format!(", shard {s}: {} of them", self.selected)).unwrap_or_default();
            out.push_str(&format!(
                "suite: {} system{}{shard}; {} already complete, {} run in {:.3} s\n",
                self.systems,
                if self.systems == 1 { "" } else { "s" },
                self.skipped,
                self.ran,
                self.wall_s
            ));
        }
        out.push_str(&self.completion.text(&self.dir, self.systems, quiet));
        out
    }
}

/// The config files of `inputs`: a file as given, a folder as every
/// `*.toml` below it (recursively, in path order) except sweep configs
/// (those with a `[sweep]` table, which describe grids, not systems).
///
/// # Errors
/// [`SimError::Io`] for an input that cannot be read; [`SimError::Usage`]
/// when no config is found.
pub fn config_files(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for input in inputs {
        if input.is_dir() {
            let mut found = Vec::new();
            toml_files(input, &mut found)?;
            found.sort();
            for f in found {
                if !is_sweep_config(&f) {
                    files.push(f);
                }
            }
        } else {
            files.push(input.clone());
        }
    }
    if files.is_empty() {
        return Err(SimError::Usage {
            option: "DIR|CONFIG".into(),
            reason: "no config found (a folder is searched for *.toml files that have no [sweep] table)".into(),
        });
    }
    Ok(files)
}

fn toml_files(dir: &Path, out: &mut Vec<PathBuf>) -> Result<()> {
    let entries = std::fs::read_dir(dir).map_err(|e| SimError::io(dir, "cannot list", e))?;
    for entry in entries {
        let entry = entry.map_err(|e| SimError::io(dir, "cannot list", e))?;
        let path = entry.path();
        let kind = entry.file_type().map_err(|e| SimError::io(&path, "cannot read", e))?;
        if kind.is_dir() {
            toml_files(&path, out)?;
        } else if kind.is_file() && path.extension().is_some_and(|e| e == "toml") {
            out.push(path);
        }
    }
    Ok(())
}

fn is_sweep_config(file: &Path) -> bool {
    std::fs::read_to_string(file)
        .ok()
        .and_then(|text| lbmpc_sim::load::parse_table(&text, file).ok())
        .is_some_and(|t| t.contains_key("sweep"))
}

/// A loaded system.
struct Prepared {
    index: usize,
    exp: Experiment,
    settings: CompareSettings,
    premises: Premises,
}

/// Loads every config of `files` with `overrides`, checks its comparison
/// settings (every controller of [`ControllerKind::ALL`]) and evaluates its
/// premises; refuses two systems of one name.
fn prepare(files: &[PathBuf], overrides: &Overrides) -> Result<(Vec<ManifestSystem>, Vec<Prepared>)> {
    let mut systems: Vec<ManifestSystem> = Vec::with_capacity(files.len());
    let mut prepared = Vec::with_capacity(files.len());
    for (index, file) in files.iter().enumerate() {
        let mut exp = Experiment::load(file)?;
        exp.apply(&Overrides { seed: None, ..*overrides })?;
        if let Some(other) = systems.iter().position(|s| s.name == exp.name) {
            return Err(SimError::Usage {
                option: "DIR|CONFIG".into(),
                reason: format!(
                    "{} and {} are both named {:?}: the leaderboard needs one name per system (set `name` in one of them)",
                    files[other].display(),
                    file.display(),
                    exp.name
                ),
            });
        }
        let mut settings = exp.compare_settings()?;
        settings.controllers = ControllerKind::ALL.to_vec();
        settings.c_sweep = None;
        let text = std::fs::read_to_string(file).map_err(|e| SimError::io(file, "cannot read", e))?;
        let config = serde_json::to_value(lbmpc_sim::load::parse_table(&text, file)?)
            .map_err(|e| SimError::Render { path: file.clone(), message: e.to_string() })?;
        systems.push(ManifestSystem { name: exp.name.clone(), config });
        prepared.push(Prepared { index, premises: premises(&exp)?, exp, settings });
    }
    Ok((systems, prepared))
}

fn progress_bar(total: u64, enabled: bool) -> ProgressBar {
    let target = if enabled { ProgressDrawTarget::stderr() } else { ProgressDrawTarget::hidden() };
    let bar = ProgressBar::with_draw_target(Some(total), target);
    if let Ok(style) =
        ProgressStyle::with_template("{bar:40} {percent:>3}% {pos}/{len} episodes of the suite, ETA {eta}")
    {
        bar.set_style(style);
    }
    bar
}

/// Runs the suite of the configs `files` into `dir`: loads and checks every
/// config, records the manifest `dir/suite.json`, runs the shard's systems
/// that are not complete yet (every controller of
/// [`ControllerKind::ALL`] on common random numbers, `lbmpc compare`'s
/// episodes), and — when every system is complete in `dir` — writes the
/// leaderboard and the figures of `figures`.
///
/// # Errors
/// A config's error, naming it; [`SimError::SweepDir`] when `dir` holds
/// another suite; [`SimError::OutputFolder`] when `dir` holds foreign files.
/// A diverging system is a result, not an error.
pub fn run_suite(
    files: &[PathBuf],
    dir: &Path,
    options: &SuiteOptions,
    figures: &dyn StudyFigures,
) -> Result<SuiteRun> {
    let (systems, prepared) = prepare(files, &options.overrides)?;
    let count = systems.len();
    let manifest = Manifest::new(systems, ControllerKind::ALL.to_vec(), &options.overrides);
    claim_shared_dir(
        dir,
        MANIFEST,
        &manifest.to_text(),
        "holds a different suite (other configs, --episodes/--steps or lbmpc version); \
         choose another output directory or delete this one",
    )?;
    let selected: Vec<Prepared> =
        prepared.into_iter().filter(|p| options.shard.is_none_or(|s| s.contains(p.index))).collect();
    let n_selected = selected.len();
    let pending: Vec<Prepared> = selected.into_iter().filter(|p| read_result(dir, p.index).is_none()).collect();
    let total: usize = pending.iter().map(|p| p.exp.run.episodes).sum();
    let bar = progress_bar(total as u64, options.progress);
    let start = Instant::now();
    for p in &pending {
        run_system(p, dir, options.threads, &bar, figures)?;
    }
    let wall_s = start.elapsed().as_secs_f64();
    bar.finish_and_clear();
    Ok(SuiteRun {
        dir: dir.to_owned(),
        systems: count,
        shard: options.shard,
        selected: n_selected,
        skipped: n_selected - pending.len(),
        ran: pending.len(),
        wall_s,
        completion: finish(dir, figures)?,
    })
}

/// Runs system `p` and writes its figures (those of `lbmpc compare`:
/// the regret over t of every controller, …) into `systems/<index>/`, then
/// its `result.json`, last.
fn run_system(
    p: &Prepared,
    dir: &Path,
    threads: Option<usize>,
    bar: &ProgressBar,
    figures: &dyn StudyFigures,
) -> Result<()> {
    let cmp = run_compare_reporting(&p.exp, &p.settings, threads, bar)?;
    let oracle_cost = cmp
        .controllers
        .iter()
        .find(|r| r.kind == ControllerKind::Oracle)
        .and_then(|r| r.series.cost.mean.last().copied())
        .unwrap_or(f64::NAN);
    let cells: Vec<Cell> = cmp.controllers.iter().map(|r| Cell::of(r, oracle_cost)).collect();
    let time_per_step_s = cmp.controllers.iter().map(|r| r.wall_s / (cmp.episodes * cmp.steps).max(1) as f64).collect();
    let result = SystemResult {
        index: p.index,
        name: p.exp.name.clone(),
        n: p.exp.n(),
        m: p.exp.m(),
        episodes: cmp.episodes,
        steps: cmp.steps,
        seed: p.exp.run.seed,
        premises: p.premises.clone(),
        oracle_cost,
        cells,
        time_per_step_s,
        wall_s: cmp.wall_s,
        threads: cmp.threads,
        platform: lbmpc_sim::platform::platform().to_owned(),
    };
    let path = result_path(dir, p.index);
    let parent = crate::suite::record::system_dir(dir, p.index);
    std::fs::create_dir_all(&parent).map_err(|e| SimError::io(&parent, "cannot create the directory", e))?;
    for (name, svg) in figures.compare(&p.exp, &cmp, &parent)? {
        write_atomic(&parent.join(name), svg.as_bytes())?;
    }
    let mut json = serde_json::to_string_pretty(&result)
        .map_err(|e| SimError::Render { path: path.clone(), message: e.to_string() })?;
    json.push('\n');
    write_atomic(&path, json.as_bytes())
}
