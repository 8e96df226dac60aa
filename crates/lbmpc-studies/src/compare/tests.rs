//! The comparison's contracts: `algorithm1` is `lbmpc run`'s episode bit for
//! bit, the oracle's regret against itself is exactly 0, runs reproduce
//! from the seed for any thread count, and every controller of an episode
//! sees the same noise and (if it excites) the same excitation draws.

use std::convert::Infallible;
use std::path::Path;

use faer::MatRef;
use lbmpc_plant::{Policy, PolicyError, PolicyStats};
use rand::{Rng, TryRng};

use super::*;
use lbmpc_sim::{Experiment, Overrides, RunOptions, run_ensemble};

fn paper(episodes: usize, steps: usize, compare: &str) -> Experiment {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/paper.toml");
    let text = std::fs::read_to_string(&path).unwrap() + compare;
    let mut exp = Experiment::from_config(lbmpc_sim::load::parse_config(&text, &path).unwrap(), &path).unwrap();
    exp.apply(&Overrides { episodes: Some(episodes), steps: Some(steps), seed: None }).unwrap();
    exp
}

fn options(threads: usize) -> CompareOptions {
    CompareOptions { threads: Some(threads), progress: false }
}

#[test]
fn algorithm1_inside_compare_reproduces_lbmpc_run_exactly() {
    let exp = paper(4, 600, "[compare]\ncontrollers = [\"algorithm1\"]\n");
    let settings = exp.compare_settings().unwrap();
    let cmp = run_compare(&exp, &settings, &options(2)).unwrap();
    let ens = run_ensemble(&exp, &RunOptions { threads: Some(2), progress: false }).unwrap();
    assert_eq!(cmp.controllers.len(), 1);
    let ours = &cmp.controllers[0];
    assert_eq!(ours.kind, ControllerKind::Algorithm1);
    assert_eq!(ours.episodes.len(), ens.episodes.len());
    for (e, (a, b)) in ours.episodes.iter().zip(&ens.episodes).enumerate() {
        assert_eq!(a.final_state_norm, b.final_state_norm, "episode {e}");
        assert_eq!(a.mean_state_norm_second_half, b.mean_state_norm_second_half, "episode {e}");
        assert_eq!(a.final_estimation_error, b.final_estimation_error, "episode {e}");
        assert_eq!(a.mpc_fraction, b.mpc_fraction, "episode {e}");
        assert_eq!(a.switches, b.switches, "episode {e}");
        assert_eq!(a.max_abs_input, b.max_abs_input, "episode {e}");
    }
    let (s, r) = (ours.stats, ens.stats);
    assert_eq!((s.steps, s.solves, s.solver_failures, s.switches), (r.steps, r.solves, r.solver_failures, r.switches));
    assert!(r.solves > 0 && ens.episodes.iter().any(|e| e.mpc_fraction > 0.0), "the check covers MPC steps");
}

#[test]
fn the_oracle_has_zero_regret_and_runs_reproduce_for_any_thread_count() {
    let exp = paper(3, 300, "");
    let settings = exp.compare_settings().unwrap();
    assert_eq!(settings.controllers, ControllerKind::DEFAULT.to_vec());
    let one = run_compare(&exp, &settings, &options(1)).unwrap();
    let two = run_compare(&exp, &settings, &options(2)).unwrap();
    let again = run_compare(&exp, &settings, &options(2)).unwrap();
    assert_eq!(compare_csv(&one), compare_csv(&two));
    assert_eq!(compare_csv(&two), compare_csv(&again));
    for (a, b) in one.controllers.iter().zip(&two.controllers) {
        for (x, y) in a.episodes.iter().zip(&b.episodes) {
            assert_eq!(x.total_cost.to_bits(), y.total_cost.to_bits(), "{}", a.kind.name());
            assert_eq!(x.ln_total_ell.to_bits(), y.ln_total_ell.to_bits(), "{}", a.kind.name());
        }
    }
    let oracle = one.controllers.iter().find(|r| r.kind == ControllerKind::Oracle).unwrap();
    assert!(oracle.regret.iter().all(|&r| r == 0.0));
    assert!(oracle.regret_ell.iter().all(|&r| r == SignedLog::ZERO));
    assert!(oracle.series.regret.mean.iter().chain(&oracle.series.regret.q95).all(|&r| r == 0.0));
    // The learners pay for learning and excitation: a positive regret.
    let alg = one.controllers.iter().find(|r| r.kind == ControllerKind::Algorithm1).unwrap();
    assert!(alg.regret.iter().all(|&r| r > 0.0), "{:?}", alg.regret);
}

