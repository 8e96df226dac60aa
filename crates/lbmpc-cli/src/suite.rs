//! `lbmpc suite`: its arguments and the command.

use std::io::IsTerminal;
use std::path::PathBuf;

use lbmpc_plots::Svg;
use lbmpc_studies::suite::{SuiteOptions, config_files, run_suite};

use crate::out::out;
use crate::{SizeArgs, ThreadArgs};

/// The arguments of `lbmpc suite`.
#[derive(Debug, clap::Args)]
pub(crate) struct SuiteArgs {
    /// Configs, or folders searched for *.toml files (recursively, in path
    /// order; sweep configs, those with a [sweep] table, are skipped).
    #[arg(required = true, value_name = "DIR|CONFIG")]
    inputs: Vec<PathBuf>,
    /// Output directory [default: runs/suite/].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Run only the systems with index ≡ i (mod K), 0 ≤ i < K; let every
    /// shard write into one shared DIR, and the last to finish writes the
    /// leaderboard.
    #[arg(long, value_name = "i/K")]
    shard: Option<lbmpc_sim::shard::Shard>,
    #[command(flatten)]
    size: SizeArgs,
    #[command(flatten)]
    threads: ThreadArgs,
    /// No progress bar and no summary; only the output folder.
    #[arg(long)]
    quiet: bool,
}

/// `lbmpc suite`.
pub(crate) fn suite(SuiteArgs { inputs, out, shard, size, threads, quiet }: SuiteArgs) -> anyhow::Result<()> {
    let files = config_files(&inputs)?;
    let dir = out.unwrap_or_else(|| PathBuf::from("runs").join("suite"));
    let options = SuiteOptions {
        shard,
        threads: threads.get(),
        progress: !quiet && std::io::stderr().is_terminal(),
        overrides: size.overrides(None),
    };
    out!("{}", run_suite(&files, &dir, &options, &Svg)?.text(quiet));
    Ok(())
}
