//! `lbmpc compare` end to end: `algorithm1` in `compare.json` is exactly the
//! per-episode statistics of `lbmpc run` for the same config and seed, the
//! oracle's regret is 0, an open-loop unstable system is announced up front,
//! and the outputs do not depend on the thread count.

use crate::common::{lbmpc, paper_config, stderr, stdout};
use serde_json::Value;

fn read_json(path: &std::path::Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn compare_reproduces_lbmpc_run_and_writes_every_output() {
    let dir = crate::common::scratch("lbmpc-sim-compare", "paper");
    let (run_dir, cmp_dir, cmp2_dir) = (dir.join("run"), dir.join("compare"), dir.join("compare2"));
    let config = paper_config();
    let common_args = ["--episodes", "3", "--steps", "400", "--seed", "7"];
    let mut args = vec!["run", config.as_str(), "--quiet", "--out", run_dir.to_str().unwrap()];
    args.extend(common_args);
    let out = lbmpc(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    let mut args = vec!["compare", config.as_str(), "--threads", "1", "--out", cmp_dir.to_str().unwrap()];
    args.extend(common_args);
    let out = lbmpc(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stdout(&out).contains("| algorithm1 |"), "{}", stdout(&out));
    for f in ["compare.json", "compare.csv", "compare.md", "regret.svg", "states.svg", "estimation_error.svg"] {
        assert!(cmp_dir.join(f).is_file(), "{f} missing");
    }

    let run = read_json(&run_dir.join("summary.json"));
    let cmp = read_json(&cmp_dir.join("compare.json"));
    let controllers = cmp["controllers"].as_array().unwrap();
    let alg = controllers.iter().find(|c| c["name"] == "algorithm1").unwrap();
    let (ours, theirs) = (alg["episodes"].as_array().unwrap(), run["episodes"].as_array().unwrap());
    assert_eq!(ours.len(), 3);
    for (e, (a, b)) in ours.iter().zip(theirs).enumerate() {
        for key in [
            "final_state_norm",
            "mean_state_norm_second_half",
            "final_estimation_error",
            "mpc_fraction",
            "switches",
            "max_abs_input",
        ] {
            // serde_json prints the shortest round-trip form: equal text, equal bits.
            assert_eq!(a[key].to_string(), b[key].to_string(), "episode {e}, {key}");
        }
    }
    let oracle = controllers.iter().find(|c| c["name"] == "oracle").unwrap();
    assert!(oracle["episodes"].as_array().unwrap().iter().all(|e| e["regret"] == 0.0));

    let mut args = vec!["compare", config.as_str(), "--threads", "2", "--quiet", "--out", cmp2_dir.to_str().unwrap()];
    args.extend(common_args);
    let out = lbmpc(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    for f in ["compare.csv", "compare.md", "regret.svg", "states.svg", "estimation_error.svg"] {
        assert_eq!(std::fs::read(cmp_dir.join(f)).unwrap(), std::fs::read(cmp2_dir.join(f)).unwrap(), "{f}");
    }
}

#[test]
fn an_unstable_system_is_announced_before_the_run() {
    let dir = crate::common::scratch("lbmpc-sim-compare", "dean");
    let config = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/dean_laplacian.toml");
    let out = lbmpc(&[
        "compare",
        config.to_str().unwrap(),
        "--episodes",
        "1",
        "--steps",
        "100",
        "--quiet",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("Assumption 2 fails: ‖A‖₂ = 1.024142 > 1"), "{}", stderr(&out));
    let cmp = read_json(&dir.join("compare.json"));
    assert_eq!(cmp["assumption2"]["holds"], false);
    assert!(cmp["notes"][0].as_str().unwrap().contains("Assumption 2 fails"));
}
