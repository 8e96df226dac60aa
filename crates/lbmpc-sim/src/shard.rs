//! Sharded ensembles: `lbmpc run CONFIG --shard i/K` runs a contiguous
//! block of the episodes and writes its partial aggregates; `lbmpc merge`
//! turns the K shard folders into the outputs of the unsharded run, byte
//! for byte (`summary.json` up to `timing`).
//!
//! Shard i/K runs chunks ⌊i·C/K⌋ … ⌊(i+1)·C/K⌋ − 1 of the C =
//! [`chunk_count`] chunks of [`chunk_size`] episodes, so a merge repeats the
//! operations of an unsharded run exactly ([`crate::aggregate`]); K ≤ C =
//! ⌈E/⌈E/1024⌉⌉ (C = E up to 1024 episodes, 512 < C ≤ 1024 above: e.g.
//! 750 chunks of 2 for E = 1500). A shard folder (format [`FORMAT`]) holds:
//!
//! - `shard.json`: the manifest — format, code version (package version
//!   and a digest of the executable), the platform it ran on
//!   ([`crate::platform::platform`]), the effective config, `i/K`, the
//!   episode range, the per-episode numbers and the controller counters;
//! - `moments.bin`: the chunks' moments, chunk after chunk, each the
//!   (T+1) counts of episodes recorded at t (u64), then the (T+1)·(n+2)
//!   sums and the (T+1)·(n+2) sums of squared deviations M2 (f64, per step:
//!   |x|, x_1…x_n, ‖θ̂ − θ*‖₂), all little-endian;
//! - `mpc.u64`: the episodes in MPC mode at t;
//! - `quantiles.f64`: the values on the quantile grid, `[grid point][quantity][episode]`.
//!
//! `merge` refuses shards of different configs (seed, sizes included),
//! code versions or formats (format 1, before the variances, had no M2),
//! repeated shards, and names the missing ones. It also refuses shards that
//! ran on different platforms (their last bits can differ, so the merged
//! outputs would match no single machine's run) unless told
//! [`MixedPlatforms::Allow`].

use std::io::{BufReader, BufWriter, Write};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use lbmpc_switch::ControllerStats;
use serde::{Deserialize, Serialize};

use crate::aggregate::{Aggregator, ChunkSink, Moments, chunk_count, chunk_size, read_f64s, write_f64s};
use crate::ensemble::{Ensemble, Episodes, run_block};
use crate::episode::EpisodeSummary;
use crate::error::{Result, SimError};
use crate::experiment::Experiment;
use crate::outdir::Staging;
use crate::output::{Figures, Outputs};

/// `--shard i/K`: the combinations with index ≡ i (mod K), 0 ≤ i < K.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// i.
    pub index: usize,
    /// K ≥ 1.
    pub count: usize,
}

impl Shard {
    /// Whether combination `combination` belongs to this shard.
    pub fn contains(&self, combination: usize) -> bool {
        combination % self.count == self.index
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl std::str::FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let bad = || format!("{s:?} is not i/K with integers 0 ≤ i < K (e.g. 0/4)");
        let (i, k) = s.split_once('/').ok_or_else(bad)?;
        let (index, count): (usize, usize) =
            (i.trim().parse().map_err(|_| bad())?, k.trim().parse().map_err(|_| bad())?);
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }
}

/// The version of the shard folder layout (2: the chunks' second moments;
/// 3: the manifest's checksum).
pub const FORMAT: u32 = 3;
/// The largest `shard.json` lbmpc reads (1 GiB: about 2.5 million episodes'
/// numbers; a larger block of episodes is split into more shards).
pub const MAX_MANIFEST_BYTES: u64 = 1 << 30;
/// The manifest's file name; its presence makes a folder a shard folder.
pub const MANIFEST: &str = "shard.json";

