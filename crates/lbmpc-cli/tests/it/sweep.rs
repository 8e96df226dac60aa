//! `lbmpc sweep` and `lbmpc merge` end to end, each shard in its own
//! process: sharding + merge and interrupted + resumed sweeps give a
//! `sweep.csv` byte-identical to one uninterrupted, unsharded run; bad
//! input is rejected before anything is written.

use crate::common::{lbmpc, stderr, stdout};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// A fresh scratch directory for one test.
fn scratch_in(name: &str) -> std::path::PathBuf {
    crate::common::scratch("lbmpc-sim-sweep", name)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The paper's experiment, shortened, with `sweep` as its `[sweep]` table,
/// written to `dir/name`.
fn sweep_config(dir: &Path, name: &str, steps: usize, sweep: &str) -> PathBuf {
    let paper = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/paper.toml");
    let text = std::fs::read_to_string(paper)
        .unwrap()
        .replace("name = \"paper\" ", "name = \"tiny\"  ")
        .replace("steps = 8000", &format!("steps = {steps}"))
        .replace("episodes = 20", "episodes = 3");
    let path = dir.join(name);
    std::fs::write(&path, format!("{text}ew_samples = 1000\n\n[sweep]\n{sweep}\n")).unwrap();
    path
}

const GRID: &str = "\"controller.horizon\" = [2, 5]\n\"controller.c\" = [1.0, 3.0, 5.0]";

fn sweep(config: &Path, out: &Path, extra: &[&str]) -> Output {
    let o = lbmpc(&[&["sweep", s(config), "--out", s(out), "--quiet"], extra].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    o
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn sweep_csv_has_one_row_per_combination_in_grid_order() {
    let dir = scratch_in("table");
    let config = sweep_config(&dir, "tiny.toml", 60, GRID);
    let out = dir.join("out");
    let o = sweep(&config, &out, &[]);
    assert!(stdout(&o).contains("sweep.csv"), "{}", stdout(&o));
    let csv = String::from_utf8(read(&out.join("sweep.csv"))).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        header[..5],
        ["index", "controller.c", "controller.horizon", "final_state_norm", "final_state_norm_q05"]
    );
    for col in [
        "mean_state_norm_second_half",
        "final_estimation_error",
        "mpc_fraction",
        "switches",
        "max_abs_input_q95",
        "condition_iss",
        "horizon_lemma",
        "corollary",
    ] {
        assert!(header.contains(&col), "{col} missing from {header:?}");
    }
    assert!(!header.iter().any(|h| h.contains("wall")), "wall time belongs in timing.csv");
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let params: Vec<(&str, &str, &str)> = rows.iter().map(|r| (r[0], r[1], r[2])).collect();
    assert_eq!(
        params,
        [("0", "1", "2"), ("1", "1", "5"), ("2", "3", "2"), ("3", "3", "5"), ("4", "5", "2"), ("5", "5", "5")]
    );
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for r in &rows {
        assert_eq!(r.len(), header.len());
        // N = 2 violates N > 1 + γ² (γ ≈ 1.1 needs N ≥ 3); N = 5 satisfies it.
        assert_eq!(r[col("horizon_lemma")], if r[2] == "2" { "false" } else { "true" }, "{r:?}");
        assert_eq!(r[col("corollary")], "false"); // c_MPC = 200 ≠ 2c₃ = 100
        let max_u: f64 = r[col("max_abs_input")].parse().unwrap();
        assert!(max_u <= 6.0 && max_u > 0.0, "{r:?}");
    }
    let timing = String::from_utf8(read(&out.join("timing.csv"))).unwrap();
    assert!(timing.starts_with("index,wall_s,"), "{timing}");
    assert_eq!(timing.lines().count(), 7);
    for i in 0..6 {
        for f in ["summary.json", "ensemble.csv", "figure.svg", "result.json"] {
            assert!(out.join(format!("runs/{i}/{f}")).is_file(), "runs/{i}/{f}");
        }
    }
    let heat = String::from_utf8(read(&out.join("heatmap_mean_state_norm_second_half.svg"))).unwrap();
    assert!(heat.starts_with("<svg") && heat.contains("controller.horizon"));
    // A complete directory re-run is a no-op that rewrites the same table.
    let again = lbmpc(&["sweep", s(&config), "--out", s(&out)]);
    assert!(stdout(&again).contains("6 already complete, 0 run"), "{}", stdout(&again));
    assert!(read(&out.join("sweep.csv")) == csv.as_bytes());
}

#[test]
fn three_shards_in_separate_processes_merge_to_the_unsharded_bytes() {
    let dir = scratch_in("shards");
    let config = sweep_config(&dir, "tiny.toml", 60, GRID);
    let whole = dir.join("whole");
    sweep(&config, &whole, &["--threads", "2"]);
    let shards: Vec<PathBuf> = (0..3).map(|i| dir.join(format!("shard{i}"))).collect();
    let children: Vec<_> = shards
        .iter()
        .enumerate()
        .map(|(i, out)| {
            Command::new(env!("CARGO_BIN_EXE_lbmpc"))
                .args(["sweep", s(&config), "--out", s(out), "--quiet", "--threads", "1"])
                .args(["--shard", &format!("{i}/3")])
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    for child in children {
        let o = child.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(stdout(&o).contains("2 of 6 combinations complete"), "{}", stdout(&o));
    }
    assert!(!shards[0].join("sweep.csv").exists(), "a shard alone has no complete table");
    let merged = dir.join("merged");
    let o = lbmpc(&["merge", s(&shards[0]), s(&shards[1]), s(&shards[2]), "--out", s(&merged)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("merged 6 combinations"), "{}", stdout(&o));
    for f in ["sweep.csv", "heatmap_mean_state_norm_second_half.svg", "runs/4/ensemble.csv"] {
        assert!(read(&whole.join(f)) == read(&merged.join(f)), "{f} differs between unsharded and merged");
    }
    // Merging into the first shard's directory (the default) works too.
    let o = lbmpc(&["merge", s(&shards[0]), s(&shards[1]), s(&shards[2]), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(read(&whole.join("sweep.csv")) == read(&shards[0].join("sweep.csv")));
    assert!(!stdout(&o).contains("warning"), "{}", stdout(&o));
    // A combination that ran on another platform (here: marked as such; the
    // first shard's directory now holds them all, so merge copies from it)
    // is merged, with a warning naming both platforms.
    let result = shards[0].join("runs/2/result.json");
    let mut r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&result).unwrap()).unwrap();
    let here = r["platform"].as_str().expect("result.json records the platform").to_owned();
    r["platform"] = serde_json::Value::from("x86_64-linux scalar math 0123456789abcdef");
    crate::common::write_sealed(&result, &r);
    let mixed = dir.join("mixed");
    let o = lbmpc(&["merge", s(&shards[0]), s(&shards[1]), s(&shards[2]), "--out", s(&mixed), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("warning: the combinations ran on 2 platforms"), "{text}");
    assert!(text.contains(&here) && text.contains("scalar math 0123456789abcdef"), "{text}");
    assert!(read(&whole.join("sweep.csv")) == read(&mixed.join("sweep.csv")));
    // The comparison can fail: another seed gives other bytes.
    let other = sweep_config(&dir, "other.toml", 60, GRID);
    let text = std::fs::read_to_string(&other).unwrap().replace("seed = 1", "seed = 2");
    std::fs::write(&other, text).unwrap();
    sweep(&other, &dir.join("other"), &[]);
    assert!(read(&whole.join("sweep.csv")) != read(&dir.join("other/sweep.csv")));
}

#[test]
fn merge_rejects_incomplete_shards_and_different_sweeps() {
    let dir = scratch_in("merge_errors");
    let config = sweep_config(&dir, "tiny.toml", 30, GRID);
    let (a, b) = (dir.join("a"), dir.join("b"));
    sweep(&config, &a, &["--shard", "0/3"]);
    sweep(&config, &b, &["--shard", "1/3"]);
    let o = lbmpc(&["merge", s(&a), s(&b), "--out", s(&dir.join("m"))]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("4 of 6 combinations complete; missing: 2, 5"), "{}", stderr(&o));
    // Another grid (or --steps) is another sweep: not merged, not resumed into.
    let c = dir.join("c");
    sweep(&config, &c, &["--shard", "2/3", "--steps", "20"]);
    let o = lbmpc(&["merge", s(&a), s(&c), "--out", s(&dir.join("m2"))]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("holds a different sweep than"), "{}", stderr(&o));
    let o = lbmpc(&["sweep", s(&config), "--out", s(&c), "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("sweep.json: holds a different sweep"), "{}", stderr(&o));
}

#[test]
fn an_interrupted_sweep_resumes_to_the_same_bytes() {
    let dir = scratch_in("resume");
    let config = sweep_config(&dir, "tiny.toml", 60, GRID);
    let whole = dir.join("whole");
    sweep(&config, &whole, &[]);
    // Simulate a sweep killed at various points: combinations 1 and 4 never
    // finished (no result.json; 4 left a stale temporary file and a
    // truncated summary.json), 2 was killed before writing anything, and
    // the table was never written.
    let resumed = dir.join("resumed");
    sweep(&config, &resumed, &[]);
    for i in [1, 2, 4] {
        std::fs::remove_file(resumed.join(format!("runs/{i}/result.json"))).unwrap();
    }
    std::fs::remove_dir_all(resumed.join("runs/2")).unwrap();
    std::fs::write(resumed.join("runs/4/result.json.tmp"), "{\"index\": 4, \"ro").unwrap();
    std::fs::write(resumed.join("runs/4/summary.json"), "{\"name\"").unwrap();
    for f in ["sweep.csv", "timing.csv"] {
        std::fs::remove_file(resumed.join(f)).unwrap();
    }
    let o = lbmpc(&["sweep", s(&config), "--out", s(&resumed)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("3 already complete, 3 run"), "{}", stdout(&o));
    for f in ["runs/2/ensemble.csv", "runs/4/ensemble.csv", "runs/4/figure.svg"] {
        assert!(read(&whole.join(f)) == read(&resumed.join(f)), "{f} differs after resuming");
    }
    let summary: serde_json::Value = serde_json::from_slice(&read(&resumed.join("runs/4/summary.json"))).unwrap();
    assert_eq!(summary["experiment"]["episodes"], 3, "the truncated summary.json was not rewritten");
    assert!(read(&whole.join("sweep.csv")) == read(&resumed.join("sweep.csv")), "sweep.csv differs after resuming");
    assert!(!resumed.join("runs/4/result.json.tmp").exists(), "the stale temporary file was not replaced");
}

#[test]
fn a_killed_sweep_process_resumes_to_the_same_bytes() {
    let dir = scratch_in("kill");
    let grid = "\"controller.horizon\" = [2, 5, 10, 20]\n\"controller.c\" = [1.0, 3.0]";
    let config = sweep_config(&dir, "tiny.toml", 1500, grid);
    let killed = dir.join("killed");
    let mut child = Command::new(env!("CARGO_BIN_EXE_lbmpc"))
        .args(["sweep", s(&config), "--out", s(&killed), "--quiet", "--threads", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let first = killed.join("runs/0/result.json");
    let start = Instant::now();
    while !first.exists() && start.elapsed() < Duration::from_secs(60) {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().ok();
    child.wait().unwrap();
    let complete = (0..8).filter(|i| killed.join(format!("runs/{i}/result.json")).exists()).count();
    assert!(complete >= 1, "no combination finished before the kill");
    eprintln!("killed with {complete} of 8 combinations complete");
    let o = lbmpc(&["sweep", s(&config), "--out", s(&killed)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains(&format!("{complete} already complete")), "{}", stdout(&o));
    let whole = dir.join("whole");
    sweep(&config, &whole, &[]);
    assert!(read(&whole.join("sweep.csv")) == read(&killed.join("sweep.csv")), "sweep.csv differs after the kill");
}

#[test]
fn bad_sweeps_are_rejected_before_anything_is_written() {
    let dir = scratch_in("bad");
    let cases = [
        (
            "unknown.toml",
            "\"controller.cc\" = [1, 2]",
            "sweep combination 0 (controller.cc = 1): controller.cc: unknown key",
        ),
        (
            "type.toml",
            "\"controller.horizon\" = [5, \"ten\"]",
            "sweep combination 1 (controller.horizon = \"ten\"): controller.horizon: invalid type",
        ),
        (
            "constraint.toml",
            "\"controller.c\" = [1.0, 3.0, 5.0, 7]",
            "sweep combination 3 (controller.c = 7): controller.c = 7: must satisfy 0 < C < u_max = 6",
        ),
        ("empty.toml", "\"controller.c\" = []", "sweep.controller.c: must list at least one value"),
    ];
    for (name, sweep, expected) in cases {
        let config = sweep_config(&dir, name, 30, sweep);
        let out = dir.join(format!("out-{name}"));
        let o = lbmpc(&["sweep", s(&config), "--out", s(&out)]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert_eq!(err.lines().count(), 1, "{name}: not one line: {err}");
        assert!(err.starts_with(&format!("error: {}: ", config.display())), "{name}: {err}");
        assert!(err.contains(expected), "{name}: {err:?} lacks {expected:?}");
        assert!(!out.exists(), "{name}: output written before the error");
    }
    for (args, expected) in [
        (&["--shard", "3/3"][..], "is not i/K"),
        (&["--metric", "speed"][..], "unknown metric \"speed\""),
        (&["--episodes", "0"][..], "--episodes"),
    ] {
        let config = sweep_config(&dir, "ok.toml", 30, GRID);
        let o = lbmpc(&[&["sweep", s(&config), "--out", s(&dir.join("never"))], args].concat());
        assert!(!o.status.success() && stderr(&o).contains(expected), "{args:?}: {}", stderr(&o));
        assert!(!dir.join("never").exists());
    }
}

#[test]
fn a_one_parameter_sweep_plots_every_metric_and_sweep_and_merge_have_help() {
    let dir = scratch_in("one");
    let config = sweep_config(&dir, "one.toml", 40, "\"controller.r\" = [1e-5, 0.1, 10.0]");
    let out = dir.join("out");
    sweep(&config, &out, &["--episodes", "2"]);
    let svg = String::from_utf8(read(&out.join("sweep.svg"))).unwrap();
    for label in ["final_state_norm", "mpc_fraction", "max_abs_input", "controller.r (log scale)", "5–95 %"] {
        assert!(svg.contains(label), "sweep.svg lacks {label}");
    }
    let csv = String::from_utf8(read(&out.join("sweep.csv"))).unwrap();
    assert!(csv.lines().nth(1).unwrap().starts_with("0,1e-5,"), "{csv}");
    for (sub, options) in [
        ("sweep", &["--out", "--shard", "--threads", "--quiet", "--episodes", "--steps", "--metric"][..]),
        ("merge", &["--out", "--metric", "--quiet"][..]),
    ] {
        let o = lbmpc(&[sub, "--help"]);
        assert!(o.status.success());
        for opt in options {
            assert!(stdout(&o).contains(opt), "`lbmpc {sub} --help` lacks {opt}");
        }
    }
}
