//! What a sweep writes and reads back: the manifest `sweep.json` and each
//! combination's `runs/<index>/result.json`.
//!
//! A combination counts as complete once its `result.json` exists (it is
//! written atomically, after the combination's other outputs). The table
//! and the figures are always built from these files — by `sweep` and by
//! `merge` alike — and each `result.json` carries its `sweep.csv` row as
//! text, formatted once from the in-memory numbers: no number goes through
//! a decimal round trip, so `sweep.csv` is byte-identical however the
//! combinations were run.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::sweep::grid::SweepGrid;
use crate::sweep::grid::value_text;
use crate::sweep::verdict::Verdicts;
use lbmpc_sim::EnsembleMeans;
use lbmpc_sim::EpisodeSummary;
use lbmpc_sim::Overrides;
use lbmpc_sim::quantile_sorted;
use lbmpc_sim::{Result, SimError};

/// The version of the files' layout; a directory of another version is a
/// different sweep (2: `sweep.json` and `result.json` carry a checksum).
pub const FORMAT: u32 = 2;
/// The largest `sweep.json` lbmpc reads (the base config is at most
/// [`lbmpc_sim::load::MAX_CONFIG_BYTES`]; its values are listed twice).
pub const MAX_MANIFEST_BYTES: u64 = 16 * lbmpc_sim::load::MAX_CONFIG_BYTES;
/// The largest `result.json` lbmpc reads (a few KiB are usual).
pub const MAX_RESULT_BYTES: u64 = 64 << 20;

/// A per-episode number of `summary.json`, as a sweep metric.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Metric {
    /// |x_T|.
    FinalStateNorm,
    /// The mean of |x_t| over the second half.
    MeanStateNormSecondHalf,
    /// ‖θ̂_T − θ*‖₂.
    FinalEstimationError,
    /// The fraction of inputs in MPC mode.
    MpcFraction,
    /// Mode switches.
    Switches,
    /// max_t ‖u_t‖∞.
    MaxAbsInput,
}

impl Metric {
    /// Every metric, in the column order of `sweep.csv`.
    pub const ALL: [Metric; 6] = [
        Metric::FinalStateNorm,
        Metric::MeanStateNormSecondHalf,
        Metric::FinalEstimationError,
        Metric::MpcFraction,
        Metric::Switches,
        Metric::MaxAbsInput,
    ];

    /// The key in `summary.json` and the column name in `sweep.csv`.
    pub fn name(self) -> &'static str {
        match self {
            Metric::FinalStateNorm => "final_state_norm",
            Metric::MeanStateNormSecondHalf => "mean_state_norm_second_half",
            Metric::FinalEstimationError => "final_estimation_error",
            Metric::MpcFraction => "mpc_fraction",
            Metric::Switches => "switches",
            Metric::MaxAbsInput => "max_abs_input",
        }
    }

    /// A label for figures.
    pub fn label(self) -> &'static str {
        match self {
            Metric::FinalStateNorm => "|x_T|",
            Metric::MeanStateNormSecondHalf => "mean |x_t|, second half",
            Metric::FinalEstimationError => "‖θ̂_T − θ*‖₂",
            Metric::MpcFraction => "fraction of inputs in MPC mode",
            Metric::Switches => "mode switches",
            Metric::MaxAbsInput => "max_t ‖u_t‖∞",
        }
    }

    fn of(self, e: &EpisodeSummary) -> f64 {
        match self {
            Metric::FinalStateNorm => e.final_state_norm,
            Metric::MeanStateNormSecondHalf => e.mean_state_norm_second_half,
            Metric::FinalEstimationError => e.final_estimation_error,
            Metric::MpcFraction => e.mpc_fraction,
            Metric::Switches => e.switches as f64,
            Metric::MaxAbsInput => e.max_abs_input,
        }
    }

    fn mean(self, m: &EnsembleMeans) -> f64 {
        match self {
            Metric::FinalStateNorm => m.final_state_norm,
            Metric::MeanStateNormSecondHalf => m.mean_state_norm_second_half,
            Metric::FinalEstimationError => m.final_estimation_error,
            Metric::MpcFraction => m.mpc_fraction,
            Metric::Switches => m.switches,
            Metric::MaxAbsInput => m.max_abs_input,
        }
    }
}

