//! `lbmpc bounds` and `lbmpc check` end to end: the JSON contract of docs/spec.md §9,
//! the paper's numbers, and one-line errors naming the key path.

use crate::common::{lbmpc, paper_config};
use std::path::Path;
use std::process::Output;

use serde_json::Value;

/// A fresh scratch directory for one test.
fn scratch_in(name: &str) -> std::path::PathBuf {
    crate::common::scratch("lbmpc-sim-theorem", name)
}

/// The paper config with its `[bounds]` table replaced by `bounds` (used
/// also to set smaller Monte Carlo sizes so the debug-build tests stay fast).
fn paper_with_bounds(dir: &Path, bounds: &str) -> String {
    let text = std::fs::read_to_string(paper_config()).unwrap();
    let head = &text[..text.find("\n[bounds]").expect("paper.toml has a [bounds] table")];
    let path = dir.join("paper.toml");
    std::fs::write(&path, format!("{head}\n[bounds]\n{bounds}\n")).unwrap();
    path.display().to_string()
}

fn json(o: &Output) -> Value {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).expect("valid JSON")
}

fn close(v: &Value, expected: f64, rel: f64) -> bool {
    v.as_f64().is_some_and(|x| (x - expected).abs() <= rel * expected.abs())
}

#[test]
fn bounds_json_has_the_contract_keys_and_the_papers_values() {
    let dir = scratch_in("bounds");
    let config = paper_with_bounds(&dir, "ew_samples = 20000");
    let r = json(&lbmpc(&["bounds", &config, "--json"]));
    // docs/spec.md §6 paper check values.
    assert!(close(&r["sigma_min"], 0.980776, 1e-6), "{}", r["sigma_min"]);
    assert!(close(&r["p"], 0.0527427, 1e-5));
    assert!(close(&r["gamma"], 1.107038, 1e-6));
    assert!(close(&r["m2_sq"], 0.413421, 1e-5));
    assert!(close(&r["q2"], 17.71261, 1e-6));
    assert!(close(&r["condition_iss"]["lhs"], 5.7590, 1e-4));
    assert_eq!(r["condition_iss"]["holds"], Value::Bool(false), "the paper's example fails its own condition");
    for key in ["q3_min", "q3_max"] {
        assert!(r[key].is_number(), "{key}");
    }
    for (obj, keys) in [
        ("horizon_lemma", &["n_min", "holds"][..]),
        ("condition_iss_with_ew", &["ew_bar", "ew_bar_stderr", "lhs", "holds"][..]),
        ("corollary", &["xi", "xi_max", "u_max_min", "lambda_max_r_max", "horizon_min", "holds"][..]),
        ("assumptions", &["a_norm", "kappa", "sigma_min", "holds"][..]),
    ] {
        for key in keys {
            assert!(r[obj].get(key).is_some(), "{obj}.{key} missing: {}", r[obj]);
        }
    }
    assert_eq!(r["condition_iss_with_ew"]["ew_samples"], Value::from(20000));
    // Ē_w ≈ 67 for the paper's noise and excitation (quadrature: 66.985); 4σ.
    let ew = r["condition_iss_with_ew"]["ew_bar"].as_f64().unwrap();
    let se = r["condition_iss_with_ew"]["ew_bar_stderr"].as_f64().unwrap();
    assert!((ew - 66.985).abs() <= 4.0 * se, "Ē_w = {ew} ± {se}");
    // The readable table names the same quantities.
    let table = lbmpc(&["bounds", &config]);
    assert!(table.status.success());
    let text = String::from_utf8_lossy(&table.stdout);
    assert!(text.contains("condition_ISS (as stated)") && text.contains("+5.7590"), "{text}");
}

#[test]
fn check_json_has_one_item_per_statement_with_verdicts() {
    let dir = scratch_in("check");
    let config = paper_with_bounds(&dir, "seed = 3");
    let r = json(&lbmpc(&["check", &config, "--json", "--samples", "3"]));
    let items = r["items"].as_array().expect("items");
    let names: Vec<&str> = items.iter().map(|i| i["name"].as_str().unwrap()).collect();
    for expected in ["temp2", "sandwich", "decrease_db", "decrease_mpc", "lipschitz_db", "lipschitz_mpc", "bmsb"] {
        assert!(names.contains(&expected), "{expected} missing from {names:?}");
    }
    for item in items {
        for key in ["name", "verdict", "worst", "samples"] {
            assert!(item.get(key).is_some(), "{key} missing in {item}");
        }
        let verdict = item["verdict"].as_str().unwrap();
        assert!(["holds", "violated", "not_applicable"].contains(&verdict), "{verdict}");
    }
    assert_eq!(r["seed"], Value::from(3));
    // The sandwich and temp2 hold on the paper's system (they are theorems
    // there); a "violated" here would be a finding, not noise.
    for name in ["temp2", "sandwich"] {
        let item = items.iter().find(|i| i["name"] == name).unwrap();
        assert_eq!(item["verdict"], "holds", "{item}");
    }
}

#[test]
fn theorem_commands_reject_bad_input_in_one_line_naming_the_key() {
    let dir = scratch_in("bad");
    for (bounds, key) in
        [("delta = 1.5", "bounds.delta"), ("c_pe = -1.0", "bounds.c_pe"), ("ew_samples = 0", "bounds.ew_samples")]
    {
        let config = paper_with_bounds(&dir, bounds);
        for sub in ["bounds", "check"] {
            let o = lbmpc(&[sub, &config, "--json"]);
            let err = String::from_utf8_lossy(&o.stderr);
            assert!(!o.status.success(), "{sub} {bounds}: succeeded");
            assert_eq!(err.trim().lines().count(), 1, "{err}");
            assert!(err.contains(key) && err.contains("paper.toml"), "{sub} {bounds}: {err}");
        }
    }
    // ξ beyond ξ_max (≈ 2.2e-4 for the paper's Ē_w) is rejected by the corollary.
    let config = paper_with_bounds(&dir, "xi = 0.1\new_samples = 5000");
    let o = lbmpc(&["bounds", &config, "--json"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("bounds.xi"), "{err}");
    let o = lbmpc(&["check", &paper_config(), "--samples", "0"]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("--samples"));
}
