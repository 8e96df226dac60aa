//! The bodies of the fuzz targets in `fuzz/` (cargo-fuzz), here so that
//! `cargo test` replays the committed corpus through exactly the same code
//! (`tests/tests/it/fuzz_corpus.rs`) without nightly.
//!
//! Each function panics only when an invariant is broken:
//!
//! - [`config_bytes`], [`config_structured`]: loading never panics; every
//!   error is one line; an accepted config runs a short ensemble with
//!   ‖u_t‖∞ ≤ u_max and no NaN in `ensemble.csv`.
//! - [`evaluate_bytes`]: `evaluate` with arbitrary finite states and
//!   estimates never panics, returns no NaN, and keeps the MPC inputs
//!   within u_max − C.
//! - [`fast_solver_bytes`]: the fast solver on arbitrary finite problems
//!   never panics; a `solved` status comes with finite inputs within the
//!   bound, a value that matches the exact cost of those inputs, and a
//!   value no worse than Clarabel's (when Clarabel solves it) beyond the
//!   tolerance [`SOLVED_LOG_GAP`].

use std::fmt::Write as _;
use std::path::Path;

use faer::Mat;
use lbmpc_mpc::{MpcCost, MpcProblem, MpcSolver, SolveStatus, Solver, SolverKind};

use lbmpc_sim::load::parse_config;
use lbmpc_sim::{Experiment, Overrides, RunOptions, run_ensemble};
use lbmpc_studies::evaluate;

/// A "solved" fast solution may exceed Clarabel's optimal ln Y_MPC by at
/// most this (absolute, in log space, i.e. a relative gap in Y_MPC): both
/// solvers stop at relative tolerances far below it.
pub const SOLVED_LOG_GAP: f64 = 1e-5;

/// Reads structure from fuzz bytes: zeros once exhausted.
struct Bytes<'a> {
    data: &'a [u8],
}

impl Bytes<'_> {
    fn u8(&mut self) -> u8 {
        match self.data.split_first() {
            Some((&b, rest)) => {
                self.data = rest;
                b
            }
            None => 0,
        }
    }

    fn below(&mut self, n: usize) -> usize {
        usize::from(self.u8()) % n.max(1)
    }

    fn bool(&mut self) -> bool {
        self.u8() & 1 == 1
    }

    /// A number: often a "nice" one, sometimes any finite bit pattern.
    fn number(&mut self) -> f64 {
        const NICE: [f64; 16] =
            [0.0, 1.0, -1.0, 0.5, -0.5, 2.0, 0.1, 3.0, 6.0, 1e-8, -1e-8, 1e3, -1e3, 1e12, 1e-300, 0.99];
        match self.below(4) {
            0..=1 => NICE[self.below(NICE.len())],
            2 => (f64::from(self.u8()) - 128.0) / 16.0,
            _ => {
                let mut b = [0u8; 8];
                for x in &mut b {
                    *x = self.u8();
                }
                let v = f64::from_le_bytes(b);
                if v.is_finite() { v } else { 1.0 }
            }
        }
    }

    fn int(&mut self) -> i64 {
        const INTS: [i64; 10] = [0, 1, 2, 3, 5, -1, 18, 1000, 1001, i64::MAX];
        if self.bool() { INTS[self.below(INTS.len())] } else { i64::from(self.u8()) }
    }
}

fn toml_number(v: f64) -> String {
    // TOML floats need a dot or an exponent; Debug prints both forms right.
    format!("{v:?}")
}

fn matrix(b: &mut Bytes<'_>, rows: usize, cols: usize) -> String {
    let rows: Vec<String> = (0..rows)
        .map(|_| format!("[{}]", (0..cols).map(|_| toml_number(b.number())).collect::<Vec<_>>().join(", ")))
        .collect();
    format!("[{}]", rows.join(", "))
}

fn vector(b: &mut Bytes<'_>, len: usize) -> String {
    format!("[{}]", (0..len).map(|_| toml_number(b.number())).collect::<Vec<_>>().join(", "))
}