#[test]
fn a_comparison_without_the_oracle_listed_still_measures_regret_against_it() {
    let exp = paper(2, 200, "[compare]\ncontrollers = [\"ce_lqr\", \"deadbeat_only\", \"ce_lqr\"]\n");
    let settings = exp.compare_settings().unwrap();
    assert_eq!(settings.controllers, vec![ControllerKind::DeadbeatOnly, ControllerKind::CeLqr]);
    let cmp = run_compare(&exp, &settings, &options(1)).unwrap();
    let kinds: Vec<_> = cmp.controllers.iter().map(|r| r.kind).collect();
    assert_eq!(kinds, settings.controllers);
    let full = run_compare(&paper(2, 200, ""), &paper(2, 200, "").compare_settings().unwrap(), &options(1)).unwrap();
    let lqr = |c: &Comparison| c.controllers.iter().find(|r| r.kind == ControllerKind::CeLqr).unwrap().regret.clone();
    assert_eq!(lqr(&cmp), lqr(&full), "the regret does not depend on which other controllers run");
}

/// Records what a policy is given: the states, its inputs, the next states
/// and every raw word it draws from the excitation stream.
struct Recorder {
    inner: Box<dyn Policy>,
    x: Vec<Vec<f64>>,
    u: Vec<Vec<f64>>,
    x_next: Vec<Vec<f64>>,
    draws: Vec<u64>,
}

struct RecordingRng<'a> {
    inner: &'a mut dyn Rng,
    log: &'a mut Vec<u64>,
}

impl TryRng for RecordingRng<'_> {
    type Error = Infallible;
    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        let v = self.inner.next_u32();
        self.log.push(u64::from(v));
        Ok(v)
    }
    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        let v = self.inner.next_u64();
        self.log.push(v);
        Ok(v)
    }
    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
        self.inner.fill_bytes(dst);
        self.log.extend(dst.iter().map(|&b| u64::from(b)));
        Ok(())
    }
}

impl Policy for Recorder {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn input(&mut self, x: &[f64], rng: &mut dyn Rng, u: &mut [f64]) -> Result<(), PolicyError> {
        let mut rec = RecordingRng { inner: rng, log: &mut self.draws };
        self.inner.input(x, &mut rec, u)?;
        self.x.push(x.to_vec());
        self.u.push(u.to_vec());
        Ok(())
    }
    fn observe(&mut self, x_next: &[f64]) -> Result<(), PolicyError> {
        self.x_next.push(x_next.to_vec());
        self.inner.observe(x_next)
    }
    fn theta_hat(&self) -> Option<MatRef<'_, f64>> {
        self.inner.theta_hat()
    }
    fn stats(&self) -> PolicyStats {
        self.inner.stats()
    }
    fn reset(&mut self) {
        self.inner.reset();
    }
}

