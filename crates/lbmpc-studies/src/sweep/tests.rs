//! Sweep tests through the library: the shipped sweep configs, bad input
//! rejected before any run, and the same seed for every combination. The
//! `lbmpc sweep` / `lbmpc merge` processes are tested in `tests/sweep.rs`.

use std::path::{Path, PathBuf};

use crate::sweep::verdict::theorem;
use crate::sweep::{Completion, SweepGrid, SweepOptions, run_sweep};
use lbmpc_sim::Overrides;
use lbmpc_sim::load::parse_table;

fn sweeps_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/sweeps")
}

/// The paper's system, a short run, and `sweep` (a `[sweep]` table body).
fn tiny(sweep: &str) -> String {
    format!(
        "[system]\na = [[0.7071067811865476, 0.7071067811865475], [-0.7071067811865475, 0.7071067811865476]]\n\
         b = [[1.0, 0.2], [-0.3, 1.0]]\n[run]\nsteps = 40\nepisodes = 2\nx0 = [5.0, -5.0]\n\
         [bounds]\new_samples = 500\n[sweep]\n{sweep}\n"
    )
}

fn grid(text: &str) -> SweepGrid {
    let file = Path::new("configs/sweeps/x.toml");
    SweepGrid::from_table(parse_table(text, file).unwrap(), file).unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lbmpc-sweep-unit-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn every_shipped_sweep_config_validates_in_every_combination() {
    let mut names = Vec::new();
    for entry in std::fs::read_dir(sweeps_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let grid = SweepGrid::load(&path).unwrap_or_else(|e| panic!("{e}"));
            assert!(grid.combinations() >= 4, "{}", path.display());
            for i in 0..grid.combinations() {
                grid.experiment(i, &Overrides::default()).unwrap_or_else(|e| panic!("{e}"));
            }
            names.push(grid.name());
        }
    }
    names.sort();
    assert_eq!(
        names,
        [
            "certification_cost_certified_tuning",
            "certification_cost_paper_tuning",
            "paper_corollary",
            "paper_horizon_excitation",
            "theorem_region_heavy_tail",
            "theorem_region_horizon",
            "theorem_region_noise",
            "theorem_region_paper_tuning",
            "theorem_region_tuning",
        ]
    );
}

/// The premise of the corollary holds exactly in the corner of the grid
/// that the config's comments promise (r ≤ 3e-5 and u_max ≥ 8.5), and
/// condition_ISS holds wherever the corollary does.
#[test]
fn the_corollary_sweep_straddles_the_sufficient_region() {
    let grid = SweepGrid::load(&sweeps_dir().join("paper_corollary.toml")).unwrap();
    let mut holds = Vec::new();
    for i in 0..grid.combinations() {
        let exp = grid.experiment(i, &Overrides::default()).unwrap();
        let report = theorem(&exp).unwrap();
        assert_eq!(report.corollary.horizon_min, Some(18), "N ≥ 18 at ξ = ξ_max/2");
        assert!(report.corollary.c_mpc_is_2c3 && report.corollary.horizon_ok);
        if report.corollary.holds {
            assert!(report.condition_iss.holds, "{}", grid.assignment_text(i));
            holds.push(grid.assignment_text(i));
        }
    }
    assert_eq!(
        holds,
        [
            "controller.r = 0.00001, controller.u_max = 8.5",
            "controller.r = 0.00001, controller.u_max = 10.0",
            "controller.r = 0.00003, controller.u_max = 8.5",
            "controller.r = 0.00003, controller.u_max = 10.0",
        ]
    );
}

#[test]
fn bad_input_names_the_path_and_the_combination() {
    let cases = [
        // unknown parameter path
        (
            "\"controller.gain\" = [1, 2]",
            "configs/sweeps/x.toml: sweep combination 0 (controller.gain = 1): controller.gain: unknown key",
        ),
        (
            "\"contoller.c\" = [1.0]",
            "configs/sweeps/x.toml: sweep combination 0 (contoller.c = 1.0): contoller: unknown key",
        ),
        // a value of the wrong type
        (
            "\"controller.horizon\" = [2, \"five\"]",
            "sweep combination 1 (controller.horizon = \"five\"): controller.horizon: invalid type: string \"five\"",
        ),
        ("\"controller.c\" = [true]", "sweep combination 0 (controller.c = true): controller.c: invalid type"),
        // a combination that violates a constraint (the module docs' example)
        (
            "\"controller.c\" = [1.0, 3.0, 5.0, 7]",
            "configs/sweeps/x.toml: sweep combination 3 (controller.c = 7): controller.c = 7: \
             must satisfy 0 < C < u_max = 6",
        ),
        (
            "\"controller.c\" = [1.0, 5.0]\n\"controller.u_max\" = [6.0, 4.0]",
            "sweep combination 3 (controller.c = 5.0, controller.u_max = 4.0): controller.c = 5: \
             must satisfy 0 < C < u_max = 4",
        ),
        ("\"run.x0\" = [[1.0, 2.0, 3.0]]", "sweep combination 0 (run.x0 = [1.0, 2.0, 3.0]): run.x0: has 3 entries"),
        (
            "\"run.steps.max\" = [1]",
            "(run.steps.max = 1): run.steps.max: cannot be overridden: `run.steps` is not a table",
        ),
        // theorem inputs rejected by lbmpc-bounds
        ("\"bounds.xi\" = [0.1]", "sweep combination 0 (bounds.xi = 0.1): theorem constants: xi = 0.1 is invalid"),
    ];
    for (sweep, expected) in cases {
        let g = grid(&tiny(sweep));
        let dir = scratch("bad");
        let err = run_sweep(&g, &dir, &SweepOptions::default(), &crate::NoFigures).unwrap_err().to_string();
        assert!(err.contains(expected), "{sweep}:\n  {err}\nlacks\n  {expected}");
        assert!(!err.contains('\n'), "{err}");
        assert!(!dir.exists(), "{sweep}: the output directory was created before validation failed");
    }
}

#[test]
fn every_combination_runs_with_the_same_seed() {
    // Two combinations with the same effective config give the same row
    // apart from the index: the seed does not depend on the index.
    let g = grid(&tiny("\"controller.q\" = [1.0, 1, 2.0]"));
    let dir = scratch("seed");
    let run = run_sweep(&g, &dir, &SweepOptions { threads: Some(2), ..Default::default() }, &crate::NoFigures).unwrap();
    assert!(matches!(run.completion, Completion::Complete { .. }), "{:?}", run.completion);
    let csv = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    let tail = |row: &str| row.split_once(',').unwrap().1.split_once(',').unwrap().1.to_owned();
    assert_eq!(rows.len(), 3);
    assert_eq!(tail(rows[0]), tail(rows[1]));
    assert_ne!(tail(rows[0]), tail(rows[2]), "q = 2 changes the closed loop");
    for i in 0..3 {
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join(format!("runs/{i}/summary.json"))).unwrap())
                .unwrap();
        assert_eq!(summary["experiment"]["seed"], 1);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