/// A TOML config built from `data` along the schema of docs/spec.md §8:
/// sections and keys of the right names (now and then a wrong one), values
/// of the right kinds (now and then not), sizes that may disagree.
pub fn structured_toml(data: &[u8]) -> String {
    let mut b = Bytes { data };
    let n = 1 + b.below(3);
    let m = 1 + b.below(n);
    let mut t = String::new();
    let (rn, cn) = if b.below(8) == 0 { (n, 1 + b.below(3)) } else { (n, n) };
    let _ = writeln!(t, "[system]\na = {}\nb = {}", matrix(&mut b, rn, cn), matrix(&mut b, n, m));
    if b.bool() {
        t.push_str("[controller]\n");
        for key in ["u_max", "c", "q", "c_mpc", "c_db", "c3"] {
            if b.bool() {
                let _ = writeln!(t, "{key} = {}", toml_number(b.number()));
            }
        }
        for key in ["horizon", "kappa"] {
            match b.below(4) {
                0 => {}
                1 if key == "kappa" => t.push_str("kappa = \"auto\"\n"),
                _ => {
                    let _ = writeln!(t, "{key} = {}", b.int());
                }
            }
        }
        match b.below(4) {
            0 => {}
            1 => {
                let _ = writeln!(t, "r = {}", toml_number(b.number()));
            }
            2 => {
                let len = 1 + b.below(4);
                let _ = writeln!(t, "r = {}", vector(&mut b, len));
            }
            _ => {
                let k = 1 + b.below(4);
                let _ = writeln!(t, "r = {}", matrix(&mut b, k, k));
            }
        }
        if b.bool() {
            t.push_str(if b.bool() { "solver = \"clarabel\"\n" } else { "solver = \"fastest\"\n" });
        }
    }
    if b.bool() {
        let kinds = ["gaussian", "uniform", "rademacher", "student_t", "cauchy"];
        let kind = kinds[b.below(kinds.len())];
        let _ = writeln!(t, "[noise]\nkind = \"{kind}\"");
        let key = match kind {
            "gaussian" => "std",
            "uniform" => "half_width",
            _ => "scale",
        };
        let _ = writeln!(t, "{key} = {}", toml_number(b.number()));
        if kind == "student_t" {
            let _ = writeln!(t, "dof = {}", toml_number(b.number()));
        }
    }
    if b.bool() {
        let _ = writeln!(t, "[run]\nsteps = {}\nepisodes = {}\nseed = {}", b.int(), b.int(), b.u8());
        if b.bool() {
            let len = n + usize::from(b.below(8) == 0);
            let _ = writeln!(t, "x0 = {}", vector(&mut b, len));
        }
        if b.bool() {
            let _ = writeln!(t, "divergence_threshold = {}", toml_number(b.number()));
        }
    }
    if b.bool() {
        let _ = writeln!(t, "[estimator]\npsi = {}\nrefactor_every = {}", toml_number(b.number()), b.int());
    }
    if b.bool() {
        let _ = writeln!(t, "[bounds]\nxi = {}\nsamples = {}", toml_number(b.number()), b.int());
    }
    if b.below(16) == 0 {
        t.push_str("[extra]\nkey = 1\n");
    }
    t
}

/// Loads `text` as a config; if accepted, runs 2 episodes × ≤ 30 steps and
/// checks the outputs.
pub fn config_text(text: &str) {
    let file = Path::new("fuzz.toml");
    let exp = match parse_config(text, file).and_then(|c| Experiment::from_config(c, file)) {
        Ok(exp) => exp,
        Err(e) => {
            let msg = e.to_string();
            assert!(!msg.contains('\n'), "a multi-line error: {msg:?}");
            return;
        }
    };
    let mut exp = exp;
    let steps = exp.run.steps.min(30);
    exp.apply(&Overrides { episodes: Some(2), steps: Some(steps), seed: None }).expect("small overrides are valid");
    let ens = match run_ensemble(&exp, &RunOptions { threads: Some(1), progress: false }) {
        Ok(ens) => ens,
        Err(e) => panic!("an accepted config failed to run: {e}"),
    };
    let u_max = exp.controller.switch.u_max;
    for e in &ens.episodes {
        assert!(e.max_abs_input <= u_max, "‖u‖∞ = {} > u_max = {u_max}", e.max_abs_input);
    }
    let csv = lbmpc_sim::ensemble_csv(&ens);
    assert!(!csv.contains("NaN"), "NaN in ensemble.csv");
}

