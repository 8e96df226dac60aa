//! The leaderboard of a complete suite, built from the systems'
//! `result.json` files: `leaderboard.md`, `leaderboard.csv`,
//! `leaderboard.json`, `timing.csv` and the figures.
//!
//! Ranks: on each system the controllers other than the reference
//! `oracle` are ranked by (episodes diverged, mean regret R_T), the
//! smallest first; equal keys share a rank (1, 2, 2, 4). A controller's
//! rank across systems is the mean of its ranks.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::compare::ControllerKind;
use crate::figures::StudyFigures;
use crate::marked;
use crate::suite::record::{Cell, Manifest, SystemResult, read_result};
use crate::sweep::collect::index_ranges;
use crate::sweep::record::write_shared;
use crate::sweep::table::csv_field;
use lbmpc_sim::Result;

/// Whether every system of a suite folder is complete.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Completion {
    /// All are; these files were written.
    Complete {
        /// The files.
        files: Vec<PathBuf>,
        /// The summary for a terminal ([`summary_text`]).
        summary: String,
    },
    /// Some are missing (e.g. another shard's); nothing was written.
    Incomplete {
        /// Complete systems.
        complete: usize,
        /// The indices of the missing ones.
        missing: Vec<usize>,
    },
}

impl Completion {
    /// The files written, or a line saying what is missing in `dir`.
    pub fn text(&self, dir: &Path, systems: usize, quiet: bool) -> String {
        match self {
            Completion::Complete { files, summary } => {
                let mut out = if quiet { String::new() } else { summary.clone() };
                out.push_str(&format!("outputs in {}/\n", dir.display()));
                if !quiet {
                    for f in files {
                        out.push_str(&format!("  {}\n", f.display()));
                    }
                }
                out
            }
            Completion::Incomplete { complete, missing } => format!(
                "{complete} of {systems} systems complete in {}/ (missing: {}); the leaderboard is written once \
                 all are: run the other shards into this directory\n",
                dir.display(),
                index_ranges(missing)
            ),
        }
    }
}

/// The rank of every cell of `r` (`None` for the reference oracle): one
/// more than the number of controllers strictly better.
pub fn ranks(r: &SystemResult) -> Vec<Option<usize>> {
    let ranked: Vec<&Cell> = r.cells.iter().filter(|c| c.controller != ControllerKind::Oracle).collect();
    let better = |o: &Cell, c: &Cell| {
        o.diverged < c.diverged || (o.diverged == c.diverged && o.regret.mean.total_cmp(&c.regret.mean).is_lt())
    };
    r.cells
        .iter()
        .map(|c| (c.controller != ControllerKind::Oracle).then(|| 1 + ranked.iter().filter(|o| better(o, c)).count()))
        .collect()
}

/// One controller's standing across the systems.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Standing {
    /// The controller.
    pub controller: ControllerKind,
    /// The mean of its ranks over the systems.
    pub mean_rank: f64,
    /// Systems where it ranks first.
    pub wins: usize,
    /// Systems where an episode diverged.
    pub systems_diverged: usize,
    /// Its rank on each system, in system order.
    pub ranks: Vec<usize>,
}

/// The standings of every ranked controller, best mean rank first (ties in
/// report order).
pub fn standings(results: &[SystemResult], controllers: &[ControllerKind]) -> Vec<Standing> {
    let per_system: Vec<Vec<Option<usize>>> = results.iter().map(ranks).collect();
    let mut out: Vec<Standing> = controllers
        .iter()
        .filter(|&&k| k != ControllerKind::Oracle)
        .map(|&k| {
            let mut ranks = Vec::new();
            let mut systems_diverged = 0;
            for (r, rk) in results.iter().zip(&per_system) {
                if let Some(i) = r.cells.iter().position(|c| c.controller == k) {
                    ranks.extend(rk[i]);
                    systems_diverged += usize::from(r.cells[i].diverged > 0);
                }
            }
            let mean_rank = ranks.iter().sum::<usize>() as f64 / ranks.len().max(1) as f64;
            Standing {
                controller: k,
                mean_rank,
                wins: ranks.iter().filter(|&&r| r == 1).count(),
                systems_diverged,
                ranks,
            }
        })
        .collect();
    out.sort_by(|a, b| a.mean_rank.total_cmp(&b.mean_rank));
    out
}