/// The package version and an FNV-1a digest of the running executable:
/// shards of two different builds are refused by `merge`.
pub fn code_version() -> &'static str {
    static VERSION: OnceLock<String> = OnceLock::new();
    VERSION.get_or_init(|| {
        let digest = std::env::current_exe().ok().and_then(|p| std::fs::read(p).ok()).map(|bytes| {
            let mut h = crate::platform::Fnv::new();
            h.bytes(&bytes);
            h.finish()
        });
        match digest {
            Some(d) => format!("{}+exe.{d:016x}", env!("CARGO_PKG_VERSION")),
            None => env!("CARGO_PKG_VERSION").to_owned(),
        }
    })
}

/// The episodes of shard `shard` of a run of `episodes` episodes.
pub fn shard_episodes(episodes: usize, shard: Shard) -> Result<Range<usize>> {
    let chunks = chunk_count(episodes);
    if shard.count > chunks {
        return Err(SimError::Usage {
            option: "--shard".into(),
            reason: format!(
                "{shard}: K = {} is more than the {chunks} chunks of {} episode{} that {episodes} episodes are cut \
                 into (K ≤ ⌈E/⌈E/1024⌉⌉ = {chunks})",
                shard.count,
                chunk_size(episodes),
                if chunk_size(episodes) == 1 { "" } else { "s" }
            ),
        });
    }
    let size = chunk_size(episodes);
    let (c0, c1) = (shard.index * chunks / shard.count, (shard.index + 1) * chunks / shard.count);
    Ok(c0 * size..(c1 * size).min(episodes))
}

/// The controller counters as stored in `shard.json`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
struct Counters {
    steps: usize,
    decisions: usize,
    mpc_decisions: usize,
    switches: usize,
    solves: usize,
    solver_iterations: usize,
    solver_failures: usize,
    shortcut_skips: usize,
}

impl From<ControllerStats> for Counters {
    fn from(s: ControllerStats) -> Self {
        Self {
            steps: s.steps,
            decisions: s.decisions,
            mpc_decisions: s.mpc_decisions,
            switches: s.switches,
            solves: s.solves,
            solver_iterations: s.solver_iterations,
            solver_failures: s.solver_failures,
            shortcut_skips: s.shortcut_skips,
        }
    }
}

impl From<Counters> for ControllerStats {
    fn from(c: Counters) -> Self {
        Self {
            steps: c.steps,
            decisions: c.decisions,
            mpc_decisions: c.mpc_decisions,
            switches: c.switches,
            solves: c.solves,
            solver_iterations: c.solver_iterations,
            solver_failures: c.solver_failures,
            shortcut_skips: c.shortcut_skips,
        }
    }
}

/// `shard.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Manifest {
    format: u32,
    code_version: String,
    /// [`crate::platform::platform`] where the shard ran (empty in shards
    /// written before it was recorded).
    #[serde(default)]
    platform: String,
    /// The config file the shard was run from (for messages).
    file: PathBuf,
    name: String,
    shard: String,
    index: usize,
    count: usize,
    first_episode: usize,
    episodes: usize,
    total_episodes: usize,
    steps: usize,
    n: usize,
    threads: usize,
    wall_s: f64,
    controller: Counters,
    per_episode: Vec<EpisodeSummary>,
    config: serde_json::Value,
}

fn io<'a>(path: &'a Path, action: &'static str) -> impl Fn(std::io::Error) -> SimError + 'a {
    move |e| SimError::io(path, action, e)
}

fn create(path: &Path) -> Result<BufWriter<std::fs::File>> {
    Ok(BufWriter::new(std::fs::File::create(path).map_err(io(path, "cannot write"))?))
}

/// What [`run_shard`] did.
#[derive(Debug, Clone)]
pub struct ShardRun {
    /// The shard folder.
    pub dir: PathBuf,
    /// Its episodes.
    pub episodes: Range<usize>,
    /// Wall-clock seconds of the episodes.
    pub wall_s: f64,
    /// How many of its episodes diverged.
    pub diverged: usize,
}

