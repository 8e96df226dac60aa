//! The theorem commands: `lbmpc bounds` (the constants of docs/spec.md §6 for the
//! config's true θ*) and `lbmpc check` (the numerical verification of the
//! paper's lemmas), both from crate `lbmpc-bounds`; the closed-loop
//! episodes of the check's items `non_asymp_bound` and `slya1` run here,
//! through the one closed loop ([`Algorithm1Episodes`]).
//!
//! Inputs come from the validated [`Experiment`]: the true (A, B), κ, the
//! controller constants, the noise model, `[bounds]` (δ, ξ, c_PE, p_PE,
//! `ew_samples`, `samples`, `seed`), `[estimator]` (ψ, θ̂_0) and `run.x0`.
//! The check's episode e is `lbmpc run`'s episode e with `run.seed` = the
//! check's seed (both default to 1): the same controller, x_0, noise and
//! excitation streams.

mod episodes;

pub use episodes::{Algorithm1Episodes, controller_config};

use lbmpc_bounds::{BoundsError, CheckReport, CheckSettings, EwSettings, TheoremInputs, TheoremReport, Verdict};
use lbmpc_plant::{InputError, LinearPlant, mat_to_rows};

use lbmpc_sim::Experiment;
use lbmpc_sim::{Result, SimError};

/// The key path in a config of a quantity named by `lbmpc-bounds`.
fn key_of(name: &str) -> String {
    match name {
        "delta" | "xi" | "c_pe" | "p_pe" | "samples" | "seed" => format!("bounds.{name}"),
        "psi" => "estimator.psi".into(),
        "u_max" | "c" | "q" | "c_mpc" | "c_db" | "c3" | "horizon" | "kappa" => format!("controller.{name}"),
        "R" | "r" => "controller.r".into(),
        slya1 if slya1.starts_with("slya1.") => format!("bounds.{slya1}"),
        other => other.to_owned(),
    }
}

fn bounds_error(exp: &Experiment, e: BoundsError) -> SimError {
    match e {
        BoundsError::Input(InputError::Invalid { what, value, reason }) => {
            SimError::Config { file: exp.file.clone(), key: key_of(&what), value: Some(value.to_string()), reason }
        }
        other => {
            SimError::Config { file: exp.file.clone(), key: "bounds".into(), value: None, reason: other.to_string() }
        }
    }
}

/// The [`TheoremInputs`] of an experiment (true model, controller constants,
/// noise, `bounds.xi`).
pub fn theorem_inputs(exp: &Experiment) -> TheoremInputs {
    let c = &exp.controller;
    TheoremInputs {
        a: exp.plant.a().to_owned(),
        b: exp.plant.b().to_owned(),
        kappa: c.kappa,
        u_max: c.switch.u_max,
        c: c.switch.c,
        q: c.q,
        r: c.r.clone(),
        horizon: c.horizon,
        c_mpc: c.switch.c_mpc,
        c_db: c.switch.c_db,
        c3: c.switch.c3,
        noise: exp.noise.clone(),
        xi: exp.config.bounds.as_ref().and_then(|b| b.xi),
    }
}

/// Ē_w's Monte Carlo settings: `bounds.ew_samples` (default 100 000) and
/// `bounds.seed` (default 1).
pub fn ew_settings(exp: &Experiment) -> EwSettings {
    let b = exp.config.bounds.clone().unwrap_or_default();
    let default = EwSettings::default();
    EwSettings {
        samples: b.ew_samples.map_or(default.samples, |s| usize::try_from(s).unwrap_or(usize::MAX)),
        seed: b.seed.unwrap_or(default.seed),
    }
}

/// `lbmpc bounds`: every constant and condition of docs/spec.md §6.
pub fn bounds_report(exp: &Experiment) -> Result<TheoremReport> {
    lbmpc_bounds::theorem_report(&theorem_inputs(exp), &ew_settings(exp)).map_err(|e| bounds_error(exp, e))
}

/// The text of `lbmpc bounds --json`: `report` (of [`bounds_report`]) with
/// the premises of the config's (A, B, κ) under `premises`
/// ([`lbmpc_bounds::BoundsJson`]).
pub fn bounds_json(exp: &Experiment, report: &TheoremReport) -> Result<String> {
    let premises =
        lbmpc_bounds::premises(exp.plant.a(), exp.plant.b(), exp.controller.kappa).map_err(|e| bounds_error(exp, e))?;
    serde_json::to_string_pretty(&lbmpc_bounds::BoundsJson { report, premises })
        .map_err(|e| SimError::Render { path: "bounds.json".into(), message: e.to_string() })
}

