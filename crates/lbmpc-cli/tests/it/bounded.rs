//! Every input bounded before work starts, and messages that name the
//! right thing once: config files have a size cap, counts from flags have
//! ranges, `sweep`, `compare` and `tube` check their memory up front,
//! shard and sweep files carry a checksum and are checked field by field.

use crate::common::{fails, lbmpc, ok, paper_config, stderr};
use lbmpc_sim::checksum::{seal, unseal};
use std::path::{Path, PathBuf};

fn scratch_in(name: &str) -> PathBuf {
    crate::common::scratch("lbmpc-bounded", name)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn sweep_config(dir: &Path) -> PathBuf {
    let path = dir.join("grid.toml");
    let text = std::fs::read_to_string(paper_config()).unwrap();
    std::fs::write(&path, format!("{text}\n[sweep]\n\"controller.c\" = [0.5, 1.0]\n")).unwrap();
    path
}

/// Whether this machine reports its available memory (the estimates are
/// checked against it; elsewhere nothing is refused for memory).
fn memory_known() -> bool {
    lbmpc_sim::resources::available_memory().is_some()
}

#[test]
fn a_config_larger_than_the_cap_is_refused_without_reading_it_whole() {
    let dir = scratch_in("cap");
    let cap = lbmpc_sim::load::MAX_CONFIG_BYTES;
    // One byte over the cap: refused; /dev/zero (endless) as quickly.
    let big = dir.join("big.toml");
    std::fs::write(&big, vec![b'#'; cap as usize + 1]).unwrap();
    for config in [s(&big), "/dev/zero"] {
        for command in ["run", "sweep", "bounds"] {
            let err = fails(&[command, config]);
            assert!(err.contains(config) && err.contains("larger than 4 MiB (4194304 bytes)"), "{err}");
        }
    }
    // At the cap: read (and refused only for its contents).
    std::fs::write(&big, vec![b'#'; cap as usize]).unwrap();
    let err = fails(&["bounds", s(&big)]);
    assert!(!err.contains("larger than") && err.contains("system"), "{err}");
}

#[test]
fn the_os_reason_of_an_io_error_is_printed_once() {
    let err = fails(&["run", "/nonexistent/lbmpc.toml"]);
    assert_eq!(err.matches("No such file or directory").count(), 1, "{err}");
    assert_eq!(err.matches("os error 2").count(), 1, "{err}");
}

#[test]
fn merge_names_a_missing_or_foreign_first_folder() {
    let dir = scratch_in("merge-missing");
    let missing = dir.join("no-such-shard");
    let err = fails(&["merge", s(&missing), "--out", s(&dir.join("out"))]);
    assert!(err.contains(&format!("{}: cannot open the folder to merge", missing.display())), "{err}");
    assert!(!err.contains("sweep.json"), "{err}");
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let err = fails(&["merge", s(&empty)]);
    assert!(err.contains("is neither a sweep folder") && err.contains(s(&empty)), "{err}");
}

#[test]
fn check_samples_respect_their_documented_range() {
    let config = paper_config();
    for bad in ["0", "100000001", "1000000000000"] {
        let out = lbmpc(&["check", &config, "--samples", bad]);
        assert_eq!(out.status.code(), Some(2), "--samples {bad} was accepted");
        let err = stderr(&out);
        assert!(err.contains("--samples") && err.contains("1..=100000000"), "{err}");
    }
}

#[test]
fn compare_config_errors_show_values_as_written() {
    let dir = scratch_in("lqr-q");
    let config = dir.join("q.toml");
    let base = "[system]\na = [[1.0, 0.1], [0.0, 1.0]]\nb = [[0.0], [1.0]]\n[compare]\n";
    for (lqr_q, shown) in [("[[1.0, 2.0], [0.0, 1.0]]", "[[1, 2], [0, 1]]"), ("[[1.0, 2.0], [1.0]]", "[[1, 2], [1]]")] {
        std::fs::write(&config, format!("{base}lqr_q = {lqr_q}\n")).unwrap();
        // `run` validates [compare] too.
        for command in ["compare", "run"] {
            let err = fails(&[command, s(&config), "--out", s(&dir.join("out"))]);
            assert!(err.contains(&format!("compare.lqr_q = {shown}:")), "{err}");
            assert!(!err.contains("Some(") && !err.contains("Matrix("), "{err}");
        }
    }
    std::fs::write(&config, format!("{base}points = 1000000000000\n")).unwrap();
    let err = fails(&["compare", s(&config)]);
    assert!(err.contains("compare.points = 1000000000000: must be in 2..=1000000"), "{err}");
}

#[test]
fn sweep_compare_and_tube_refuse_what_does_not_fit_in_memory_up_front() {
    if !memory_known() {
        return;
    }
    let dir = scratch_in("memory");
    let config = paper_config();
    let grid = sweep_config(&dir);
    let cases: [(&str, Vec<&str>, &str); 4] = [
        ("sweep", vec!["sweep", s(&grid), "--steps", "1000000000"], "--steps"),
        ("sweep", vec!["sweep", s(&grid), "--steps", "300000000"], "--steps"),
        ("comparison", vec!["compare", &config, "--episodes", "100000000"], "--episodes"),
        ("tube", vec!["tube", &config, "--episodes", "100000000", "--steps", "1000"], "--episodes"),
    ];
    for (what, mut args, flag) in cases {
        let out = dir.join("out");
        args.extend(["--out", s(&out)]);
        let err = fails(&args);
        assert!(err.starts_with(&format!("error: {flag}: the {what} needs about ")), "{err}");
        assert!(err.contains("available; it would fit with") && err.contains(&format!("{flag} ≤ ")), "{err}");
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
}

/// Two shard folders of a 4-episode run.
fn two_shards(dir: &Path) -> (PathBuf, PathBuf) {
    let config = paper_config();
    let (a, b) = (dir.join("s0"), dir.join("s1"));
    for (i, d) in [(0, &a), (1, &b)] {
        let spec = format!("{i}/2");
        let args =
            ["run", &config, "--episodes", "4", "--steps", "30", "--threads", "1", "--shard", &spec, "--out", s(d)];
        ok(&args);
    }
    (a, b)
}

/// Rewrites `path` with `edit` applied to its contents and a fresh checksum
/// (as a tool that knows the format would): the field checks, not the
/// checksum, must then refuse it.
fn edit_sealed(path: &Path, edit: &dyn Fn(&str) -> String) {
    let body = unseal(&std::fs::read_to_string(path).unwrap()).unwrap();
    let edited = edit(&body);
    assert_ne!(edited, body, "the edit changed nothing in {}", path.display());
    std::fs::write(path, seal(&edited)).unwrap();
}

#[test]
fn tampered_shard_manifests_and_counts_are_refused_naming_file_and_field() {
    let dir = scratch_in("shard-tamper");
    let (a, b) = two_shards(&dir);
    let manifest = a.join("shard.json");
    let original = std::fs::read_to_string(&manifest).unwrap();
    let out = dir.join("merged");
    let merge = || fails(&["merge", s(&a), s(&b), "--out", s(&out), "--quiet"]);
    let cases: [(&str, &str, &str); 6] = [
        ("\"count\": 2,", "\"count\": 0,", "count = 0: must be in 1..=4"),
        ("\"count\": 2,", "\"count\": 1000000000000000000,", "count = 1000000000000000000: must be in 1..=4"),
        ("\"count\": 2,", "\"count\": NaN,", "not a shard manifest"),
        ("\"index\": 0,", "\"index\": 5,", "index = 5: must be in 0..2"),
        ("\"episodes\": 2,", "\"episodes\": 3,", "first_episode = 0, episodes = 3"),
        ("\"threads\": 1,", "\"threads\": 0,", "threads = 0: must be in 1..=1024"),
    ];
    for (from, to, expected) in cases {
        std::fs::write(&manifest, &original).unwrap();
        edit_sealed(&manifest, &|t| t.replacen(from, to, 1));
        let err = merge();
        assert!(err.contains(&format!("{}: ", manifest.display())) && err.contains(expected), "{to}: {err}");
        assert!(!out.exists());
    }
    // An edit without a new checksum, and a manifest without one (as an
    // older lbmpc wrote), are refused as such.
    std::fs::write(&manifest, original.replacen("\"count\": 2,", "\"count\": 0,", 1)).unwrap();
    let err = merge();
    assert!(err.contains("checksum") && err.contains("does not match"), "{err}");
    std::fs::write(&manifest, format!("{}\n", unseal(&original).unwrap())).unwrap();
    let err = merge();
    assert!(err.contains("checksum: missing"), "{err}");
    std::fs::write(&manifest, &original).unwrap();
    // The binary counts: an episode count at t of the bits of NaN (which
    // made mpc_fraction 2.3e18), or more episodes than the shard has.
    let counts = a.join("mpc.u64");
    let good = std::fs::read(&counts).unwrap();
    let mut bad = good.clone();
    bad[8..16].copy_from_slice(&f64::NAN.to_bits().to_le_bytes());
    std::fs::write(&counts, &bad).unwrap();
    let err = merge();
    assert!(err.contains(&format!("{}: count at t = 1 is 9221120237041090560", counts.display())), "{err}");
    std::fs::write(&counts, &good).unwrap();
    let moments = a.join("moments.bin");
    let good = std::fs::read(&moments).unwrap();
    let mut bad = good.clone();
    bad[0..8].copy_from_slice(&3u64.to_le_bytes());
    std::fs::write(&moments, &bad).unwrap();
    let err = merge();
    assert!(err.contains("moments.bin: chunk 0: count at t = 0 is 3, more than its 1 episodes"), "{err}");
    std::fs::write(&moments, &good).unwrap();
    // Untouched, they merge.
    ok(&["merge", s(&a), s(&b), "--out", s(&out), "--quiet"]);
}

#[test]
fn tampered_sweep_files_are_refused_naming_file_and_field() {
    let dir = scratch_in("sweep-tamper");
    let grid = sweep_config(&dir);
    let (a, b) = (dir.join("a"), dir.join("b"));
    for (i, d) in [(0, &a), (1, &b)] {
        let spec = format!("{i}/2");
        ok(&["sweep", s(&grid), "--episodes", "2", "--steps", "20", "--shard", &spec, "--out", s(d), "--quiet"]);
    }
    let out = dir.join("merged");
    let merge = || fails(&["merge", s(&a), s(&b), "--out", s(&out), "--quiet"]);
    // A result row that is not the row of its stored numbers (it would go
    // into sweep.csv verbatim), with and without a new checksum.
    let result = b.join("runs/1/result.json");
    let original = std::fs::read_to_string(&result).unwrap();
    // A 9 before the first metric (after the index and the value of C).
    let row = |t: &str| {
        let start = t.find("\"row\": \"").unwrap() + 8;
        let at = start + t[start..].match_indices(',').nth(1).unwrap().0 + 1;
        format!("{}9{}", &t[..at], &t[at..])
    };
    edit_sealed(&result, &row);
    let err = merge();
    assert!(err.contains(&format!("{}: row: column final_state_norm is", result.display())), "{err}");
    std::fs::write(&result, row(&original)).unwrap();
    let err = merge();
    assert!(err.contains("checksum") && err.contains("does not match"), "{err}");
    // Another combination's parameter value.
    std::fs::write(&result, &original).unwrap();
    edit_sealed(&result, &|t| t.replacen("\"value\": 1.0", "\"value\": 0.5", 1));
    let err = merge();
    assert!(err.contains("parameters[0]: controller.c = 0.5, but combination 1 has controller.c = 1.0"), "{err}");
    std::fs::write(&result, &original).unwrap();
    // The manifest's combination count.
    let manifest = a.join("sweep.json");
    let text = std::fs::read_to_string(&manifest).unwrap();
    for (count, expected) in [("0", "combinations = 0"), ("1000000000000000000", "combinations = 1000000000000000000")]
    {
        edit_sealed(&manifest, &|t| t.replacen("\"combinations\": 2,", &format!("\"combinations\": {count},"), 1));
        let err = merge();
        assert!(err.contains(&format!("{}: {expected}: must be the product", manifest.display())), "{err}");
        std::fs::write(&manifest, &text).unwrap();
    }
    // A resumed sweep refuses the tampered result too, rather than taking
    // its row.
    edit_sealed(&result, &row);
    let err = fails(&["sweep", s(&grid), "--episodes", "2", "--steps", "20", "--shard", "1/2", "--out", s(&b)]);
    assert!(err.contains("row: column final_state_norm"), "{err}");
    std::fs::write(&result, &original).unwrap();
    ok(&["merge", s(&a), s(&b), "--out", s(&out), "--quiet"]);
    assert!(out.join("sweep.csv").is_file());
}