/// A number for the Markdown table: 4 significant digits, or its marker.
fn short(v: f64) -> String {
    marked::text(v, marked::OVERFLOW, |v| if v == 0.0 { "0".to_owned() } else { format!("{v:.3e}") })
}

/// A number for the CSV: the shortest text that reads back exactly, or its marker.
fn exact(v: f64) -> String {
    marked::text(v, marked::OVERFLOW, |v| format!("{v}"))
}

/// The regret cell: "mean [q05, q95]", or "diverged at t (k of E)".
pub fn regret_text(c: &Cell, episodes: usize) -> String {
    match c.diverged_at {
        Some(t) => format!("diverged at {t} ({} of {episodes})", c.diverged),
        None => format!("{} [{}, {}]", short(c.regret.mean), short(c.regret.q05), short(c.regret.q95)),
    }
}

fn premise_line(r: &SystemResult) -> String {
    let p = &r.premises;
    let mut line = format!(
        "Assumption 2 {} (‖A‖₂ = {:.6}{}; σ_min(R_κ) = {} at κ = {}{}); ρ(A) = {:.6}, {}; condition_ISS {}; \
         N > 1 + γ² {}; corollary {}",
        p.assumption2.text(),
        p.a_norm,
        if p.a_norm_ok { " ≤ 1" } else { " > 1" },
        short(p.sigma_min),
        p.kappa,
        if p.full_rank { "" } else { ", rank deficient" },
        p.spectral_radius,
        if p.contractive_in_some_coordinates {
            format!("contractive in some coordinates (‖P^½AP^−½‖₂ = {:.6})", p.contraction_norm)
        } else {
            "contractive in no coordinates".to_owned()
        },
        p.condition_iss.text(),
        p.horizon.text(),
        p.corollary.text()
    );
    if !p.theorem_note.is_empty() {
        line.push_str(&format!(" ({})", p.theorem_note));
    }
    line
}

/// `leaderboard.md`.
pub fn leaderboard_md(manifest: &Manifest, results: &[SystemResult]) -> String {
    let mut out = format!(
        "# Leaderboard: {} system{} × {} controllers\n\n\
         Regret R_T against the known-model `oracle` on the same noise (quadratic cost; mean [5 %, 95 %] over \
         the episodes); normalized: mean R_T / the oracle's mean J_T. Ranks by (episodes diverged, mean R_T).\n\n\
         ## Ranks across systems\n\n| controller | mean rank | wins | systems with divergence |",
        results.len(),
        if results.len() == 1 { "" } else { "s" },
        manifest.controllers.len()
    );
    for r in results {
        out.push_str(&format!(" {} |", r.name));
    }
    out.push_str("\n|---|---|---|---|");
    out.push_str(&"---|".repeat(results.len()));
    out.push('\n');
    for s in standings(results, &manifest.controllers) {
        out.push_str(&format!(
            "| {} | {:.2} | {} | {} |",
            s.controller.name(),
            s.mean_rank,
            s.wins,
            s.systems_diverged
        ));
        for rank in &s.ranks {
            out.push_str(&format!(" {rank} |"));
        }
        out.push('\n');
    }
    for r in results {
        out.push_str(&format!(
            "\n## {}\n\nn = {}, m = {}, {} episodes × {} steps, seed {}. Premises: {}.\n\n\
             | controller | rank | regret R_T | normalized | late mean \\|x\\| | ‖θ̂_T − θ*‖₂ | diverged | saturated | solver failures |\n\
             |---|---|---|---|---|---|---|---|---|\n",
            r.name,
            r.n,
            r.m,
            r.episodes,
            r.steps,
            r.seed,
            premise_line(r)
        ));
        for (c, rank) in r.cells.iter().zip(ranks(r)) {
            out.push_str(&format!(
                "| {} | {} | {} | {} | {} | {} | {} | {:.3} | {} |\n",
                c.controller.name(),
                rank.map_or_else(|| "reference".to_owned(), |k| k.to_string()),
                regret_text(c, r.episodes),
                if c.diverged_at.is_some() { "diverged".to_owned() } else { short(c.normalized_regret) },
                short(c.late_mean_state_norm),
                if c.controller.knows_model() { "known model".to_owned() } else { short(c.estimation_error) },
                c.diverged,
                c.saturated_fraction,
                c.solver_failures
            ));
        }
    }
    out
}