impl std::fmt::Display for Metric {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Metric {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, String> {
        Metric::ALL.into_iter().find(|m| m.name() == s).ok_or_else(|| {
            let names: Vec<&str> = Metric::ALL.iter().map(|m| m.name()).collect();
            format!("unknown metric {s:?}, expected one of {}", names.join(", "))
        })
    }
}

/// JSON `null` (how serde_json writes NaN: no episode left after
/// divergence) reads back as NaN.
fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// Mean and 5 / 50 / 95 % quantiles of one metric across the episodes
/// (NaN when every episode diverged).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// The ensemble mean (as in `summary.json` → `ensemble`).
    #[serde(deserialize_with = "nan_if_null")]
    pub mean: f64,
    /// 5 % quantile.
    #[serde(deserialize_with = "nan_if_null")]
    pub q05: f64,
    /// Median.
    #[serde(deserialize_with = "nan_if_null")]
    pub q50: f64,
    /// 95 % quantile.
    #[serde(deserialize_with = "nan_if_null")]
    pub q95: f64,
}

/// [`Stats`] of every [`Metric`] (a JSON object keyed by metric name).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metrics(pub BTreeMap<Metric, Stats>);

impl Metrics {
    /// The statistics of the episodes of `episodes` that did not diverge
    /// (means exactly as in `summary.json`).
    pub fn of(episodes: &[EpisodeSummary]) -> Self {
        let means = EnsembleMeans::of(episodes);
        let episodes: Vec<&EpisodeSummary> = episodes.iter().filter(|e| e.diverged_at.is_none()).collect();
        Self(
            Metric::ALL
                .into_iter()
                .map(|m| {
                    let mut v: Vec<f64> = episodes.iter().map(|e| m.of(e)).collect();
                    v.sort_by(f64::total_cmp);
                    let q = |p| quantile_sorted(&v, p);
                    (m, Stats { mean: m.mean(&means), q05: q(0.05), q50: q(0.5), q95: q(0.95) })
                })
                .collect(),
        )
    }

    /// The statistics of `metric` (NaN if missing).
    pub fn get(&self, metric: Metric) -> Stats {
        self.0.get(&metric).copied().unwrap_or(Stats { mean: f64::NAN, q05: f64::NAN, q50: f64::NAN, q95: f64::NAN })
    }
}

/// One swept parameter in the manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ManifestParameter {
    /// The key path.
    pub path: String,
    /// Its values (TOML values as JSON).
    pub values: Vec<serde_json::Value>,
    /// The same values as written in `sweep.csv`.
    pub labels: Vec<String>,
}

/// `sweep.json`: what identifies a sweep. Two directories hold the same
/// sweep exactly when their manifests are byte-identical; the config file's
/// path is not part of it (shards may name it differently).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// [`FORMAT`].
    pub format: u32,
    /// The lbmpc-sim version that wrote it.
    pub version: String,
    /// The sweep's name.
    pub name: String,
    /// The number of combinations.
    pub combinations: usize,
    /// The swept parameters in grid order (the last varies fastest).
    pub parameters: Vec<ManifestParameter>,
    /// `--episodes`, if given.
    pub episodes: Option<usize>,
    /// `--steps`, if given.
    pub steps: Option<usize>,
    /// The base config without `[sweep]` (the TOML tree as JSON).
    pub base: serde_json::Value,
}

