//! `lbmpc run --shard i/K` + `lbmpc merge` against unsharded runs (byte for
//! byte), merge refusals, divergence as a result, and `--out` refused
//! before the first step.

use crate::common::{fails, lbmpc, ok, paper_config, stderr};
use std::path::{Path, PathBuf};

fn scratch_in(name: &str) -> PathBuf {
    crate::common::scratch("lbmpc-sim-shard", name)
}

/// `summary.json` without its `timing` object (the only part that may differ).
fn without_timing(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let start = text.find("  \"timing\": {").expect("a timing object");
    let end = start + text[start..].find("  },\n").expect("its end") + 5;
    format!("{}{}", &text[..start], &text[end..])
}

/// Asserts that two run folders hold the same outputs, byte for byte.
fn assert_same_outputs(a: &Path, b: &Path) {
    for f in ["ensemble.csv", "figure.svg", "states.svg", "estimation_error.svg"] {
        let (x, y) = (std::fs::read(a.join(f)).unwrap(), std::fs::read(b.join(f)).unwrap());
        assert!(x == y, "{f} differs between {} and {}", a.display(), b.display());
    }
    assert_eq!(without_timing(&a.join("summary.json")), without_timing(&b.join("summary.json")));
}

fn run_and_merge(dir: &Path, extra: &[&str], shards: usize) {
    run_and_merge_config(dir, &paper_config(), extra, shards);
}

fn run_and_merge_config(dir: &Path, config: &str, extra: &[&str], shards: usize) {
    let whole = dir.join("whole");
    let mut args = vec!["run", config, "--quiet", "--threads", "2", "--out", whole.to_str().unwrap()];
    args.extend_from_slice(extra);
    ok(&args);
    let mut shard_dirs = Vec::new();
    for i in (0..shards).rev() {
        let d = dir.join(format!("s{i}"));
        let spec = format!("{i}/{shards}");
        let mut args = vec!["run", config, "--quiet", "--threads", "1", "--shard", &spec, "--out", d.to_str().unwrap()];
        args.extend_from_slice(extra);
        ok(&args);
        assert!(d.join("shard.json").is_file() && !d.join("ensemble.csv").exists());
        shard_dirs.push(d.display().to_string());
    }
    let merged = dir.join("merged");
    let mut args = vec!["merge", "--quiet", "--out", merged.to_str().unwrap()];
    args.extend(shard_dirs.iter().map(String::as_str));
    ok(&args);
    assert_same_outputs(&whole, &merged);
}

#[test]
fn merged_shards_equal_the_unsharded_run_byte_for_byte() {
    let dir = scratch_in("merge");
    run_and_merge(&dir, &["--episodes", "7", "--steps", "60"], 3);
}

#[test]
fn episodes_diverged_at_step_0_merge_like_the_unsharded_run() {
    // An initial estimate of entries 1e308 makes the first input non-finite:
    // every episode breaks down at t = 0 and records no step, so its final
    // numbers are undefined (null in summary.json).
    let dir = scratch_in("diverged0");
    let text = std::fs::read_to_string(paper_config()).unwrap();
    let config = dir.join("d0.toml");
    std::fs::write(&config, text.replace("a0 = [[1.0, 0.0], [0.0, 1.0]]", "a0 = [[1e308, 1e308], [1e308, 1e308]]"))
        .unwrap();
    run_and_merge_config(&dir, config.to_str().unwrap(), &["--episodes", "5", "--steps", "10"], 2);
    let summary = std::fs::read_to_string(dir.join("merged/summary.json")).unwrap();
    assert_eq!(summary.matches("\"diverged_at\": 0").count(), 5, "{summary}");
}

#[test]
fn merged_shards_equal_the_unsharded_run_with_multi_episode_chunks() {
    // 1100 > 1024 episodes: chunks of 2 episodes, summed chunk by chunk.
    let dir = scratch_in("chunks");
    run_and_merge(&dir, &["--episodes", "1100", "--steps", "4"], 4);
}

