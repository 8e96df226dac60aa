//! Output folders: every command replaces only empty folders or its own
//! marked outputs, checks `--out` before computing, refuses links and
//! folder names from data that leave `runs/`, keeps the other commands'
//! results in the default layout, and cleans stale staging folders.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use proptest::prelude::*;

use crate::common::{paper_config, stderr};

fn scratch(name: &str) -> PathBuf {
    crate::common::scratch("lbmpc-outdir", name)
}

/// Runs `lbmpc` with `args` in `cwd` (default outputs land under `cwd/runs/`).
fn lbmpc_in(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lbmpc")).args(args).current_dir(cwd).output().expect("the lbmpc binary runs")
}

fn ok_in(cwd: &Path, args: &[&str]) {
    let out = lbmpc_in(cwd, args);
    assert!(out.status.success(), "{args:?}: {}", stderr(&out));
}

fn fails_in(cwd: &Path, args: &[&str]) -> String {
    let out = lbmpc_in(cwd, args);
    assert_eq!(out.status.code(), Some(2), "{args:?} did not exit 2");
    let err = stderr(&out);
    assert!(err.starts_with("error: ") && err.lines().count() == 1, "{args:?}: {err}");
    err
}

fn config(rel: &str) -> String {
    format!("{}/../../{rel}", env!("CARGO_MANIFEST_DIR"))
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Every file under `dir` (links not followed), with its bytes.
fn files(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_owned()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let e = e.unwrap();
            let t = e.file_type().unwrap();
            if t.is_dir() {
                stack.push(e.path());
            } else if t.is_file() {
                out.push((e.path(), std::fs::read(e.path()).unwrap()));
            }
        }
    }
    out.sort();
    out
}

/// A small run of the paper config into `out`.
fn small_run(cwd: &Path, out: &Path) {
    ok_in(cwd, &["run", &paper_config(), "--episodes", "2", "--steps", "40", "--quiet", "--out", s(out)]);
}

#[test]
fn merge_refuses_a_shard_name_that_would_leave_runs() {
    let dir = scratch("merge-name");
    let shard = dir.join("s0");
    ok_in(
        &dir,
        &["run", &paper_config(), "--episodes", "2", "--steps", "30", "--shard", "0/1", "--quiet", "--out", s(&shard)],
    );
    let manifest = shard.join("shard.json");
    let text = std::fs::read_to_string(&manifest).unwrap();
    let victim = dir.join("victim");
    std::fs::create_dir_all(&victim).unwrap();
    std::fs::write(victim.join("precious.txt"), "keep").unwrap();
    for bad in ["../victim", s(&victim), ".", "a/b"] {
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        v["name"] = serde_json::Value::String(bad.to_owned());
        crate::common::write_sealed(&manifest, &v);
        let err = fails_in(&dir, &["merge", "--quiet", s(&shard)]);
        assert!(err.contains("shard.json") && err.contains("name = ") && err.contains("plain folder name"), "{err}");
    }
    assert_eq!(std::fs::read_to_string(victim.join("precious.txt")).unwrap(), "keep");
    assert!(!dir.join("runs").exists());
}

#[test]
fn a_config_name_that_would_leave_runs_is_refused_by_field() {
    let dir = scratch("config-name");
    let base = std::fs::read_to_string(paper_config()).unwrap();
    for bad in ["../up", "/abs", "..", "tab\\there"] {
        let path = dir.join("bad.toml");
        std::fs::write(&path, format!("name = \"{bad}\"\n{}", base.replace("name = \"paper\"", ""))).unwrap();
        for cmd in ["run", "compare", "tube"] {
            let err = fails_in(&dir, &[cmd, s(&path), "--episodes", "1", "--steps", "5"]);
            assert!(err.contains("bad.toml: name = ") && err.contains("plain folder name"), "{cmd} {bad}: {err}");
        }
    }
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
}