impl Manifest {
    /// The manifest of `grid` run with `overrides`.
    pub fn new(grid: &SweepGrid, overrides: &Overrides) -> Result<Self> {
        let json = |v: &toml::Value| {
            serde_json::to_value(v).map_err(|e| SimError::Render { path: grid.file.clone(), message: e.to_string() })
        };
        let parameters = grid
            .parameters
            .iter()
            .map(|p| {
                Ok(ManifestParameter {
                    path: p.path.clone(),
                    values: p.values.iter().map(json).collect::<Result<_>>()?,
                    labels: p.values.iter().map(value_text).collect(),
                })
            })
            .collect::<Result<_>>()?;
        Ok(Self {
            format: FORMAT,
            version: env!("CARGO_PKG_VERSION").to_owned(),
            name: grid.name(),
            combinations: grid.combinations(),
            parameters,
            episodes: overrides.episodes,
            steps: overrides.steps,
            base: json(&toml::Value::Table(grid.base().clone()))?,
        })
    }

    /// The bytes of `sweep.json` (with its checksum, [`lbmpc_sim::checksum`]).
    pub fn to_text(&self) -> String {
        lbmpc_sim::checksum::seal(&serde_json::to_string_pretty(self).unwrap_or_default())
    }

    /// Reads `dir/sweep.json`: its text and its contents.
    pub fn read(dir: &Path) -> Result<(String, Self)> {
        let path = manifest_path(dir);
        let text = lbmpc_sim::load::read_capped(&path, "cannot read the sweep manifest", MAX_MANIFEST_BYTES)?;
        let manifest = Self::parse(&text, &path)?;
        Ok((text, manifest))
    }

    /// Parses and checks the text of a `sweep.json` (`path`, for messages):
    /// the format first, then the checksum, then every field.
    pub fn parse(text: &str, path: &Path) -> Result<Self> {
        let bad = |reason: String| SimError::SweepDir { dir: path.to_owned(), reason };
        let not_a_manifest = |e: serde_json::Error| bad(format!("not a sweep manifest: {e}"));
        #[derive(Deserialize)]
        struct FormatOnly {
            format: u32,
        }
        let FormatOnly { format } = serde_json::from_str(text).map_err(not_a_manifest)?;
        if format != FORMAT {
            return Err(bad(format!(
                "sweep format {format} (this lbmpc reads format {FORMAT}; format 2 added the checksum): run the \
                 sweep again into a new directory"
            )));
        }
        let body = lbmpc_sim::checksum::unseal(text).map_err(bad)?;
        let manifest: Self = serde_json::from_str(&body).map_err(not_a_manifest)?;
        manifest.validate().map_err(bad)?;
        Ok(manifest)
    }

    /// Every field in its range and consistent with the others.
    fn validate(&self) -> std::result::Result<(), String> {
        let mut product: usize = 1;
        for (j, p) in self.parameters.iter().enumerate() {
            if p.values.is_empty() || p.values.len() != p.labels.len() {
                return Err(format!(
                    "parameters[{j}] ({}): {} values and {} labels, expected the same number ≥ 1",
                    p.path,
                    p.values.len(),
                    p.labels.len()
                ));
            }
            if j > 0 && self.parameters[j - 1].path >= p.path {
                return Err(format!("parameters[{j}] ({}): the paths must be sorted and distinct", p.path));
            }
            product = product.saturating_mul(p.values.len());
        }
        let max = crate::sweep::grid::MAX_COMBINATIONS;
        if self.combinations != product || !(1..=max).contains(&self.combinations) {
            return Err(format!(
                "combinations = {}: must be the product of the parameters' value counts ({product}), in 1..={max}",
                self.combinations
            ));
        }
        check_override("episodes", self.episodes, lbmpc_sim::MAX_EPISODES as usize)?;
        check_override("steps", self.steps, lbmpc_sim::MAX_STEPS as usize)
    }

    /// The index of each parameter's value in combination `index` (the
    /// last parameter varies fastest).
    fn digits(&self, mut index: usize) -> Vec<usize> {
        let mut digits = vec![0; self.parameters.len()];
        for (d, p) in digits.iter_mut().zip(&self.parameters).rev() {
            let len = p.values.len().max(1);
            *d = index % len;
            index /= len;
        }
        digits
    }
}

