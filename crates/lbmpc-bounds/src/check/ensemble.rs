//! Proposition `non-asymp bound` over an ensemble of closed-loop episodes:
//! the fraction of episodes with $\|\hat\theta_t - \theta^*\|_2 \le \epsilon_t$ for
//! all checked $t \ge T_{\text{burn-in}}$ must be at least $1-\delta$.
//!
//! Episode e is episode e of the caller's closed loop ([`Episodes`]: Algorithm 1
//! on the true plant from x_0 with the episode's noise and excitation
//! streams), for `steps` steps; ε_t and T_burn-in are [`EstimationBound`] as
//! printed (see its docs for the literal readings). The proposition speaks
//! of all t ≥ T_burn-in; only t ≤ `steps` can be checked.

use faer::{Mat, MatRef};
use lbmpc_plant::Noise;
use lbmpc_plant::matrix::singular_values;
use serde_json::Value;

use crate::check::bmsb::PeConstants;
use crate::check::episodes::{EpisodeState, Episodes};
use crate::check::model::TrueModel;
use crate::check::report::{CheckItem, Verdict, Worst, WorstTracker, context, num};
use crate::check::settings::CheckSettings;
use crate::error::Result;
use crate::estimation::{EstimationBound, EstimationInputs};

/// $P(\mathrm{Bin}(n, q) \le k)$, by summing the pmf in log form.
pub(crate) fn binomial_cdf(k: usize, n: usize, q: f64) -> f64 {
    if k >= n {
        return 1.0;
    }
    let ln_choose = |i: usize| -> f64 { (1..=i).map(|j| ((n - i + j) as f64 / j as f64).ln()).sum() };
    (0..=k).map(|i| (ln_choose(i) + i as f64 * q.ln() + (n - i) as f64 * (1.0 - q).ln()).exp()).sum::<f64>().min(1.0)
}

fn not_applicable(premise: String, detail: String) -> CheckItem {
    CheckItem {
        name: "non_asymp_bound".into(),
        label: "non-asymp bound".into(),
        verdict: Verdict::NotApplicable,
        worst: None,
        samples: 0,
        premise,
        detail,
    }
}

/// Result of one episode.
struct Episode {
    /// max over checked t of ‖θ̂_t − θ*‖₂ / ε_t, with its t and error.
    max_ratio: f64,
    t_at_max: u64,
    err_at_max: f64,
    first_violation: Option<u64>,
    error: Option<String>,
}

