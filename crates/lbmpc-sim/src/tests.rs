//! Loader tests: the shipped configs, defaults, and one-line errors naming
//! the file, the key path and the reason for every kind of bad input.

use std::path::{Path, PathBuf};

use crate::config::NoiseConfig;
use crate::load::parse_config;
use crate::{Experiment, Kappa, SimError};

const PAPER_SYSTEM: &str = r#"
[system]
a = [[0.7071067811865476, 0.7071067811865475], [-0.7071067811865475, 0.7071067811865476]]
b = [[1.0, 0.2], [-0.3, 1.0]]
"#;

fn configs_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

fn load_text(text: &str) -> crate::Result<Experiment> {
    let file = Path::new("configs/bad.toml");
    Experiment::from_config(parse_config(text, file)?, file)
}

/// The error message of a config that must be rejected; checks it is one
/// line that starts with the file name.
fn error_of(text: &str) -> String {
    let msg = match load_text(text) {
        Ok(_) => panic!("accepted a bad config:\n{text}"),
        Err(e) => e.to_string(),
    };
    assert!(!msg.contains('\n'), "not one line: {msg}");
    assert!(msg.starts_with("configs/bad.toml: "), "no file name: {msg}");
    msg
}

/// `PAPER_SYSTEM` plus `extra` (whole tables).
fn with(extra: &str) -> String {
    format!("{PAPER_SYSTEM}\n{extra}")
}

#[test]
fn every_shipped_config_loads() {
    let mut names = Vec::new();
    for entry in std::fs::read_dir(configs_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let exp = Experiment::load(&path).unwrap_or_else(|e| panic!("{e}"));
            names.push(exp.name);
        }
    }
    names.sort();
    for expected in ["heavy_tail", "integrator", "paper", "rotation3"] {
        assert!(names.iter().any(|n| n == expected), "{expected} missing from {names:?}");
    }
}

#[test]
fn the_paper_config_is_the_papers_experiment() {
    let exp = Experiment::load(&configs_dir().join("paper.toml")).unwrap();
    let c = &exp.controller;
    assert_eq!((exp.name.as_str(), exp.n(), exp.m()), ("paper", 2, 2));
    assert_eq!((c.switch.u_max, c.switch.c, c.q, c.horizon, c.kappa), (6.0, 3.0, 1.0, 5, 1));
    assert_eq!((c.switch.c_mpc, c.switch.c_db, c.switch.c3, c.rls.psi), (200.0, 100.0, 50.0, 0.1));
    assert_eq!((c.r[(0, 0)], c.r[(1, 1)], c.r[(0, 1)]), (0.1, 0.1, 0.0));
    assert_eq!((c.a0[(0, 0)], c.a0[(0, 1)], c.b0[(1, 1)]), (1.0, 0.0, 0.0));
    assert_eq!((exp.run.steps, exp.run.episodes, exp.run.seed), (8000, 20, 1));
    assert_eq!(exp.run.x0, vec![20.0, -20.0]);
    assert_eq!(exp.noise, lbmpc_plant::NoiseModel::gaussian(vec![1.0, 1.0]).unwrap());
    assert_eq!(exp.config.bounds.as_ref().and_then(|b| b.delta), Some(0.05));
    assert!(exp.estimate.is_none());
}

#[test]
fn rotation3_satisfies_assumption_2_with_kappa_3() {
    let exp = Experiment::load(&configs_dir().join("rotation3.toml")).unwrap();
    assert_eq!(exp.config.controller.kappa, Kappa::Auto);
    assert_eq!((exp.n(), exp.m(), exp.controller.kappa), (3, 1, 3));
    assert_eq!(exp.controller.r.nrows(), 3);
    let report = lbmpc_plant::assumption2(exp.plant.a(), exp.plant.b(), 3).unwrap();
    assert!(report.holds, "{report:?}");
    assert!((report.a_norm - 1.0).abs() < 1e-12 && (report.sigma_min - 1.0).abs() < 1e-12, "{report:?}");
}

