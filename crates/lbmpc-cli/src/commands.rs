//! One function per command of `lbmpc`: each loads its input, calls the
//! libraries and prints what the command prints.

use std::io::IsTerminal;
use std::path::PathBuf;

use lbmpc_plots::Svg;
use lbmpc_sim::outdir::{OutputKind, Staging};
use lbmpc_sim::{Experiment, RunOptions, run_ensemble, write_outputs_into};

use crate::out::{out, outln};
use crate::text::{diverged_note, print_run};
use crate::{
    BoundsArgs, CheckArgs, CompareArgs, EvaluateArgs, MergeArgs, RegionArgs, RunArgs, SweepArgs, TubeArgs, to_usize,
};

/// `lbmpc run`.
pub(crate) fn run(RunArgs { config, out, size, seed, threads, shard, traces, quiet }: RunArgs) -> anyhow::Result<()> {
    let mut exp = Experiment::load(&config)?;
    exp.apply(&size.overrides(seed))?;
    if let Some(line) = lbmpc_plant::assumption2(exp.plant.a(), exp.plant.b(), exp.controller.kappa)?.warning() {
        eprintln!("warning: {line}");
    }
    let dir = out.unwrap_or_else(|| match shard {
        Some(s) => PathBuf::from("runs").join(format!("{}.shard-{}-of-{}", exp.name, s.index, s.count)),
        None => PathBuf::from("runs").join(&exp.name),
    });
    let threads = threads.get();
    let workers = workers(threads);
    if let Some(s) = shard {
        lbmpc_sim::shard::shard_episodes(exp.run.episodes, s)?;
    }
    lbmpc_sim::resources::check_run(&exp, shard, workers, traces, &dir)?;
    // Before the first step: an unusable --out is refused now.
    let staging = Staging::begin(&dir, if shard.is_some() { OutputKind::Shard } else { OutputKind::Run })?;
    let options = RunOptions { threads, progress: !quiet && std::io::stderr().is_terminal() };
    if let Some(s) = shard {
        let done = lbmpc_sim::shard::run_shard_with(&exp, s, &options, staging)?;
        if !quiet {
            outln!(
                "{}: shard {s}, episodes {}..{} × {} steps in {:.3} s{}",
                exp.name,
                done.episodes.start,
                done.episodes.end,
                exp.run.steps,
                done.wall_s,
                diverged_note(done.diverged, done.episodes.len())
            );
        }
        outln!("shard outputs in {}/", done.dir.display());
        return Ok(());
    }
    let ens = if traces {
        lbmpc_sim::run_ensemble_with_traces(&exp, &options, &staging.path().join("traces"))?
    } else {
        run_ensemble(&exp, &options)?
    };
    // The outputs are made on as many threads as the episodes were.
    let (pool, _) = lbmpc_sim::thread_pool(threads)?;
    let mut names = pool.install(|| write_outputs_into(&exp, &ens, staging.path(), &dir, &Svg))?;
    if traces {
        names.extend(["x.npy", "x_norm.npy", "est_err.npy", "mpc.npy"].map(|f| format!("traces/{f}")));
    }
    let dir = staging.commit()?;
    if !quiet {
        print_run(&exp, &ens);
    }
    outln!("outputs in {}/", dir.display());
    for f in &names {
        outln!("  {}", dir.join(f).display());
    }
    Ok(())
}

/// The worker count of `--threads` (default: the available parallelism).
fn workers(threads: Option<usize>) -> usize {
    threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// `lbmpc bounds`.
pub(crate) fn bounds(BoundsArgs { config, json }: BoundsArgs) -> anyhow::Result<()> {
    let exp = Experiment::load(&config)?;
    let report = lbmpc_studies::theorem::bounds_report(&exp)?;
    if json {
        outln!("{}", lbmpc_studies::theorem::bounds_json(&exp, &report)?);
    } else {
        out!("{}", lbmpc_studies::theorem::bounds_table(&report));
    }
    Ok(())
}

/// `lbmpc check`.
pub(crate) fn check(CheckArgs { config, json, samples, seed }: CheckArgs) -> anyhow::Result<()> {
    let exp = Experiment::load(&config)?;
    let report = lbmpc_studies::theorem::check_report(&exp, to_usize(samples), seed)?;
    if json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        out!("{}", lbmpc_studies::theorem::check_table(&report));
    }
    Ok(())
}

/// `lbmpc sweep`.
pub(crate) fn sweep(SweepArgs { config, out, shard, size, threads, metric, quiet }: SweepArgs) -> anyhow::Result<()> {
    let grid = lbmpc_studies::sweep::SweepGrid::load(&config)?;
    let dir = out.unwrap_or_else(|| PathBuf::from("runs").join(grid.name()));
    let options = lbmpc_studies::sweep::SweepOptions {
        shard,
        threads: threads.get(),
        progress: !quiet && std::io::stderr().is_terminal(),
        overrides: size.overrides(None),
        metric,
    };
    out!("{}", lbmpc_studies::sweep::run_sweep(&grid, &dir, &options, &Svg)?.text(quiet));
    Ok(())
}

