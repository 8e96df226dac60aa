//! The files of a run: `summary.json`, `ensemble.csv` and the figures,
//! written into a staging folder that replaces `--out` as a whole
//! ([`crate::outdir`]); `ensemble.csv` is streamed to disk row by row.
//!
//! `ensemble.csv` and the SVGs depend only on the config and the seed, so
//! they are byte-identical for any number of threads; `summary.json` differs
//! between runs only in its `timing` object.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::aggregate::Series;
use crate::ensemble::Ensemble;
use crate::episode::EpisodeSummary;
use crate::error::{Result, SimError};
use crate::experiment::Experiment;
use crate::outdir::{OutputKind, Staging};

/// Writes `bytes` to `path` atomically: an interrupted run leaves either the
/// old file or the new one, never a truncated one.
/// The temporary name is unique to the process and the call, so concurrent
/// writers of one file never share it (the last rename wins, whole).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    static SERIAL: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let serial = SERIAL.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(format!(".tmp-{}-{serial}", std::process::id()));
    let tmp = PathBuf::from(tmp);
    std::fs::write(&tmp, bytes).map_err(|e| SimError::io(&tmp, "cannot write", e))?;
    std::fs::rename(&tmp, path).map_err(|e| SimError::io(path, "cannot replace", e))
}

/// One statistic over episodes of each per-episode number: their means
/// ([`EnsembleMeans::of`], `summary.json` key `ensemble`) or their sample
/// variances ([`EnsembleMeans::variances_of`], key `ensemble_var`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EnsembleMeans {
    /// Of `final_state_norm`.
    pub final_state_norm: f64,
    /// Of `mean_state_norm_second_half`.
    pub mean_state_norm_second_half: f64,
    /// Of `final_estimation_error`.
    pub final_estimation_error: f64,
    /// Of `mpc_fraction`.
    pub mpc_fraction: f64,
    /// Of `switches`.
    pub switches: f64,
    /// Of `max_abs_input`.
    pub max_abs_input: f64,
}

impl EnsembleMeans {
    /// The means over the episodes of `episodes` that did not diverge
    /// (summed in episode order); NaN (`null` in JSON) if all diverged.
    pub fn of(episodes: &[EpisodeSummary]) -> Self {
        let kept = || episodes.iter().filter(|e| e.diverged_at.is_none());
        let count = kept().count();
        let mean = |f: fn(&EpisodeSummary) -> f64| kept().map(f).sum::<f64>() / count as f64;
        Self {
            final_state_norm: mean(|e| e.final_state_norm),
            mean_state_norm_second_half: mean(|e| e.mean_state_norm_second_half),
            final_estimation_error: mean(|e| e.final_estimation_error),
            mpc_fraction: mean(|e| e.mpc_fraction),
            switches: mean(|e| e.switches as f64),
            max_abs_input: mean(|e| e.max_abs_input),
        }
    }

    /// The sample variances (n − 1 denominator) over the episodes of
    /// `episodes` that did not diverge, by two passes in episode order (the
    /// mean of [`EnsembleMeans::of`], then the squared deviations from it);
    /// NaN (`null` in JSON) for fewer than two such episodes.
    pub fn variances_of(episodes: &[EpisodeSummary]) -> Self {
        let means = Self::of(episodes);
        let kept = || episodes.iter().filter(|e| e.diverged_at.is_none());
        let count = kept().count();
        let var = |f: fn(&EpisodeSummary) -> f64, mean: f64| {
            if count < 2 { f64::NAN } else { kept().map(|e| (f(e) - mean).powi(2)).sum::<f64>() / (count - 1) as f64 }
        };
        Self {
            final_state_norm: var(|e| e.final_state_norm, means.final_state_norm),
            mean_state_norm_second_half: var(|e| e.mean_state_norm_second_half, means.mean_state_norm_second_half),
            final_estimation_error: var(|e| e.final_estimation_error, means.final_estimation_error),
            mpc_fraction: var(|e| e.mpc_fraction, means.mpc_fraction),
            switches: var(|e| e.switches as f64, means.switches),
            max_abs_input: var(|e| e.max_abs_input, means.max_abs_input),
        }
    }
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary<'a> {
    /// The experiment's name.
    pub name: &'a str,
    /// Resolved sizes and run settings.
    pub experiment: ExperimentInfo,
    /// Per-episode numbers, in episode order.
    pub episodes: &'a [EpisodeSummary],
    /// Their means (over the episodes that did not diverge).
    pub ensemble: EnsembleMeans,
    /// Their sample variances (n − 1 denominator, same episodes).
    pub ensemble_var: EnsembleMeans,
    /// The episodes that diverged.
    pub divergence: Divergence,
    /// MPC solver counters over all episodes.
    pub solver: SolverInfo,
    /// All controller counters over all episodes.
    pub controller: lbmpc_switch::ControllerStats,
    /// Wall-clock timing: the only part that differs between identical runs.
    pub timing: Timing,
    /// The config with command-line overrides applied.
    pub config: &'a crate::config::Config,
}