fn check_override(field: &str, value: Option<usize>, max: usize) -> std::result::Result<(), String> {
    match value {
        Some(v) if !(1..=max).contains(&v) => Err(format!("{field} = {v}: must be in 1..={max}")),
        _ => Ok(()),
    }
}

/// One (path, value) of a combination.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParameterValue {
    /// The key path.
    pub path: String,
    /// The value (a TOML value as JSON).
    pub value: serde_json::Value,
}

/// `runs/<index>/result.json`: one finished combination.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CombinationResult {
    /// The combination's index.
    pub index: usize,
    /// Its parameter values, in grid order.
    pub parameters: Vec<ParameterValue>,
    /// Its `sweep.csv` row, without the newline.
    pub row: String,
    /// Episodes run.
    pub episodes: usize,
    /// Steps per episode.
    pub steps: usize,
    /// The metrics across episodes.
    pub metrics: Metrics,
    /// The theorem verdicts.
    pub verdicts: Verdicts,
    /// Wall-clock seconds of the episodes (only here and in `timing.csv`,
    /// never in `sweep.csv`).
    pub wall_s: f64,
    /// Worker threads of the process that ran it (shared between the
    /// combinations running at the same time).
    pub threads: usize,
    /// [`lbmpc_sim::platform::platform`] where it ran (empty in results written
    /// before it was recorded): rows of different platforms can differ in
    /// their last digits from a sweep on one machine.
    #[serde(default)]
    pub platform: String,
    /// The full report of lbmpc-bounds (`theorem_report`).
    pub theorem: serde_json::Value,
}

/// Creates `dir` and records the sweep's manifest there, or checks that the
/// manifest already there is the same (resuming or sharing the directory).
/// A sweep folder is never replaced whole (shards share it, runs resume
/// in it), so instead of a marker its `sweep.json` marks it: an existing
/// folder without one must hold nothing but other lbmpc outputs (such as
/// `region/`), and a link is refused, as everywhere
/// ([`lbmpc_sim::outdir`]).
pub(crate) fn claim_dir(dir: &Path, manifest_text: &str) -> Result<()> {
    claim_shared_dir(
        dir,
        "sweep.json",
        manifest_text,
        "holds a different sweep (another config, grid, --episodes/--steps or lbmpc version); \
         choose another output directory or delete this one",
    )
}

/// [`claim_dir`] for any study whose folder is shared by shards and
/// resumed, marked by its manifest `dir/<manifest>` (`sweep.json`,
/// `suite.json`); `different` is the refusal when the manifest there differs.
pub(crate) fn claim_shared_dir(dir: &Path, manifest: &str, manifest_text: &str, different: &str) -> Result<()> {
    let path = dir.join(manifest);
    if lbmpc_sim::outdir::refuse_link_or_file(dir)? && !path.is_file() {
        // A shard sharing the folder may be writing its manifest now.
        let foreign = lbmpc_sim::outdir::foreign_entries(dir, None)?;
        if foreign.iter().any(|f| !(f.starts_with(&format!("{manifest}.")) && f.ends_with(".tmp"))) {
            lbmpc_sim::outdir::refuse_foreign(dir, None)?;
        }
    }
    std::fs::create_dir_all(dir).map_err(|e| SimError::io(dir, "cannot create the output directory", e))?;
    match lbmpc_sim::load::read_capped(&path, "cannot read the manifest", MAX_MANIFEST_BYTES) {
        Ok(existing) if existing == manifest_text => Ok(()),
        Ok(_) => Err(SimError::SweepDir { dir: path, reason: different.to_owned() }),
        Err(SimError::Io { source, .. }) if source.kind() == std::io::ErrorKind::NotFound => {
            write_shared(&path, manifest_text.as_bytes())
        }
        Err(e) => Err(e),
    }
}

/// `dir/sweep.json`.
pub fn manifest_path(dir: &Path) -> PathBuf {
    dir.join("sweep.json")
}