/// `lbmpc compare`.
pub(crate) fn compare(CompareArgs { config, out, size, seed, threads, quiet }: CompareArgs) -> anyhow::Result<()> {
    let mut exp = Experiment::load(&config)?;
    exp.apply(&size.overrides(seed))?;
    let dir = out.unwrap_or_else(|| PathBuf::from("runs").join(&exp.name).join("compare"));
    let settings = exp.compare_settings()?;
    lbmpc_studies::compare::check_compare_memory(&exp, &settings, workers(threads.get()))?;
    // Before the first step: an unusable --out is refused now.
    let staging = Staging::begin(&dir, OutputKind::Compare)?;
    out!("{}", compare_outputs(&exp, staging, threads.get(), quiet)?);
    Ok(())
}

/// `lbmpc merge`.
pub(crate) fn merge(MergeArgs { dirs, out, metric, quiet, allow_mixed_platforms }: MergeArgs) -> anyhow::Result<()> {
    // An explicit --out is a new folder: never one of the inputs (a run's
    // merge would replace it; a sweep merges into its first folder when
    // --out is left out).
    if let Some(out) = &out {
        if let Some(dir) = dirs.iter().find(|d| lbmpc_sim::outdir::same_folder(d, out)) {
            return Err(lbmpc_sim::SimError::OutputFolder {
                dir: out.clone(),
                reason: format!(
                    "is {}, one of the folders being merged; choose a new output folder{}",
                    dir.display(),
                    if lbmpc_sim::shard::is_shard_dir(dir) {
                        ""
                    } else {
                        " (or leave --out out to merge a sweep into its first folder)"
                    }
                ),
            }
            .into());
        }
    }
    if dirs.first().is_some_and(|d| lbmpc_sim::shard::is_shard_dir(d)) {
        let out = match out {
            Some(out) => out,
            None => lbmpc_sim::shard::default_merge_dir(&dirs)?,
        };
        let mixed = if allow_mixed_platforms {
            lbmpc_sim::shard::MixedPlatforms::Allow
        } else {
            lbmpc_sim::shard::MixedPlatforms::Refuse
        };
        let merged = lbmpc_sim::shard::merge(&dirs, &out, mixed, &Svg)?;
        if merged.platforms.len() > 1 {
            eprintln!(
                "warning: the shards ran on {} platforms ({}); the outputs are not byte-identical to a \
                 run on one machine",
                merged.platforms.len(),
                merged.platforms.join("; ")
            );
        }
        if !quiet {
            outln!("merged {} shards", dirs.len());
            print_run(&merged.experiment, &merged.ensemble);
        }
        outln!("outputs in {}/", merged.outputs.dir.display());
        for f in &merged.outputs.files {
            outln!("  {}", f.display());
        }
        return Ok(());
    }
    let out = out.or_else(|| dirs.first().cloned()).unwrap_or_default();
    out!("{}", lbmpc_studies::sweep::merge(&dirs, &out, metric, &Svg)?.text(quiet));
    Ok(())
}

/// `lbmpc region`.
pub(crate) fn region(RegionArgs { config, out, rtol, threads, quiet }: RegionArgs) -> anyhow::Result<()> {
    if !(rtol > 0.0 && rtol < 1.0) {
        anyhow::bail!("--rtol = {rtol}: must be in (0, 1)");
    }
    let grid = lbmpc_studies::sweep::SweepGrid::load(&config)?;
    let dir = out.unwrap_or_else(|| PathBuf::from("runs").join(grid.name()).join("region"));
    let staging = Staging::begin(&dir, OutputKind::Region)?;
    let (pool, _) = lbmpc_sim::thread_pool(threads.get())?;
    let (rows, bounds) = pool.install(|| -> anyhow::Result<_> {
        let rows = lbmpc_studies::sweep::region_rows(&grid)?;
        let bounds = lbmpc_studies::sweep::boundaries(&grid, &rows, &lbmpc_studies::sweep::BoundaryOptions { rtol })?;
        Ok((rows, bounds))
    })?;
    let files = lbmpc_studies::sweep::write_region(&grid, &rows, &bounds, staging.path(), &Svg)?;
    let files = committed(staging, &files)?;
    if !quiet {
        let all = rows.iter().filter(|r| r.get(lbmpc_studies::sweep::Premise::All)).count();
        outln!(
            "{}: {} combinations, {all} with every premise; {} boundaries bisected to rtol {rtol}",
            grid.name(),
            rows.len(),
            bounds.len()
        );
    }
    for f in files {
        outln!("  {}", f.display());
    }
    Ok(())
}

