//! Running a sweep: every combination validated before the first run, the
//! shard's combinations that are not complete yet run in parallel (episodes
//! of several combinations share the rayon pool), each combination's
//! outputs written under `DIR/runs/<index>/` with `result.json` last.

use std::path::{Path, PathBuf};
use std::time::Instant;

use lbmpc_sim::progress::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;

use crate::figures::StudyFigures;
use crate::sweep::collect::{Completion, finish};
use crate::sweep::grid::SweepGrid;
use crate::sweep::record::{
    CombinationResult, MAX_MANIFEST_BYTES, Manifest, Metric, Metrics, ParameterValue, claim_dir, manifest_path,
    read_result, result_path, run_dir,
};
use crate::sweep::table;
use crate::sweep::verdict::{Verdicts, theorem};
use lbmpc_sim::Experiment;
use lbmpc_sim::Overrides;
use lbmpc_sim::resources::{BASE_BYTES, Knob, Size, check_disk, check_memory, ensemble_estimate};
pub use lbmpc_sim::shard::Shard;
use lbmpc_sim::{Result, SimError};
use lbmpc_sim::{ensemble_in_current_pool, thread_pool};
use lbmpc_sim::{write_atomic, write_outputs};

/// How to run a sweep. Only `overrides` changes results.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SweepOptions {
    /// Run only this shard's combinations (default: all).
    pub shard: Option<Shard>,
    /// Worker threads (default: the available parallelism).
    pub threads: Option<usize>,
    /// Progress bars on stderr (over combinations and over episode steps).
    pub progress: bool,
    /// `--episodes`, `--steps` for every combination (`seed` is not used:
    /// every combination runs with the config's `run.seed`).
    pub overrides: Overrides,
    /// The metric of the two-parameter heat map.
    pub metric: Metric,
}

impl Default for SweepOptions {
    fn default() -> Self {
        Self {
            shard: None,
            threads: None,
            progress: false,
            overrides: Overrides::default(),
            metric: Metric::MeanStateNormSecondHalf,
        }
    }
}

/// What [`run_sweep`] did.
#[derive(Debug, Clone)]
pub struct SweepRun {
    /// The sweep's name.
    pub name: String,
    /// The shard run, if any.
    pub shard: Option<Shard>,
    /// The output directory.
    pub dir: PathBuf,
    /// The number of combinations of the grid.
    pub combinations: usize,
    /// Those in the shard.
    pub selected: usize,
    /// Those of the shard found complete and skipped.
    pub skipped: usize,
    /// Those run now.
    pub ran: usize,
    /// Wall-clock seconds of running them.
    pub wall_s: f64,
    /// Whether the whole grid is now complete in `dir` (then `sweep.csv`,
    /// `timing.csv` and the figures were written).
    pub completion: Completion,
}

/// A validated combination.
struct Prepared {
    index: usize,
    exp: Experiment,
    verdicts: Verdicts,
    theorem: serde_json::Value,
}

/// Validates every combination (config and theorem inputs) in the current
/// pool and keeps those with `keep[index]` (the others are dropped, so a
/// large grid split into many shards does not hold every experiment in
/// memory). The first error in index order is returned, so the message
/// does not depend on the thread count.
fn prepare(grid: &SweepGrid, overrides: &Overrides, keep: &[bool]) -> Result<Vec<Prepared>> {
    let all: Vec<Result<Option<Prepared>>> = (0..grid.combinations())
        .into_par_iter()
        .map(|index| {
            let exp = grid.experiment(index, overrides)?;
            let report = theorem(&exp).map_err(|reason| grid.error_at(index, reason))?;
            if !keep[index] {
                return Ok(None);
            }
            let theorem = serde_json::to_value(&report)
                .map_err(|e| SimError::Render { path: grid.file.clone(), message: e.to_string() })?;
            Ok(Some(Prepared { index, verdicts: Verdicts::of(&report), theorem, exp }))
        })
        .collect();
    Ok(all.into_iter().collect::<Result<Vec<_>>>()?.into_iter().flatten().collect())
}

struct SweepProgress {
    _multi: MultiProgress,
    combinations: ProgressBar,
    steps: ProgressBar,
}

impl SweepProgress {
    fn new(combinations: u64, steps: u64, enabled: bool) -> Self {
        let target = if enabled { ProgressDrawTarget::stderr() } else { ProgressDrawTarget::hidden() };
        let multi = MultiProgress::with_draw_target(target);
        let bar = |len: u64, template: &str| {
            let bar = multi.add(ProgressBar::new(len));
            if let Ok(style) = ProgressStyle::with_template(template) {
                bar.set_style(style);
            }
            bar
        };
        Self {
            combinations: bar(combinations, "{bar:40} {pos}/{len} combinations"),
            steps: bar(steps, "{bar:40} {percent:>3}% of the episode steps, ETA {eta}"),
            _multi: multi,
        }
    }

