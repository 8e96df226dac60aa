//! Premises up front: `lbmpc run` warns in one line when Assumption 2 fails,
//! and `lbmpc bounds --json` reports the premises, checked against closed forms.

use crate::common::{lbmpc, paper_config, scratch, stderr};

use serde_json::Value;

fn dean() -> String {
    format!("{}/../../configs/dean_laplacian.toml", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn run_warns_in_one_line_naming_the_norm_and_is_silent_when_the_assumption_holds() {
    let dir = scratch("lbmpc-premises", "run");
    let (dean_out, paper_out) = (dir.join("dean"), dir.join("paper"));
    let out =
        lbmpc(&["run", &dean(), "--episodes", "1", "--steps", "20", "--quiet", "--out", dean_out.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let warnings: Vec<String> = stderr(&out).lines().filter(|l| l.starts_with("warning:")).map(String::from).collect();
    // Symmetric A: ‖A‖₂ = ρ(A) = 1.01 + 0.01·√2.
    let norm = 1.01 + 0.01 * 2f64.sqrt();
    assert_eq!(
        warnings,
        [format!(
            "warning: Assumption 2 fails: ‖A‖₂ = {norm:.6} > 1; the paper's guarantees do not cover this system (docs/spec.md §6)"
        )]
    );
    let out = lbmpc(&[
        "run",
        &paper_config(),
        "--episodes",
        "1",
        "--steps",
        "20",
        "--quiet",
        "--out",
        paper_out.to_str().unwrap(),
    ]);
    assert!(out.status.success() && !stderr(&out).contains("warning:"), "{}", stderr(&out));
}

#[test]
fn bounds_json_reports_the_premises_of_a_symmetric_unstable_system() {
    let out = lbmpc(&["bounds", &dean(), "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let r: Value = serde_json::from_slice(&out.stdout).unwrap();
    let p = &r["premises"];
    let norm = 1.01 + 0.01 * 2f64.sqrt();
    for key in ["a_norm", "spectral_radius", "contraction_norm"] {
        let v = p[key].as_f64().unwrap();
        assert!((v - norm).abs() <= 1e-13, "{key} = {v}, closed form {norm}");
    }
    assert_eq!(p["contractive_in_some_coordinates"], Value::Bool(false));
    assert_eq!(p["unit_circle_eigenvalues"], Value::from(0));
    assert_eq!(
        (&p["controllable"], &p["reachability_index"], &p["kappa"]),
        (&Value::Bool(true), &Value::from(1), &Value::from(1))
    );
    assert_eq!((&p["rank_r_kappa"], &p["assumption2"]), (&Value::from(3), &Value::Bool(false)));
    // The existing keys are unchanged, and agree.
    assert_eq!(r["assumptions"]["holds"], Value::Bool(false));
    assert_eq!(r["assumptions"]["a_norm"], p["a_norm"]);
}