#[test]
fn heavy_tail_uses_student_t_noise_on_the_paper_system() {
    let heavy = Experiment::load(&configs_dir().join("heavy_tail.toml")).unwrap();
    let paper = Experiment::load(&configs_dir().join("paper.toml")).unwrap();
    assert!(matches!(heavy.config.noise, NoiseConfig::StudentT { dof: 3.0, .. }));
    assert_eq!(heavy.plant, paper.plant);
    assert_eq!(format!("{:?}", heavy.controller), format!("{:?}", paper.controller));
}

#[test]
fn defaults_fill_everything_but_the_system() {
    let file = Path::new("some/dir/minimal.toml");
    let exp = Experiment::from_config(parse_config(PAPER_SYSTEM, file).unwrap(), file).unwrap();
    assert_eq!(exp.name, "minimal");
    assert_eq!(exp.controller.kappa, 1); // "auto" → reachability index 1
    assert_eq!((exp.controller.a0[(0, 0)], exp.controller.a0[(1, 0)]), (1.0, 0.0));
    assert_eq!(exp.controller.b0[(0, 0)], 0.0);
    assert_eq!(exp.run.x0, vec![0.0, 0.0]);
    assert_eq!(exp.noise, lbmpc_plant::NoiseModel::gaussian(vec![1.0, 1.0]).unwrap());
    assert_eq!(exp.controller.rls, lbmpc_rls::RlsSettings::default());
}

#[test]
fn r_and_noise_accept_scalar_vector_and_matrix_forms() {
    let diag = load_text(&with("[controller]\nr = [0.1, 0.2]\n[noise]\nkind = \"uniform\"\nhalf_width = [1.0, 2.0]"));
    let c = diag.unwrap().controller;
    assert_eq!((c.r[(0, 0)], c.r[(1, 1)], c.r[(1, 0)]), (0.1, 0.2, 0.0));
    let full =
        load_text(&with("[controller]\nr = [[0.2, 0.05], [0.05, 0.3]]\n[noise]\nkind = \"rademacher\"\nscale = 0.5"));
    let exp = full.unwrap();
    assert_eq!((exp.controller.r[(0, 1)], exp.controller.r[(1, 1)]), (0.05, 0.3));
    assert_eq!(exp.noise, lbmpc_plant::NoiseModel::rademacher(vec![0.5, 0.5]).unwrap());
    let kappa2 = load_text(&with("[controller]\nkappa = 2\nr = [1.0, 2.0, 3.0, 4.0]")).unwrap();
    assert_eq!((kappa2.controller.kappa, kappa2.controller.r.nrows(), kappa2.controller.r[(3, 3)]), (2, 4, 4.0));
}

#[test]
fn estimate_bounds_and_sweep_tables_are_kept() {
    let exp = load_text(&with(
        "[estimate]\na = [[1.0, 0.0], [0.0, 1.0]]\nb = [[0.5, 0.0], [0.0, 0.5]]\n\
         [bounds]\ndelta = 0.1\nxi = 0.01\nc_pe = 0.5\np_pe = 0.3\new_samples = 1000\nsamples = 50\nseed = 4\n\
         [sweep]\n\"controller.c\" = [1.0, 2.0]\n\"run.seed\" = [1, 2, 3]",
    ))
    .unwrap();
    let (a, b) = exp.estimate.as_ref().unwrap();
    assert_eq!((a[(0, 0)], b[(1, 1)]), (1.0, 0.5));
    let bounds = exp.config.bounds.as_ref().unwrap();
    assert_eq!((bounds.xi, bounds.ew_samples, bounds.seed), (Some(0.01), Some(1000), Some(4)));
    assert_eq!(exp.config.sweep.as_ref().unwrap()["run.seed"].len(), 3);
}