/// The columns of `leaderboard.csv`.
pub const CSV_HEADER: &str = "system,n,m,episodes,steps,assumption2,a_norm,a_norm_ok,sigma_min,full_rank,\
spectral_radius,contractive_in_some_coordinates,condition_iss,horizon,corollary,controller,rank,regret_mean,regret_q05,regret_q50,regret_q95,normalized_regret,\
late_mean_state_norm,estimation_error,diverged,diverged_at,saturated_fraction,solver_failures";

/// What `lbmpc suite` prints once the suite is complete: per system its
/// premise verdict, the best-ranked controller and the controllers that
/// diverged; then the standings.
pub fn summary_text(manifest: &Manifest, results: &[SystemResult]) -> String {
    let width = results.iter().map(|r| r.name.chars().count()).max().unwrap_or(0);
    let mut out = String::new();
    for r in results {
        let ranked = ranks(r);
        let best: Vec<&str> =
            r.cells.iter().zip(&ranked).filter(|(_, k)| **k == Some(1)).map(|(c, _)| c.controller.name()).collect();
        let diverged: Vec<String> =
            r.cells.iter().filter_map(|c| c.diverged_at.map(|t| format!("{} at {t}", c.controller.name()))).collect();
        out.push_str(&format!(
            "{:width$}  Assumption 2 {:5}  best: {}{}\n",
            r.name,
            r.premises.assumption2.text(),
            best.join(", "),
            if diverged.is_empty() { String::new() } else { format!("; diverged: {}", diverged.join(", ")) }
        ));
    }
    out.push_str("controller        mean rank  wins  systems with divergence\n");
    for s in standings(results, &manifest.controllers) {
        out.push_str(&format!(
            "{:17} {:9.2}  {:4}  {}\n",
            s.controller.name(),
            s.mean_rank,
            s.wins,
            s.systems_diverged
        ));
    }
    out
}

/// `leaderboard.csv`: one row per (system, controller); `rank` is
/// `reference` for the oracle, `diverged_at` is `none` when no episode diverged.
pub fn leaderboard_csv(results: &[SystemResult]) -> String {
    let mut out = format!("{CSV_HEADER}\n");
    for r in results {
        let p = &r.premises;
        for (c, rank) in r.cells.iter().zip(ranks(r)) {
            let fields = [
                csv_field(&r.name),
                r.n.to_string(),
                r.m.to_string(),
                r.episodes.to_string(),
                r.steps.to_string(),
                p.assumption2.text().to_owned(),
                exact(p.a_norm),
                p.a_norm_ok.to_string(),
                exact(p.sigma_min),
                p.full_rank.to_string(),
                exact(p.spectral_radius),
                p.contractive_in_some_coordinates.to_string(),
                p.condition_iss.text().to_owned(),
                p.horizon.text().to_owned(),
                p.corollary.text().to_owned(),
                c.controller.name().to_owned(),
                rank.map_or_else(|| "reference".to_owned(), |k| k.to_string()),
                exact(c.regret.mean),
                exact(c.regret.q05),
                exact(c.regret.q50),
                exact(c.regret.q95),
                exact(c.normalized_regret),
                exact(c.late_mean_state_norm),
                exact(c.estimation_error),
                c.diverged.to_string(),
                c.diverged_at.map_or_else(|| "none".to_owned(), |t| t.to_string()),
                exact(c.saturated_fraction),
                c.solver_failures.to_string(),
            ];
            out.push_str(&fields.join(","));
            out.push('\n');
        }
    }
    out
}