/// Fuzz target `config_bytes`: arbitrary bytes as a config file.
pub fn config_bytes(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        config_text(text);
    }
}

/// Fuzz target `config_structured`: a schema-shaped config from the bytes.
pub fn config_structured(data: &[u8]) {
    config_text(&structured_toml(data));
}

fn system(b: &mut Bytes<'_>) -> (usize, usize, Mat<f64>, Mat<f64>) {
    let n = 1 + b.below(3);
    let m = 1 + b.below(n);
    let mut a = Mat::zeros(n, n);
    for j in 0..n {
        for i in 0..n {
            a[(i, j)] = b.number();
        }
    }
    let mut bm = Mat::zeros(n, m);
    for j in 0..m {
        for i in 0..n {
            bm[(i, j)] = b.number();
        }
    }
    (n, m, a, bm)
}

fn rows(m: &Mat<f64>) -> String {
    let r: Vec<String> = (0..m.nrows())
        .map(|i| format!("[{}]", (0..m.ncols()).map(|j| toml_number(m[(i, j)])).collect::<Vec<_>>().join(", ")))
        .collect();
    format!("[{}]", r.join(", "))
}

/// Fuzz target `evaluate`: `evaluate` at an arbitrary finite state with an
/// arbitrary finite estimate (on a controllable true system from the bytes).
pub fn evaluate_bytes(data: &[u8]) {
    let mut b = Bytes { data };
    let (n, _, a, bm) = system(&mut b);
    let mut ea = a.clone();
    let mut eb = bm.clone();
    for j in 0..n {
        for i in 0..n {
            if b.bool() {
                ea[(i, j)] = b.number();
            }
        }
    }
    for j in 0..bm.ncols() {
        for i in 0..n {
            if b.bool() {
                eb[(i, j)] = b.number();
            }
        }
    }
    let solver = if b.below(4) == 0 { "clarabel" } else { "fast" };
    let text = format!(
        "[system]\na = {}\nb = {}\n[controller]\nsolver = \"{solver}\"\n[estimate]\na = {}\nb = {}\n",
        rows(&a),
        rows(&bm),
        rows(&ea),
        rows(&eb)
    );
    let file = Path::new("fuzz.toml");
    let Ok(exp) = parse_config(&text, file).and_then(|c| Experiment::from_config(c, file)) else { return };
    let state: Vec<f64> = (0..n).map(|_| b.number()).collect();
    let Ok(eval) = evaluate(&exp, &state, None) else { return };
    let bound = exp.controller.switch.nominal_bound();
    for &u in &eval.mpc.u {
        assert!(u.is_finite() && u.abs() <= bound * (1.0 + 1e-12), "MPC input {u} outside ±{bound}");
    }
    for &u in &eval.deadbeat.u {
        assert!(!u.is_nan(), "NaN deadbeat input");
    }
    for v in [eval.mpc.log_value, eval.deadbeat.log_cost, eval.log_lower_bound] {
        assert!(!v.is_nan(), "NaN in the evaluation: {eval:?}");
    }
    let json = serde_json::to_string(&eval).expect("the evaluation serializes");
    assert!(!json.contains("NaN") && !json.contains("null"), "{json}");
}

/// The problem and state the `fast_solver` target decodes from `data`
/// (`None` when the bytes give no well-posed problem): controllable (Â, B̂),
/// Q, R = r·I, N ∈ 2..=20, the bound and x₀.
pub fn fast_solver_problem(data: &[u8]) -> Option<(MpcProblem, Vec<f64>)> {
    let mut b = Bytes { data };
    let (n, m, a, bm) = system(&mut b);
    let Ok(Some(kappa)) = lbmpc_plant::reachability_index(a.as_ref(), bm.as_ref()) else { return None };
    let p = kappa * m;
    let q = b.number().abs().max(1e-6);
    let r_scale = b.number().abs().max(1e-6);
    let r = Mat::from_fn(p, p, |i, j| if i == j { r_scale } else { 0.0 });
    let horizon = 2 + b.below(19);
    let bound = b.number().abs().max(1e-3);
    let cost = MpcCost::builder(r).q(q).horizon(horizon).bound(bound).build().ok()?;
    let problem = MpcProblem::new(a.as_ref(), bm.as_ref(), kappa, cost).ok()?;
    let x0: Vec<f64> = (0..n).map(|_| b.number()).collect();
    Some((problem, x0))
}