#[test]
fn every_controller_of_an_episode_sees_the_same_noise_and_excitation() {
    // All eleven (the default is the first seven).
    let names: Vec<String> = ControllerKind::ALL.iter().map(|k| format!("\"{}\"", k.name())).collect();
    let exp = paper(2, 250, &format!("\n[compare]\ncontrollers = [{}]\n", names.join(", ")));
    let settings = exp.compare_settings().unwrap();
    let grid = time_grid(exp.run.steps, settings.points);
    let (a, b) = (exp.plant.a(), exp.plant.b());
    let mut per_episode = Vec::new();
    for episode in 0..2 {
        let mut noises: Vec<(ControllerKind, Vec<Vec<f64>>)> = Vec::new();
        let mut draws: Vec<(ControllerKind, Vec<u64>)> = Vec::new();
        for kind in settings.run_order() {
            let inner = build_policy(&exp, &settings, kind).unwrap();
            let mut rec = Recorder { inner, x: vec![], u: vec![], x_next: vec![], draws: vec![] };
            run_controller(&exp, &settings, kind, &mut rec, episode, &grid).unwrap();
            assert_eq!(rec.x_next.len(), exp.run.steps);
            // w_t = x_{t+1} − A x_t − B u_t, recovered from what the controller saw.
            let w: Vec<Vec<f64>> = (0..exp.run.steps)
                .map(|t| {
                    (0..2)
                        .map(|i| {
                            rec.x_next[t][i]
                                - (0..2).map(|j| a[(i, j)] * rec.x[t][j] + b[(i, j)] * rec.u[t][j]).sum::<f64>()
                        })
                        .collect()
                })
                .collect();
            noises.push((kind, w));
            draws.push((kind, rec.draws));
        }
        let (_, reference) = &noises[0];
        for (kind, w) in &noises {
            for (t, (wt, rt)) in w.iter().zip(reference).enumerate() {
                for (x, y) in wt.iter().zip(rt) {
                    // Recovered by a subtraction of O(|x|) numbers: round-off only.
                    assert!(
                        (x - y).abs() <= 1e-9,
                        "{} episode {episode} t = {t}: w = {x} vs oracle's {y}",
                        kind.name()
                    );
                }
            }
        }
        let exciting: Vec<&(ControllerKind, Vec<u64>)> = draws.iter().filter(|(_, d)| !d.is_empty()).collect();
        let names: Vec<&str> = exciting.iter().map(|(k, _)| k.name()).collect();
        assert_eq!(
            names,
            ["algorithm1", "ce_mpc", "deadbeat_only", "ce_lqr", "ce_lqr_decaying", "ce_mpc_decaying", "ts_lqr", "gpc"]
        );
        for (kind, d) in &exciting {
            assert_eq!(d, &exciting[0].1, "{}: the same excitation draws as algorithm1", kind.name());
            assert_eq!(d.len(), 2 * exp.run.steps, "{}: m draws per step", kind.name());
        }
        per_episode.push((reference.clone(), exciting[0].1.clone()));
    }
    assert_ne!(per_episode[0].1, per_episode[1].1, "episodes draw different excitation");
    assert!(per_episode[0].0[0] != per_episode[1].0[0], "episodes draw different noise");
}

#[test]
fn bad_compare_keys_are_errors_naming_the_key() {
    let path = Path::new("bad.toml");
    let base = "[system]\na = [[1.0]]\nb = [[1.0]]\n[compare]\n";
    for (table, key) in [
        ("controllers = [\"lqg\"]", "compare.controllers"),
        ("controllers = []", "compare.controllers"),
        ("lqr_every = 0", "compare.lqr_every"),
        ("decay_t0 = -3", "compare.decay_t0"),
        ("decay_alpha = 0.0", "compare.decay_alpha"),
        ("ts_every = 0", "compare.ts_every"),
        ("ts_beta = -1.0", "compare.ts_beta"),
        ("ts_tries = 0", "compare.ts_tries"),
        ("gpc_h = 0", "compare.gpc_h"),
        ("gpc_lr = 0.0", "compare.gpc_lr"),
        ("gpc_explore = 0", "compare.gpc_explore"),
        ("gpc_gain = \"lqg\"", "compare.gpc_gain"),
        ("divergence = -1.0", "compare.divergence"),
        ("points = 1", "compare.points"),
        ("lqr_q = [1.0, 2.0]", "compare.lqr_q"),
        ("lqr_q = -1.0", "compare.lqr_q"),
        ("c_sweep = [1.0, 6.5]", "compare.c_sweep[1]"),
        ("unknown = 1", "compare.unknown"),
    ] {
        let text = format!("{base}{table}\n");
        let err = lbmpc_sim::load::parse_config(&text, path)
            .and_then(|c| Experiment::from_config(c, path))
            .expect_err(table)
            .to_string();
        assert!(err.contains(key), "{table}: {err}");
    }
}

#[test]
fn the_time_grid_covers_both_ends_and_the_slope_fit_is_exact_on_a_power_law() {
    for (steps, points) in [(1, 1000), (10, 3), (8000, 1000), (999, 1000)] {
        let g = time_grid(steps, points);
        assert_eq!((g[0], *g.last().unwrap()), (0, steps));
        assert!(g.len() <= points + 1 && g.windows(2).all(|w| w[0] < w[1]));
    }
    let grid: Vec<usize> = (0..=1000).step_by(10).collect();
    let y: Vec<f64> = grid.iter().map(|&t| 3.0 * (t.max(1) as f64).powf(-0.5)).collect();
    assert!((fit_slope(&grid, &y, 1000).unwrap() + 0.5).abs() < 1e-12);
}
