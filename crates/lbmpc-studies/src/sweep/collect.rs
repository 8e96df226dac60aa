//! Turning complete results into the table and the figures, and merging
//! the output directories of shards.

use std::path::{Path, PathBuf};

use crate::figures::StudyFigures;
use crate::sweep::record::{
    CombinationResult, Manifest, Metric, claim_dir, manifest_path, read_result, result_path, run_dir, write_shared,
};
use crate::sweep::table::{sweep_csv, timing_csv};
use lbmpc_sim::write_atomic;
use lbmpc_sim::{Result, SimError};

/// Whether every combination of a sweep directory is complete.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Completion {
    /// All are; these files were written (`sweep.csv`, `timing.csv`, figures).
    Complete {
        /// The files.
        files: Vec<PathBuf>,
        /// The platforms the combinations ran on, each once, in index order
        /// (more than one: the table is not byte-identical to a sweep on one
        /// machine, and [`Completion::text`] says so).
        platforms: Vec<String>,
    },
    /// Some are missing (e.g. another shard's); nothing was written.
    Incomplete {
        /// Complete combinations.
        complete: usize,
        /// The indices of the missing ones.
        missing: Vec<usize>,
    },
}

impl Completion {
    /// The files written, or a line saying what is missing in `dir`.
    pub fn text(&self, dir: &Path, combinations: usize) -> String {
        match self {
            Completion::Complete { files, platforms } => {
                let mut out = String::new();
                if platforms.len() > 1 {
                    out.push_str(&format!(
                        "warning: the combinations ran on {} platforms ({}): each sweep.csv row is its machine's, \
                         so the table is not byte-identical to a sweep on one machine (docs/architecture.md, \
                         \"Reproducibility across machines\")\n",
                        platforms.len(),
                        platforms.join("; ")
                    ));
                }
                out.push_str(&format!("outputs in {}/\n", dir.display()));
                for f in files {
                    out.push_str(&format!("  {}\n", f.display()));
                }
                out
            }
            Completion::Incomplete { complete, missing } => format!(
                "{complete} of {combinations} combinations complete in {}/ (missing: {}); sweep.csv is written \
                 once all are: run the other shards into this directory, or `lbmpc merge` the shards' directories\n",
                dir.display(),
                index_ranges(missing)
            ),
        }
    }
}

/// Reads `dir`'s manifest and results; if every combination is complete,
/// writes `sweep.csv`, `timing.csv` and the figures (heat map of `metric`
/// for two parameters) into `dir`.
/// The figures come from `figures` ([`StudyFigures::sweep`]).
pub fn finish(dir: &Path, metric: Metric, figures: &dyn StudyFigures) -> Result<Completion> {
    let (_, manifest) = Manifest::read(dir)?;
    let mut results: Vec<CombinationResult> = Vec::with_capacity(manifest.combinations);
    let mut missing = Vec::new();
    for index in 0..manifest.combinations {
        match read_result(dir, index, &manifest)? {
            Some(r) => results.push(r),
            None => missing.push(index),
        }
    }
    if !missing.is_empty() {
        return Ok(Completion::Incomplete { complete: results.len(), missing });
    }
    let paths: Vec<&str> = manifest.parameters.iter().map(|p| p.path.as_str()).collect();
    let mut outputs =
        vec![("sweep.csv".to_owned(), sweep_csv(&paths, &results)), ("timing.csv".to_owned(), timing_csv(&results))];
    outputs.extend(figures.sweep(&manifest, &results, metric, dir)?);
    let mut files = Vec::new();
    for (name, text) in outputs {
        let path = dir.join(name);
        write_shared(&path, text.as_bytes())?;
        files.push(path);
    }
    let platforms = lbmpc_sim::platform::distinct(results.iter().map(|r| r.platform.as_str()));
    Ok(Completion::Complete { files, platforms })
}

/// `2, 5–7, 9`: sorted indices as ranges (the first 20 ranges).
pub fn index_ranges(indices: &[usize]) -> String {
    let mut ranges: Vec<(usize, usize)> = Vec::new();
    for &i in indices {
        match ranges.last_mut() {
            Some((_, hi)) if *hi + 1 == i => *hi = i,
            _ => ranges.push((i, i)),
        }
    }
    let mut parts: Vec<String> =
        ranges.iter().take(20).map(|&(lo, hi)| if lo == hi { lo.to_string() } else { format!("{lo}–{hi}") }).collect();
    if ranges.len() > 20 {
        parts.push("…".to_owned());
    }
    parts.join(", ")
}

/// What [`merge`] did.
#[derive(Debug, Clone)]
pub struct MergeReport {
    /// The merged directory.
    pub out: PathBuf,
    /// The grid's combinations.
    pub combinations: usize,
    /// Combinations copied into `out` from the other directories.
    pub copied: usize,
    /// The files written (`sweep.csv`, `timing.csv`, figures).
    pub files: Vec<PathBuf>,
    /// The platforms the combinations ran on ([`Completion::Complete`]).
    pub platforms: Vec<String>,
}

