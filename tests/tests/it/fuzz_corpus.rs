//! Replays the committed cargo-fuzz corpus (`fuzz/corpus/<target>/`) and the
//! regression inputs (`fuzz/regressions/<target>/`, crashes once found)
//! through the fuzz targets' bodies ([`lbmpc_tests::fuzzing`]), so CI checks
//! every input the fuzzers kept, on stable and without libFuzzer.

use std::path::Path;

/// A fuzz target: its name and its body.
type Target = (&'static str, fn(&[u8]));

fn replay(target: &str, body: fn(&[u8])) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz");
    let mut count = 0;
    for kind in ["corpus", "regressions"] {
        let Ok(entries) = std::fs::read_dir(root.join(kind).join(target)) else { continue };
        let mut files: Vec<_> = entries.map(|e| e.unwrap().path()).collect();
        files.sort();
        for file in files {
            let data = std::fs::read(&file).unwrap();
            let outcome = std::panic::catch_unwind(|| body(&data));
            assert!(outcome.is_ok(), "{target}: {} breaks an invariant", file.display());
            count += 1;
        }
    }
    assert!(count > 0, "{target}: no corpus under {}", root.display());
}

/// Open findings (`fuzz/findings/<target>/`, see docs/fuzzing.md) are
/// inputs that still break an invariant: there must be none. A fixed one
/// moves to `fuzz/regressions/<target>/`, which [`replay`] runs.
#[test]
fn no_open_findings() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/findings");
    let open: Vec<_> = walk(&root);
    assert!(open.is_empty(), "open fuzz findings (fix them, then move them to fuzz/regressions/): {open:?}");
}

/// Every file below `dir` (none if it does not exist).
fn walk(dir: &Path) -> Vec<std::path::PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Vec::new() };
    entries.map(|e| e.unwrap().path()).flat_map(|p| if p.is_dir() { walk(&p) } else { vec![p] }).collect()
}

#[test]
fn config_bytes_corpus() {
    replay("config_bytes", lbmpc_tests::fuzzing::config_bytes);
}

#[test]
fn config_structured_corpus() {
    replay("config_structured", lbmpc_tests::fuzzing::config_structured);
}

#[test]
fn evaluate_corpus() {
    replay("evaluate", lbmpc_tests::fuzzing::evaluate_bytes);
}

#[test]
fn fast_solver_corpus() {
    replay("fast_solver", lbmpc_tests::fuzzing::fast_solver_bytes);
}

#[test]
fn shard_manifest_corpus() {
    replay("shard_manifest", lbmpc_tests::fuzzing::shard_manifest_bytes);
}

#[test]
fn sweep_files_corpus() {
    replay("sweep_files", lbmpc_tests::fuzzing::sweep_files_bytes);
}

#[test]
fn shard_folder_corpus() {
    replay("shard_folder", lbmpc_tests::fuzzing::shard_folder_bytes);
}

/// Opt-in random inputs through every target (not coverage-guided; for a
/// machine without cargo-fuzz): `LBMPC_FUZZ_CASES=20000 cargo test --release
/// -p lbmpc-tests -- --ignored fuzz_corpus::`. A failing input is
/// written to `fuzz/findings/<target>/random-<seed>-<case>`.
#[test]
#[ignore = "opt-in: random inputs, minutes"]
fn random_inputs_through_every_target() {
    use rand::{RngExt, SeedableRng};
    let cases: usize = std::env::var("LBMPC_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(2000);
    let seed: u64 = std::env::var("LBMPC_FUZZ_SEED").ok().and_then(|v| v.parse().ok()).unwrap_or(13);
    let targets: [Target; 7] = [
        ("config_bytes", lbmpc_tests::fuzzing::config_bytes),
        ("config_structured", lbmpc_tests::fuzzing::config_structured),
        ("evaluate", lbmpc_tests::fuzzing::evaluate_bytes),
        ("fast_solver", lbmpc_tests::fuzzing::fast_solver_bytes),
        ("shard_manifest", lbmpc_tests::fuzzing::shard_manifest_bytes),
        ("sweep_files", lbmpc_tests::fuzzing::sweep_files_bytes),
        ("shard_folder", lbmpc_tests::fuzzing::shard_folder_bytes),
    ];
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/findings");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut failures = Vec::new();
    for case in 0..cases {
        for (name, body) in targets {
            let len = rng.random_range(0..256);
            let mut data: Vec<u8> = (0..len).map(|_| rng.random()).collect();
            if name == "config_bytes" && rng.random_bool(0.5) {
                // Mutate a real config instead of pure noise.
                let mut text =
                    std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/paper.toml")).unwrap();
                for b in data.iter().take(8) {
                    let at = usize::from(*b) * text.len() / 256;
                    text[at] = data[usize::from(*b) % data.len()];
                }
                data = text;
            }
            if std::panic::catch_unwind(|| body(&data)).is_err() {
                let dir = root.join(name);
                std::fs::create_dir_all(&dir).unwrap();
                std::fs::write(dir.join(format!("random-{seed}-{case}")), &data).unwrap();
                failures.push(format!("{name} case {case}"));
            }
        }
    }
    assert!(failures.is_empty(), "{} failures: {failures:?}", failures.len());
}