/// Divergence over the ensemble (`summary.json` key `divergence`).
#[derive(Debug, Clone, Serialize)]
pub struct Divergence {
    /// `run.divergence_threshold` on |x_t|.
    pub threshold: f64,
    /// How many episodes diverged.
    pub episodes: usize,
    /// (episode, step) of each, in episode order.
    pub diverged: Vec<(usize, usize)>,
}

impl Divergence {
    /// The divergence facts of `episodes` under `threshold`.
    pub fn of(episodes: &[EpisodeSummary], threshold: f64) -> Self {
        let diverged: Vec<(usize, usize)> =
            episodes.iter().enumerate().filter_map(|(i, e)| e.diverged_at.map(|t| (i, t))).collect();
        Self { threshold, episodes: diverged.len(), diverged }
    }
}

/// Resolved experiment facts.
#[derive(Debug, Clone, Serialize)]
pub struct ExperimentInfo {
    /// State dimension n.
    pub n: usize,
    /// Input dimension m.
    pub m: usize,
    /// κ (resolved if the config says `"auto"`).
    pub kappa: usize,
    /// Episodes.
    pub episodes: usize,
    /// Steps per episode.
    pub steps: usize,
    /// Base seed.
    pub seed: u64,
    /// The MPC solver.
    pub solver: lbmpc_mpc::SolverKind,
}

/// Solver counters.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct SolverInfo {
    /// MPC solves run.
    pub solves: usize,
    /// Iterations per solve (0 without solves).
    pub mean_iterations: f64,
    /// Solves that failed (deadbeat fallback applied).
    pub failures: usize,
}

/// Timing of the episodes.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Timing {
    /// Wall-clock seconds of the ensemble (without writing outputs).
    pub wall_s: f64,
    /// Plant steps (all episodes) per wall-clock second.
    pub steps_per_s: f64,
    /// Worker threads.
    pub threads: usize,
}

impl<'a> Summary<'a> {
    /// The summary of a finished ensemble.
    pub fn new(exp: &'a Experiment, ens: &'a Ensemble) -> Self {
        let stats = ens.stats;
        let total_steps = (ens.episodes.len() * ens.steps) as f64;
        Summary {
            name: &exp.name,
            experiment: ExperimentInfo {
                n: exp.n(),
                m: exp.m(),
                kappa: exp.controller.kappa,
                episodes: exp.run.episodes,
                steps: exp.run.steps,
                seed: exp.run.seed,
                solver: exp.controller.solver.kind,
            },
            episodes: &ens.episodes,
            ensemble: EnsembleMeans::of(&ens.episodes),
            ensemble_var: EnsembleMeans::variances_of(&ens.episodes),
            divergence: Divergence::of(&ens.episodes, exp.run.divergence_threshold),
            solver: SolverInfo {
                solves: stats.solves,
                mean_iterations: if stats.solves == 0 {
                    0.0
                } else {
                    stats.solver_iterations as f64 / stats.solves as f64
                },
                failures: stats.solver_failures,
            },
            controller: stats,
            timing: Timing {
                wall_s: ens.wall_s,
                steps_per_s: if ens.wall_s > 0.0 { total_steps / ens.wall_s } else { f64::INFINITY },
                threads: ens.threads,
            },
            config: &exp.config,
        }
    }
}

/// A number for the CSV: the shortest representation that reads back to
/// the same f64, in exponent form outside [1e-4, 1e15).
pub fn fmt_number(v: f64) -> String {
    let mut s = String::new();
    push_number(&mut s, v);
    s
}