impl MergeReport {
    /// What `lbmpc merge` prints.
    pub fn text(&self, quiet: bool) -> String {
        let mut out = String::new();
        if !quiet {
            out.push_str(&format!(
                "merged {} combinations into {}/ ({} copied from the other directories)\n",
                self.combinations,
                self.out.display(),
                self.copied
            ));
        }
        let completion = Completion::Complete { files: self.files.clone(), platforms: self.platforms.clone() };
        out.push_str(&completion.text(&self.out, self.combinations));
        out
    }
}

/// Merges the output directories of shards of one sweep into `out` (which
/// may be one of them): checks that every directory holds the same sweep
/// (byte-identical `sweep.json`), copies each combination missing in `out`
/// from the first directory that has it complete (`runs/<index>/`, with
/// `result.json` last), and writes the table and the figures. Errors if a
/// combination is complete nowhere.
pub fn merge(dirs: &[PathBuf], out: &Path, metric: Metric, figures: &dyn StudyFigures) -> Result<MergeReport> {
    let first = dirs.first().ok_or_else(|| SimError::Usage {
        option: "DIR".into(),
        reason: "merge needs at least one sweep directory".into(),
    })?;
    for dir in dirs {
        lbmpc_sim::shard::check_merge_folder(dir)?;
        if !manifest_path(dir).exists() && !lbmpc_sim::shard::is_shard_dir(dir) {
            return Err(SimError::SweepDir {
                dir: dir.to_owned(),
                reason: "is neither a sweep folder (it has no sweep.json) nor a shard folder of a run (no \
                         shard.json)"
                    .to_owned(),
            });
        }
    }
    let (text, manifest) = Manifest::read(first)?;
    for dir in &dirs[1..] {
        if Manifest::read(dir)?.0 != text {
            return Err(SimError::SweepDir {
                dir: dir.join("sweep.json"),
                reason: format!("holds a different sweep than {}", first.join("sweep.json").display()),
            });
        }
    }
    claim_dir(out, &text)?;
    let mut copied = 0;
    for index in 0..manifest.combinations {
        if read_result(out, index, &manifest)?.is_some() {
            continue;
        }
        for dir in dirs {
            if read_result(dir, index, &manifest)?.is_some() {
                copy_run(dir, out, index)?;
                copied += 1;
                break;
            }
        }
    }
    match finish(out, metric, figures)? {
        Completion::Complete { files, platforms } => {
            Ok(MergeReport { out: out.to_owned(), combinations: manifest.combinations, copied, files, platforms })
        }
        Completion::Incomplete { complete, missing } => Err(SimError::SweepDir {
            dir: out.to_owned(),
            reason: format!(
                "{complete} of {} combinations complete; missing: {} (run the shards that hold them, then merge again)",
                manifest.combinations,
                index_ranges(&missing)
            ),
        }),
    }
}

/// Copies `from/runs/<index>/` into `to/runs/<index>/`, `result.json` last
/// and every file atomically, so an interrupted merge leaves the
/// combination incomplete, never half-copied and complete.
fn copy_run(from: &Path, to: &Path, index: usize) -> Result<()> {
    let (src, dst) = (run_dir(from, index), run_dir(to, index));
    std::fs::create_dir_all(&dst).map_err(|e| SimError::io(&dst, "cannot create the directory", e))?;
    let entries = std::fs::read_dir(&src).map_err(|e| SimError::io(&src, "cannot list", e))?;
    for entry in entries {
        let entry = entry.map_err(|e| SimError::io(&src, "cannot list", e))?;
        let name = entry.file_name();
        let name_text = name.to_string_lossy();
        let is_file = entry.file_type().is_ok_and(|t| t.is_file());
        if !is_file || name_text == "result.json" || name_text.ends_with(".tmp") {
            continue;
        }
        let bytes = std::fs::read(entry.path()).map_err(|e| SimError::io(&entry.path(), "cannot read", e))?;
        write_atomic(&dst.join(&name), &bytes)?;
    }
    let result = result_path(from, index);
    let bytes = std::fs::read(&result).map_err(|e| SimError::io(&result, "cannot read", e))?;
    write_atomic(&result_path(to, index), &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_indices_are_listed_as_ranges() {
        assert_eq!(index_ranges(&[2, 5, 6, 7, 9]), "2, 5–7, 9");
        assert_eq!(index_ranges(&[0]), "0");
        let many: Vec<usize> = (0..50).map(|i| 2 * i).collect();
        assert!(index_ranges(&many).ends_with("38, …"));
    }
}