    fn finish(&self) {
        self.steps.finish_and_clear();
        self.combinations.finish_and_clear();
    }
}

/// Runs the sweep `grid` into `dir`: validates every combination, records
/// the manifest `dir/sweep.json`, runs the shard's combinations that are
/// not complete yet, and — when the whole grid is complete in `dir` —
/// writes `sweep.csv`, `timing.csv` and the figures.
///
/// Every combination runs with the same `run.seed` (unless the sweep itself
/// sweeps `run.seed`), so combinations differ only in the swept values and
/// see the same noise and excitation draws episode by episode. Each
/// combination's figures and the sweep's come from `figures`.
pub fn run_sweep(grid: &SweepGrid, dir: &Path, options: &SweepOptions, figures: &dyn StudyFigures) -> Result<SweepRun> {
    let (pool, threads) = thread_pool(options.threads)?;
    let selected: Vec<usize> =
        (0..grid.combinations()).filter(|&i| options.shard.is_none_or(|s| s.contains(i))).collect();
    // Complete combinations are skipped; if `dir` holds another sweep,
    // `claim_dir` refuses it below, before anything runs.
    let manifest = Manifest::new(grid, &options.overrides)?;
    let text = manifest.to_text();
    let same_sweep = lbmpc_sim::load::read_capped(&manifest_path(dir), "cannot read", MAX_MANIFEST_BYTES)
        .is_ok_and(|existing| existing == text);
    let mut keep = vec![false; grid.combinations()];
    for &i in &selected {
        keep[i] = !same_sweep || read_result(dir, i, &manifest)?.is_none();
    }
    let pending = pool.install(|| prepare(grid, &options.overrides, &keep))?;
    let sizes: Vec<Size> = pending.iter().map(|p| Size::of(&p.exp)).collect();
    check_sweep_resources(&sizes, threads, dir)?;
    claim_dir(dir, &text)?;
    // Each combination's folder is replaced whole when it runs: checked now,
    // after removing what the sweep itself left in it when it was killed.
    for p in &pending {
        forget_partial_result(dir, p.index);
        lbmpc_sim::outdir::check_target(&run_dir(dir, p.index), lbmpc_sim::outdir::OutputKind::Run)?;
    }

    let total_steps: usize = pending.iter().map(|p| p.exp.run.episodes * p.exp.run.steps).sum();
    let progress = SweepProgress::new(pending.len() as u64, total_steps as u64, options.progress);
    let start = Instant::now();
    let outcomes: Vec<Result<()>> = pool
        .install(|| pending.par_iter().map(|p| run_combination(grid, p, dir, threads, &progress, figures)).collect());
    let wall_s = start.elapsed().as_secs_f64();
    progress.finish();
    outcomes.into_iter().collect::<Result<Vec<()>>>()?;
    Ok(SweepRun {
        name: grid.name(),
        shard: options.shard,
        dir: dir.to_owned(),
        combinations: grid.combinations(),
        selected: selected.len(),
        skipped: selected.len() - pending.len(),
        ran: pending.len(),
        wall_s,
        completion: finish(dir, options.metric, figures)?,
    })
}

impl SweepRun {
    /// What `lbmpc sweep` prints: a summary line (unless `quiet`), then the
    /// files written, or how many combinations are still missing.
    pub fn text(&self, quiet: bool) -> String {
        let mut out = String::new();
        if !quiet {
            let shard = self.shard.map(|s| format!(", shard {s}: {} of them", self.selected)).unwrap_or_default();
            out.push_str(&format!(
                "{}: {} combination{}{shard}; {} already complete, {} run in {:.3} s\n",
                self.name,
                self.combinations,
                if self.combinations == 1 { "" } else { "s" },
                self.skipped,
                self.ran,
                self.wall_s
            ));
        }
        out.push_str(&self.completion.text(&self.dir, self.combinations));
        out
    }
}

