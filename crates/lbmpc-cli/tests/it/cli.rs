//! The `lbmpc` binary end to end: bad input, `run` outputs and their
//! determinism across thread counts, `evaluate` against the paper's numbers.

use crate::common::{lbmpc, paper_config, stderr, stdout};
use std::path::Path;

use serde_json::Value;

/// A fresh scratch directory for one test.
fn scratch_in(name: &str) -> std::path::PathBuf {
    crate::common::scratch("lbmpc-sim-cli", name)
}

/// Writes the paper config with `edit` applied to its text into `dir/name`.
fn edited_paper(dir: &Path, name: &str, edit: impl Fn(String) -> String) -> String {
    let text = std::fs::read_to_string(paper_config()).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, edit(text)).unwrap();
    path.display().to_string()
}

#[test]
fn bad_input_exits_nonzero_with_one_line_naming_file_and_key() {
    let dir = scratch_in("bad");
    let cases: Vec<(String, Vec<&str>)> = vec![
        (
            edited_paper(&dir, "unknown.toml", |t| t.replace("q = 1.0", "q = 1.0\nqq = 2.0")),
            vec!["controller.qq", "unknown key"],
        ),
        (
            edited_paper(&dir, "shape.toml", |t| t.replace("b = [[1.0, 0.2], [-0.3, 1.0]]", "b = [[1.0, 0.2]]")),
            vec!["system.b", "must have n = 2 rows"],
        ),
        (
            edited_paper(&dir, "nonfinite.toml", |t| t.replace("q = 1.0", "q = nan")),
            vec!["controller.q = NaN", "finite"],
        ),
        (
            edited_paper(&dir, "c.toml", |t| t.replace("c = 3.0 ", "c = 7 ")),
            vec!["controller.c = 7: must satisfy 0 < C < u_max = 6"],
        ),
        (
            edited_paper(&dir, "hyst.toml", |t| t.replace("c3 = 50.0", "c3 = 150.0")),
            vec!["controller.c_db = 100", "c_MPC − c₃ ≥ c_DB"],
        ),
        (
            edited_paper(&dir, "horizon.toml", |t| t.replace("horizon = 5", "horizon = 1")),
            vec!["controller.horizon = 1", "must be in 2..=1000"],
        ),
        (
            edited_paper(&dir, "episodes.toml", |t| t.replace("episodes = 20", "episodes = 0")),
            vec!["run.episodes = 0", "must be in 1..="],
        ),
        (dir.join("missing.toml").display().to_string(), vec!["missing.toml", "cannot read the config"]),
    ];
    for (config, fragments) in cases {
        for args in
            [vec!["run", config.as_str(), "--quiet"], vec!["evaluate", config.as_str(), "--state", "1,2", "--json"]]
        {
            let out = lbmpc(&args);
            let err = stderr(&out);
            assert!(!out.status.success(), "{args:?} succeeded");
            assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
            assert_eq!(err.lines().count(), 1, "{args:?}: not one line: {err}");
            assert!(err.starts_with("error: ") && err.contains(&config), "{args:?}: {err}");
            for f in &fragments {
                assert!(err.contains(f), "{args:?}: {err:?} lacks {f:?}");
            }
        }
    }
    let out = lbmpc(&["evaluate", &paper_config(), "--state", "1,2,3", "--json"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("--state: has 3 components, the system has n = 2"), "{}", stderr(&out));
    let out = lbmpc(&["run", &paper_config(), "--episodes", "0"]);
    assert!(!out.status.success());
}

#[test]
fn run_writes_the_required_outputs_within_the_input_bound() {
    let dir = scratch_in("smoke");
    let out = lbmpc(&["run", &paper_config(), "--episodes", "2", "--steps", "200", "--out", dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stdout(&out).contains(&format!("outputs in {}", dir.display())), "{}", stdout(&out));

    let summary: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let episodes = summary["episodes"].as_array().unwrap();
    assert_eq!(episodes.len(), 2);
    let keys = [
        "final_state_norm",
        "mean_state_norm_second_half",
        "final_estimation_error",
        "mpc_fraction",
        "switches",
        "max_abs_input",
    ];
    for key in keys {
        assert!(summary["ensemble"][key].is_number(), "ensemble.{key}");
        for e in episodes {
            assert!(e[key].is_number(), "episodes[].{key}");
        }
    }
    for e in episodes {
        let max_abs = e["max_abs_input"].as_f64().unwrap();
        assert!(max_abs <= 6.0 && max_abs > 3.0, "max |u| = {max_abs}");
        // From |x0| = 28 the closed loop reaches the noise level within 200 steps.
        assert!(e["mean_state_norm_second_half"].as_f64().unwrap() < 6.0, "{e}");
        assert!(e["final_estimation_error"].as_f64().unwrap() < 1.0, "{e}");
    }
    for key in ["wall_s", "steps_per_s"] {
        assert!(summary["timing"][key].as_f64().unwrap() > 0.0, "timing.{key}");
    }
    for key in ["solves", "mean_iterations", "failures"] {
        assert!(summary["solver"][key].is_number(), "solver.{key}");
    }
    assert!(summary["solver"]["solves"].as_u64().unwrap() > 0);

    let csv = std::fs::read_to_string(dir.join("ensemble.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t,x_norm_mean,x_norm_q05,x_norm_q50,x_norm_q95,x1_mean,x2_mean,est_err_mean,est_err_q05,est_err_q50,est_err_q95,mpc_fraction,episodes_running,\
         x_norm_var,x1_var,x2_var,est_err_var"
    );
    assert!(lines.next().unwrap().starts_with("0,28.284271247461902,"));
    assert_eq!(csv.lines().count(), 1 + 201);
    for svg in ["figure.svg", "states.svg", "estimation_error.svg"] {
        let text = std::fs::read_to_string(dir.join(svg)).unwrap();
        assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"), "{svg}");
    }
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().extension().is_some_and(|x| x == "tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}

#[test]
fn outputs_are_byte_identical_for_any_thread_count() {
    let run = |threads: &str| {
        let dir = scratch_in(&format!("threads{threads}"));
        let args = [
            "run",
            &paper_config(),
            "--episodes",
            "4",
            "--steps",
            "300",
            "--seed",
            "7",
            "--threads",
            threads,
            "--quiet",
        ];
        let out = lbmpc(&[&args[..], &["--out", dir.to_str().unwrap()]].concat());
        assert!(out.status.success(), "{}", stderr(&out));
        dir
    };
    let (one, two) = (run("1"), run("2"));
    for file in ["ensemble.csv", "figure.svg", "states.svg", "estimation_error.svg"] {
        let (a, b) = (std::fs::read(one.join(file)).unwrap(), std::fs::read(two.join(file)).unwrap());
        assert!(a == b, "{file} differs between --threads 1 and 2");
    }
    let summary = |dir: &Path| {
        let mut v: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
        v.as_object_mut().unwrap().remove("timing");
        v
    };
    assert_eq!(summary(&one), summary(&two), "summary.json differs outside `timing`");
    // A different seed gives different data (the comparison above can fail).
    let other = scratch_in("seed8");
    let out = lbmpc(&[
        "run",
        &paper_config(),
        "--episodes",
        "4",
        "--steps",
        "300",
        "--seed",
        "8",
        "--quiet",
        "--out",
        other.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    assert!(std::fs::read(other.join("ensemble.csv")).unwrap() != std::fs::read(one.join("ensemble.csv")).unwrap());
}

fn evaluate_json(state: &str, solver: &str) -> Value {
    let out = lbmpc(&["evaluate", &paper_config(), "--state", state, "--solver", solver, "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    serde_json::from_str(&stdout(&out)).unwrap()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn evaluate_matches_the_reference_values_at_a_small_state() {
    let v = evaluate_json("0.5,-0.3", "fast");
    let value = f(&v["mpc"]["value"]);
    assert!((value - 0.654535412).abs() < 1e-8, "Y_MPC = {value}");
    assert!((f(&v["mpc"]["log_value"]) - value.ln()).abs() < 1e-12);
    let u = v["mpc"]["u"].as_array().unwrap();
    assert_eq!(u.len(), 5 * 2); // N·κm, stage-major
    assert!((f(&u[0]) + 0.225499).abs() < 1e-6 && (f(&u[1]) - 0.457146).abs() < 1e-6, "û0 = {u:?}");
    assert_eq!(v["mpc"]["status"], "solved");
    assert!(v["mpc"]["iterations"].as_u64().unwrap() >= 1);
    assert_eq!(v["deadbeat"]["u"].as_array().unwrap().len(), 2);
    assert!(f(&v["deadbeat"]["cost"]) >= value);
    // The Clarabel reference agrees to its accuracy.
    let c = evaluate_json("0.5,-0.3", "clarabel");
    assert!((f(&c["mpc"]["value"]) - value).abs() < 1e-6 * value, "{c}");
}

/// Every number of the evaluation, as JSON text, is a number or a marker
/// string; `null` (serde_json's non-finite f64) never appears.
#[test]
fn evaluate_marks_costs_beyond_f64_and_never_prints_null() {
    // σ(x) = (e^{|x|} − 1)² at |x| = 400 is e^{800}: beyond f64, its log is not.
    let v = evaluate_json("400,0", "fast");
    assert!(!v.to_string().contains("null"), "{v}");
    assert_eq!(v["lower_bound"], "+∞ (overflow)");
    assert!((f(&v["log_lower_bound"]) - 800.0).abs() < 1e-9, "{v}");
    assert_eq!(v["deadbeat"]["cost"], "+∞ (overflow)");
    assert!(f(&v["deadbeat"]["log_cost"]) >= 800.0, "{v}");
    let out = lbmpc(&["evaluate", &paper_config(), "--state", "400,0"]);
    assert!(stdout(&out).contains("+∞ (overflow), ln = 800.000000"), "{}", stdout(&out));
    // At x = 0 every cost is 0 and its log −∞.
    let z = evaluate_json("0,0", "fast");
    assert!(!z.to_string().contains("null"), "{z}");
    assert_eq!(z["deadbeat"]["cost"], 0.0);
    assert_eq!(z["deadbeat"]["log_cost"], "−∞ (zero)");
}

#[test]
fn evaluate_at_a_large_state_saturates_and_keeps_the_huge_value() {
    let v = evaluate_json("20,-20", "fast");
    let value = f(&v["mpc"]["value"]);
    assert!((value / 3.69514163e24 - 1.0).abs() < 1e-8, "Y_MPC = {value:e}");
    let u = v["mpc"]["u"].as_array().unwrap();
    assert!((f(&u[0]) + 3.0).abs() < 1e-9 && (f(&u[1]) - 3.0).abs() < 1e-9, "û0 = {u:?}");
    // Beyond f64 the value is marked as an overflow and the logarithm carries it.
    let far = evaluate_json("400,0", "fast");
    assert!(far["mpc"]["value"] == "+∞ (overflow)" && far["deadbeat"]["cost"] == "+∞ (overflow)", "{far}");
    assert!(f(&far["mpc"]["log_value"]) > 700.0);
}

#[test]
fn evaluate_without_json_prints_a_table_and_every_subcommand_has_help() {
    let out = lbmpc(&["evaluate", &paper_config(), "--state", "0.5,-0.3"]);
    assert!(out.status.success());
    let table = stdout(&out);
    assert!(table.contains("Y_MPC") && table.contains("6.545354") && table.contains("solved"), "{table}");
    for (sub, options) in [
        ("run", &["--out", "--episodes", "--steps", "--seed", "--threads", "--quiet"][..]),
        ("evaluate", &["--state", "--solver", "--json"][..]),
    ] {
        let out = lbmpc(&[sub, "--help"]);
        assert!(out.status.success());
        let help = stdout(&out);
        for o in options {
            assert!(help.contains(o), "`lbmpc {sub} --help` lacks {o}:\n{help}");
        }
    }
}

#[test]
fn a_name_with_markup_characters_is_escaped_in_every_figure_and_kept_in_json() {
    // A control character is refused at load (outdir tests); `<&"'>` are
    // legal in a folder name and must reach the SVGs escaped.
    let dir = scratch_in("markup-name");
    let name = "a<&\"'>b";
    let config = edited_paper(&dir, "markup.toml", |t| t.replace("name = \"paper\"", r#"name = "a<&\"'>b""#));
    for (cmd, sub) in [("run", "run"), ("tube", "tube")] {
        let out_dir = dir.join(sub);
        let out =
            lbmpc(&[cmd, &config, "--episodes", "2", "--steps", "40", "--quiet", "--out", out_dir.to_str().unwrap()]);
        assert!(out.status.success(), "{cmd}: {}", stderr(&out));
        let mut svgs = 0;
        for entry in std::fs::read_dir(&out_dir).unwrap() {
            let path = entry.unwrap().path();
            let body = std::fs::read_to_string(&path).unwrap();
            match path.extension().and_then(|e| e.to_str()) {
                Some("svg") => {
                    svgs += 1;
                    assert!(body.contains("a&lt;&amp;&quot;&apos;&gt;b") && !body.contains(name), "{}", path.display());
                }
                Some("json") if body.contains("\"name\"") => {
                    let v: Value = serde_json::from_str(&body).unwrap();
                    assert_eq!(v["name"], name, "{}", path.display());
                }
                _ => {}
            }
        }
        assert!(svgs >= 1, "{cmd} wrote no figure");
    }
}

/// A reader that has gone before lbmpc writes (`lbmpc … | head -1`) ends it
/// quietly with the shell's SIGPIPE status, not with a panic.
#[test]
fn a_closed_stdout_pipe_ends_the_command_quietly() {
    let bin = env!("CARGO_BIN_EXE_lbmpc");
    // `true` exits at once; lbmpc starts writing 0.3 s later into a pipe
    // with no reader.
    let script = format!(
        "set -o pipefail; {{ sleep 0.3; exec '{bin}' platform; }} | true; echo \"status=${{PIPESTATUS[0]}}\" >&2"
    );
    let o = std::process::Command::new("bash").args(["-c", &script]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("status=141"), "{err}");
    assert!(!err.contains("panicked") && !err.contains("Broken pipe"), "{err}");
}
