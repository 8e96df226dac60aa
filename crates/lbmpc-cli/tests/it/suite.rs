//! `lbmpc suite` end to end: three small systems give complete
//! leaderboards, byte-identical for 1 and 2 threads, for two shards in
//! their own processes sharing one folder, and when resumed; a diverging
//! plant is a result, not an error.

use crate::common::{lbmpc, stderr, stdout};
use std::path::{Path, PathBuf};

const FILES: [&str; 4] = ["leaderboard.md", "leaderboard.csv", "leaderboard.json", "regret_heatmap.svg"];

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn shipped(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs").join(name)
}

/// The scalar integrator made unstable (a = 1.5) with an input bound too
/// small to hold it: every controller diverges.
fn unstable_config(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(shipped("integrator.toml"))
        .unwrap()
        .replace("name = \"integrator\"", "name = \"unstable\"")
        .replace("a = [[1.0]]", "a = [[1.5]]")
        .replace("u_max = 6.0", "u_max = 0.05")
        .replace("c = 3.0", "c = 0.02");
    let path = dir.join("unstable.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn suite(configs: &[&Path], out: &Path, extra: &[&str]) -> String {
    let mut args = vec!["suite"];
    args.extend(configs.iter().map(|c| s(c)));
    args.extend(["--out", s(out), "--episodes", "3", "--steps", "120"]);
    args.extend(extra);
    let o = lbmpc(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    stdout(&o)
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn suite_is_complete_and_the_same_bytes_for_any_thread_count_sharding_and_resumption() {
    let dir = crate::common::scratch("lbmpc-cli-suite", "bytes");
    let (a, b, c) = (shipped("integrator.toml"), shipped("paper.toml"), shipped("rotation3.toml"));
    let configs = [a.as_path(), b.as_path(), c.as_path()];
    let one = dir.join("one");
    let text = suite(&configs, &one, &["--threads", "1"]);
    assert!(text.contains("suite: 3 systems; 0 already complete, 3 run") && text.contains("mean rank"), "{text}");

    let json: serde_json::Value = serde_json::from_slice(&read(&one.join("leaderboard.json"))).unwrap();
    // Every controller of `compare`: Algorithm 1, the oracle and the baselines.
    let controllers = json["controllers"].as_array().unwrap().len();
    assert!(controllers >= 7 && json["controllers"][0] == "algorithm1", "{}", json["controllers"]);
    let csv = String::from_utf8(read(&one.join("leaderboard.csv"))).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 1 + 3 * controllers, "{csv}");
    let columns = lines[0].split(',').count();
    for line in &lines {
        assert_eq!(line.split(',').count(), columns, "{line}");
        for bad in ["NaN", "null", "inf"] {
            assert!(!line.contains(bad), "{line}");
        }
    }
    let systems = json["systems"].as_array().unwrap();
    let names: Vec<&str> = systems.iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["integrator", "paper", "rotation3"]);
    for system in systems {
        let cells = system["controllers"].as_array().unwrap();
        assert_eq!(cells.len(), controllers);
        let oracle = cells.iter().find(|c| c["controller"] == "oracle").unwrap();
        // The reference against itself on the same noise: exactly zero.
        assert_eq!(oracle["regret"]["mean"], 0.0);
        assert!(oracle.get("rank").is_none());
        assert!(system["premises"]["a_norm"].is_number());
    }
    assert_eq!(json["standings"].as_array().unwrap().len(), controllers - 1);
    let md = String::from_utf8(read(&one.join("leaderboard.md"))).unwrap();
    for name in names {
        assert!(md.contains(&format!("\n## {name}\n")), "{md}");
    }
    let leaderboard = [&md, &csv, &String::from_utf8(read(&one.join("leaderboard.json"))).unwrap()];
    assert!(leaderboard.iter().all(|t| !t.contains("null") && !t.contains("NaN")));

    let two = dir.join("two");
    suite(&configs, &two, &["--threads", "2"]);
    let sharded = dir.join("sharded");
    let first = suite(&configs, &sharded, &["--shard", "0/2", "--threads", "2"]);
    assert!(first.contains("2 of 3 systems complete") && first.contains("missing: 1"), "{first}");
    assert!(!sharded.join("leaderboard.csv").exists());
    suite(&configs, &sharded, &["--shard", "1/2", "--threads", "1"]);
    let resumed = suite(&configs, &sharded, &[]);
    assert!(resumed.contains("3 already complete, 0 run"), "{resumed}");
    let per_system: Vec<String> =
        (0..3).flat_map(|i| ["regret.svg", "states.svg"].map(|f| format!("systems/{i}/{f}"))).collect();
    for f in FILES.iter().copied().chain(per_system.iter().map(String::as_str)) {
        let reference = read(&one.join(f));
        for other in [&two, &sharded] {
            assert!(read(&other.join(f)) == reference, "{f} differs in {}", other.display());
        }
    }

    // Another suite (other configs) is refused in that folder.
    let o = lbmpc(&["suite", s(&a), "--out", s(&one), "--episodes", "3", "--steps", "120"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("holds a different suite"), "{}", stderr(&o));
}

#[test]
fn a_diverging_plant_is_a_result_not_an_error() {
    let dir = crate::common::scratch("lbmpc-cli-suite", "diverging");
    let unstable = unstable_config(&dir);
    let integrator = shipped("integrator.toml");
    let out = dir.join("out");
    let text = suite(&[&unstable, &integrator], &out, &[]);
    assert!(text.contains("unstable") && text.contains("Assumption 2 fails") && text.contains("diverged:"), "{text}");
    let md = String::from_utf8(read(&out.join("leaderboard.md"))).unwrap();
    let section = &md[md.find("## unstable").unwrap()..md.find("## integrator").unwrap()];
    assert!(section.contains("‖A‖₂ = 1.500000 > 1"), "{section}");
    for row in section.lines().filter(|l| l.starts_with("| ") && !l.starts_with("| controller")) {
        assert!(row.contains("diverged at "), "{row}");
    }
    let json: serde_json::Value = serde_json::from_slice(&read(&out.join("leaderboard.json"))).unwrap();
    let system = &json["systems"][0];
    assert_eq!(system["premises"]["assumption2"], "fails");
    for cell in system["controllers"].as_array().unwrap() {
        assert_eq!(cell["diverged"], 3, "{cell}");
        assert!(cell["diverged_at"].as_u64().is_some(), "{cell}");
    }
    let svg = String::from_utf8(read(&out.join("regret_heatmap.svg"))).unwrap();
    assert!(svg.contains("diverged at "));
    for f in FILES {
        let t = String::from_utf8(read(&out.join(f))).unwrap();
        assert!(!t.contains("null") && !t.contains("NaN"), "{f}");
    }
}
