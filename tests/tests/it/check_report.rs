//! The numerical verification (lbmpc-bounds' items, with Algorithm 1's
//! episodes from lbmpc-studies) on the paper's example and on systems built
//! to violate or leave premises unmet.

use faer::Mat;
use lbmpc_bounds::{CheckReport, CheckSettings, Slya1Settings, TheoremInputs, Verdict};
use lbmpc_plant::{NoiseModel, mat_from_rows};
use lbmpc_sim::Experiment;
use lbmpc_studies::theorem::{run_checks, theorem_inputs};
use std::path::Path;

/// The paper's example, as the shipped configs/paper.toml states it (the
/// bounds crate's own tests build the same inputs literally and check them
/// against docs/spec.md §8).
fn paper_inputs() -> TheoremInputs {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/paper.toml");
    theorem_inputs(&Experiment::load(&file).unwrap())
}

fn mat(rows: &[&[f64]]) -> Mat<f64> {
    mat_from_rows("M", &rows.iter().map(|r| r.to_vec()).collect::<Vec<_>>()).unwrap()
}

/// Small counts: the test exercises every item and every scale regime
/// (unsaturated, saturated, σ beyond f64 at |x| = 1000).
fn small() -> CheckSettings {
    CheckSettings {
        samples: 4,
        scales: vec![0.01, 1.0, 10.0, 1000.0],
        bmsb_draws: 32,
        episodes: 2,
        c_pe: Some(0.5),
        p_pe: Some(0.25),
        x0: Some(vec![20.0, -20.0]),
        slya1: Slya1Settings { episodes: 1, steps: 200, points: 4, noise_draws: 16, c4: None, ew_samples: 2000 },
        ..CheckSettings::default()
    }
}

fn verdicts(r: &CheckReport) -> Vec<(&str, Verdict)> {
    r.items.iter().map(|i| (i.name.as_str(), i.verdict)).collect()
}

#[test]
fn paper_example_verdicts() {
    let r = run_checks(&paper_inputs(), &small()).unwrap();
    use Verdict::*;
    assert_eq!(
        verdicts(&r),
        vec![
            ("temp2", Holds),
            ("sandwich", Holds),
            ("decrease_db", Holds),
            ("decrease_mpc", Holds),
            ("lipschitz_db", NotApplicable),
            ("lipschitz_mpc", NotApplicable),
            ("bmsb", Holds),
            ("non_asymp_bound", Holds),
            ("slya1", NotApplicable),
        ],
        "{r:#?}"
    );
    let temp2 = r.item("temp2").unwrap();
    assert_eq!(temp2.samples, 16);
    let w = temp2.worst.as_ref().unwrap();
    assert!(w.value < 1.0 && w.value > 0.5, "{w:?}");
    // The decrease is far stronger than the lemma's: (Y(g)−Y)/(Qσ) ≤ −1 < −1 + γ²/(N−1).
    for name in ["decrease_db", "decrease_mpc"] {
        let w = r.item(name).unwrap().worst.clone().unwrap();
        assert!(w.value <= -1.0 + 1e-9 && w.bound.unwrap() > -0.7, "{name}: {w:?}");
    }
    let est = r.item("non_asymp_bound").unwrap();
    assert_eq!(est.samples, 2);
    assert!(est.premise.contains("from the settings"), "{}", est.premise);
}

#[test]
fn same_seed_same_report_other_seed_other_samples() {
    let s = CheckSettings { episodes: 1, steps: None, ..small() };
    let (a, b) = (run_checks(&paper_inputs(), &s).unwrap(), run_checks(&paper_inputs(), &s).unwrap());
    assert_eq!(a, b);
    let c = run_checks(&paper_inputs(), &CheckSettings { seed: 2, ..s }).unwrap();
    assert_ne!(a.item("temp2").unwrap().worst, c.item("temp2").unwrap().worst);
}