#[test]
fn run_and_merge_refuse_an_out_with_foreign_entries_and_name_them() {
    let dir = scratch("foreign");
    // `--out runs`: a parent of other results, with a file of the user's.
    let runs = dir.join("runs");
    small_run(&dir, &runs.join("paper"));
    std::fs::write(runs.join("notes.md"), "mine").unwrap();
    let before = files(&dir);
    let err = fails_in(&dir, &["run", &paper_config(), "--episodes", "2", "--steps", "40", "--out", s(&runs)]);
    assert!(err.contains("notes.md") && err.contains("did not write"), "{err}");
    let shard = dir.join("s0");
    ok_in(
        &dir,
        &["run", &paper_config(), "--episodes", "2", "--steps", "30", "--shard", "0/1", "--quiet", "--out", s(&shard)],
    );
    let before_merge = files(&dir);
    let err = fails_in(&dir, &["merge", "--quiet", s(&shard), "--out", s(&runs)]);
    assert!(err.contains("notes.md"), "{err}");
    assert_eq!(files(&dir), before_merge);
    assert!(before.iter().all(|f| before_merge.contains(f)));
}

#[test]
fn merge_refuses_an_out_that_is_one_of_its_inputs() {
    let dir = scratch("merge-input");
    let (s0, s1) = (dir.join("s0"), dir.join("s1"));
    for (i, d) in [(0, &s0), (1, &s1)] {
        let spec = format!("{i}/2");
        ok_in(
            &dir,
            &["run", &paper_config(), "--episodes", "4", "--steps", "30", "--shard", &spec, "--quiet", "--out", s(d)],
        );
    }
    let before = files(&dir);
    for out in [s(&s0).to_owned(), format!("{}/.", s(&s1)), "s0".to_owned()] {
        let err = fails_in(&dir, &["merge", "--quiet", s(&s0), s(&s1), "--out", &out]);
        assert!(err.contains("one of the folders being merged"), "{err}");
    }
    assert_eq!(files(&dir), before);
    // A sweep's explicit --out is refused the same way.
    let sweep = dir.join("sweep");
    let cfg = config("configs/sweeps/paper_horizon_excitation.toml");
    ok_in(&dir, &["sweep", &cfg, "--episodes", "1", "--steps", "20", "--shard", "0/2", "--quiet", "--out", s(&sweep)]);
    let err = fails_in(&dir, &["merge", "--quiet", s(&sweep), "--out", s(&sweep)]);
    assert!(err.contains("one of the folders being merged") && err.contains("leave --out out"), "{err}");
}

#[test]
fn the_default_layout_keeps_every_commands_results() {
    let dir = scratch("layout");
    let cfg = paper_config();
    let size = ["--episodes", "2", "--steps", "40", "--quiet"];
    ok_in(&dir, &[&["compare", &cfg][..], &size].concat());
    ok_in(&dir, &[&["run", &cfg][..], &size].concat());
    ok_in(&dir, &[&["tube", &cfg][..], &size].concat());
    let paper = dir.join("runs/paper");
    let compare = files(&paper.join("compare"));
    let tube = files(&paper.join("tube"));
    ok_in(&dir, &[&["run", &cfg][..], &size].concat());
    assert!(paper.join("summary.json").is_file());
    assert_eq!(files(&paper.join("compare")), compare);
    assert_eq!(files(&paper.join("tube")), tube);
    // A sweep and its region share runs/<name>/ the same way.
    let grid = config("configs/sweeps/theorem_region_noise.toml");
    ok_in(&dir, &["region", &grid, "--quiet"]);
    let region = files(&dir.join("runs/theorem_region_noise/region"));
    ok_in(&dir, &["sweep", &grid, "--episodes", "1", "--steps", "10", "--shard", "0/50", "--quiet"]);
    ok_in(&dir, &["region", &grid, "--quiet"]);
    assert_eq!(files(&dir.join("runs/theorem_region_noise/region")), region);
    assert!(dir.join("runs/theorem_region_noise/sweep.json").is_file());
    // A run never replaces a sweep's folder.
    let err = fails_in(&dir, &["run", &cfg, "--episodes", "2", "--steps", "40", "--out", "runs/theorem_region_noise"]);
    assert!(err.contains("sweep.json"), "{err}");
}