/// Runs shard `shard` of `exp` on the current rayon pool into `staging`
/// (committed on success).
pub fn run_shard(
    exp: &Experiment,
    shard: Shard,
    threads: usize,
    staging: Staging,
    report: &(dyn Fn(usize) + Sync),
) -> Result<ShardRun> {
    let range = shard_episodes(exp.run.episodes, shard)?;
    let moments_path = staging.path().join("moments.bin");
    let mut moments = create(&moments_path)?;
    let block = {
        let mut sink = ChunkSink::Write(&mut moments);
        run_block(
            exp,
            Episodes { first: range.start, count: range.len(), inputs: false },
            threads,
            report,
            &mut sink,
            &mut |_| Ok(()),
        )?
    };
    moments.flush().map_err(io(&moments_path, "cannot write"))?;
    let counts_path = staging.path().join("mpc.u64");
    let mut counts = create(&counts_path)?;
    for v in &block.agg.in_mpc {
        counts.write_all(&v.to_le_bytes()).map_err(io(&counts_path, "cannot write"))?;
    }
    counts.flush().map_err(io(&counts_path, "cannot write"))?;
    let q_path = staging.path().join("quantiles.f64");
    let mut q = create(&q_path)?;
    write_f64s(&mut q, &block.agg.qvals).and_then(|()| q.flush()).map_err(io(&q_path, "cannot write"))?;
    let manifest = Manifest {
        format: FORMAT,
        code_version: code_version().to_owned(),
        platform: crate::platform::platform().to_owned(),
        file: exp.file.clone(),
        name: exp.name.clone(),
        shard: shard.to_string(),
        index: shard.index,
        count: shard.count,
        first_episode: range.start,
        episodes: range.len(),
        total_episodes: exp.run.episodes,
        steps: exp.run.steps,
        n: exp.n(),
        threads,
        wall_s: block.wall_s,
        controller: block.stats.into(),
        per_episode: block.episodes.clone(),
        config: serde_json::to_value(&exp.config)
            .map_err(|e| SimError::Render { path: exp.file.clone(), message: e.to_string() })?,
    };
    let path = staging.path().join(MANIFEST);
    let json = serde_json::to_string_pretty(&manifest)
        .map_err(|e| SimError::Render { path: path.clone(), message: e.to_string() })?;
    std::fs::write(&path, crate::checksum::seal(&json)).map_err(io(&path, "cannot write"))?;
    let dir = staging.commit()?;
    let diverged = block.episodes.iter().filter(|e| e.diverged_at.is_some()).count();
    Ok(ShardRun { dir, episodes: range, wall_s: block.wall_s, diverged })
}

/// [`run_shard`] on a pool of `options.threads` workers, with a progress
/// bar when `options.progress`.
pub fn run_shard_with(
    exp: &Experiment,
    shard: Shard,
    options: &crate::RunOptions,
    staging: Staging,
) -> Result<ShardRun> {
    let (pool, threads) = crate::ensemble::thread_pool(options.threads)?;
    let range = shard_episodes(exp.run.episodes, shard)?;
    let progress = crate::ensemble::Progress::new((range.len() * exp.run.steps) as u64, options.progress);
    let report = |k: usize| progress.inc(k);
    let done = pool.install(|| run_shard(exp, shard, threads, staging, &report));
    progress.finish();
    done
}

/// `runs/<name>/` of the run whose first shard folder is `dirs[0]`.
pub fn default_merge_dir(dirs: &[PathBuf]) -> Result<PathBuf> {
    let first =
        dirs.first().ok_or_else(|| SimError::Usage { option: "merge".into(), reason: "no folders given".into() })?;
    let name = read_manifest(first)?.name;
    crate::outdir::check_folder_name(&first.join(MANIFEST), "name", &name)?;
    Ok(PathBuf::from("runs").join(name))
}

/// Whether `dir` is a shard folder of an ensemble (it has a `shard.json`).
pub fn is_shard_dir(dir: &Path) -> bool {
    dir.join(MANIFEST).is_file()
}

