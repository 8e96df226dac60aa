//! `compare.json`, `compare.csv`, `compare.md` and the terminal table.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::episode::ControllerEpisode;
use super::run::{Comparison, ControllerReport, Spread};
use super::signed::SignedLog;
use lbmpc_sim::Experiment;
use lbmpc_sim::compare_config::{CompareSettings, ControllerKind};
use lbmpc_sim::{Result, SimError};
use lbmpc_sim::{fmt_number, write_atomic};

/// The regret in ℓ of one episode, in every form (`compare.json`).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct LogRegret {
    /// The value, ±∞ where it exceeds f64 (JSON: `"+∞ (overflow)"` or
    /// `"−∞ (overflow)"`, [`crate::marked`]; `ln_abs` carries it).
    #[serde(serialize_with = "crate::marked::signed_overflow")]
    pub value: f64,
    /// sign(R)·ln(1 + |R|), always finite.
    pub slog: f64,
    /// −1, 0 or +1.
    pub sign: i8,
    /// ln |R| (`null` for R = 0).
    pub ln_abs: Option<f64>,
}

impl LogRegret {
    fn of(v: SignedLog) -> Self {
        let value = v.value();
        Self { value, slog: v.slog(), sign: v.sign, ln_abs: v.ln_abs.is_finite().then_some(v.ln_abs) }
    }
}

#[derive(Serialize)]
struct EpisodeJson<'a> {
    #[serde(flatten)]
    numbers: &'a ControllerEpisode,
    regret: f64,
    regret_ell: LogRegret,
}

#[derive(Serialize)]
struct ControllerJson<'a> {
    name: &'static str,
    summary: std::collections::BTreeMap<&'static str, Spread>,
    diverged_episodes: usize,
    stopped_episodes: usize,
    est_err_slope: Option<f64>,
    counters: lbmpc_plant::PolicyStats,
    time_per_step_s: f64,
    episodes: Vec<EpisodeJson<'a>>,
}

#[derive(Serialize)]
struct CompareJson<'a> {
    name: &'a str,
    experiment: ExperimentJson,
    assumption2: &'a lbmpc_plant::Assumption2Report,
    notes: Vec<String>,
    controllers: Vec<ControllerJson<'a>>,
    timing: TimingJson,
    config: &'a lbmpc_sim::config::Config,
}

#[derive(Serialize)]
struct ExperimentJson {
    n: usize,
    m: usize,
    kappa: usize,
    episodes: usize,
    steps: usize,
    seed: u64,
    u_max: f64,
    c: f64,
    lqr_q: Vec<Vec<f64>>,
    lqr_r: Vec<Vec<f64>>,
    lqr_every: usize,
    decay_t0: usize,
    /// The settings of the literature's learners, each written only when its
    /// controller runs (so that the outputs of the first seven stay as they were).
    #[serde(skip_serializing_if = "Option::is_none")]
    decay_alpha: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    ts_every: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    ts_beta: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    ts_tries: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    gpc_h: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    gpc_lr: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    gpc_explore: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    gpc_gain: Option<&'static str>,
    divergence: f64,
    points: usize,
}

#[derive(Serialize)]
struct TimingJson {
    wall_s: f64,
    threads: usize,
}

/// The per-controller summary metrics, by name.
pub fn summary_metrics(r: &ControllerReport) -> std::collections::BTreeMap<&'static str, Spread> {
    let col = |f: &dyn Fn(&ControllerEpisode) -> f64| -> Vec<f64> { r.episodes.iter().map(f).collect() };
    let mut m = std::collections::BTreeMap::new();
    m.insert("final_state_norm", Spread::of(&mut col(&|e| e.final_state_norm)));
    m.insert("mean_state_norm_second_half", Spread::of(&mut col(&|e| e.mean_state_norm_second_half)));
    m.insert("final_estimation_error", Spread::of(&mut col(&|e| e.final_estimation_error)));
    m.insert("total_cost", Spread::of(&mut col(&|e| e.total_cost)));
    m.insert("regret", Spread::of(&mut r.regret.clone()));
    m.insert("regret_ell_slog", Spread::of_log(&mut r.regret_ell.clone()));
    m.insert("ln_total_ell", Spread::of(&mut col(&|e| e.ln_total_ell)));
    m.insert("saturated_fraction", Spread::of(&mut col(&|e| e.saturated_fraction)));
    m.insert("mpc_fraction", Spread::of(&mut col(&|e| e.mpc_fraction)));
    m.insert("max_abs_input", Spread::of(&mut col(&|e| e.max_abs_input)));
    m
}

