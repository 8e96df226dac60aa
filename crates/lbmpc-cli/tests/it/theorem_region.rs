//! Where the theorem applies (docs/theorem/where-it-applies.md): the certified configs pass every
//! premise, the region map's boundaries are reproducible with the verdicts
//! on both sides as stated, and the tube measurement is sane.

use std::path::{Path, PathBuf};

use lbmpc_sim::Experiment;
use lbmpc_sim::load::parse_table;
use lbmpc_studies::sweep::{
    BoundaryOptions, Premise, PremiseRow, SweepGrid, boundaries, premises_at, region_csv, region_rows,
};
use lbmpc_studies::tube::{TubeOptions, measure_tube};

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(path)
}

#[test]
fn the_certified_configs_pass_every_premise() {
    for name in ["configs/certified_paper.toml", "configs/certified_rotation3.toml"] {
        let exp = Experiment::load(&repo(name)).unwrap();
        let row = PremiseRow::of(&exp).unwrap();
        for p in Premise::EVERY {
            assert!(row.get(p), "{name}: {} fails: {row:?}", p.name());
        }
        let r = lbmpc_studies::theorem::bounds_report(&exp).unwrap();
        assert!(r.assumptions.holds && r.thresholds_ok && r.horizon_lemma.holds && r.condition_iss.holds);
        assert!(r.condition_iss_with_ew.holds && r.condition_iss_with_ew.lhs.unwrap() < -0.2, "{r:?}");
        assert!(r.corollary.holds, "{:?}", r.corollary);
    }
    // κ = 3 really is κ = 3.
    let exp = Experiment::load(&repo("configs/certified_rotation3.toml")).unwrap();
    assert_eq!(exp.controller.kappa, 3);
    // And the paper's own config passes none of the noise-dependent ones.
    let paper = PremiseRow::of(&Experiment::load(&repo("configs/paper.toml")).unwrap()).unwrap();
    assert!(!paper.get(Premise::ConditionIss) && !paper.get(Premise::ConditionIssWithEw) && !paper.get(Premise::All));
}

const BASE: &str = r#"
[system]
a = [[0.7071067811865476, 0.7071067811865475], [-0.7071067811865475, 0.7071067811865476]]
b = [[1.0, 0.2], [-0.3, 1.0]]
[noise]
kind = "gaussian"
std = 0.01
[controller]
u_max = 9.0
c = 0.05
r = 1e-5
horizon = 35
c_mpc = 100.0
c_db = 40.0
c3 = 50.0
[bounds]
ew_samples = 5000
"#;

fn grid(sweep: &str) -> SweepGrid {
    let file = Path::new("region.toml");
    SweepGrid::from_table(parse_table(&format!("{BASE}\n[sweep]\n{sweep}"), file).unwrap(), file).unwrap()
}

/// Re-evaluates both ends of every boundary: the verdicts are the stated
/// ones and differ, and the bracket is as narrow as asked.
fn check_both_sides(g: &SweepGrid, bs: &[lbmpc_studies::sweep::Boundary], rtol: f64, integer: bool) {
    assert!(!bs.is_empty());
    for b in bs {
        assert_ne!(b.holds_at_lo, b.holds_at_hi, "{b:?}");
        let slot = g.parameters.iter().position(|p| p.path == b.parameter).unwrap();
        for (x, want) in [(b.lo, b.holds_at_lo), (b.hi, b.holds_at_hi)] {
            let mut a: Vec<(String, toml::Value)> =
                g.parameters.iter().map(|p| (p.path.clone(), p.values[0].clone())).collect();
            for (path, text) in &b.fixed {
                let i = a.iter().position(|(p, _)| p == path).unwrap();
                a[i].1 = g.parameters[i]
                    .values
                    .iter()
                    .find(|v| lbmpc_studies::sweep::table::value_text(v) == *text)
                    .unwrap()
                    .clone();
            }
            a[slot].1 = if integer { toml::Value::Integer(x as i64) } else { toml::Value::Float(x) };
            assert_eq!(premises_at(g, &a).unwrap().get(b.premise), want, "{b:?} at {x}");
        }
        if integer {
            assert_eq!((b.hi - b.lo).to_bits(), 1.0_f64.to_bits(), "{b:?}");
        } else {
            assert!(b.hi - b.lo <= rtol * b.hi.abs(), "{b:?}");
        }
    }
}

#[test]
fn noise_boundary_of_the_ew_form_is_reproducible_with_both_sides_verified() {
    let g = grid("\"noise.std\" = [0.01, 1.0]");
    let rows = region_rows(&g).unwrap();
    assert!(rows[0].get(Premise::ConditionIssWithEw) && !rows[1].get(Premise::ConditionIssWithEw));
    let opts = BoundaryOptions { rtol: 1e-3 };
    let bs = boundaries(&g, &rows, &opts).unwrap();
    let ew: Vec<_> = bs.iter().filter(|b| b.premise == Premise::ConditionIssWithEw).cloned().collect();
    assert_eq!(ew.len(), 1, "{bs:?}");
    assert!(ew[0].lo > 0.01 && ew[0].hi < 1.0 && ew[0].holds_at_lo && !ew[0].holds_at_hi, "{:?}", ew[0]);
    check_both_sides(&g, &bs, 1e-3, false);
    // Reproducible to the bit.
    assert_eq!(boundaries(&g, &rows, &opts).unwrap(), bs);
    // The stated condition does not see the noise: no flip of it here.
    assert!(bs.iter().all(|b| b.premise != Premise::ConditionIss));
    let csv = region_csv(&g, &rows);
    assert_eq!(csv.lines().count(), 3);
    assert!(csv.starts_with("index,noise.std,assumption2,thresholds_ok,horizon_lemma,condition_iss,"), "{csv}");
}