/// Item `non_asymp_bound`.
pub(crate) fn check_estimation_bound(
    model: &TrueModel<'_>,
    settings: &CheckSettings,
    pe: PeConstants,
    episodes: &mut dyn Episodes,
) -> Result<CheckItem> {
    let inputs = model.inputs;
    let premise = |extra: &str| {
        format!(
            "Assumptions 1-2 (sub-Gaussian noise: {}; Assumption 2: {}); c_PE = {:.6}, p_PE = {:.6} ({}){extra}",
            inputs.noise.sub_gaussian_sigma().is_some(),
            model.assumption2.holds,
            pe.c_pe,
            pe.p_pe,
            match pe.source {
                crate::check::bmsb::PeSource::Settings => "from the settings",
                crate::check::bmsb::PeSource::EstimatedP => "c_PE given, p_PE from item bmsb",
                crate::check::bmsb::PeSource::Estimated => "both from item bmsb",
            }
        )
    };
    let Some(sigma_w) = inputs.noise.sub_gaussian_sigma() else {
        return Ok(not_applicable(premise(""), "the noise is not sub-Gaussian: sigma_w does not exist".into()));
    };
    if pe.p_pe <= 0.0 {
        return Ok(not_applicable(premise(""), "no positive p_PE: epsilon_t and T_burn-in do not exist".into()));
    }
    let x0 = settings.initial_state(inputs)?;
    let bound = EstimationBound::new(&EstimationInputs {
        a: inputs.a.clone(),
        b: inputs.b.clone(),
        u_max: inputs.u_max,
        sigma_w,
        psi: settings.psi,
        c_pe: pe.c_pe,
        p_pe: pe.p_pe,
        delta: settings.delta,
        x0: x0.clone(),
    })?;
    let Some(t_burn) = bound.burn_in(settings.max_steps) else {
        return Ok(not_applicable(
            premise(""),
            format!("T_burn-in > max_steps = {}: nothing can be checked within the step budget", settings.max_steps),
        ));
    };
    let steps = settings.steps.unwrap_or(2 * t_burn).min(settings.max_steps);
    if steps < t_burn {
        return Ok(not_applicable(
            premise(""),
            format!("steps = {steps} < T_burn-in = {t_burn}: no t >= T_burn-in is simulated"),
        ));
    }
    let eps: Vec<f64> = (t_burn..=steps).map(|t| bound.epsilon(t)).collect::<Result<_>>()?;

    let n = inputs.n();
    let theta_star =
        Mat::from_fn(n, n + inputs.m(), |i, j| if j < n { inputs.a[(i, j)] } else { inputs.b[(i, j - n)] });

    let mut worst = WorstTracker::default();
    let mut ok = 0usize;
    let mut errors = 0usize;
    for e in 0..settings.episodes {
        let mut window = Window::new(t_burn, &eps, theta_star.as_ref());
        let ended = episodes.run(e, steps, &mut |s| window.visit(s))?;
        let mut ep = window.ep;
        ep.error = ended.map(|t| format!("the closed loop broke down at t = {t}"));
        ok += usize::from(ep.first_violation.is_none() && ep.error.is_none());
        errors += usize::from(ep.error.is_some());
        let key = if ep.error.is_some() { f64::INFINITY } else { ep.max_ratio };
        worst.offer(key, || Worst {
            quantity: "max over T_burn-in <= t <= steps of ||theta_hat_t - theta*||_2 / epsilon_t".into(),
            value: ep.max_ratio,
            bound: Some(1.0),
            sample: e,
            sample_seed: settings.seed,
            state: x0.clone(),
            context: context([
                ("t_at_max", num(ep.t_at_max as f64)),
                ("error_at_max", num(ep.err_at_max)),
                (
                    "epsilon_at_max",
                    num(eps.get((ep.t_at_max.saturating_sub(t_burn)) as usize).copied().unwrap_or(f64::NAN)),
                ),
                ("first_violation_t", ep.first_violation.map_or(Value::Null, |t| num(t as f64))),
                ("episode_error", ep.error.clone().map_or(Value::Null, Value::String)),
                ("t_burn_in", num(t_burn as f64)),
                ("steps", num(steps as f64)),
                ("epsilon_t_burn_in", num(eps[0])),
                ("epsilon_steps", num(eps[eps.len() - 1])),
                ("c_pe", num(pe.c_pe)),
                ("p_pe", num(pe.p_pe)),
                ("sigma_w", num(sigma_w)),
            ]),
        });
    }
    let episodes = settings.episodes;
    let fraction = ok as f64 / episodes as f64;
    let target = 1.0 - settings.delta;
    // P(fewer successes than observed | success probability exactly 1 − δ).
    let p_value = binomial_cdf(ok, episodes, target);
    let verdict = if !model.assumption2.holds {
        Verdict::NotApplicable
    } else if fraction >= target {
        Verdict::Holds
    } else {
        Verdict::Violated
    };
    let mut w = worst.into_worst();
    if let Some(w) = w.as_mut() {
        w.context.insert("fraction".into(), num(fraction));
        w.context.insert("binomial_p_value".into(), num(p_value));
    }
    Ok(CheckItem {
        name: "non_asymp_bound".into(),
        label: "non-asymp bound".into(),
        verdict,
        samples: episodes,
        premise: premise(&format!("; delta = {}, psi = {}", settings.delta, settings.psi)),
        detail: format!(
            "{ok} of {episodes} episodes (fraction {fraction:.4}, required >= 1 - delta = {target}) keep \
             ||theta_hat_t - theta*||_2 <= epsilon_t for all T_burn-in = {t_burn} <= t <= {steps} \
             (epsilon_t from {:.4} down to {:.4}){}; P(Bin({episodes}, {target}) <= {ok}) = {p_value:.3}; \
             the largest ratio ||theta_hat_t - theta*|| / epsilon_t was {:.4}",
            eps[0],
            eps[eps.len() - 1],
            if errors > 0 {
                format!("; {errors} episodes stopped with an error and count as failures")
            } else {
                String::new()
            },
            w.as_ref().map_or(f64::NAN, |w| w.value)
        ),
        worst: w,
    })
}

/// What an episode is checked against (ε_t for t = T_burn-in..=steps and
/// θ*), and what it found so far.
struct Window<'a> {
    t_burn: u64,
    /// ε_t, indexed from t = T_burn-in.
    eps: &'a [f64],
    theta_star: MatRef<'a, f64>,
    diff: Mat<f64>,
    ep: Episode,
}

impl<'a> Window<'a> {
    fn new(t_burn: u64, eps: &'a [f64], theta_star: MatRef<'a, f64>) -> Self {
        let ep = Episode { max_ratio: 0.0, t_at_max: t_burn, err_at_max: f64::NAN, first_violation: None, error: None };
        Self { t_burn, eps, theta_star, diff: Mat::zeros(theta_star.nrows(), theta_star.ncols()), ep }
    }

    /// Checks θ̂_t at t = max(1, T_burn-in), …, steps.
    fn visit(&mut self, state: &EpisodeState<'_>) {
        let (t, ep) = (state.t, &mut self.ep);
        if t == 0 || t < self.t_burn {
            return;
        }
        let eps_t = self.eps[(t - self.t_burn) as usize];
        let (theta, theta_star) = (state.theta_hat, self.theta_star);
        let mut fro = 0.0;
        for i in 0..theta.nrows() {
            for j in 0..theta.ncols() {
                let d = theta[(i, j)] - theta_star[(i, j)];
                self.diff[(i, j)] = d;
                fro += d * d;
            }
        }
        // ‖Δ‖₂ ≤ ‖Δ‖_F: the SVD is only needed when the Frobenius bound could matter.
        let fro = fro.sqrt();
        if fro / eps_t <= ep.max_ratio && fro <= eps_t {
            return;
        }
        let err = singular_values(self.diff.as_ref()).first().copied().unwrap_or(0.0);
        let ratio = err / eps_t;
        if ratio > ep.max_ratio || ep.err_at_max.is_nan() {
            (ep.max_ratio, ep.t_at_max, ep.err_at_max) = (ratio, t, err);
        }
        let within = err <= eps_t;
        if !within && ep.first_violation.is_none() {
            ep.first_violation = Some(t);
        }
    }
}