/// Fuzz target `fast_solver`: the fast solver on an arbitrary finite,
/// well-posed MPC problem (controllable (Â, B̂), Q, R, N, bound from the bytes).
pub fn fast_solver_bytes(data: &[u8]) {
    let Some((problem, x0)) = fast_solver_problem(data) else { return };
    let bound = problem.cost().bound();
    let Ok(mut fast) = Solver::of_kind(SolverKind::Fast) else { return };
    let Ok(info) = fast.solve(&problem, &x0) else { return };
    let u = fast.inputs();
    assert!(!info.log_value.is_nan(), "NaN value, status {:?}", info.status);
    if info.status != SolveStatus::Solved {
        return;
    }
    for &ui in u {
        assert!(ui.is_finite() && ui.abs() <= bound * (1.0 + 1e-12), "solved input {ui} outside ±{bound}");
    }
    if let Ok(exact) = problem.cost_of(&x0, u) {
        let tol = 1e-9 * exact.log_value.abs().max(1.0);
        // Equal infinities (Y = 0 at x₀ = 0) agree; their difference is NaN.
        let agree =
            exact.log_value.total_cmp(&info.log_value).is_eq() || (exact.log_value - info.log_value).abs() <= tol;
        assert!(agree, "reported {} vs exact {}", info.log_value, exact.log_value);
    }
    let Ok(mut reference) = Solver::of_kind(SolverKind::Clarabel) else { return };
    if let Ok(r) = reference.solve(&problem, &x0) {
        if r.status == SolveStatus::Solved && r.log_value.is_finite() {
            let gap = info.log_value - r.log_value;
            assert!(
                gap <= SOLVED_LOG_GAP * r.log_value.abs().max(1.0),
                "'solved' but ln Y = {} exceeds Clarabel's {} by {gap}",
                info.log_value,
                r.log_value
            );
        }
    }
}

/// `data` as text twice: as given, and with a fresh checksum
/// ([`lbmpc_sim::checksum`]) so that the fuzzer reaches the field checks
/// behind it; nothing if it is not UTF-8.
fn as_written_and_sealed(data: &[u8]) -> Vec<String> {
    let Ok(text) = std::str::from_utf8(data) else { return Vec::new() };
    let body = lbmpc_sim::checksum::unseal(text).unwrap_or_else(|_| text.to_owned());
    vec![text.to_owned(), lbmpc_sim::checksum::seal(&body)]
}

/// An error of a reader: one line that names the file it read.
fn one_line_naming(e: &lbmpc_sim::SimError, file: &str) {
    let text = e.to_string();
    assert!(!text.contains('\n'), "{text}");
    assert!(text.contains(file), "{text}");
}

/// Fuzz target `shard_manifest`: `merge`'s reader of `shard.json` on
/// arbitrary bytes never panics and refuses with one line naming the file.
pub fn shard_manifest_bytes(data: &[u8]) {
    for text in as_written_and_sealed(data) {
        if let Err(e) = lbmpc_sim::shard::check_manifest_text(&text, Path::new("s0/shard.json")) {
            one_line_naming(&e, "s0/shard.json");
        }
    }
}

/// Fuzz target `sweep_files`: the readers of a sweep's `sweep.json` and of
/// a combination's `result.json` (the bytes before and after the first NUL)
/// never panic, refuse with one line naming the file, and accept only a
/// manifest whose combination count is its grid's and a result of the
/// combination asked for.
pub fn sweep_files_bytes(data: &[u8]) {
    use lbmpc_studies::sweep::{CombinationResult, Manifest};
    let (manifest, result) = match data.iter().position(|&b| b == 0) {
        Some(at) => (&data[..at], &data[at + 1..]),
        None => (data, &[][..]),
    };
    for text in as_written_and_sealed(manifest) {
        let m = match Manifest::parse(&text, Path::new("d/sweep.json")) {
            Ok(m) => m,
            Err(e) => {
                one_line_naming(&e, "d/sweep.json");
                continue;
            }
        };
        let grid: usize = m.parameters.iter().map(|p| p.values.len()).product();
        assert!(m.combinations >= 1 && m.combinations == grid, "{} combinations", m.combinations);
        for text in as_written_and_sealed(result) {
            for index in [0, m.combinations - 1] {
                match CombinationResult::parse(&text, Path::new("d/runs/0/result.json"), index, &m) {
                    Ok(r) => assert_eq!(r.index, index),
                    Err(e) => one_line_naming(&e, "d/runs/0/result.json"),
                }
            }
        }
    }
}

