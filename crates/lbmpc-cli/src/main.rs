//! `lbmpc`: run ensembles of the learning-based MPC controller and evaluate
//! its control laws (docs/spec.md §9).

// The doc comments below are the CLI's `--help` text (clap), written for a
// terminal: brackets and `<name>` are literal there, not rustdoc links/HTML.
#![allow(rustdoc::broken_intra_doc_links, rustdoc::invalid_html_tags)]

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use lbmpc_mpc::SolverKind;
use lbmpc_sim::Overrides;

mod commands;
mod out;
mod suite;
mod text;

/// The largest accepted `--threads` (the library's bound, as clap wants it).
const MAX_THREADS: u64 = lbmpc_sim::MAX_THREADS as u64;

/// `--episodes` and `--steps`, the ensemble's size (overrides of the
/// config's [run] table), shared by the commands that run episodes.
#[derive(Debug, Clone, Copy, clap::Args)]
struct SizeArgs {
    /// Number of episodes (overrides run.episodes; ≥ 1).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    episodes: Option<u64>,
    /// Steps per episode (overrides run.steps; ≥ 1).
    #[arg(long, value_name = "T", value_parser = clap::value_parser!(u64).range(1..))]
    steps: Option<u64>,
}

impl SizeArgs {
    /// The overrides of the config, with `seed` (for the commands that take one).
    fn overrides(self, seed: Option<u64>) -> Overrides {
        Overrides { episodes: to_usize(self.episodes), steps: to_usize(self.steps), seed }
    }
}

/// `--threads`, shared by every command with a worker pool.
#[derive(Debug, Clone, Copy, clap::Args)]
struct ThreadArgs {
    /// Worker threads, 1..=1024 [default: the available parallelism];
    /// does not change any result.
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u64).range(1..=MAX_THREADS))]
    threads: Option<u64>,
}

impl ThreadArgs {
    /// The count, if given.
    fn get(self) -> Option<usize> {
        to_usize(self.threads)
    }
}