/// `lbmpc tube`.
pub(crate) fn tube(TubeArgs { config, out, size, delta, threads, quiet }: TubeArgs) -> anyhow::Result<()> {
    let mut exp = Experiment::load(&config)?;
    exp.apply(&size.overrides(None))?;
    let delta = delta.or(exp.config.bounds.as_ref().and_then(|b| b.delta)).unwrap_or(0.05);
    let options = lbmpc_studies::tube::TubeOptions { delta, threads: threads.get(), ..Default::default() };
    let dir = out.unwrap_or_else(|| PathBuf::from("runs").join(&exp.name).join("tube"));
    lbmpc_studies::tube::check_tube_resources(&exp, &dir)?;
    // Before the first step: an unusable --out is refused now.
    let staging = Staging::begin(&dir, OutputKind::Tube)?;
    let tube = lbmpc_studies::tube::measure_tube(&exp, &options)?;
    let files = lbmpc_studies::tube::write_tube(&tube, &exp.name, staging.path(), &Svg)?;
    let files = committed(staging, &files)?;
    if !quiet {
        out!("{}", tube.text(&exp.name));
    }
    for f in files {
        outln!("  {}", f.display());
    }
    Ok(())
}

/// `lbmpc platform`.
pub(crate) fn platform() -> anyhow::Result<()> {
    outln!("{}", lbmpc_sim::platform::platform());
    Ok(())
}

/// `lbmpc evaluate`.
pub(crate) fn evaluate(EvaluateArgs { config, state, solver, json }: EvaluateArgs) -> anyhow::Result<()> {
    let exp = Experiment::load(&config)?;
    let eval = lbmpc_studies::evaluate(&exp, &state, solver)?;
    if json {
        outln!("{}", serde_json::to_string_pretty(&eval)?);
    } else {
        out!("{}", eval.table());
    }
    Ok(())
}

/// Commits `staging` and returns where its `files` (written into the
/// staging folder) are now.
fn committed(staging: Staging, files: &[PathBuf]) -> lbmpc_sim::Result<Vec<PathBuf>> {
    let tmp = staging.path().to_owned();
    let dir = staging.commit()?;
    Ok(files.iter().map(|f| f.strip_prefix(&tmp).map_or_else(|_| f.clone(), |rel| dir.join(rel))).collect())
}

/// What `lbmpc compare` does after loading: the notes (printed to stderr
/// before anything runs), the comparison, the optional C sweep, the
/// outputs; returns the text for stdout (the table unless `quiet`, then
/// the output paths).
fn compare_outputs(
    exp: &lbmpc_sim::Experiment,
    staging: Staging,
    threads: Option<usize>,
    quiet: bool,
) -> lbmpc_sim::Result<String> {
    use lbmpc_studies::compare::{
        CompareOptions, c_sweep_md, notes, run_c_sweep, run_compare, summary_table, write_c_sweep, write_compare,
    };
    use std::fmt::Write as _;
    let settings = exp.compare_settings()?;
    let a2 = lbmpc_plant::assumption2(exp.plant.a(), exp.plant.b(), exp.controller.kappa)
        .map_err(|e| lbmpc_sim::SimError::config_key(&exp.file, "system", e.to_string()))?;
    for note in notes(exp, &a2) {
        eprintln!("note: {note}");
    }
    let options = CompareOptions { threads, progress: !quiet && std::io::stderr().is_terminal() };
    let cmp = run_compare(exp, &settings, &options)?;
    let mut files = write_compare(exp, &settings, &cmp, staging.path(), &Svg)?;
    let points = run_c_sweep(exp, &settings, &options)?;
    if !points.is_empty() {
        files.extend(write_c_sweep(exp, &points, staging.path(), &Svg)?);
    }
    let dir = staging.target().to_owned();
    let files = committed(staging, &files)?;
    let mut out = String::new();
    if !quiet {
        let total = (cmp.episodes * cmp.steps * settings.run_order().len()) as f64;
        let _ = writeln!(
            out,
            "{}: {} controllers × {} episodes × {} steps in {:.3} s ({:.0} controller-steps/s, {} threads)",
            exp.name,
            cmp.controllers.len(),
            cmp.episodes,
            cmp.steps,
            cmp.wall_s,
            total / cmp.wall_s.max(f64::MIN_POSITIVE),
            cmp.threads
        );
        out.push_str(&summary_table(&cmp, true));
        if !points.is_empty() {
            out.push_str(&c_sweep_md(exp, &points));
        }
    }
    let _ = writeln!(out, "outputs in {}/", dir.display());
    for f in &files {
        let _ = writeln!(out, "  {}", f.display());
    }
    Ok(out)
}