#[test]
fn merge_refuses_missing_mixed_and_repeated_shards() {
    let dir = scratch_in("refuse");
    let config = paper_config();
    let shard = |i: usize, seed: &str| {
        let d = dir.join(format!("s{i}-{seed}"));
        let spec = format!("{i}/3");
        ok(&[
            "run",
            &config,
            "--quiet",
            "--episodes",
            "6",
            "--steps",
            "20",
            "--seed",
            seed,
            "--shard",
            &spec,
            "--out",
            d.to_str().unwrap(),
        ]);
        d.display().to_string()
    };
    let (a, b, c) = (shard(0, "1"), shard(2, "1"), shard(1, "2"));
    let out = dir.join("m").display().to_string();
    let err = fails(&["merge", "--out", &out, &a, &b]);
    assert!(err.contains("missing shard 1/3"), "{err}");
    let err = fails(&["merge", "--out", &out, &a, &b, &c]);
    assert!(err.contains("different config"), "{err}");
    let err = fails(&["merge", "--out", &out, &a, &a]);
    assert!(err.contains("is shard 0/3 again"), "{err}");
    assert!(!Path::new(&out).exists());
    // A shard of format 1 (no second moments) is named as such.
    let manifest = Path::new(&a).join("shard.json");
    let text = std::fs::read_to_string(&manifest).unwrap();
    std::fs::write(&manifest, text.replacen("\"format\": 3", "\"format\": 1", 1)).unwrap();
    let err = fails(&["merge", "--out", &out, &a, &b]);
    assert!(err.contains("shard format 1") && err.contains("run the shards again"), "{err}");
    let err = fails(&["run", &config, "--episodes", "6", "--shard", "0/7"]);
    assert!(err.contains("--shard") && err.contains("K ≤ ⌈E/⌈E/1024⌉⌉ = 6"), "{err}");
    // Above 1024 episodes the chunks hold several episodes: 1500 episodes
    // are 750 chunks of 2, so K = 751 is refused although it is below
    // both E and 1024.
    let err = fails(&["run", &config, "--episodes", "1500", "--steps", "1", "--shard", "0/751"]);
    assert!(err.contains("750 chunks of 2 episodes") && err.contains("= 750"), "{err}");
}

#[test]
fn merge_refuses_shards_of_different_platforms_unless_allowed() {
    let dir = scratch_in("platforms");
    let config = paper_config();
    let whole = dir.join("whole");
    ok(&["run", &config, "--quiet", "--episodes", "4", "--steps", "20", "--out", whole.to_str().unwrap()]);
    let shards: Vec<String> = (0..2)
        .map(|i| {
            let d = dir.join(format!("s{i}"));
            let spec = format!("{i}/2");
            let args = ["run", &config, "--quiet", "--episodes", "4", "--steps", "20", "--shard", &spec, "--out"];
            let mut args = args.to_vec();
            args.push(d.to_str().unwrap());
            ok(&args);
            d.display().to_string()
        })
        .collect();
    // Shard 1 as if it had run on a machine whose math differs.
    let manifest = Path::new(&shards[1]).join("shard.json");
    let mut m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&manifest).unwrap()).unwrap();
    let here = m["platform"].as_str().expect("the manifest records the platform").to_owned();
    assert!(here.contains(" math "), "{here}");
    assert_eq!(ok(&["platform"]).trim_end(), here, "`lbmpc platform` prints what the manifest records");
    m["platform"] = serde_json::Value::from("x86_64-linux scalar math 0123456789abcdef");
    crate::common::write_sealed(&manifest, &m);
    let out = dir.join("m");
    let err = fails(&["merge", "--out", out.to_str().unwrap(), &shards[0], &shards[1]]);
    assert!(err.contains("ran on platform `x86_64-linux scalar math 0123456789abcdef`"), "{err}");
    assert!(err.contains(&format!("on `{here}`")) && err.contains("--allow-mixed-platforms"), "{err}");
    assert!(!out.exists());
    let merged =
        lbmpc(&["merge", "--allow-mixed-platforms", "--quiet", "--out", out.to_str().unwrap(), &shards[0], &shards[1]]);
    assert!(merged.status.success(), "{}", stderr(&merged));
    assert!(stderr(&merged).contains("warning: the shards ran on 2 platforms"), "{}", stderr(&merged));
    // The data are this machine's, so the outputs are still the unsharded run's.
    assert_same_outputs(&whole, &out);
}

