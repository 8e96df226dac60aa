//! The text the commands print: the summary lines of a run.

use lbmpc_sim::{Ensemble, Experiment};

use crate::out::outln;

/// ", k of E episodes diverged" (or nothing).
pub(crate) fn diverged_note(diverged: usize, episodes: usize) -> String {
    if diverged == 0 { String::new() } else { format!("; {diverged} of {episodes} episodes diverged") }
}

/// The two summary lines of a run.
pub(crate) fn print_run(exp: &Experiment, ens: &Ensemble) {
    let means = lbmpc_sim::EnsembleMeans::of(&ens.episodes);
    let total = (ens.episodes.len() * ens.steps) as f64;
    let diverged = lbmpc_sim::Divergence::of(&ens.episodes, exp.run.divergence_threshold);
    outln!(
        "{}: {} episodes × {} steps in {:.3} s ({:.0} steps/s, {} threads){}",
        exp.name,
        ens.episodes.len(),
        ens.steps,
        ens.wall_s,
        total / ens.wall_s.max(f64::MIN_POSITIVE),
        ens.threads,
        diverged_note(diverged.episodes, ens.episodes.len())
    );
    if let Some((e, t)) = diverged.diverged.first() {
        outln!("episode {e} diverged at step {t} (|x| > {:e} or a non-finite state/estimate)", diverged.threshold);
    }
    outln!(
        "mean |x_T| = {:.3}, mean |x| (2nd half) = {:.3}, mean ‖θ̂_T − θ*‖₂ = {:.3e}, MPC fraction = {:.3}",
        means.final_state_norm,
        means.mean_state_norm_second_half,
        means.final_estimation_error,
        means.mpc_fraction
    );
}