#[test]
fn integer_horizon_boundaries_are_exact() {
    let g = grid("\"controller.horizon\" = [2, 100]");
    let rows = region_rows(&g).unwrap();
    let bs = boundaries(&g, &rows, &BoundaryOptions::default()).unwrap();
    check_both_sides(&g, &bs, 0.0, true);
    let at = |p: Premise| bs.iter().find(|b| b.premise == p).unwrap();
    // N > 1 + γ² with γ ≈ 1.00001: N_min = 3.
    let h = at(Premise::HorizonLemma);
    assert_eq!(
        (h.lo.to_bits(), h.hi.to_bits(), h.holds_at_lo, h.holds_at_hi),
        (2.0_f64.to_bits(), 3.0_f64.to_bits(), false, true)
    );
    // The corollary asks N ≥ 35 at ξ = ξ_max/2 (docs/theorem/where-it-applies.md).
    let c = at(Premise::CorollaryHorizon);
    assert_eq!((c.lo.to_bits(), c.hi.to_bits()), (34.0_f64.to_bits(), 35.0_f64.to_bits()));
}

#[test]
fn a_two_parameter_map_writes_csvs_and_a_figure_with_the_grid_values() {
    let g = grid("\"noise.std\" = [0.01, 1.0]\n\"controller.c\" = [0.05, 1.0]");
    let rows = region_rows(&g).unwrap();
    let bs = boundaries(&g, &rows, &BoundaryOptions { rtol: 1e-2 }).unwrap();
    let dir = std::env::temp_dir().join(format!("lbmpc-region-{}", std::process::id()));
    let files = lbmpc_studies::sweep::write_region(&g, &rows, &bs, &dir, &lbmpc_plots::Svg).unwrap();
    assert_eq!(files.len(), 3);
    let svg = std::fs::read_to_string(dir.join("region.svg")).unwrap();
    for label in ["controller.c", "noise.std (log)", "0.05", "0.01"] {
        assert!(svg.contains(label), "{label} missing");
    }
    let boundary = std::fs::read_to_string(dir.join("boundary.csv")).unwrap();
    assert_eq!(boundary.lines().count(), bs.len() + 1);
    assert!(boundary.starts_with("premise,parameter,fixed,lo,hi,holds_at_lo,holds_at_hi,steps\n"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_slya1_setting_names_its_key_path() {
    let mut exp = Experiment::load(&repo("configs/certified_paper.toml")).unwrap();
    let bounds = exp.config.bounds.get_or_insert_with(Default::default);
    bounds.slya1 = Some(lbmpc_bounds::Slya1Settings { c4: Some(30.0), ..Default::default() });
    bounds.samples = Some(1);
    let err = lbmpc_studies::theorem::check_report(&exp, Some(1), None).unwrap_err().to_string();
    assert!(err.contains("bounds.slya1.c4 = 30: must be in (0, c3/2) = (0, 25)"), "{err}");
}

#[test]
fn the_tube_of_the_certified_config_starts_at_x0_and_settles() {
    let mut exp = Experiment::load(&repo("configs/certified_paper.toml")).unwrap();
    exp.run.episodes = 12;
    exp.run.steps = 300;
    let t = measure_tube(&exp, &TubeOptions { threads: Some(2), ..TubeOptions::default() }).unwrap();
    let x0 = 20.0_f64.hypot(20.0);
    assert!((t.quantile[0] - x0).abs() < 1e-12 && (t.level - 0.85).abs() < 1e-15);
    assert!(t.quantile.iter().zip(&t.lower).zip(&t.upper).all(|((q, l), u)| l <= q && q <= u));
    assert!(
        t.settled && t.settling_time.is_some_and(|t| t < 50) && t.steady_quantile < 0.1,
        "{}",
        t.text("certified_paper")
    );
    let again = measure_tube(&exp, &TubeOptions { threads: Some(1), ..TubeOptions::default() }).unwrap();
    assert_eq!(t, again, "thread count must not matter");
    let err = measure_tube(&exp, &TubeOptions { delta: 0.4, ..TubeOptions::default() }).unwrap_err();
    assert!(err.to_string().contains("--delta: = 0.4: must be in (0, 1/3)"), "{err}");
}

#[test]
fn the_tube_band_is_exact_at_500_episodes_and_holds_the_quantile_at_tiny_delta() {
    // The defaults (δ = α = 0.05) at 500 episodes once gave the order
    // statistics 500–500 (an underflow); exact rational arithmetic gives 409–441.
    let mut exp = Experiment::load(&repo("configs/paper.toml")).unwrap();
    exp.run.episodes = 500;
    exp.run.steps = 3;
    let t = measure_tube(&exp, &TubeOptions { threads: Some(2), ..TubeOptions::default() }).unwrap();
    assert_eq!(t.band_order_statistics, (409, 441));
    assert!(t.text("paper").contains("order statistics 409–441"), "{}", t.text("paper"));
    // δ = 1e-300: the quantile level 1 − 3δ is 1 in f64, the quantile the
    // sample maximum, and the band must hold it (it once was X_(1)…X_(2)).
    exp.run.episodes = 40;
    let t = measure_tube(&exp, &TubeOptions { delta: 1e-300, threads: Some(2), ..TubeOptions::default() }).unwrap();
    assert_eq!(t.band_order_statistics, (40, 40));
    assert!(t.quantile.iter().zip(&t.lower).zip(&t.upper).all(|((q, l), u)| l <= q && q <= u), "{t:?}");
}
