//! `lbmpc`: run ensembles of the learning-based MPC controller and evaluate
//! its control laws (SPEC §9).

// The doc comments below are the CLI's `--help` text (clap), written for a
// terminal: brackets and `<name>` are literal there, not rustdoc links/HTML.
#![allow(rustdoc::broken_intra_doc_links, rustdoc::invalid_html_tags)]

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use lbmpc_mpc::SolverKind;
use lbmpc_sim::{Experiment, Overrides, RunOptions, evaluate, run_ensemble, write_outputs};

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
    Run {
        /// The experiment config (TOML, see configs/paper.toml).
        config: PathBuf,
        /// Output directory [default: runs/<name>/, name = the config's
        /// `name` or its file stem].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Number of episodes (overrides run.episodes; ≥ 1).
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
        episodes: Option<u64>,
        /// Steps per episode (overrides run.steps; ≥ 1).
        #[arg(long, value_name = "T", value_parser = clap::value_parser!(u64).range(1..))]
        steps: Option<u64>,
        /// Base random seed (overrides run.seed); episode e's noise and
        /// excitation streams depend only on (seed, e).
        #[arg(long, value_name = "S")]
        seed: Option<u64>,
        /// Worker threads [default: the available parallelism]; does not
        /// change any result.
        #[arg(long, value_name = "K", value_parser = clap::value_parser!(u64).range(1..))]
        threads: Option<u64>,
        /// No progress bar (it is shown on a terminal for runs longer than a
        /// second) and no summary lines on stdout except the output paths.
        #[arg(long)]
        quiet: bool,
    },
    /// Evaluate the deadbeat law and the MPC problem at one state, with
    /// θ̂ = the config's [estimate] if present, else the true θ*.
    Evaluate {
        /// The experiment config (TOML).
        config: PathBuf,
        /// The state x as comma-separated numbers, e.g. `--state 0.5,-0.3`.
        #[arg(long, value_name = "X1,X2,…", value_delimiter = ',', allow_hyphen_values = true, required = true)]
        state: Vec<f64>,
        /// The MPC solver [default: the config's controller.solver].
        #[arg(long, value_name = "fast|clarabel")]
        solver: Option<SolverKind>,
        /// Print JSON: {"deadbeat": {"u", "cost", "log_cost"}, "mpc": {"u",
        /// "value", "log_value", "status", "iterations"}, …}; values beyond
        /// f64 are null (their logarithms are always given).
        #[arg(long)]
        json: bool,
    },
}

fn to_usize(v: Option<u64>) -> Option<usize> {
    v.map(|v| usize::try_from(v).unwrap_or(usize::MAX))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let message = format!("{e:#}").replace('\n', " ");
            eprintln!("error: {message}");
            ExitCode::from(2)
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Run { config, out, episodes, steps, seed, threads, quiet } => {
            let mut exp = Experiment::load(&config)?;
            exp.apply(&Overrides { episodes: to_usize(episodes), steps: to_usize(steps), seed })?;
            let dir = out.unwrap_or_else(|| PathBuf::from("runs").join(&exp.name));
            let options =
                RunOptions { threads: to_usize(threads), progress: !quiet && std::io::stderr().is_terminal() };
            let ens = run_ensemble(&exp, &options)?;
            let outputs = write_outputs(&exp, &ens, &dir)?;
            if !quiet {
                let means = lbmpc_sim::EnsembleMeans::of(&ens.episodes);
                let total = (ens.episodes.len() * ens.steps) as f64;
                println!(
                    "{}: {} episodes × {} steps in {:.3} s ({:.0} steps/s, {} threads)",
                    exp.name,
                    ens.episodes.len(),
                    ens.steps,
                    ens.wall_s,
                    total / ens.wall_s.max(f64::MIN_POSITIVE),
                    ens.threads
                );
                println!(
                    "mean |x_T| = {:.3}, mean |x| (2nd half) = {:.3}, mean ‖θ̂_T − θ*‖₂ = {:.3e}, MPC fraction = {:.3}",
                    means.final_state_norm,
                    means.mean_state_norm_second_half,
                    means.final_estimation_error,
                    means.mpc_fraction
                );
            }
            println!("outputs in {}/", outputs.dir.display());
            for f in &outputs.files {
                println!("  {}", f.display());
            }
            Ok(())
        }
        Command::Evaluate { config, state, solver, json } => {
            let exp = Experiment::load(&config)?;
            let eval = evaluate(&exp, &state, solver)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&eval)?);
            } else {
                print!("{}", eval.table());
            }
            Ok(())
        }
    }
}