#[cfg(unix)]
#[test]
fn every_command_refuses_a_symlinked_out() {
    let dir = scratch("link");
    let real = dir.join("real");
    std::fs::create_dir_all(&real).unwrap();
    std::fs::write(real.join("keep.txt"), "keep").unwrap();
    let link = dir.join("link");
    std::os::unix::fs::symlink(&real, &link).unwrap();
    let cfg = paper_config();
    let grid = config("configs/sweeps/theorem_region_noise.toml");
    let shard = dir.join("s0");
    ok_in(&dir, &["run", &cfg, "--episodes", "2", "--steps", "30", "--shard", "0/1", "--quiet", "--out", s(&shard)]);
    let size = ["--episodes", "2", "--steps", "30", "--quiet", "--out", s(&link)];
    for args in [
        [&["run", &cfg][..], &size].concat(),
        [&["compare", &cfg][..], &size].concat(),
        [&["tube", &cfg][..], &size].concat(),
        [&["sweep", &grid][..], &size].concat(),
        vec!["region", &grid, "--quiet", "--out", s(&link)],
        vec!["merge", s(&shard), "--quiet", "--out", s(&link)],
    ] {
        let err = fails_in(&dir, &args);
        assert!(err.contains("symbolic link"), "{args:?}: {err}");
        assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
        assert_eq!(files(&real), vec![(real.join("keep.txt"), b"keep".to_vec())]);
    }
}

#[test]
fn compare_replaces_its_own_output_whole_and_refuses_foreign_files_before_computing() {
    let dir = scratch("compare");
    let out = dir.join("cmp");
    let size = ["--episodes", "2", "--steps", "40", "--quiet", "--out", s(&out)];
    ok_in(&dir, &[&["compare", &config("configs/compare/paper_c_sweep.toml")][..], &size].concat());
    assert!(out.join("c_sweep.csv").is_file());
    ok_in(&dir, &[&["compare", &paper_config()][..], &size].concat());
    assert!(
        out.join("compare.csv").is_file() && !out.join("c_sweep.csv").exists(),
        "a stale file of the older config stayed"
    );
    std::fs::write(out.join("mine.txt"), "mine").unwrap();
    // Far too long to finish within the test (but within the memory of a
    // small machine, which is checked first): refused before any step.
    let huge = ["--episodes", "1000", "--steps", "100000", "--out", s(&out)];
    for cmd in ["compare", "tube", "run"] {
        let err = fails_in(&dir, &[&[cmd, &paper_config()][..], &huge].concat());
        // compare names the foreign file; the others refuse compare's folder.
        let expected = if cmd == "compare" { "mine.txt" } else { "holds the outputs of `lbmpc compare`" };
        assert!(err.contains(expected), "{cmd}: {err}");
    }
    assert_eq!(std::fs::read_to_string(out.join("mine.txt")).unwrap(), "mine");
}

#[test]
fn an_out_ending_in_a_dot_is_the_folder_itself() {
    let dir = scratch("dot");
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    small_run(&dir, &out.join("."));
    assert!(out.join("summary.json").is_file());
    ok_in(&dir, &["tube", &paper_config(), "--episodes", "4", "--steps", "30", "--quiet", "--out", "t/."]);
    assert!(dir.join("t/tube.csv").is_file());
}

#[test]
fn a_killed_runs_staging_folder_is_cleaned_by_the_next_run() {
    let Ok(host) = std::fs::read_to_string("/proc/sys/kernel/hostname") else { return };
    let dir = scratch("stale");
    let dead = dir.join(".out.tmp-4294967288-0");
    std::fs::create_dir_all(&dead).unwrap();
    std::fs::write(dead.join("ensemble.csv"), "partial").unwrap();
    std::fs::write(dead.join(".lbmpc-staging"), format!("4294967288 {}\n", host.trim())).unwrap();
    let unmarked = dir.join(".out.tmp-4294967287-0");
    std::fs::create_dir_all(&unmarked).unwrap();
    small_run(&dir, &dir.join("out"));
    assert!(!dead.exists() && unmarked.exists());
    let mut left: Vec<String> =
        std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    left.sort();
    assert_eq!(left, vec![".out.tmp-4294967287-0", "out"]);
}