/// Notes printed before the run and kept in `compare.json`: where the
/// paper's assumptions fail for this system.
pub fn notes(exp: &Experiment, cmp_a2: &lbmpc_plant::Assumption2Report) -> Vec<String> {
    let mut notes = Vec::new();
    if !cmp_a2.a_norm_ok {
        notes.push(format!(
            "Assumption 2 fails: ‖A‖₂ = {:.6} > 1 (the paper's guarantees do not apply; compare runs anyway and counts divergent episodes)",
            cmp_a2.a_norm
        ));
    }
    if !cmp_a2.full_rank {
        notes.push(format!(
            "Assumption 2 fails: rank R_κ(A,B) < n for κ = {} (σ_min = {:e})",
            cmp_a2.kappa, cmp_a2.sigma_min
        ));
    }
    if lbmpc_plant::Noise::sub_gaussian_sigma(&exp.noise).is_none() {
        notes.push("the noise is not sub-Gaussian (outside the paper's assumptions)".into());
    }
    notes
}

fn time_per_step(r: &ControllerReport, cmp: &Comparison) -> f64 {
    r.wall_s / (cmp.episodes * cmp.steps).max(1) as f64
}

/// `compare.json`.
pub fn compare_json(exp: &Experiment, settings: &CompareSettings, cmp: &Comparison) -> Result<String> {
    let controllers = cmp
        .controllers
        .iter()
        .map(|r| ControllerJson {
            name: r.kind.name(),
            summary: summary_metrics(r),
            diverged_episodes: r.diverged,
            stopped_episodes: r.episodes.iter().filter(|e| e.stopped_at.is_some()).count(),
            est_err_slope: r.est_err_slope,
            counters: r.stats,
            time_per_step_s: time_per_step(r, cmp),
            episodes: r
                .episodes
                .iter()
                .zip(r.regret.iter().zip(&r.regret_ell))
                .map(|(numbers, (&regret, &ell))| EpisodeJson { numbers, regret, regret_ell: LogRegret::of(ell) })
                .collect(),
        })
        .collect();
    let runs = |kind: ControllerKind| settings.controllers.contains(&kind);
    let doc = CompareJson {
        name: &exp.name,
        experiment: ExperimentJson {
            n: exp.n(),
            m: exp.m(),
            kappa: exp.controller.kappa,
            episodes: cmp.episodes,
            steps: cmp.steps,
            seed: exp.run.seed,
            u_max: exp.controller.switch.u_max,
            c: exp.controller.switch.c,
            lqr_q: lbmpc_plant::mat_to_rows(settings.lqr.q.as_ref()),
            lqr_r: lbmpc_plant::mat_to_rows(settings.lqr.r.as_ref()),
            lqr_every: settings.lqr.every,
            decay_t0: settings.decay_t0,
            decay_alpha: runs(ControllerKind::CeMpcDecaying).then_some(settings.decay_alpha),
            ts_every: runs(ControllerKind::TsLqr).then_some(settings.ts.every),
            ts_beta: runs(ControllerKind::TsLqr).then_some(settings.ts.beta),
            ts_tries: runs(ControllerKind::TsLqr).then_some(settings.ts.tries),
            gpc_h: runs(ControllerKind::Gpc).then_some(settings.gpc.h),
            gpc_lr: runs(ControllerKind::Gpc).then_some(settings.gpc.lr),
            gpc_explore: runs(ControllerKind::Gpc).then_some(settings.gpc.explore),
            gpc_gain: runs(ControllerKind::Gpc).then_some(match settings.gpc.gain {
                lbmpc_baselines::GpcGain::Zero => "zero",
                lbmpc_baselines::GpcGain::CeLqr => "ce_lqr",
            }),
            divergence: settings.divergence,
            points: settings.points,
        },
        assumption2: &cmp.assumption2,
        notes: notes(exp, &cmp.assumption2),
        controllers,
        timing: TimingJson { wall_s: cmp.wall_s, threads: cmp.threads },
        config: &exp.config,
    };
    let mut json = serde_json::to_string_pretty(&doc)
        .map_err(|e| SimError::Render { path: PathBuf::from("compare.json"), message: e.to_string() })?;
    json.push('\n');
    Ok(json)
}

/// The columns of `compare.csv` after `controller,t`.
pub const CSV_SERIES: [&str; 6] = ["x_norm", "est_err", "cost", "regret", "ell_slog", "regret_ell_slog"];

/// `compare.csv`: long format, one row per (controller, recorded t).
pub fn compare_csv(cmp: &Comparison) -> String {
    let mut out = String::from("controller,t");
    for s in CSV_SERIES {
        for q in ["mean", "q05", "q50", "q95"] {
            let _ = write!(out, ",{s}_{q}");
        }
    }
    out.push('\n');
    for r in &cmp.controllers {
        let s = &r.series;
        let bands = [&s.x_norm, &s.est_err, &s.cost, &s.regret, &s.ell_slog, &s.regret_ell_slog];
        for (i, t) in cmp.grid.iter().enumerate() {
            let _ = write!(out, "{},{t}", r.kind.name());
            for b in bands {
                for v in [b.mean[i], b.q05[i], b.q50[i], b.q95[i]] {
                    out.push(',');
                    out.push_str(&fmt_number(v));
                }
            }
            out.push('\n');
        }
    }
    out
}