#[test]
fn config_errors_name_the_file_the_key_and_the_reason() {
    // (config, fragments the one-line message must contain)
    let cases: Vec<(String, Vec<&str>)> = vec![
        // unknown keys, at every level
        (with("[controller]\ngain = 3"), vec!["controller.gain", "unknown key"]),
        (format!("seed = 3\n{PAPER_SYSTEM}"), vec!["bad.toml: seed: unknown key"]),
        (with("[noise]\nkind = \"gaussian\"\nsigma = 1.0"), vec!["noise.sigma", "unknown key"]),
        (with("[runs]\nsteps = 3"), vec!["runs", "unknown key"]),
        (with("[bounds]\ndelt = 0.1"), vec!["bounds.delt", "unknown key"]),
        // wrong matrix shapes
        (
            "[system]\na = [[1.0, 0.0], [0.0, 1.0]]\nb = [[1.0], [0.0], [2.0]]".to_owned(),
            vec!["system.b", "3×1", "n = 2"],
        ),
        ("[system]\na = [[1.0, 0.0]]\nb = [[1.0]]".to_owned(), vec!["system.a", "square"]),
        ("[system]\na = [[1.0, 0.0], [0.0]]\nb = [[1.0], [1.0]]".to_owned(), vec!["system.a", "row 1 has 1 entries"]),
        (
            with("[controller]\nr = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]"),
            vec!["controller.r", "3×3, expected 2×2"],
        ),
        (with("[controller]\nr = [0.1, 0.1, 0.1]"), vec!["controller.r", "expected κm = 2"]),
        (with("[controller]\nr = [[1.0, 2.0], [2.0, 1.0]]"), vec!["controller.r", "positive definite"]),
        (with("[estimator]\na0 = [[1.0]]"), vec!["estimator.a0", "expected 2×2"]),
        (with("[estimate]\na = [[1.0, 0.0], [0.0, 1.0]]\nb = [[1.0, 0.0]]"), vec!["estimate.b", "expected 2×2"]),
        (with("[run]\nx0 = [1.0]"), vec!["run.x0", "has 1 entries, expected 2"]),
        (with("[noise]\nkind = \"gaussian\"\nstd = [1.0, 1.0, 1.0]"), vec!["noise.std", "expected 2"]),
        // non-finite numbers
        (with("[controller]\nq = nan"), vec!["controller.q = NaN", "finite"]),
        (
            "[system]\na = [[1.0, inf], [0.0, 1.0]]\nb = [[1.0], [1.0]]".to_owned(),
            vec!["system.a[0][1] = inf", "finite"],
        ),
        (with("[run]\nx0 = [1.0, -inf]"), vec!["run.x0[1] = -inf", "finite"]),
        (with("[controller]\nu_max = inf"), vec!["controller.u_max = inf", "finite"]),
        // violated constraints
        (with("[controller]\nc = 7"), vec!["configs/bad.toml: controller.c = 7: must satisfy 0 < C < u_max = 6"]),
        (with("[controller]\nc = 6"), vec!["controller.c = 6", "0 < C < u_max"]),
        (with("[controller]\nc = 0"), vec!["controller.c = 0"]),
        (with("[controller]\nc_db = 160"), vec!["controller.c_db = 160", "c_MPC − c₃ ≥ c_DB", "150"]),
        (with("[controller]\nhorizon = 1"), vec!["controller.horizon = 1", "must be in 2..=1000"]),
        (with("[controller]\nhorizon = 100000000"), vec!["controller.horizon = 100000000", "must be in 2..=1000"]),
        (with("[run]\nepisodes = 0"), vec!["run.episodes = 0", "must be in 1..=100000000"]),
        (with("[run]\nepisodes = 1000000000"), vec!["run.episodes = 1000000000", "must be in 1..=100000000"]),
        (with("[run]\nsteps = -5"), vec!["run.steps = -5", "must be in 1..=1000000000"]),
        (with("[controller]\nkappa = 0"), vec!["controller.kappa = 0", "must be in 1..=64"]),
        (with("[controller]\nkappa = 1000000"), vec!["controller.kappa = 1000000", "must be in 1..=64"]),
        (
            "[system]\na = [[1.0, 0.0], [0.0, 1.0]]\nb = [[1.0], [0.0]]\n[controller]\nkappa = 2".to_owned(),
            vec!["controller.kappa = 2", "not controllable"],
        ),
        (
            "[system]\na = [[1.0, 0.1], [0.0, 1.0]]\nb = [[0.0], [1.0]]\n[controller]\nkappa = 1".to_owned(),
            vec!["controller.kappa = 1", "needs κ ≥ 2"],
        ),
        (
            with("[run]\ndivergence_threshold = 0.5\nx0 = [1.0, 0.0]"),
            vec!["run.divergence_threshold = 0.5", "> |x₀| = 1"],
        ),
        (with("[bounds]\nsamples = 1000000000"), vec!["bounds.samples = 1000000000", "must be in 1..=100000000"]),
        (with("[controller]\nkappa = \"fast\""), vec!["controller.kappa", "\"auto\""]),
        (
            "[system]\na = [[1.0, 0.0], [0.0, 1.0]]\nb = [[1.0], [0.0]]".to_owned(),
            vec!["controller.kappa = \"auto\"", "not controllable"],
        ),
        (with("[estimator]\npsi = 0"), vec!["estimator.psi = 0", "> 0"]),
        (with("[noise]\nkind = \"student_t\"\ndof = -1"), vec!["noise.dof = -1", "> 0"]),
        (with("[noise]\nkind = \"gaussian\"\nstd = [1.0, -2.0]"), vec!["noise.std[1] = -2", "≥ 0"]),
        (with("[noise]\nkind = \"laplace\""), vec!["noise", "laplace"]),
        (with("[bounds]\ndelta = 1.5"), vec!["bounds.delta = 1.5", "0 < δ < 1"]),
        (with("[controller.fast]\nmax_iter = 0"), vec!["controller.fast.max_iter = 0", "≥ 1"]),
        (with("[controller.fast]\nstep_tol = -1e-3"), vec!["controller.fast.step_tol = -0.001", "> 0"]),
        (with("[controller.clarabel]\ntolerance = 0"), vec!["controller.clarabel.tolerance = 0", "> 0"]),
        (with("[controller.fast]\nmax_iterations = 5"), vec!["controller.fast.max_iterations", "unknown"]),
        (format!("name = \"a/b\"\n{PAPER_SYSTEM}"), vec!["name = \"a/b\""]),
        // types, missing tables, syntax
        (with("[controller]\nc = \"three\""), vec!["controller.c", "invalid type"]),
        (with("[controller]\nsolver = \"gurobi\""), vec!["controller.solver", "gurobi"]),
        (with("[controller]\nr = \"big\""), vec!["controller.r", "an array of rows"]),
        ("[run]\nsteps = 3".to_owned(), vec!["system", "required key is missing"]),
        ("[system\na = 1".to_owned(), vec!["line 1, column"]),
    ];
    let mut failures = Vec::new();
    for (text, fragments) in cases {
        let msg = error_of(&text);
        failures.extend(fragments.iter().filter(|f| !msg.contains(**f)).map(|f| format!("{msg:?} lacks {f:?}")));
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn a_missing_file_is_named() {
    let err = Experiment::load(Path::new("configs/does_not_exist.toml")).unwrap_err();
    assert!(matches!(err, SimError::Io { .. }));
    let msg = err.to_string();
    assert!(msg.starts_with("configs/does_not_exist.toml: cannot read the config:"), "{msg}");
    assert!(!msg.contains('\n'));
}

#[test]
fn overrides_replace_run_settings_and_reject_zero() {
    let mut exp = load_text(PAPER_SYSTEM).unwrap();
    exp.apply(&crate::Overrides { episodes: Some(3), steps: Some(10), seed: Some(9) }).unwrap();
    assert_eq!((exp.run.episodes, exp.run.steps, exp.run.seed), (3, 10, 9));
    assert_eq!((exp.config.run.episodes, exp.config.run.steps, exp.config.run.seed), (3, 10, 9));
    let err = exp.apply(&crate::Overrides { episodes: Some(0), ..Default::default() }).unwrap_err();
    assert_eq!(err.to_string(), "--episodes: 0: must be in 1..=100000000");
}

#[test]
fn solver_settings_reach_the_controller_from_toml() {
    let text = with(
        "[controller]\nsolver = \"clarabel\"\n[controller.fast]\nmax_iter = 7\nwarm_start = false\n\
         [controller.clarabel]\ntolerance = 1e-9\nmax_iter = 50",
    );
    let exp = load_text(&text).unwrap();
    let s = exp.controller.solver;
    assert_eq!(s.kind, lbmpc_mpc::SolverKind::Clarabel);
    assert_eq!((s.fast.max_iter, s.fast.warm_start, s.fast.step_tol), (7, false, 1e-11));
    assert_eq!((s.clarabel.tolerance, s.clarabel.max_iter, s.clarabel.retry_tolerance), (1e-9, 50, 1e-8));
}