/// `dir/runs/<index>/`.
pub fn run_dir(dir: &Path, index: usize) -> PathBuf {
    dir.join("runs").join(index.to_string())
}

/// `dir/runs/<index>/result.json`.
pub fn result_path(dir: &Path, index: usize) -> PathBuf {
    run_dir(dir, index).join("result.json")
}

/// The result of combination `index` of the sweep `manifest` in `dir`:
/// `None` if it is not complete (no `result.json`), an error naming the
/// file and the field if its `result.json` is not one lbmpc wrote for this
/// combination ([`CombinationResult::parse`]).
pub fn read_result(dir: &Path, index: usize, manifest: &Manifest) -> Result<Option<CombinationResult>> {
    let path = result_path(dir, index);
    if !path.exists() {
        return Ok(None);
    }
    let text = lbmpc_sim::load::read_capped(&path, "cannot read the combination's result", MAX_RESULT_BYTES)?;
    CombinationResult::parse(&text, &path, index, manifest).map(Some)
}

impl CombinationResult {
    /// The bytes of `result.json` (with its checksum).
    pub fn to_text(&self) -> Result<String> {
        serde_json::to_string_pretty(self)
            .map(|json| lbmpc_sim::checksum::seal(&json))
            .map_err(|e| SimError::Render { path: PathBuf::from("result.json"), message: e.to_string() })
    }

    /// Parses and checks the text of combination `index`'s `result.json`
    /// (`path`, for messages) against the sweep's `manifest`: the checksum,
    /// then every field — the index, the parameter values of that
    /// combination, the sizes, and the `sweep.csv` row, which must be the
    /// row of the stored metrics and verdicts.
    pub fn parse(text: &str, path: &Path, index: usize, manifest: &Manifest) -> Result<Self> {
        let bad = |reason: String| SimError::SweepDir { dir: path.to_owned(), reason };
        let body = lbmpc_sim::checksum::unseal(text).map_err(bad)?;
        let r: Self = serde_json::from_str(&body).map_err(|e| bad(format!("not a combination's result: {e}")))?;
        r.validate(index, manifest).map_err(bad)?;
        Ok(r)
    }

    fn validate(&self, index: usize, m: &Manifest) -> std::result::Result<(), String> {
        if self.index != index {
            return Err(format!("index = {}: this is the result file of combination {index}", self.index));
        }
        let digits = m.digits(index);
        if self.parameters.len() != m.parameters.len() {
            return Err(format!("parameters: {} entries, the sweep has {}", self.parameters.len(), m.parameters.len()));
        }
        for (j, ((p, mp), &d)) in self.parameters.iter().zip(&m.parameters).zip(&digits).enumerate() {
            if p.path != mp.path || p.value != mp.values[d] {
                return Err(format!(
                    "parameters[{j}]: {} = {}, but combination {index} has {} = {}",
                    p.path, p.value, mp.path, mp.values[d]
                ));
            }
        }
        check_override("episodes", Some(self.episodes), lbmpc_sim::MAX_EPISODES as usize)?;
        check_override("steps", Some(self.steps), lbmpc_sim::MAX_STEPS as usize)?;
        for (field, given, stored) in [("episodes", m.episodes, self.episodes), ("steps", m.steps, self.steps)] {
            if given.is_some_and(|g| g != stored) {
                return Err(format!("{field} = {stored}: the sweep ran with --{field} {}", given.unwrap_or(0)));
            }
        }
        check_override("threads", Some(self.threads), lbmpc_sim::MAX_THREADS)?;
        if !(self.wall_s.is_finite() && self.wall_s >= 0.0) {
            return Err(format!("wall_s = {}: must be finite and ≥ 0", self.wall_s));
        }
        if let Some(m) = Metric::ALL.iter().find(|m| !self.metrics.0.contains_key(m)) {
            return Err(format!("metrics: {} is missing", m.name()));
        }
        let fraction = self.metrics.get(Metric::MpcFraction);
        if let Some(v) =
            [fraction.mean, fraction.q05, fraction.q50, fraction.q95].into_iter().find(|v| *v < 0.0 || *v > 1.0)
        {
            return Err(format!("metrics.mpc_fraction: {v} is not in [0, 1]"));
        }
        self.check_row(m, &digits)
    }