/// The verification settings of an experiment; `samples`/`seed` override
/// `bounds.samples`/`bounds.seed`.
pub fn check_settings(exp: &Experiment, samples: Option<usize>, seed: Option<u64>) -> CheckSettings {
    let b = exp.config.bounds.clone().unwrap_or_default();
    let d = CheckSettings::default();
    CheckSettings {
        samples: samples.or(b.samples.map(|s| usize::try_from(s).unwrap_or(usize::MAX))).unwrap_or(d.samples),
        seed: seed.or(b.seed).unwrap_or(d.seed),
        c_pe: b.c_pe,
        p_pe: b.p_pe,
        delta: b.delta.unwrap_or(d.delta),
        psi: exp.controller.rls.psi,
        a0: Some(mat_to_rows(exp.controller.a0.as_ref())),
        b0: Some(mat_to_rows(exp.controller.b0.as_ref())),
        x0: Some(exp.run.x0.clone()),
        slya1: b.slya1.unwrap_or_default(),
        ..d
    }
}

/// The closed-loop episodes of `lbmpc check` for `exp`: `exp`'s plant,
/// noise, x_0 and controller (those of `lbmpc run`), base seed
/// `settings.seed`.
pub fn check_episodes<'a>(exp: &'a Experiment, settings: &CheckSettings) -> Algorithm1Episodes<'a> {
    Algorithm1Episodes::new(&exp.plant, &exp.noise, &exp.run.x0, settings.seed, exp.controller.clone())
}

/// `lbmpc check`: the numerical verification, one item per lemma.
pub fn check_report(exp: &Experiment, samples: Option<usize>, seed: Option<u64>) -> Result<CheckReport> {
    if samples == Some(0) {
        return Err(SimError::Usage { option: "--samples".into(), reason: "must be ≥ 1".into() });
    }
    let settings = check_settings(exp, samples, seed);
    let mut episodes = check_episodes(exp, &settings);
    lbmpc_bounds::run_checks(&theorem_inputs(exp), &settings, &mut episodes).map_err(|e| bounds_error(exp, e))
}

/// [`lbmpc_bounds::run_checks`] with Algorithm 1 of [`controller_config`]
/// in the closed loop (episode e with the streams of `settings.seed` and e).
///
/// # Errors
/// As [`lbmpc_bounds::run_checks`].
///
/// # Example
/// ```
/// use lbmpc_bounds::{CheckSettings, TheoremInputs, Verdict};
/// use lbmpc_plant::{NoiseModel, mat_from_rows};
/// let c = std::f64::consts::FRAC_1_SQRT_2;
/// let inputs = TheoremInputs {
///     a: mat_from_rows("A", &[vec![c, c], vec![-c, c]]).unwrap(),
///     b: mat_from_rows("B", &[vec![1.0, 0.2], vec![-0.3, 1.0]]).unwrap(),
///     kappa: 1, u_max: 6.0, c: 3.0, q: 1.0,
///     r: faer::Mat::from_fn(2, 2, |i, j| if i == j { 0.1 } else { 0.0 }),
///     horizon: 5, c_mpc: 200.0, c_db: 100.0, c3: 50.0,
///     noise: NoiseModel::gaussian(vec![1.0, 1.0]).unwrap(), xi: None,
/// };
/// let settings = CheckSettings {
///     samples: 2, scales: vec![0.1, 10.0], bmsb_draws: 16, episodes: 1, steps: Some(50),
///     c_pe: Some(0.5), p_pe: Some(0.3), ..CheckSettings::default()
/// };
/// let report = lbmpc_studies::theorem::run_checks(&inputs, &settings).unwrap();
/// assert_eq!(report.items.len(), 9);
/// assert!(report.item("slya1").unwrap().samples > 0); // points of the closed-loop episodes
/// ```
pub fn run_checks(inputs: &TheoremInputs, settings: &CheckSettings) -> lbmpc_bounds::Result<CheckReport> {
    let plant = LinearPlant::new(inputs.a.clone(), inputs.b.clone())?;
    let x0 = settings.x0.clone().unwrap_or_else(|| vec![0.0; inputs.n()]);
    let config = controller_config(inputs, settings)?;
    let mut episodes = Algorithm1Episodes::new(&plant, &inputs.noise, &x0, settings.seed, config);
    lbmpc_bounds::run_checks(inputs, settings, &mut episodes)
}