#[test]
fn two_concurrent_compares_into_one_out_leave_one_consistent_folder() {
    let dir = scratch("concurrent");
    let out = dir.join("cmp");
    let spawn = |cfg: String| {
        Command::new(env!("CARGO_BIN_EXE_lbmpc"))
            .args(["compare", &cfg, "--episodes", "2", "--steps", "60", "--quiet", "--out", s(&out)])
            .current_dir(&dir)
            .output()
            .unwrap()
    };
    let (a, b) = std::thread::scope(|t| {
        let a = t.spawn(|| spawn(config("configs/compare/paper_c_sweep.toml")));
        let b = t.spawn(|| spawn(paper_config()));
        (a.join().unwrap(), b.join().unwrap())
    });
    assert!(a.status.success() && b.status.success(), "{} {}", stderr(&a), stderr(&b));
    let marker: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join(".lbmpc-output")).unwrap()).unwrap();
    let mut listed: Vec<PathBuf> =
        marker["files"].as_array().unwrap().iter().map(|f| out.join(f.as_str().unwrap())).collect();
    listed.push(out.join(".lbmpc-output"));
    listed.sort();
    let present: Vec<PathBuf> = files(&out).into_iter().map(|(p, _)| p).collect();
    assert_eq!(present, listed, "files of both runs mixed");
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1, "a staging folder was left");
}

/// What a folder holds before a command writes there.
#[derive(Debug, Clone, Copy)]
enum State {
    Missing,
    Empty,
    Foreign,
    Older,
    Link,
    File,
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    /// Whatever `--out` holds, no command deletes or changes a file it did
    /// not write (an older output of its own kind may be replaced).
    #[test]
    fn no_command_deletes_a_file_it_did_not_write(
        state in prop_oneof![
            Just(State::Missing), Just(State::Empty), Just(State::Foreign),
            Just(State::Older), Just(State::Link), Just(State::File),
        ],
        command in 0usize..4,
        stray in any::<bool>(),
    ) {
        let dir = scratch("prop");
        let out = dir.join("out");
        let elsewhere = dir.join("elsewhere");
        std::fs::create_dir_all(&elsewhere).unwrap();
        std::fs::write(elsewhere.join("keep.txt"), "keep").unwrap();
        let cfg = paper_config();
        let grid = config("configs/sweeps/theorem_region_noise.toml");
        let args: Vec<&str> = match command {
            0 => vec!["run", &cfg, "--episodes", "2", "--steps", "30"],
            1 => vec!["compare", &cfg, "--episodes", "2", "--steps", "30"],
            2 => vec!["tube", &cfg, "--episodes", "4", "--steps", "30"],
            _ => vec!["region", &grid],
        };
        let run = |extra: &[&str]| lbmpc_in(&dir, &[&args[..], &["--quiet", "--out", s(&out)], extra].concat());
        match state {
            State::Missing => {}
            State::Empty => std::fs::create_dir_all(&out).unwrap(),
            State::Foreign => {
                std::fs::create_dir_all(out.join("data")).unwrap();
                std::fs::write(out.join("data/raw.csv"), "raw").unwrap();
            }
            State::Older => prop_assert!(run(&[]).status.success()),
            #[cfg(unix)]
            State::Link => std::os::unix::fs::symlink(&elsewhere, &out).unwrap(),
            #[cfg(not(unix))]
            State::Link => {}
            State::File => std::fs::write(&out, "a file").unwrap(),
        }
        let is_dir = std::fs::symlink_metadata(&out).is_ok_and(|m| m.is_dir());
        if stray && is_dir {
            std::fs::write(out.join("stray.txt"), "mine").unwrap();
        }
        // The files lbmpc wrote (an older output's, listed by its marker).
        let ours: Vec<PathBuf> = match std::fs::read_to_string(out.join(".lbmpc-output")) {
            Ok(text) if is_dir => {
                let m: serde_json::Value = serde_json::from_str(&text).unwrap();
                let mut v: Vec<PathBuf> =
                    m["files"].as_array().unwrap().iter().map(|f| out.join(f.as_str().unwrap())).collect();
                v.push(out.join(".lbmpc-output"));
                v
            }
            _ => Vec::new(),
        };
        let before = files(&dir);
        let done = run(&[]);
        let should_work = matches!(state, State::Missing) || (matches!(state, State::Empty | State::Older) && !stray);
        prop_assert_eq!(done.status.success(), should_work, "{:?}: {}", state, stderr(&done));
        let after = files(&dir);
        for (path, bytes) in before {
            if !ours.contains(&path) {
                prop_assert!(after.contains(&(path.clone(), bytes)), "{} changed or lost", path.display());
            }
        }
        prop_assert!(!std::fs::read_dir(&dir).unwrap().any(|e| e.unwrap().file_name().to_string_lossy().contains(".tmp-")));
    }
}