#[derive(Serialize)]
struct RankedCell<'a> {
    #[serde(skip_serializing_if = "Option::is_none")]
    rank: Option<usize>,
    #[serde(flatten)]
    cell: &'a Cell,
}

#[derive(Serialize)]
struct SystemEntry<'a> {
    name: &'a str,
    n: usize,
    m: usize,
    episodes: usize,
    steps: usize,
    seed: u64,
    premises: &'a crate::suite::premises::Premises,
    #[serde(serialize_with = "marked::overflow")]
    oracle_cost: f64,
    controllers: Vec<RankedCell<'a>>,
}

#[derive(Serialize)]
struct Board<'a> {
    controllers: &'a [ControllerKind],
    standings: Vec<Standing>,
    systems: Vec<SystemEntry<'a>>,
}

/// `leaderboard.json`.
pub fn leaderboard_json(manifest: &Manifest, results: &[SystemResult]) -> Result<String> {
    let board = Board {
        controllers: &manifest.controllers,
        standings: standings(results, &manifest.controllers),
        systems: results
            .iter()
            .map(|r| SystemEntry {
                name: &r.name,
                n: r.n,
                m: r.m,
                episodes: r.episodes,
                steps: r.steps,
                seed: r.seed,
                premises: &r.premises,
                oracle_cost: r.oracle_cost,
                controllers: r.cells.iter().zip(ranks(r)).map(|(cell, rank)| RankedCell { rank, cell }).collect(),
            })
            .collect(),
    };
    let mut json = serde_json::to_string_pretty(&board)
        .map_err(|e| lbmpc_sim::SimError::Render { path: "leaderboard.json".into(), message: e.to_string() })?;
    json.push('\n');
    Ok(json)
}

/// `timing.csv`: seconds per closed-loop step of every (system, controller).
pub fn timing_csv(results: &[SystemResult]) -> String {
    let mut out = "system,controller,time_per_step_s,system_wall_s,threads,platform\n".to_owned();
    for r in results {
        for (c, t) in r.cells.iter().zip(&r.time_per_step_s) {
            out.push_str(&format!(
                "{},{},{t:e},{:.6},{},{}\n",
                csv_field(&r.name),
                c.controller.name(),
                r.wall_s,
                r.threads,
                csv_field(&r.platform)
            ));
        }
    }
    out
}