fn bad(dir: &Path, reason: impl Into<String>) -> SimError {
    SimError::SweepDir { dir: dir.to_owned(), reason: reason.into() }
}

/// The first key of a manifest, read before the rest so that a folder of
/// another format is named as such rather than as a malformed manifest.
#[derive(Deserialize)]
struct FormatOnly {
    format: u32,
}

fn read_manifest(dir: &Path) -> Result<Manifest> {
    check_merge_folder(dir)?;
    let path = dir.join(MANIFEST);
    let text = crate::load::read_capped(&path, "cannot read the shard manifest", MAX_MANIFEST_BYTES)?;
    parse_manifest(&text, &path)
}

/// Parses and checks the text of a `shard.json` (`path`, for messages):
/// the format first (so that a folder of another format is named as
/// such), then the checksum ([`crate::checksum`]), then every field.
fn parse_manifest(text: &str, path: &Path) -> Result<Manifest> {
    let not_a_manifest = |e: serde_json::Error| bad(path, format!("not a shard manifest: {e}"));
    let FormatOnly { format } = serde_json::from_str(text).map_err(not_a_manifest)?;
    if format != FORMAT {
        return Err(bad(
            path,
            format!(
                "shard format {format}, but this lbmpc reads format {FORMAT} only (format 2 added the \
                 variances, format 3 the checksum): run the shards again with this lbmpc"
            ),
        ));
    }
    let body = crate::checksum::unseal(text).map_err(|reason| bad(path, reason))?;
    let m: Manifest = serde_json::from_str(&body).map_err(not_a_manifest)?;
    m.validate().map_err(|reason| bad(path, reason))?;
    Ok(m)
}

/// Checks the manifest of a shard folder (`shard.json`'s text, `path` for
/// messages) as `merge` does, without reading the rest of the folder: for
/// fuzzing and tests.
pub fn check_manifest_text(text: &str, path: &Path) -> Result<()> {
    parse_manifest(text, path).map(|_| ())
}

/// Refuses a folder given to `merge` that does not exist or is not a
/// folder, naming it (rather than a file inside it).
pub fn check_merge_folder(dir: &Path) -> Result<()> {
    match std::fs::metadata(dir) {
        Ok(meta) if meta.is_dir() => Ok(()),
        Ok(_) => Err(bad(dir, "is not a folder (merge takes the output folders of shards or of a sweep)")),
        Err(e) => Err(SimError::io(dir, "cannot open the folder to merge", e)),
    }
}

/// `value` of `field` in 1..=`max` (`min` = 1) or why not.
fn in_range(field: &str, value: usize, min: usize, max: usize) -> std::result::Result<(), String> {
    if (min..=max).contains(&value) { Ok(()) } else { Err(format!("{field} = {value}: must be in {min}..={max}")) }
}