/// Appends [`fmt_number`]`(v)` to `out` (no allocation beyond `out`'s growth).
fn push_number(out: &mut String, v: f64) {
    use std::fmt::Write as _;
    let a = v.abs();
    // Writing into a String cannot fail.
    let _ =
        if v == 0.0 || !v.is_finite() || (1e-4..1e15).contains(&a) { write!(out, "{v}") } else { write!(out, "{v:e}") };
}

/// A CSV cell: empty for NaN (a quantile off the grid, a variance of fewer
/// than two episodes, or no episode running), else [`fmt_number`].
fn cell(out: &mut String, v: f64) {
    if !v.is_nan() {
        push_number(out, v);
    }
}

/// The column names of `ensemble.csv` for n state components: `t`,
/// `x_norm_mean`, `x_norm_q05`, `x_norm_q50`, `x_norm_q95`, `x1_mean`, …,
/// `est_err_mean`, `est_err_q05`, `est_err_q50`, `est_err_q95`,
/// `mpc_fraction`, `episodes_running`, then the sample variances
/// `x_norm_var`, `x1_var`, …, `est_err_var` (appended last, so the older
/// columns keep their positions).
pub fn ensemble_columns(n: usize) -> Vec<String> {
    let mut names: Vec<String> =
        ["t", "x_norm_mean", "x_norm_q05", "x_norm_q50", "x_norm_q95"].map(String::from).into();
    names.extend((1..=n).map(|i| format!("x{i}_mean")));
    names.extend(
        ["est_err_mean", "est_err_q05", "est_err_q50", "est_err_q95", "mpc_fraction", "episodes_running", "x_norm_var"]
            .map(String::from),
    );
    names.extend((1..=n).map(|i| format!("x{i}_var")));
    names.push("est_err_var".to_owned());
    names
}

/// Appends row t of `ensemble.csv` to `row`, as numbers in the order of
/// [`ensemble_columns`] (NaN for an empty cell; `t` and `episodes_running`
/// are integers).
pub fn ensemble_row(s: &Series, t: usize, row: &mut Vec<f64>) {
    let (xn, e) = (&s.x_norm, &s.est_err);
    row.extend([t as f64, xn.mean[t], xn.q05[t], xn.q50[t], xn.q95[t]]);
    row.extend(s.x.iter().map(|b| b.mean[t]));
    row.extend([e.mean[t], e.q05[t], e.q50[t], e.q95[t], s.mpc_fraction[t], s.running[t] as f64, xn.var[t]]);
    row.extend(s.x.iter().map(|b| b.var[t]));
    row.push(e.var[t]);
}

/// Writes `ensemble.csv`: the columns of [`ensemble_columns`], one row per
/// t = 0, …, T; the quantile cells are empty off
/// [`Series::quantile_times`], the variance cells where fewer than two
/// episodes run, and every cell of a step at which no episode runs any
/// more (all diverged) is empty but `t` and `episodes_running`.
pub fn write_ensemble_csv(ens: &Ensemble, w: &mut dyn std::io::Write) -> std::io::Result<()> {
    use rayon::prelude::*;
    let s = &ens.series;
    let mut header = ensemble_columns(s.x.len()).join(",");
    header.push('\n');
    w.write_all(header.as_bytes())?;
    // Rows are formatted in parallel (on the current rayon pool), chunk by
    // chunk, and written in order; at most one block of rows is in memory.
    const CHUNK: usize = 512;
    const BLOCK: usize = 64 * CHUNK;
    let rows = ens.steps + 1;
    for block in (0..rows).step_by(BLOCK) {
        let end = (block + BLOCK).min(rows);
        let texts: Vec<String> = (block..end)
            .step_by(CHUNK)
            .collect::<Vec<_>>()
            .into_par_iter()
            .map(|first| csv_rows(s, first..(first + CHUNK).min(end)))
            .collect();
        for text in &texts {
            w.write_all(text.as_bytes())?;
        }
    }
    Ok(())
}