#[test]
fn json_has_the_contract_keys() {
    let r = run_checks(&paper_inputs(), &CheckSettings { episodes: 1, ..small() }).unwrap();
    let v = serde_json::to_value(&r).unwrap();
    let items = v["items"].as_array().unwrap();
    assert_eq!(items.len(), 9);
    for item in items {
        for key in ["name", "verdict", "worst", "samples", "label", "premise", "detail"] {
            assert!(item.get(key).is_some(), "{key} missing in {item}");
        }
    }
    assert_eq!(items[0]["verdict"], "holds");
    assert_eq!(items[4]["verdict"], "not_applicable");
    assert!(items[0]["worst"]["sample_seed"].is_u64());
}

#[test]
fn singular_a_kappa_refutes_the_global_deadbeat_lipschitz_lemma() {
    // A = diag(1, 0) (‖A‖ = 1), B = I: Assumption 2 holds, A^κ is singular.
    // x = t·e₂ has π_DB(x, θ*) = 0; Â = A + ε e₂e₂ᵀ gives −ε t e₂, which at
    // t = (u_max − C)/ε has norm u_max − C = 3: the ratio is exactly 3/ε.
    let inputs =
        TheoremInputs { a: mat(&[&[1.0, 0.0], &[0.0, 0.0]]), b: mat(&[&[1.0, 0.0], &[0.0, 1.0]]), ..paper_inputs() };
    let s = CheckSettings { perturbations: vec![1e-2, 1e-4, 1e-6], ..small() };
    let r = run_checks(&inputs, &s).unwrap();
    let item = r.item("lipschitz_db").unwrap();
    assert_eq!(item.verdict, Verdict::Violated, "{item:#?}");
    let w = item.worst.as_ref().unwrap();
    assert!((w.value - 3e6).abs() <= 1e-6 * 3e6, "{w:?}");
    assert!((w.state[1].abs() - 3e6).abs() <= 1e-6 * 3e6 && w.state[0].abs() < 1e-9, "{w:?}");
    let ratios: Vec<f64> = w.context["probe_ratios"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    for (ratio, eps) in ratios.iter().zip([1e-2, 1e-4, 1e-6]) {
        assert!((ratio * eps - 3.0).abs() < 1e-9, "{ratio} at {eps}");
    }
    // The other items are unaffected.
    assert_eq!(r.item("temp2").unwrap().verdict, Verdict::Holds);
    assert_eq!(r.item("decrease_db").unwrap().verdict, Verdict::Holds);
}

#[test]
fn short_horizon_makes_the_decrease_lemmas_not_applicable_but_reports_them() {
    // N = 2 < 1 + γ² ≈ 2.23.
    let inputs = TheoremInputs { horizon: 2, ..paper_inputs() };
    let r = run_checks(&inputs, &small()).unwrap();
    for name in ["decrease_db", "decrease_mpc"] {
        let item = r.item(name).unwrap();
        assert_eq!(item.verdict, Verdict::NotApplicable, "{item:#?}");
        assert!(item.premise.contains("(fails)"), "{}", item.premise);
        let w = item.worst.as_ref().unwrap();
        // −1 + γ²/(N−1) = γ² − 1 > 0: the bound is not even a decrease, but Y decreases anyway.
        assert!(w.bound.unwrap() > 0.0 && w.value < 0.0, "{w:?}");
    }
}

#[test]
fn an_unstable_a_violates_temp2_and_the_check_sees_it() {
    // ‖A‖ = 1.2 breaks Assumption 2 and with it eq. temp2 for large |x|:
    // the check must find ratios > 1 (so it can fail), and reports not_applicable.
    let k = 1.2 * std::f64::consts::FRAC_1_SQRT_2;
    let inputs = TheoremInputs { a: mat(&[&[k, k], &[-k, k]]), ..paper_inputs() };
    let s = CheckSettings { scales: vec![1.0, 30.0], ..small() };
    let r = run_checks(&inputs, &s).unwrap();
    let item = r.item("temp2").unwrap();
    assert_eq!(item.verdict, Verdict::NotApplicable);
    assert!(item.worst.as_ref().unwrap().value > 10.0, "{item:#?}");
    assert!(item.detail.contains(" 4 of 8 states violate"), "{}", item.detail);
}

#[test]
fn heavy_tailed_noise_leaves_the_estimation_items_without_premise() {
    let inputs = TheoremInputs { noise: NoiseModel::student_t(3.0, vec![1.0, 1.0]).unwrap(), ..paper_inputs() };
    let r = run_checks(&inputs, &CheckSettings { scales: vec![1.0], ..small() }).unwrap();
    assert_eq!(r.item("bmsb").unwrap().verdict, Verdict::NotApplicable);
    let est = r.item("non_asymp_bound").unwrap();
    assert_eq!(est.verdict, Verdict::NotApplicable);
    assert!(est.detail.contains("not sub-Gaussian"), "{}", est.detail);
}

#[test]
fn estimated_pe_constants_feed_the_estimation_item() {
    let s = CheckSettings { c_pe: None, p_pe: None, scales: vec![0.1, 10.0], episodes: 1, ..small() };
    let r = run_checks(&paper_inputs(), &s).unwrap();
    let bmsb = r.item("bmsb").unwrap();
    assert_eq!(bmsb.verdict, Verdict::Holds, "{bmsb:#?}");
    let ctx = &bmsb.worst.as_ref().unwrap().context;
    let (c_pe, p) = (ctx["c_pe"].as_f64().unwrap(), ctx["p_search_min"].as_f64().unwrap());
    assert!(c_pe > 0.0 && p > 0.0 && p < 1.0, "{ctx:?}");
    let est = r.item("non_asymp_bound").unwrap();
    assert!(est.premise.contains("both from item bmsb"), "{}", est.premise);
}

#[test]
fn bad_settings_are_named() {
    let base = small();
    let cases: Vec<(CheckSettings, &str)> = vec![
        (CheckSettings { samples: 0, ..base.clone() }, "samples = 0 is invalid: must be > 0"),
        (CheckSettings { scales: vec![], ..base.clone() }, "scales (length) = 0 is invalid: needs at least one value"),
        (
            CheckSettings { scales: vec![1.0, -1.0], ..base.clone() },
            "scales[1] = -1 is invalid: must be finite and > 0",
        ),
        (CheckSettings { delta: 1.0, ..base.clone() }, "delta = 1 is invalid: must be in (0, 1)"),
        (CheckSettings { c_pe: Some(0.0), ..base.clone() }, "c_pe = 0 is invalid: must be finite and > 0"),
        (CheckSettings { p_pe: Some(1.5), ..base.clone() }, "p_pe = 1.5 is invalid: must be in (0, 1] (a probability)"),
        (
            CheckSettings { c_pe: None, ..base.clone() },
            "p_pe = 0.25 is invalid: needs c_pe: p_PE is the probability for a given c_PE",
        ),
        (CheckSettings { bmsb_draws: 1, ..base.clone() }, "bmsb_draws = 1 is invalid: must be ≥ 2"),
        (CheckSettings { episodes: 0, ..base.clone() }, "episodes = 0 is invalid: must be ≥ 1"),
        (CheckSettings { x0: Some(vec![1.0]), ..base.clone() }, "x0 has length 1, expected 2"),
        (CheckSettings { a0: Some(vec![vec![1.0]]), ..base.clone() }, "a0 has shape 1×1, expected 2×2"),
        (
            CheckSettings { slya1: Slya1Settings { noise_draws: 1, ..base.slya1.clone() }, ..base.clone() },
            "slya1.noise_draws = 1 is invalid: must be ≥ 2",
        ),
        (
            CheckSettings { slya1: Slya1Settings { c4: Some(25.0), ..base.slya1.clone() }, ..base.clone() },
            "slya1.c4 = 25 is invalid: must be in (0, c3/2) = (0, 25): eq:rhodefinition is inconsistent otherwise",
        ),
    ];
    for (s, want) in cases {
        assert_eq!(run_checks(&paper_inputs(), &s).unwrap_err().to_string(), want);
    }
    let e = run_checks(&TheoremInputs { horizon: 1, ..paper_inputs() }, &base).unwrap_err();
    assert_eq!(e.to_string(), "horizon = 1 is invalid: the horizon N must be ≥ 2");
}

#[test]
fn settings_deserialize_with_defaults_and_reject_unknown_keys() {
    let s: CheckSettings = serde_json::from_str(r#"{"samples": 5, "c_pe": 0.3}"#).unwrap();
    assert_eq!((s.samples, s.c_pe, s.seed), (5, Some(0.3), 1));
    assert!(serde_json::from_str::<CheckSettings>(r#"{"sample": 5}"#).is_err());
}

/// x⁺ = 0.5x + u + w, w ~ N(0, 0.01²), tuned so that every computable
/// premise of Proposition `SLya1` holds (N = 35, u_max = 9, C = 0.05,
/// R = 1e-5, c_MPC = 2c₃ = 100, c_DB = 40).
fn scalar(horizon: usize) -> TheoremInputs {
    TheoremInputs {
        a: mat(&[&[0.5]]),
        b: mat(&[&[1.0]]),
        kappa: 1,
        u_max: 9.0,
        c: 0.05,
        q: 1.0,
        r: mat(&[&[1e-5]]),
        horizon,
        c_mpc: 100.0,
        c_db: 40.0,
        c3: 50.0,
        noise: NoiseModel::gaussian(vec![0.01]).unwrap(),
        xi: None,
    }
}

/// Item `slya1` of [`run_checks`] on `inputs`, the other items sampled
/// as little as they allow.
fn slya1(inputs: &TheoremInputs) -> lbmpc_bounds::CheckItem {
    let settings = CheckSettings {
        samples: 1,
        scales: vec![1.0],
        bmsb_draws: 2,
        episodes: 1,
        steps: Some(2),
        c_pe: Some(0.5),
        p_pe: Some(0.3),
        ..slya1_settings()
    };
    run_checks(inputs, &settings).unwrap().item("slya1").unwrap().clone()
}

fn slya1_settings() -> CheckSettings {
    CheckSettings {
        x0: Some(vec![5.0]),
        slya1: Slya1Settings { episodes: 2, steps: 300, points: 8, noise_draws: 200, c4: None, ew_samples: 20_000 },
        ..CheckSettings::default()
    }
}

#[test]
fn the_certified_scalar_system_holds_and_is_reproducible() {
    let inputs = scalar(35);
    let item = slya1(&inputs);
    assert_eq!(item.verdict, Verdict::Holds, "{item:#?}");
    assert_eq!(item.samples, 2 * 2 * 8);
    let again = slya1(&inputs);
    assert_eq!(format!("{item:?}"), format!("{again:?}"));
    assert!(item.detail.contains("at theta*: 0 of 16 points above the bound"), "{}", item.detail);
    assert!(item.detail.contains("not in the verdict"), "{}", item.detail);
    assert!(!item.detail.contains(">= 0.0000;"), "a history estimate is never θ*: {}", item.detail);
    let w = item.worst.unwrap();
    assert!(w.context.contains_key("estimation_error"), "{w:?}");
}

/// The integrator x⁺ = x + u + w from θ̂₀ = [1 0]: at τ = 0 the prior's
/// deadbeat law is zero, V cannot decrease, and the history point
/// exceeds the bound at ‖θ̂₀ − θ*‖₂ = 1 — reported, not in the verdict.
#[test]
fn the_prior_estimate_exceeds_the_bound_and_is_reported_not_judged() {
    let inputs = TheoremInputs { a: mat(&[&[1.0]]), ..scalar(35) };
    let item = slya1(&inputs);
    assert_eq!(item.verdict, Verdict::Holds, "{item:#?}");
    assert!(item.detail.contains("at theta*: 0 of 16 points above the bound"), "{}", item.detail);
    assert!(item.detail.contains("all at ||theta_hat - theta*||_2 >= 1.0000;"), "{}", item.detail);
    let w = item.worst.unwrap();
    assert_eq!(w.context["tau"], 0.0);
    assert_eq!(w.context["estimate"], "theta_hat");
    assert!(w.value > 0.0, "{w:?}");
}

/// N = 3: ineq:1 fails (ℓ₁ > 0). The drifts are still measured, but the
/// verdict must be `not_applicable`, never `holds`.
#[test]
fn a_broken_premise_is_not_applicable() {
    let inputs = scalar(3);
    let item = slya1(&inputs);
    assert_eq!(item.verdict, Verdict::NotApplicable, "{item:#?}");
    assert!(item.premise.contains("ineq:1") && item.premise.contains("(fails)"), "{}", item.premise);
    assert!(item.detail.contains("the premise fails"), "{}", item.detail);
    assert!(item.samples > 0 && item.worst.is_some());
}