impl Manifest {
    /// Every field in its range and consistent with the others, or the
    /// first that is not (`FIELD = VALUE: REASON`).
    fn validate(&self) -> std::result::Result<(), String> {
        use crate::experiment::{MAX_DIM, MAX_EPISODES, MAX_STEPS};
        in_range("total_episodes", self.total_episodes, 1, MAX_EPISODES as usize)?;
        in_range("steps", self.steps, 1, MAX_STEPS as usize)?;
        in_range("n", self.n, 1, MAX_DIM)?;
        in_range("threads", self.threads, 1, crate::MAX_THREADS)?;
        let chunks = chunk_count(self.total_episodes);
        in_range("count", self.count, 1, chunks)
            .map_err(|e| format!("{e} (K ≤ the {chunks} chunks of {} episodes)", self.total_episodes))?;
        if self.index >= self.count {
            return Err(format!("index = {}: must be in 0..{} (count = {})", self.index, self.count, self.count));
        }
        if self.shard != format!("{}/{}", self.index, self.count) {
            return Err(format!("shard = {:?}: must be \"{}/{}\" (index/count)", self.shard, self.index, self.count));
        }
        let range = shard_episodes(self.total_episodes, Shard { index: self.index, count: self.count })
            .map_err(|e| e.to_string())?;
        if self.first_episode != range.start || self.episodes != range.len() {
            return Err(format!(
                "first_episode = {}, episodes = {}: shard {} of {} episodes is episodes {}..{}",
                self.first_episode, self.episodes, self.shard, self.total_episodes, range.start, range.end
            ));
        }
        if self.per_episode.len() != self.episodes {
            return Err(format!(
                "per_episode: {} entries, expected episodes = {}",
                self.per_episode.len(),
                self.episodes
            ));
        }
        if !(self.wall_s.is_finite() && self.wall_s >= 0.0) {
            return Err(format!("wall_s = {}: must be finite and ≥ 0", self.wall_s));
        }
        for (k, e) in self.per_episode.iter().enumerate() {
            e.check(self.steps).map_err(|reason| format!("per_episode[{k}].{reason}"))?;
        }
        let run = self.config.get("run");
        let config_int = |key: &str| run.and_then(|r| r.get(key)).and_then(serde_json::Value::as_u64);
        if config_int("episodes") != Some(self.total_episodes as u64) || config_int("steps") != Some(self.steps as u64)
        {
            return Err(format!(
                "config.run: episodes and steps must be total_episodes = {} and steps = {}",
                self.total_episodes, self.steps
            ));
        }
        Ok(())
    }
}

/// Whether [`merge`] combines shards that ran on different platforms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MixedPlatforms {
    /// Refuse them, naming both platforms (the default): the merged
    /// outputs would not be byte-identical to a run on one machine.
    #[default]
    Refuse,
    /// Merge them: the statistics are as valid, but their last bits match
    /// no single machine's run (`lbmpc merge --allow-mixed-platforms`).
    Allow,
}

/// Checks that `dirs` are the K shards of one run, and returns their
/// manifests in shard order.
fn collect(dirs: &[PathBuf], mixed: MixedPlatforms) -> Result<Vec<(PathBuf, Manifest)>> {
    let mut shards: Vec<(PathBuf, Manifest)> = Vec::new();
    for dir in dirs {
        let m = read_manifest(dir)?;
        if let Some((first_dir, first)) = shards.first() {
            let differs = |what: &str| {
                bad(
                    dir,
                    format!("is a shard of a different {what} than {} — shards of one run only", first_dir.display()),
                )
            };
            if m.code_version != first.code_version {
                return Err(differs(&format!("code version ({} vs {})", m.code_version, first.code_version)));
            }
            if m.config != first.config || m.name != first.name {
                return Err(differs("config (or seed, episodes, steps)"));
            }
            if m.count != first.count {
                return Err(differs(&format!("shard count ({} vs {})", m.shard, first.shard)));
            }
            if m.platform != first.platform && mixed == MixedPlatforms::Refuse {
                return Err(bad(
                    dir,
                    format!(
                        "ran on platform `{}`, but {} on `{}`: merged, the outputs would not be \
                         byte-identical to a run on one machine (docs/architecture.md, \"Reproducibility \
                         across machines\"); run every shard on one node type (one Slurm partition or \
                         `--constraint`), or merge anyway with --allow-mixed-platforms",
                        m.platform,
                        first_dir.display(),
                        first.platform
                    ),
                ));
            }
        }
        if let Some((other, _)) = shards.iter().find(|(_, o)| o.index == m.index) {
            return Err(bad(dir, format!("is shard {} again (also in {})", m.shard, other.display())));
        }
        shards.push((dir.clone(), m));
    }
    let Some((first_dir, first)) = shards.first() else {
        return Err(SimError::Usage { option: "merge".into(), reason: "no shard folders given".into() });
    };
    let count = first.count;
    let missing: Vec<String> =
        (0..count).filter(|i| !shards.iter().any(|(_, m)| m.index == *i)).map(|i| format!("{i}/{count}")).collect();
    if !missing.is_empty() {
        return Err(bad(
            first_dir,
            format!("missing shard{} {}", if missing.len() == 1 { "" } else { "s" }, missing.join(", ")),
        ));
    }
    shards.sort_by_key(|(_, m)| m.index);
    Ok(shards)
}