fn num(v: f64) -> String {
    if v.is_nan() {
        "—".into()
    } else if v != 0.0 && (v.abs() >= 1e5 || v.abs() < 1e-2) {
        format!("{v:.2e}")
    } else {
        format!("{v:.3}")
    }
}

/// The summary table (markdown; also printed in the terminal). With
/// `timing`, a last column of wall-clock µs per step (not in `compare.md`,
/// which is byte-identical for any thread count).
pub fn summary_table(cmp: &Comparison, timing: bool) -> String {
    let mut out = String::from(
        "| controller | mean \\|x\\| (2nd half) | ‖θ̂_T − θ*‖ | slope | regret R_T [5–95 %] | regret in ℓ (slog) | saturated | diverged | solver fails | DARE refusals |",
    );
    out.push_str(if timing { " µs/step |\n" } else { "\n" });
    out.push_str(&"|---".repeat(if timing { 11 } else { 10 }));
    out.push_str("|\n");
    for r in &cmp.controllers {
        let m = summary_metrics(r);
        let reg = m["regret"];
        let _ = write!(
            out,
            "| {} | {} | {} | {} | {} [{}, {}] | {} | {:.1} % | {}/{} | {} | {} |",
            r.kind.name(),
            num(m["mean_state_norm_second_half"].mean),
            num(m["final_estimation_error"].mean),
            r.est_err_slope.map_or("—".into(), |s| format!("{s:.2}")),
            num(reg.mean),
            num(reg.q05),
            num(reg.q95),
            num(m["regret_ell_slog"].mean),
            100.0 * m["saturated_fraction"].mean,
            r.diverged,
            cmp.episodes,
            r.stats.solver_failures,
            r.stats.gain_failures,
        );
        if timing {
            let _ = write!(out, " {:.2} |", 1e6 * time_per_step(r, cmp));
        }
        out.push('\n');
    }
    out
}

/// `compare.md`: the notes, the table and what its columns mean.
pub fn compare_md(exp: &Experiment, cmp: &Comparison) -> String {
    let mut out = format!(
        "# {}: {} controllers, {} episodes × {} steps (seed {})\n\n",
        exp.name,
        cmp.controllers.len(),
        cmp.episodes,
        cmp.steps,
        exp.run.seed
    );
    for note in notes(exp, &cmp.assumption2) {
        let _ = writeln!(out, "> note: {note}\n");
    }
    out.push_str(&summary_table(cmp, false));
    out.push_str(
        "\nMeans over episodes. Regret R_T = Σ_{t<T} (c_t − c_t^oracle) with c = x'Q_lqr x + u'Ru, on the same noise; \
         regret in ℓ = Σ_{t<T} (ℓ_t − ℓ_t^oracle) with ℓ = Qσ(x) + u'Ru, reported as slog = sign·ln(1 + |·|). \
         slope: of ln mean ‖θ̂_t − θ*‖ against ln t for t ≥ T/10. saturated: steps whose nominal input hit the bound u_max − C. \
         diverged: episodes with |x_t| above the threshold. See docs/baselines.md.\n",
    );
    out
}

/// Writes `compare.csv`, the figures, `compare.md` and (last)
/// `compare.json` into `dir`; returns the paths.
pub fn write_compare(
    exp: &Experiment,
    settings: &CompareSettings,
    cmp: &Comparison,
    dir: &Path,
    figures: &dyn crate::figures::StudyFigures,
) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| SimError::io(dir, "cannot create the output directory", e))?;
    let mut files = Vec::new();
    let mut put = |name: &str, text: &str| -> Result<()> {
        let path = dir.join(name);
        write_atomic(&path, text.as_bytes())?;
        files.push(path);
        Ok(())
    };
    put("compare.csv", &compare_csv(cmp))?;
    for (name, svg) in figures.compare(exp, cmp, dir)? {
        put(name, &svg)?;
    }
    put("compare.md", &compare_md(exp, cmp))?;
    put("compare.json", &compare_json(exp, settings, cmp)?)?;
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_regret_beyond_f64_is_marked_with_its_sign_and_keeps_its_log() {
        let v = serde_json::to_value(LogRegret::of(SignedLog { sign: -1, ln_abs: 800.0 })).unwrap();
        assert_eq!(v["value"], "−∞ (overflow)");
        assert_eq!((v["ln_abs"].as_f64(), v["sign"].as_i64()), (Some(800.0), Some(-1)));
        let zero = serde_json::to_value(LogRegret::of(SignedLog::ZERO)).unwrap();
        assert_eq!(zero["value"].as_f64(), Some(0.0));
    }
}