/// Removes the unreadable `result.json` and the `result.json.tmp…` files
/// of an incomplete combination, which the sweep writes beside a run's
/// outputs (only in a folder that carries lbmpc's run marker, so only
/// files the sweep wrote there go). Best effort: what stays is refused.
fn forget_partial_result(dir: &Path, index: usize) {
    let run = run_dir(dir, index);
    if lbmpc_sim::outdir::output_kind(&run) != Some(lbmpc_sim::outdir::OutputKind::Run) {
        return;
    }
    let Ok(entries) = std::fs::read_dir(&run) else { return };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let name = name.to_string_lossy();
        if (name == "result.json" || name.starts_with("result.json.tmp"))
            && entry.file_type().is_ok_and(|t| t.is_file())
        {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

fn run_combination(
    grid: &SweepGrid,
    p: &Prepared,
    dir: &Path,
    threads: usize,
    progress: &SweepProgress,
    figures: &dyn StudyFigures,
) -> Result<()> {
    let report = |k: usize| progress.steps.inc(k as u64);
    let ens =
        ensemble_in_current_pool(&p.exp, threads, &report).map_err(|e| grid.error_at(p.index, e.without_file()))?;
    write_outputs(&p.exp, &ens, &run_dir(dir, p.index), figures)?;
    let assignment = grid.assignment(p.index);
    let values: Vec<&toml::Value> = assignment.iter().map(|(_, v)| *v).collect();
    let metrics = Metrics::of(&ens.episodes);
    let parameters = assignment
        .iter()
        .map(|(path, v)| {
            Ok(ParameterValue {
                path: (*path).to_owned(),
                value: serde_json::to_value(v)
                    .map_err(|e| SimError::Render { path: grid.file.clone(), message: e.to_string() })?,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let result = CombinationResult {
        index: p.index,
        parameters,
        row: table::row(
            p.index,
            &values,
            &metrics,
            &p.verdicts,
            ens.episodes.iter().filter(|e| e.diverged_at.is_some()).count(),
        ),
        episodes: p.exp.run.episodes,
        steps: p.exp.run.steps,
        metrics,
        verdicts: p.verdicts.clone(),
        wall_s: ens.wall_s,
        threads,
        platform: lbmpc_sim::platform::platform().to_owned(),
        theorem: p.theorem.clone(),
    };
    let path = result_path(dir, p.index);
    let json = result.to_text()?;
    // Last: its presence marks the combination complete.
    write_atomic(&path, json.as_bytes())?;
    progress.combinations.inc(1);
    Ok(())
}

/// The peak memory of running the combinations of `sizes` on `threads`
/// workers, bytes: up to one combination per worker at a time (the
/// largest ones, each with the data of an unsharded run) and one episode
/// trace per worker.
pub fn sweep_memory(sizes: &[Size], threads: usize) -> u64 {
    let mut data: Vec<u64> = sizes
        .iter()
        .map(|s| ensemble_estimate(s, s.episodes, 0, false, false).memory.saturating_sub(BASE_BYTES))
        .collect();
    data.sort_unstable_by(|a, b| b.cmp(a));
    let trace = sizes.iter().map(Size::trace_bytes).max().unwrap_or(0);
    let running = data.iter().take(threads.max(1)).fold(0u64, |a, &d| a.saturating_add(d));
    BASE_BYTES.saturating_add((threads as u64).saturating_mul(trace)).saturating_add(running)
}

/// Refuses, before anything is written, a sweep whose combinations `sizes`
/// need more memory than the machine has on `threads` workers (naming
/// `--steps`, `--episodes` or `--threads` and the value that would fit),
/// or more disk than `dir` has.
fn check_sweep_resources(sizes: &[Size], threads: usize, dir: &Path) -> Result<()> {
    let with = |f: &dyn Fn(Size) -> Size| -> Vec<Size> { sizes.iter().map(|&s| f(s)).collect() };
    let steps = |v: u64| sweep_memory(&with(&|s| Size { steps: v as usize, ..s }), threads);
    let episodes = |v: u64| sweep_memory(&with(&|s| Size { episodes: v as usize, ..s }), threads);
    let workers = |v: u64| sweep_memory(sizes, v as usize);
    let max = |f: fn(&Size) -> usize| sizes.iter().map(f).max().unwrap_or(1) as u64;
    let knobs = [
        Knob { flag: "--steps", value: max(|s| s.steps), best: 1, need: &steps },
        Knob { flag: "--episodes", value: max(|s| s.episodes), best: 1, need: &episodes },
        Knob { flag: "--threads", value: threads as u64, best: 1, need: &workers },
    ];
    check_memory("the sweep", sweep_memory(sizes, threads), &knobs)?;
    let disk = sizes.iter().fold(0u64, |a, s| a.saturating_add(ensemble_estimate(s, s.episodes, 0, false, false).disk));
    check_disk(disk, dir, "or lower --steps")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_partition_the_indices() {
        let s: Shard = "1/3".parse().unwrap();
        assert_eq!((s.index, s.count, s.to_string()), (1, 3, "1/3".to_owned()));
        let members: Vec<usize> = (0..8).filter(|&i| s.contains(i)).collect();
        assert_eq!(members, [1, 4, 7]);
        for bad in ["3/3", "0/0", "1", "a/2", "-1/2", "1/2/3"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
        let all: usize = (0..3).map(|i| (0..10).filter(|&c| Shard { index: i, count: 3 }.contains(c)).count()).sum();
        assert_eq!(all, 10);
    }
}