/// Learning-based MPC with input constraints and unbounded stochastic noise:
/// closed-loop ensembles and control-law evaluation.
#[derive(Debug, Parser)]
#[command(name = "lbmpc", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the closed-loop ensemble of a config and write summary.json,
    /// ensemble.csv and SVG figures.
    ///
    /// ensemble.csv and the figures are byte-identical for a given config and
    /// seed whatever --threads is; summary.json differs only in "timing".
    Run(RunArgs),
    /// Evaluate the deadbeat law and the MPC problem at one state, with
    /// θ̂ = the config's [estimate] if present, else the true θ*.
    Evaluate(EvaluateArgs),
    /// Print this machine's platform: what, besides the binary, decides the
    /// last bits of a run.
    ///
    /// The line names the architecture, the OS, the SIMD features that
    /// libm's and faer's run-time dispatch look at, and a digest of the math
    /// results they give here. Machines that print the same line give the
    /// same bytes for the same binary, config and seed (in all likelihood:
    /// the digest probes a sample of inputs); `merge` refuses shards of
    /// different platforms (docs/architecture.md, "Reproducibility across
    /// machines"). Check a cluster's node types with e.g.
    /// `srun -p PARTITION lbmpc platform`.
    Platform,
    /// The paper's theorem constants for the config's true θ* (docs/spec.md §6):
    /// σ_min, p, γ, m₂², q₂, q₃, the horizon condition, condition_ISS as
    /// stated and with Ē_w (Monte Carlo: [bounds] ew_samples, seed), the
    /// corollary (at [bounds] xi, default ξ_max/2) and Assumption 2.
    Bounds(BoundsArgs),
    /// Numerical verification of the paper's lemmas with the true model:
    /// one item per statement with a verdict (holds / violated /
    /// not_applicable), the worst case found (reproducible from the seed)
    /// and the sample count. The closed-loop items run `lbmpc run`'s
    /// episodes: episode e is episode e of `lbmpc run --seed <the check's seed>`.
    Check(CheckArgs),
    /// Run a parameter sweep: every combination of the config's [sweep]
    /// table (key path = [values]; sorted by path, the last varying fastest)
    /// as an ensemble with the config's run.seed, into DIR/runs/<index>/;
    /// once all are complete, DIR/sweep.csv (metrics and theorem verdicts
    /// per combination), timing.csv and SVG figures. See docs/sweeps.md.
    ///
    /// Every combination is validated before the first run. Re-running into
    /// the same DIR skips complete combinations; sweep.csv is byte-identical
    /// however the sweep was sharded, interrupted or resumed.
    Sweep(SweepArgs),
    /// Map the theorem's premises over a [sweep] grid without running the
    /// closed loop: DIR/region.csv (every premise per combination),
    /// DIR/boundary.csv (where each premise flips, bisected between
    /// neighbouring grid values to --rtol) and, for two parameters,
    /// DIR/region.svg. See docs/theorem/where-it-applies.md.
    Region(RegionArgs),
    /// Measure the theorem's tube: the (1 − 3δ)-quantile of |x_t| across
    /// episodes at every t with a distribution-free 95 % band, whether it
    /// settles, and the closed-loop cost (mean |x|, estimation error at T).
    /// Writes DIR/tube.csv, DIR/tube.json and DIR/tube.svg.
    Tube(TubeArgs),
    /// Compare Algorithm 1 with the known-model oracle and the baselines
    /// (oracle_mpc, ce_mpc, deadbeat_only, ce_lqr, ce_lqr_decaying; by name
    /// also oracle_lqr, ce_mpc_decaying, ts_lqr, gpc) on common
    /// random numbers: the same noise w_t for every controller in an episode,
    /// the same excitation draws for those that excite. Writes compare.json,
    /// compare.csv, compare.md and regret.svg, states.svg,
    /// estimation_error.svg (and c_sweep.* with [compare] c_sweep) into DIR
    /// and prints the summary table. See docs/baselines.md.
    Compare(CompareArgs),
    /// Merge the output directories of the shards of one sweep into one
    /// complete sweep directory (sweep.csv byte-identical to an unsharded
    /// run, timing.csv, figures, runs/<index>/), or the shard folders of
    /// one `run --shard i/K` into the run's outputs (byte-identical to an
    /// unsharded run; summary.json up to "timing").
    Merge(MergeArgs),
    /// Run every config × every `compare` controller on common random
    /// numbers and rank them: DIR/leaderboard.md, .csv, .json (premise
    /// verdicts, regret against the oracle with its band, late mean |x|,
    /// estimation error, divergences, saturation per system; ranks per
    /// controller), timing.csv, regret_heatmap.svg and each system's
    /// comparison figures in DIR/systems/<i>/. Sharded and resumable like
    /// `sweep`. See docs/benchmarks.md.
    Suite(suite::SuiteArgs),
}

/// The arguments of `lbmpc run`.
#[derive(Debug, clap::Args)]
pub(crate) struct RunArgs {
    /// The experiment config (TOML, see configs/paper.toml).
    config: PathBuf,
    /// Output directory [default: runs/<name>/, name = the config's
    /// `name` or its file stem].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    #[command(flatten)]
    size: SizeArgs,
    /// Base random seed (overrides run.seed); episode e's noise and
    /// excitation streams depend only on (seed, e).
    #[arg(long, value_name = "S")]
    seed: Option<u64>,
    #[command(flatten)]
    threads: ThreadArgs,
    /// Run only block i of K of the episodes (contiguous, K at most the
    /// C = ⌈E/⌈E/1024⌉⌉ chunks of the E episodes: E up to 1024 episodes,
    /// between 512 and 1024 above) and write its partial aggregates into DIR
    /// [default: runs/<name>.shard-i-of-K/]; `lbmpc merge` turns the K
    /// shard folders into the outputs of the unsharded run, byte for byte.
    #[arg(long, value_name = "i/K")]
    shard: Option<lbmpc_sim::shard::Shard>,
    /// Also write every episode's full trace to DIR/traces/ as .npy files
    /// (x: E × (T+1) × n, x_norm, est_err, mpc: E × (T+1)), streamed to
    /// disk as the episodes finish.
    #[arg(long, conflicts_with = "shard")]
    traces: bool,
    /// No progress bar (it is shown on a terminal for runs longer than a
    /// second) and no summary lines on stdout except the output paths.
    #[arg(long)]
    quiet: bool,
}

