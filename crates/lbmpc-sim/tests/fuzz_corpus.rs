//! Replays the committed cargo-fuzz corpus (`fuzz/corpus/<target>/`) and the
//! regression inputs (`fuzz/regressions/<target>/`, crashes once found)
//! through the fuzz targets' bodies ([`lbmpc_sim::fuzzing`]), so CI checks
//! every input the fuzzers kept, on stable and without libFuzzer.

use std::path::Path;

fn replay(target: &str, body: fn(&[u8])) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz");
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

#[test]
fn config_bytes_corpus() {
    replay("config_bytes", lbmpc_sim::fuzzing::config_bytes);
}

#[test]
fn config_structured_corpus() {
    replay("config_structured", lbmpc_sim::fuzzing::config_structured);
}

#[test]
fn evaluate_corpus() {
    replay("evaluate", lbmpc_sim::fuzzing::evaluate_bytes);
}

#[test]
fn fast_solver_corpus() {
    replay("fast_solver", lbmpc_sim::fuzzing::fast_solver_bytes);
}