fn truncated(path: &Path) -> impl Fn(std::io::Error) -> SimError + '_ {
    move |e| bad(path, format!("is truncated or unreadable: {e}"))
}

/// Fails unless the file at `path` has exactly `expected` bytes.
fn check_len(path: &Path, expected: usize) -> Result<()> {
    let len = std::fs::metadata(path).map_err(io(path, "cannot read"))?.len();
    if len != expected as u64 {
        return Err(bad(path, format!("has {len} bytes, expected {expected}")));
    }
    Ok(())
}

/// What [`merge`] wrote.
#[derive(Debug)]
pub struct Merged {
    /// The run's experiment (from the shards' config).
    pub experiment: Experiment,
    /// The whole run's ensemble.
    pub ensemble: Ensemble,
    /// The files written.
    pub outputs: Outputs,
    /// The platforms the shards ran on, each once, in shard order (more
    /// than one only with [`MixedPlatforms::Allow`]).
    pub platforms: Vec<String>,
}

/// Merges the shard folders `dirs` into the outputs of the whole run in
/// `out` (written like `lbmpc run`'s: staged, then put in place whole).
/// `out` is checked first ([`Staging::begin`]) and must not be one of
/// `dirs`.
pub fn merge(dirs: &[PathBuf], out: &Path, mixed: MixedPlatforms, figures: &dyn Figures) -> Result<Merged> {
    if let Some(dir) = dirs.iter().find(|d| crate::outdir::same_folder(d, out)) {
        return Err(SimError::OutputFolder {
            dir: out.to_owned(),
            reason: format!(
                "is the shard folder {} being merged, which the merged outputs would replace; choose a new \
                 output folder",
                dir.display()
            ),
        });
    }
    let staging = Staging::begin(out, crate::outdir::OutputKind::Run)?;
    let shards = collect(dirs, mixed)?;
    let platforms = crate::platform::distinct(shards.iter().map(|(_, m)| m.platform.as_str()));
    let (first_dir, first) = &shards[0];
    let config: crate::config::Config = serde_json::from_value(first.config.clone())
        .map_err(|e| bad(first_dir, format!("the manifest's config does not load: {e}")))?;
    let exp = Experiment::from_config(config, &first.file)?;
    let (n, steps, total) = (exp.n(), exp.run.steps, exp.run.episodes);
    let q = n + 2;
    // Before anything is allocated: every shard matches the config, its
    // files have exactly their lengths, and the merge fits in memory.
    let grid = crate::aggregate::quantile_times(steps, total, n).len();
    for (dir, m) in &shards {
        if (m.n, m.steps, m.total_episodes) != (n, steps, total) {
            return Err(bad(
                &dir.join(MANIFEST),
                format!(
                    "n = {}, steps = {}, total_episodes = {}: its config has n = {n}, {steps} steps, {total} episodes",
                    m.n, m.steps, m.total_episodes
                ),
            ));
        }
        let range = shard_episodes(total, Shard { index: m.index, count: m.count })?;
        if m.first_episode != range.start || m.episodes != range.len() || m.per_episode.len() != range.len() {
            return Err(bad(dir, "its episode range does not match its shard number"));
        }
        let chunks = range.len().div_ceil(chunk_size(total));
        check_len(&dir.join("moments.bin"), 8 * chunks * Moments::words(steps, q))?;
        check_len(&dir.join("mpc.u64"), 8 * (steps + 1))?;
        check_len(&dir.join("quantiles.f64"), 8 * grid * q * range.len())?;
    }
    let size = crate::resources::Size { n, steps, episodes: total };
    let need = crate::resources::ensemble_estimate(&size, total, 1, false, false).memory;
    crate::resources::check_memory("the merge", need, &[])?;
    let mut agg = Aggregator::new(n, steps, total, 0, total);
    let mut chunk = Moments::new(steps, q);
    let mut episodes = Vec::with_capacity(total);
    let mut stats = ControllerStats::default();
    let (mut wall_s, mut threads) = (0.0, 0);
    // The shard's episodes recorded at each t (its chunks' counts summed).
    let mut recorded = vec![0u64; steps + 1];
    for (dir, m) in &shards {
        let range = shard_episodes(total, Shard { index: m.index, count: m.count })?;
        recorded.fill(0);
        let path = dir.join("moments.bin");
        let chunks = range.len().div_ceil(agg.chunk_size);
        let mut r = BufReader::new(std::fs::File::open(&path).map_err(io(&path, "cannot read"))?);
        for k in 0..chunks {
            chunk.read(&mut r).map_err(truncated(&path))?;
            // At most the chunk's episodes were recorded at any t.
            let in_chunk = (range.len() - k * agg.chunk_size).min(agg.chunk_size) as u64;
            if let Some((t, c)) = chunk.count.iter().enumerate().find(|(_, c)| **c > in_chunk) {
                return Err(bad(
                    &path,
                    format!("chunk {k}: count at t = {t} is {c}, more than its {in_chunk} episodes"),
                ));
            }
            for (r, c) in recorded.iter_mut().zip(&chunk.count) {
                *r += c;
            }
            agg.total.merge(&chunk);
        }
        let path = dir.join("mpc.u64");
        let bytes = std::fs::read(&path).map_err(io(&path, "cannot read"))?;
        let words = bytes.chunks_exact(8).map(|b| u64::from_le_bytes(b.try_into().unwrap_or([0; 8])));
        for (t, (slot, w)) in agg.in_mpc.iter_mut().zip(words).enumerate() {
            // Episodes in MPC mode at t: at most those recorded at t.
            if w > recorded[t] {
                return Err(bad(
                    &path,
                    format!("count at t = {t} is {w}, more than the {} episodes the shard recorded at t", recorded[t]),
                ));
            }
            *slot += w;
        }
        let path = dir.join("quantiles.f64");
        let mut local = vec![0.0; agg.times.len() * q * range.len()];
        let mut r = BufReader::new(std::fs::File::open(&path).map_err(io(&path, "cannot read"))?);
        read_f64s(&mut r, &mut local).map_err(truncated(&path))?;
        for (row, values) in local.chunks_exact(range.len().max(1)).enumerate() {
            let at = row * total + range.start;
            agg.qvals[at..at + values.len()].copy_from_slice(values);
        }
        episodes.extend_from_slice(&m.per_episode);
        stats += &m.controller.into();
        wall_s += m.wall_s;
        threads = threads.max(m.threads);
    }
    agg.folded = total;
    let ens = Ensemble { series: agg.series(), episodes, stats, steps, wall_s, threads };
    let names = crate::output::write_outputs_into(&exp, &ens, staging.path(), staging.target(), figures)?;
    let dir = staging.commit()?;
    let outputs = Outputs { files: names.iter().map(|n| dir.join(n)).collect(), dir };
    Ok(Merged { experiment: exp, ensemble: ens, outputs, platforms })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_cover_the_episodes_in_whole_chunks() {
        for (episodes, k) in [(20, 3), (20, 20), (10_000, 100), (1025, 7), (5000, 1000)] {
            let mut next = 0;
            for i in 0..k {
                let r = shard_episodes(episodes, Shard { index: i, count: k }).unwrap();
                assert_eq!(r.start, next);
                assert!(r.start % chunk_size(episodes) == 0);
                next = r.end;
            }
            assert_eq!(next, episodes);
        }
        assert!(shard_episodes(20, Shard { index: 0, count: 21 }).unwrap_err().to_string().contains("K ≤"));
    }
}