/// The arguments of `lbmpc evaluate`.
#[derive(Debug, clap::Args)]
pub(crate) struct EvaluateArgs {
    /// The experiment config (TOML).
    config: PathBuf,
    /// The state x as comma-separated numbers, e.g. `--state 0.5,-0.3`.
    #[arg(long, value_name = "X1,X2,…", value_delimiter = ',', allow_hyphen_values = true, required = true)]
    state: Vec<f64>,
    /// The MPC solver [default: the config's controller.solver].
    #[arg(long, value_name = "fast|clarabel")]
    solver: Option<SolverKind>,
    /// Print JSON: {"deadbeat": {"u", "cost", "log_cost"}, "mpc": {"u",
    /// "value", "log_value", "status", "iterations"}, …}; a value beyond
    /// f64 is "+∞ (overflow)" (its logarithm is given as a number).
    #[arg(long)]
    json: bool,
}

/// The arguments of `lbmpc bounds`.
#[derive(Debug, clap::Args)]
pub(crate) struct BoundsArgs {
    /// The experiment config (TOML).
    config: PathBuf,
    /// Print JSON (keys sigma_min, p, gamma, m2_sq, q2, q3_min, q3_max,
    /// horizon_lemma, condition_iss, condition_iss_with_ew, corollary,
    /// assumptions, …) instead of a table.
    #[arg(long)]
    json: bool,
}

/// The arguments of `lbmpc check`.
#[derive(Debug, clap::Args)]
pub(crate) struct CheckArgs {
    /// The experiment config (TOML).
    config: PathBuf,
    /// Print JSON ({"seed", "items": [{"name", "verdict", "worst",
    /// "samples", …}]}) instead of a table.
    #[arg(long)]
    json: bool,
    /// Samples per state scale, 1..=100000000 (overrides [bounds] samples).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=lbmpc_sim::MAX_SAMPLES))]
    samples: Option<u64>,
    /// Seed of the Monte Carlo samples and base seed of the closed-loop
    /// episodes (overrides [bounds] seed).
    #[arg(long, value_name = "S")]
    seed: Option<u64>,
}

/// The arguments of `lbmpc sweep`.
#[derive(Debug, clap::Args)]
pub(crate) struct SweepArgs {
    /// The sweep config (TOML with a [sweep] table, see configs/sweeps/).
    config: PathBuf,
    /// Output directory [default: runs/<name>/].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Run only the combinations with index ≡ i (mod K), 0 ≤ i < K; merge
    /// the shards' directories with `lbmpc merge`, or let every shard
    /// write into one shared DIR.
    #[arg(long, value_name = "i/K")]
    shard: Option<lbmpc_sim::shard::Shard>,
    #[command(flatten)]
    size: SizeArgs,
    #[command(flatten)]
    threads: ThreadArgs,
    /// The metric of the two-parameter heat map: final_state_norm,
    /// mean_state_norm_second_half, final_estimation_error, mpc_fraction,
    /// switches or max_abs_input.
    #[arg(long, value_name = "NAME", default_value = "mean_state_norm_second_half")]
    metric: lbmpc_studies::sweep::Metric,
    /// No progress bars and no summary line; only the output paths.
    #[arg(long)]
    quiet: bool,
}