/// Rows `ts` of `ensemble.csv` (see [`write_ensemble_csv`]).
fn csv_rows(s: &Series, ts: std::ops::Range<usize>) -> String {
    let mut out = String::new();
    let mut row = Vec::new();
    for t in ts {
        row.clear();
        ensemble_row(s, t, &mut row);
        for (j, &v) in row.iter().enumerate() {
            if j > 0 {
                out.push(',');
            }
            cell(&mut out, v);
        }
        out.push('\n');
    }
    out
}

/// `ensemble.csv` as a string (see [`write_ensemble_csv`]).
pub fn ensemble_csv(ens: &Ensemble) -> String {
    let mut bytes = Vec::new();
    // Writing into a Vec cannot fail.
    let _ = write_ensemble_csv(ens, &mut bytes);
    String::from_utf8(bytes).unwrap_or_default()
}

/// Figures as `(file name, SVG text)` pairs, in the order they are written.
pub type FigureFiles = Vec<(&'static str, String)>;

/// Draws the figures of a run. The core writes every other file; which
/// figures come with them is the caller's choice: [`NoFigures`] for none,
/// `lbmpc_plots::Svg` for the SVGs of the `lbmpc` CLI.
pub trait Figures: Sync {
    /// The figures of the ensemble `ens` of `exp`, to be written into `dir`
    /// (whose name appears in the figures' titles).
    ///
    /// # Errors
    /// [`SimError::Render`] when a figure cannot be drawn.
    fn ensemble(&self, exp: &Experiment, ens: &Ensemble, dir: &Path) -> Result<FigureFiles>;
}

/// No figures: runs write every file but the SVGs.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoFigures;

impl Figures for NoFigures {
    fn ensemble(&self, _exp: &Experiment, _ens: &Ensemble, _dir: &Path) -> Result<FigureFiles> {
        Ok(Vec::new())
    }
}

/// The files written by [`write_outputs`].
#[derive(Debug, Clone)]
pub struct Outputs {
    /// The output directory.
    pub dir: PathBuf,
    /// The files, in the order written.
    pub files: Vec<PathBuf>,
}

/// Writes `summary.json`, `ensemble.csv` and the figures of `figures` into
/// a staging folder and puts it in place of `dir` as a whole
/// ([`crate::outdir`]).
pub fn write_outputs(exp: &Experiment, ens: &Ensemble, dir: &Path, figures: &dyn Figures) -> Result<Outputs> {
    let staging = Staging::begin(dir, OutputKind::Run)?;
    let names = write_outputs_into(exp, ens, staging.path(), dir, figures)?;
    let dir = staging.commit()?;
    Ok(Outputs { files: names.iter().map(|n| dir.join(n)).collect(), dir })
}

/// Writes the files of a run into `tmp` (a staging folder of `dir`, whose
/// name is used in messages and figures); returns the file names.
pub fn write_outputs_into(
    exp: &Experiment,
    ens: &Ensemble,
    tmp: &Path,
    dir: &Path,
    figures: &dyn Figures,
) -> Result<Vec<String>> {
    let mut files = Vec::new();
    let csv = tmp.join("ensemble.csv");
    // The CSV and the figures are independent: made side by side on the
    // current rayon pool (the run's workers), the bytes are the same.
    let write_csv = || -> Result<()> {
        let file = std::fs::File::create(&csv).map_err(|e| SimError::io(&csv, "cannot write", e))?;
        let mut w = std::io::BufWriter::new(file);
        write_ensemble_csv(ens, &mut w)
            .and_then(|()| std::io::Write::flush(&mut w))
            .map_err(|e| SimError::io(&csv, "cannot write", e))
    };
    let (csv_done, figures) = rayon::join(write_csv, || figures.ensemble(exp, ens, dir));
    csv_done?;
    files.push("ensemble.csv".to_owned());
    for (name, svg) in figures? {
        let path = tmp.join(name);
        std::fs::write(&path, svg.as_bytes()).map_err(|e| SimError::io(&path, "cannot write", e))?;
        files.push(name.to_owned());
    }
    let summary = tmp.join("summary.json");
    let mut json = serde_json::to_string_pretty(&Summary::new(exp, ens))
        .map_err(|e| SimError::Render { path: summary.clone(), message: e.to_string() })?;
    json.push('\n');
    std::fs::write(&summary, json.as_bytes()).map_err(|e| SimError::io(&summary, "cannot write", e))?;
    files.push("summary.json".to_owned());
    Ok(files)
}