    /// The row must be the one [`crate::sweep::table::row`] writes for the
    /// stored values (a verdict stored as JSON `null` may be written as a
    /// non-finite number in the row).
    fn check_row(&self, m: &Manifest, digits: &[usize]) -> std::result::Result<(), String> {
        let diverged_text = self.row.rsplit(',').next().unwrap_or_default();
        let diverged: usize = diverged_text.parse().ok().filter(|&d| d <= self.episodes).ok_or_else(|| {
            format!("row: diverged = {diverged_text:?}, expected a count of at most {} episodes", self.episodes)
        })?;
        let labels: Vec<String> = m.parameters.iter().zip(digits).map(|(p, &d)| p.labels[d].clone()).collect();
        let expected = crate::sweep::table::row_of_labels(self.index, &labels, &self.metrics, &self.verdicts, diverged);
        if self.row == expected {
            return Ok(());
        }
        let paths: Vec<&str> = m.parameters.iter().map(|p| p.path.as_str()).collect();
        let header = crate::sweep::table::header(&paths);
        let (names, want, got): (Vec<&str>, Vec<&str>, Vec<&str>) =
            (header.split(',').collect(), expected.split(',').collect(), self.row.split(',').collect());
        if want.len() == got.len() {
            let differs = want
                .iter()
                .zip(&got)
                .position(|(w, g)| w != g && !(w.is_empty() && g.parse::<f64>().is_ok_and(|v| !v.is_finite())));
            match differs {
                None => return Ok(()),
                Some(k) => {
                    let name = names.get(k).copied().unwrap_or("?");
                    return Err(format!(
                        "row: column {name} is {:?}, but the stored metrics and verdicts give {:?}",
                        got[k], want[k]
                    ));
                }
            }
        }
        Err(format!(
            "row: {} columns, expected {} (the sweep's sweep.csv row of this combination)",
            got.len(),
            want.len()
        ))
    }
}

/// Writes `bytes` to `path` atomically through a temporary file named after
/// this process, so that processes sharing a directory (shards writing
/// `sweep.json`, `sweep.csv`) never write the same temporary file.
pub(crate) fn write_shared(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(format!(".{}.tmp", std::process::id()));
    let tmp = PathBuf::from(tmp);
    std::fs::write(&tmp, bytes).map_err(|e| SimError::io(&tmp, "cannot write", e))?;
    std::fs::rename(&tmp, path).map_err(|e| SimError::io(path, "cannot replace", e))
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // order statistics of exact inputs are exact
mod tests {
    use super::*;

    #[test]
    fn metrics_parse_from_their_names_and_summarize_episodes() {
        assert_eq!("mpc_fraction".parse::<Metric>(), Ok(Metric::MpcFraction));
        let err = "mpc".parse::<Metric>().unwrap_err();
        assert!(err.contains("unknown metric \"mpc\"") && err.contains("mean_state_norm_second_half"), "{err}");
        let e = |x: f64| EpisodeSummary {
            final_state_norm: x,
            mean_state_norm_second_half: 2.0 * x,
            final_estimation_error: 0.1,
            mpc_fraction: 0.5,
            switches: x as usize,
            max_abs_input: 6.0,
            diverged_at: None,
        };
        let m = Metrics::of(&[e(1.0), e(3.0), e(2.0)]);
        let s = m.get(Metric::FinalStateNorm);
        assert_eq!((s.mean, s.q50), (2.0, 2.0));
        assert!((s.q05 - 1.1).abs() < 1e-15 && (s.q95 - 2.9).abs() < 1e-15, "{s:?}");
        assert_eq!(m.get(Metric::Switches).q50, 2.0);
        assert_eq!(m.get(Metric::MeanStateNormSecondHalf).mean, 4.0);
    }
}