/// The arguments of `lbmpc region`.
#[derive(Debug, clap::Args)]
pub(crate) struct RegionArgs {
    /// The sweep config (TOML with a [sweep] table, e.g.
    /// configs/sweeps/theorem_region_noise.toml).
    config: PathBuf,
    /// Output directory [default: runs/<name>/region/].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Relative width of each bisected bracket (integer parameters:
    /// exact).
    #[arg(long, value_name = "R", default_value_t = 1e-3)]
    rtol: f64,
    #[command(flatten)]
    threads: ThreadArgs,
    /// Only the output paths.
    #[arg(long)]
    quiet: bool,
}

/// The arguments of `lbmpc tube`.
#[derive(Debug, clap::Args)]
pub(crate) struct TubeArgs {
    /// The experiment config (TOML).
    config: PathBuf,
    /// Output directory [default: runs/<name>/tube/].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    #[command(flatten)]
    size: SizeArgs,
    /// δ of the theorem [default: [bounds] delta, else 0.05].
    #[arg(long, value_name = "D")]
    delta: Option<f64>,
    #[command(flatten)]
    threads: ThreadArgs,
    /// Only the output paths.
    #[arg(long)]
    quiet: bool,
}

/// The arguments of `lbmpc compare`.
#[derive(Debug, clap::Args)]
pub(crate) struct CompareArgs {
    /// The experiment config (TOML; an optional [compare] table chooses
    /// controllers, lqr_q, lqr_every, decay_t0, decay_alpha, ts_every, ts_beta,
    /// ts_tries, gpc_h, gpc_lr, gpc_explore, gpc_gain, divergence, points,
    /// c_sweep).
    config: PathBuf,
    /// Output directory [default: runs/<name>/compare/].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    #[command(flatten)]
    size: SizeArgs,
    /// Base random seed (overrides run.seed).
    #[arg(long, value_name = "S")]
    seed: Option<u64>,
    #[command(flatten)]
    threads: ThreadArgs,
    /// No progress bar and no table; only the notes and the output paths.
    #[arg(long)]
    quiet: bool,
}

/// The arguments of `lbmpc merge`.
#[derive(Debug, clap::Args)]
pub(crate) struct MergeArgs {
    /// The shards' output directories.
    #[arg(required = true, value_name = "DIR")]
    dirs: Vec<PathBuf>,
    /// The merged directory [default: the first DIR for a sweep,
    /// runs/<name>/ for a run].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// The metric of the two-parameter heat map (as for `sweep`).
    #[arg(long, value_name = "NAME", default_value = "mean_state_norm_second_half")]
    metric: lbmpc_studies::sweep::Metric,
    /// No summary line; only the output paths.
    #[arg(long)]
    quiet: bool,
    /// Merge the shards of a run even if they ran on different
    /// platforms (CPU SIMD level or math library): the statistics are
    /// as valid, but their last bits match no single machine's run. (A
    /// sweep's combinations of different platforms always merge, with a
    /// warning.)
    #[arg(long)]
    allow_mixed_platforms: bool,
}

fn to_usize(v: Option<u64>) -> Option<usize> {
    v.map(|v| usize::try_from(v).unwrap_or(usize::MAX))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", message(&e));
            ExitCode::from(2)
        }
    }
}

/// The error and its causes on one line, each cause once: a cause whose
/// text the message already holds (the OS reason of an I/O error, which
/// the library's message includes) is not repeated.
fn message(e: &anyhow::Error) -> String {
    let mut message = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if !message.contains(&text) {
            if !message.is_empty() {
                message.push_str(": ");
            }
            message.push_str(&text);
        }
    }
    message.replace('\n', " ")
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Run(args) => commands::run(args),
        Command::Bounds(args) => commands::bounds(args),
        Command::Check(args) => commands::check(args),
        Command::Sweep(args) => commands::sweep(args),
        Command::Compare(args) => commands::compare(args),
        Command::Merge(args) => commands::merge(args),
        Command::Suite(args) => suite::suite(args),
        Command::Region(args) => commands::region(args),
        Command::Tube(args) => commands::tube(args),
        Command::Platform => commands::platform(),
        Command::Evaluate(args) => commands::evaluate(args),
    }
}