#[test]
fn a_diverging_closed_loop_is_counted_and_the_other_episodes_complete() {
    let dir = scratch_in("diverge");
    // An integrator under unit noise with a threshold inside its normal
    // range: some episodes cross |x| = 5.2 within 300 steps, others do not.
    let config = dir.join("integrator.toml");
    std::fs::write(
        &config,
        "[system]\na = [[1.0]]\nb = [[1.0]]\n[run]\nsteps = 300\nepisodes = 12\ndivergence_threshold = 5.2\n",
    )
    .unwrap();
    let out = dir.join("out");
    let text = ok(&["run", config.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(text.contains("episodes diverged") && text.contains("diverged at step"), "{text}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let count = summary["divergence"]["episodes"].as_u64().unwrap();
    assert!(count > 0 && count < 12, "{summary}");
    assert!(summary["ensemble"]["final_state_norm"].as_f64().unwrap() <= 5.2);
    let steps: Vec<u64> =
        summary["episodes"].as_array().unwrap().iter().filter_map(|e| e["diverged_at"].as_u64()).collect();
    assert_eq!(steps.len() as u64, count);
    assert!(steps.iter().all(|&t| (1..=300).contains(&t)));
    let csv = std::fs::read_to_string(out.join("ensemble.csv")).unwrap();
    assert!(!csv.contains("NaN") && !csv.contains("inf"));
    let at = csv.lines().next().unwrap().split(',').position(|c| c == "episodes_running").unwrap();
    let running: Vec<u64> = csv.lines().skip(1).map(|l| l.split(',').nth(at).unwrap().parse().unwrap()).collect();
    assert_eq!(running[0], 12);
    assert_eq!(*running.last().unwrap(), 12 - count);
    assert!(running.windows(2).all(|w| w[0] >= w[1]));
}

#[test]
fn tube_of_an_unstable_system_counts_its_diverged_episodes() {
    // |a| = 1.5 with the default bounded input: every episode leaves the
    // divergence threshold (the tube once indexed past a short trace).
    let dir = scratch_in("tube-diverge");
    let config = dir.join("unstable.toml");
    std::fs::write(&config, "[system]\na = [[1.5]]\nb = [[1.0]]\n").unwrap();
    let out = dir.join("out");
    let text =
        ok(&["tube", config.to_str().unwrap(), "--episodes", "6", "--steps", "200", "--out", out.to_str().unwrap()]);
    assert!(text.contains("6 of 6 episodes diverged") && text.contains("STILL GROWING"), "{text}");
    let json = std::fs::read_to_string(out.join("tube.json")).unwrap();
    assert!(!json.contains("null") && !json.contains("NaN"), "{json}");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["diverged_episodes"], 6);
    assert_eq!(v["steady_quantile"], "+∞ (diverged)");
    assert_eq!(v["mpc_fraction"], "undefined");
    assert_eq!(v["settling_time"], "undefined");
    let csv = std::fs::read_to_string(out.join("tube.csv")).unwrap();
    assert_eq!(csv.lines().count(), 202);
    let last = csv.lines().last().unwrap();
    assert_eq!(last, "200,inf,inf,inf,", "{csv}");
    // Every cell is a number, `inf` or (the mean over no running episode) empty.
    for line in csv.lines().skip(1) {
        assert!(line.split(',').all(|c| c.is_empty() || c.parse::<f64>().is_ok()), "{line}");
    }
}

#[test]
fn an_unusable_out_or_oversized_flag_is_refused_before_the_first_step() {
    let dir = scratch_in("out");
    let config = paper_config();
    let file = dir.join("file");
    std::fs::write(&file, "").unwrap();
    let err = fails(&["run", &config, "--out", file.to_str().unwrap()]);
    assert!(err.contains("--out") && err.contains("not a folder"), "{err}");
    let long = dir.join("n".repeat(240));
    let err = fails(&["run", &config, "--out", long.to_str().unwrap()]);
    assert!(err.contains("at most 200"), "{err}");
    // Every command that starts a pool has the same bound (a million threads
    // once loaded the machine for a minute before anything was checked).
    let sweep = format!("{}/../../configs/sweeps/paper_corollary.toml", env!("CARGO_MANIFEST_DIR"));
    for args in [
        vec!["run", &config],
        vec!["compare", &config],
        vec!["tube", &config],
        vec!["sweep", &sweep],
        vec!["region", &sweep],
    ] {
        let out = lbmpc(&[&args[..], &["--threads", "1000000"]].concat());
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(stderr(&out).contains("--threads") && stderr(&out).contains("1..=1024"), "{args:?}: {}", stderr(&out));
    }
    let err = fails(&["run", &config, "--steps", "2000000000"]);
    assert!(err.contains("--steps") && err.contains("1..=1000000000"), "{err}");
}

#[test]
fn a_sweep_counts_diverged_episodes_in_its_table_and_completes_every_combination() {
    let dir = scratch_in("sweep-diverge");
    let config = dir.join("sweep.toml");
    std::fs::write(
        &config,
        "[system]\na = [[1.0]]\nb = [[1.0]]\n[run]\nsteps = 200\nepisodes = 6\n\
         [sweep]\n\"run.divergence_threshold\" = [1e12, 5.2, 0.5]\n",
    )
    .unwrap();
    let out = dir.join("out");
    ok(&["sweep", config.to_str().unwrap(), "--quiet", "--out", out.to_str().unwrap()]);
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let mut lines = csv.lines();
    assert!(lines.next().unwrap().ends_with(",corollary,diverged"));
    let diverged: Vec<u64> = lines.map(|l| l.rsplit(',').next().unwrap().parse().unwrap()).collect();
    // None, some, and (threshold 0.5 under unit noise) all episodes diverge;
    // every combination completes, and one without episodes left has empty
    // metric fields, never NaN.
    assert_eq!(diverged.len(), 3);
    assert!(diverged[0] == 0 && diverged[1] > 0 && diverged[1] < 6 && diverged[2] == 6, "{csv}");
    assert!(!csv.contains("NaN"), "{csv}");
}

#[test]
fn traces_stream_every_episode_to_npy_files_that_agree_with_the_csv() {
    let dir = scratch_in("traces");
    let out = dir.join("out");
    let config = paper_config();
    ok(&["run", &config, "--quiet", "--episodes", "3", "--steps", "40", "--traces", "--out", out.to_str().unwrap()]);
    let read = |name: &str| {
        let bytes = std::fs::read(out.join("traces").join(name)).unwrap();
        assert!(bytes.starts_with(b"\x93NUMPY\x01\x00"));
        let header_len = usize::from(u16::from_le_bytes([bytes[8], bytes[9]]));
        let header = String::from_utf8(bytes[10..10 + header_len].to_vec()).unwrap();
        (header, bytes[10 + header_len..].to_vec())
    };
    let (h, x_norm) = read("x_norm.npy");
    assert!(h.contains("'shape': (3, 41)") && h.contains("'<f8'"), "{h}");
    let (h, x) = read("x.npy");
    assert!(h.contains("'shape': (3, 41, 2)"), "{h}");
    assert_eq!((x_norm.len(), x.len()), (3 * 41 * 8, 3 * 41 * 2 * 8));
    let (h, mpc) = read("mpc.npy");
    assert!(h.contains("'|b1'") && mpc.len() == 3 * 41 && mpc.iter().all(|&b| b <= 1), "{h}");
    let f = |b: &[u8], i: usize| f64::from_le_bytes(b[8 * i..8 * i + 8].try_into().unwrap());
    let csv = std::fs::read_to_string(out.join("ensemble.csv")).unwrap();
    let var_at = csv.lines().next().unwrap().split(',').position(|c| c == "x_norm_var").unwrap();
    for (t, line) in csv.lines().skip(1).enumerate() {
        let mean = (0..3).map(|e| f(&x_norm, e * 41 + t)).sum::<f64>() / 3.0;
        let col: f64 = line.split(',').nth(1).unwrap().parse().unwrap();
        assert!(mean.to_bits() == col.to_bits(), "t = {t}: {mean} vs {col}");
        // Two passes over the traces against the streamed sample variance.
        let var = (0..3).map(|e| (f(&x_norm, e * 41 + t) - mean).powi(2)).sum::<f64>() / 2.0;
        let col: f64 = line.split(',').nth(var_at).unwrap().parse().unwrap();
        assert!((var - col).abs() <= 1e-12 * var, "t = {t}: variance {var} vs {col}");
        let e0 = (f(&x, 2 * t), f(&x, 2 * t + 1));
        assert!((e0.0.hypot(e0.1) - f(&x_norm, t)).abs() <= 1e-12 * f(&x_norm, t).max(1.0));
    }
}

#[test]
fn two_concurrent_runs_into_one_out_leave_one_complete_consistent_folder() {
    let dir = scratch_in("concurrent");
    let out = dir.join("out");
    let config = paper_config();
    let spawn = |seed: &str| {
        std::process::Command::new(env!("CARGO_BIN_EXE_lbmpc"))
            .args(["run", &config, "--quiet", "--episodes", "4", "--steps", "300", "--seed", seed])
            .args(["--out", out.to_str().unwrap()])
            .stdout(std::process::Stdio::null())
            .spawn()
            .unwrap()
    };
    let (mut a, mut b) = (spawn("1"), spawn("2"));
    assert!(a.wait().unwrap().success() && b.wait().unwrap().success());
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let seed = summary["experiment"]["seed"].as_u64().unwrap().to_string();
    let reference = dir.join("reference");
    ok(&[
        "run",
        &config,
        "--quiet",
        "--episodes",
        "4",
        "--steps",
        "300",
        "--seed",
        &seed,
        "--out",
        reference.to_str().unwrap(),
    ]);
    assert_same_outputs(&out, &reference);
    let left: Vec<String> =
        std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert!(left.iter().all(|n| !n.starts_with('.')), "staging folders left: {left:?}");
}