fn yes(b: bool) -> &'static str {
    if b { "holds" } else { "does not hold" }
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(|| "—".to_owned(), |v| format!("{v:.6}"))
}

/// A readable table of a [`TheoremReport`].
pub fn bounds_table(r: &TheoremReport) -> String {
    let mut s = String::new();
    let mut row = |name: &str, value: String| s.push_str(&format!("{name:<38} {value}\n"));
    row("σ_min(R*)", format!("{:.6}", r.sigma_min));
    row("‖R*^† A^κ‖₂", format!("{:.6}", r.gain_norm));
    row("λ_max(R)", format!("{:.6}", r.lambda_max_r));
    row("L", format!("{:.6}", r.l));
    row("p", format!("{:.7}", r.p));
    row("γ", format!("{:.6}", r.gamma));
    row("m₂²", format!("{:.6}", r.m2_sq));
    row("q₂", format!("{:.5}", r.q2));
    row("q₃^min, q₃^max", format!("{:.6}, {:.6}", r.q3_min, r.q3_max));
    row(
        "horizon N > 1 + γ²",
        format!(
            "{} (N_min = {})",
            yes(r.horizon_lemma.holds),
            r.horizon_lemma.n_min.map_or("—".into(), |n| n.to_string())
        ),
    );
    row("condition_ISS (as stated)", format!("LHS = {:+.4}: {}", r.condition_iss.lhs, yes(r.condition_iss.holds)));
    let e = &r.condition_iss_with_ew;
    row(
        "condition_ISS with Ē_w",
        format!(
            "Ē_w = {} ± {} ({} samples, seed {}), LHS = {}: {}",
            opt(e.ew_bar),
            opt(e.ew_bar_stderr),
            e.ew_samples,
            e.ew_seed,
            opt(e.lhs),
            yes(e.holds)
        ),
    );
    let c = &r.corollary;
    row(
        "corollary",
        format!(
            "ξ = {} (ξ_max = {:.4e}): u_max ≥ {} [{}], λ_max(R) ≤ {} [{}], N ≥ {} [{}], c_MPC = 2c₃ [{}]: {}",
            c.xi.map_or("—".into(), |x| format!("{x:.4e}")),
            c.xi_max,
            opt(c.u_max_min),
            if c.u_max_ok { "ok" } else { "no" },
            c.lambda_max_r_max.map_or("—".into(), |x| format!("{x:.4e}")),
            if c.lambda_max_r_ok { "ok" } else { "no" },
            c.horizon_min.map_or("—".into(), |n| n.to_string()),
            if c.horizon_ok { "ok" } else { "no" },
            if c.c_mpc_is_2c3 { "ok" } else { "no" },
            yes(c.holds)
        ),
    );
    let a = &r.assumptions;
    row(
        "Assumption 2",
        format!("‖A‖₂ = {:.6}, κ = {}, σ_min(R_κ) = {:.6}: {}", a.a_norm, a.kappa, a.sigma_min, yes(a.holds)),
    );
    row("c_MPC − c₃ ≥ c_DB", yes(r.thresholds_ok).to_owned());
    s
}

/// A readable table of a [`CheckReport`].
pub fn check_table(r: &CheckReport) -> String {
    let mut s = format!("seed {}, round-off allowance {:e} (relative)\n", r.seed, r.round_off_rtol);
    for item in &r.items {
        let verdict = match item.verdict {
            Verdict::Holds => "holds",
            Verdict::Violated => "VIOLATED",
            Verdict::NotApplicable => "not applicable",
        };
        let worst = item.worst.as_ref().map_or_else(String::new, |w| {
            format!(
                "worst {} = {:.6e}{} (sample {}, seed {})",
                w.quantity,
                w.value,
                w.bound.map_or_else(String::new, |b| format!(" vs bound {b:.6e}")),
                w.sample,
                w.sample_seed
            )
        });
        s.push_str(&format!("{:<18} {:<15} {:>7} samples  {worst}\n", item.name, verdict, item.samples));
    }
    s
}