/// The files of one shard folder (shard 0/1 of 2 episodes × 6 steps of a
/// double integrator), made once per process.
fn seed_shard() -> &'static [(String, Vec<u8>)] {
    static FILES: std::sync::OnceLock<Vec<(String, Vec<u8>)>> = std::sync::OnceLock::new();
    FILES.get_or_init(|| {
        let text = "[system]\na = [[1.0, 0.1], [0.0, 1.0]]\nb = [[0.0], [1.0]]\n[run]\nepisodes = 2\nsteps = 6\n";
        let file = Path::new("fuzz.toml");
        let exp = Experiment::from_config(parse_config(text, file).expect("the seed config parses"), file)
            .expect("the seed config is valid");
        let dir = scratch_dir("seed");
        let staging = lbmpc_sim::outdir::Staging::begin(&dir.join("s0"), lbmpc_sim::outdir::OutputKind::Shard)
            .expect("a fresh folder can be staged");
        let shard = lbmpc_sim::shard::Shard { index: 0, count: 1 };
        let done = lbmpc_sim::shard::run_shard(&exp, shard, 1, staging, &|_| {}).expect("the seed shard runs");
        let files = ["shard.json", "moments.bin", "mpc.u64", "quantiles.f64"]
            .map(|f| (f.to_owned(), std::fs::read(done.dir.join(f)).expect("the seed shard wrote its files")));
        let _ = std::fs::remove_dir_all(&dir);
        files.to_vec()
    })
}

/// A fresh folder of this process under the temporary directory.
fn scratch_dir(what: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("lbmpc-fuzz-{what}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("the temporary directory is writable");
    dir
}

/// Fuzz target `shard_folder`: `merge` of a shard folder one of whose files
/// (chosen by the first byte: `shard.json`, sealed afresh half of the
/// time, `moments.bin`, `mpc.u64` or `quantiles.f64`) is replaced by the
/// rest of the bytes never panics, refuses with one line, and a merge it
/// accepts has its episodes and an MPC fraction in [0, 1] at every step.
pub fn shard_folder_bytes(data: &[u8]) {
    let Some((&choice, bytes)) = data.split_first() else { return };
    let mut files = seed_shard().to_vec();
    let slot = usize::from(choice) % files.len();
    files[slot].1 = match (slot, std::str::from_utf8(bytes)) {
        (0, Ok(text)) if choice & 0x80 != 0 => {
            let body = lbmpc_sim::checksum::unseal(text).unwrap_or_else(|_| text.to_owned());
            lbmpc_sim::checksum::seal(&body).into_bytes()
        }
        _ => bytes.to_vec(),
    };
    let dir = scratch_dir("merge");
    let shard = dir.join("s0");
    std::fs::create_dir_all(&shard).expect("the shard folder can be made");
    for (name, contents) in &files {
        std::fs::write(shard.join(name), contents).expect("the shard's files can be written");
    }
    let merged = lbmpc_sim::shard::merge(
        &[shard],
        &dir.join("out"),
        lbmpc_sim::shard::MixedPlatforms::Refuse,
        &lbmpc_sim::NoFigures,
    );
    match merged {
        Ok(m) => {
            assert_eq!(m.ensemble.episodes.len(), m.experiment.run.episodes);
            let f = &m.ensemble.series.mpc_fraction;
            assert!(f.iter().all(|v| (0.0..=1.0).contains(v) || v.is_nan()), "{f:?}");
        }
        Err(e) => assert!(!e.to_string().contains('\n'), "{e}"),
    }
    let _ = std::fs::remove_dir_all(&dir);
}