/// Reads `dir`'s manifest and results; if every system is complete, writes
/// the leaderboard, `timing.csv` and the figures of `figures` into `dir`.
pub fn finish(dir: &Path, figures: &dyn StudyFigures) -> Result<Completion> {
    let manifest = Manifest::read(dir)?;
    let mut results = Vec::with_capacity(manifest.systems.len());
    let mut missing = Vec::new();
    for index in 0..manifest.systems.len() {
        match read_result(dir, index) {
            Some(r) => results.push(r),
            None => missing.push(index),
        }
    }
    if !missing.is_empty() {
        return Ok(Completion::Incomplete { complete: results.len(), missing });
    }
    let mut outputs = vec![
        ("leaderboard.md".to_owned(), leaderboard_md(&manifest, &results)),
        ("leaderboard.csv".to_owned(), leaderboard_csv(&results)),
        ("leaderboard.json".to_owned(), leaderboard_json(&manifest, &results)?),
        ("timing.csv".to_owned(), timing_csv(&results)),
    ];
    outputs.extend(figures.suite(&manifest, &results, dir)?);
    let mut files = Vec::new();
    for (name, text) in outputs {
        let path = dir.join(name);
        write_shared(&path, text.as_bytes())?;
        files.push(path);
    }
    Ok(Completion::Complete { files, summary: summary_text(&manifest, &results) })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::suite::premises::{Premises, Verdict};
    use crate::suite::record::MarkedSpread;

    fn cell(controller: ControllerKind, regret: f64, diverged_at: Option<usize>) -> Cell {
        let spread = MarkedSpread { mean: regret, q05: regret, q50: regret, q95: regret };
        Cell {
            controller,
            regret: spread,
            normalized_regret: regret,
            late_mean_state_norm: 1.0,
            estimation_error: f64::NAN,
            diverged: usize::from(diverged_at.is_some()),
            diverged_at,
            saturated_fraction: 0.0,
            solver_failures: 0,
        }
    }

    fn system(name: &str, cells: Vec<Cell>) -> SystemResult {
        let premises = Premises {
            a_norm: 1.5,
            a_norm_ok: false,
            kappa: 1,
            sigma_min: 1.0,
            full_rank: true,
            spectral_radius: 1.5,
            contractive_in_some_coordinates: false,
            contraction_norm: 1.5,
            assumption2: Verdict::Fails,
            condition_iss: Verdict::NotComputable,
            horizon: Verdict::NotComputable,
            corollary: Verdict::NotComputable,
            theorem_note: "theorem constants: no".into(),
        };
        let time_per_step_s = vec![1e-6; cells.len()];
        SystemResult {
            index: 0,
            name: name.into(),
            n: 1,
            m: 1,
            episodes: 2,
            steps: 10,
            seed: 1,
            premises,
            oracle_cost: f64::INFINITY,
            cells,
            time_per_step_s,
            wall_s: 0.1,
            threads: 1,
            platform: "p".into(),
        }
    }

    #[test]
    fn ranks_put_divergence_first_then_regret_and_share_ties() {
        use ControllerKind::*;
        let r = system(
            "s",
            vec![
                cell(Algorithm1, 5.0, None),
                cell(Oracle, 0.0, None),
                cell(OracleMpc, -1.0, Some(3)),
                cell(CeMpc, 5.0, None),
                cell(CeLqr, 2.0, None),
                cell(DeadbeatOnly, f64::INFINITY, None),
            ],
        );
        assert_eq!(ranks(&r), [Some(2), None, Some(5), Some(2), Some(1), Some(4)]);
        let s = standings(&[r.clone(), r], &[Algorithm1, Oracle, CeLqr]);
        let names: Vec<(ControllerKind, usize)> = s.iter().map(|s| (s.controller, s.wins)).collect();
        assert_eq!(names, [(CeLqr, 2), (Algorithm1, 0)]);
    }

    #[test]
    fn non_finite_numbers_are_markers_and_divergence_is_named() {
        let r = system("s", vec![cell(ControllerKind::Oracle, 0.0, None), cell(ControllerKind::CeLqr, 1.0, Some(7))]);
        let manifest =
            Manifest::new(Vec::new(), vec![ControllerKind::Oracle, ControllerKind::CeLqr], &Default::default());
        let json = leaderboard_json(&manifest, std::slice::from_ref(&r)).unwrap();
        assert!(
            !json.contains("null") && json.contains("\"undefined\"") && json.contains("\"+∞ (overflow)\""),
            "{json}"
        );
        let md = leaderboard_md(&manifest, std::slice::from_ref(&r));
        assert!(
            md.contains("diverged at 7 (1 of 2)") && md.contains("corollary not computable (theorem constants: no)"),
            "{md}"
        );
        let csv = leaderboard_csv(std::slice::from_ref(&r));
        assert!(csv.lines().nth(2).is_some_and(|l| l.contains(",1,7,")), "{csv}");
        // The result file reads back as written, markers included.
        let text = serde_json::to_string(&r).unwrap();
        let back: SystemResult = serde_json::from_str(&text).unwrap();
        assert_eq!(serde_json::to_string(&back).unwrap(), text);
    }
}
