//! `lbmpc check`'s episode e is `lbmpc run`'s episode e: for the paper's
//! config with one seed, the states x_t and estimation errors ‖θ̂_t − θ*‖₂
//! that the check's closed-loop items see are, bit for bit, those of
//! `lbmpc_sim::run_episode` (the same plant, controller, x_0 and the
//! episode's noise and excitation streams).

use std::path::Path;

use lbmpc_bounds::Episodes;
use lbmpc_sim::{ErrorNorm, Experiment, run_episode};
use lbmpc_studies::theorem::{check_episodes, check_settings};

#[test]
fn check_episode_e_is_run_episode_e() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let mut exp = Experiment::load(&root.join("configs/paper.toml")).unwrap();
    let steps = 300;
    exp.run.steps = steps;
    let settings = check_settings(&exp, None, None);
    // The config leaves [bounds] seed unset: the check's seed is 1, as run.seed.
    assert_eq!((settings.seed, exp.run.seed), (1, 1));
    let (n, m) = (exp.n(), exp.m());
    let theta = exp.plant.theta();
    let bits = |v: &[f64]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
    let mut episodes = check_episodes(&exp, &settings);
    for e in 0..3 {
        let run = run_episode(&exp, e, &|_| {}).unwrap();
        assert_eq!(run.summary.diverged_at, None);
        let (mut x, mut est_err) = (Vec::new(), Vec::new());
        let mut norm = ErrorNorm::new(n, n + m);
        let ended = episodes
            .run(e, steps as u64, &mut |s| {
                assert_eq!(s.t as usize, x.len() / n);
                x.extend_from_slice(s.x);
                est_err.push(norm.of(s.theta_hat, theta.as_ref()));
            })
            .unwrap();
        assert_eq!(ended, None);
        assert_eq!(x.len(), (steps + 1) * n);
        assert_eq!(bits(&x), bits(&run.x), "episode {e}: x_t");
        assert_eq!(bits(&est_err), bits(&run.est_err), "episode {e}: estimation error");
    }
    // Another seed is another episode.
    let other = check_settings(&exp, None, Some(2));
    let mut x2 = Vec::new();
    check_episodes(&exp, &other).run(0, 5, &mut |s| x2.extend_from_slice(s.x)).unwrap();
    let first = run_episode(&exp, 0, &|_| {}).unwrap();
    assert_ne!(bits(&x2[n..2 * n]), bits(&first.x[n..2 * n]));
}
