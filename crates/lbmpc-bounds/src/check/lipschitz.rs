//! Empirical Lipschitz constants of the control laws in θ: D_DB (Lemma
//! `lem:loballipschitzDB`, global in x) and D_MPC(x̄_s) (Lemma
//! `localxlipschitzMPC`, on |x| ≤ x̄_s).
//!
//! The paper states neither constant (D_DB is cited from Siriya et al.
//! 2023, Lemma 1; D_MPC is only shown to exist), so there is no value to
//! verify: the items report the empirical suprema
//! $\sup |\pi(x,\hat\theta) - \pi(x,\theta^*)|_2 / \|\hat\theta - \theta^*\|_2$ with
//! verdict `not_applicable` — except when the existence claim itself is
//! refuted. For D_DB that happens whenever $A^\kappa$ is singular: with
//! $v \in \ker A^\kappa$, $\hat A = A + \varepsilon u v^\top$ and
//! $x = t v$, $t = (u_{\max}-C)/|\hat K v|$, the true law gives
//! $\pi_{\mathrm{DB}}(x,\theta^*) = 0$ while the perturbed one has norm
//! $u_{\max} - C$, so the ratio is $(u_{\max}-C)/\varepsilon$ — unbounded as
//! ε → 0, for every $\bar\epsilon_2$.

use faer::Mat;
use lbmpc_deadbeat::DeadbeatLaw;
use lbmpc_mpc::{FastSolver, MpcProblem, MpcSolver};
use lbmpc_plant::matrix::{mat_vec_accumulate, norm2, rank_tolerance};
use serde_json::Value;

use crate::check::model::TrueModel;
use crate::check::report::{CheckItem, Verdict, Worst, WorstTracker, context, num};
use crate::check::sampling::{item, perturbation, states};
use crate::check::settings::CheckSettings;
use crate::error::Result;

fn diff_norm(a: &[f64], b: &[f64]) -> f64 {
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    norm2(&d)
}

fn json_vec(v: &[f64]) -> Value {
    Value::Array(v.iter().map(|&x| num(x)).collect())
}

/// The explicit counterexample to Lemma `lem:loballipschitzDB` when
/// $A^\kappa$ is singular: for each ε, the ratio $|\Delta\pi|/\varepsilon$
/// at $x = t v$ (see the module docs). `None` if $A^\kappa$ is nonsingular.
pub(crate) struct NullSpaceProbe {
    /// (ε, x, ratio) per perturbation size.
    pub(crate) cases: Vec<(f64, Vec<f64>, f64)>,
}

fn null_space_probe(model: &TrueModel<'_>, settings: &CheckSettings) -> Result<Option<NullSpaceProbe>> {
    let a_pow = model.lifted.a_pow();
    let n = model.n();
    let Ok(svd) = a_pow.thin_svd() else { return Ok(None) };
    let s = svd.S().column_vector();
    let tol = rank_tolerance(n, n, s[0]).max(f64::MIN_POSITIVE);
    if s[n - 1] > tol {
        return Ok(None);
    }
    let v: Vec<f64> = (0..n).map(|i| svd.V()[(i, n - 1)]).collect();
    let (a, b, kappa) = (&model.inputs.a, &model.inputs.b, model.inputs.kappa);
    let (mut pi_true, mut pi_hat, mut kv) =
        (vec![0.0; model.input_dim()], vec![0.0; model.input_dim()], vec![0.0; model.input_dim()]);
    let mut cases = Vec::new();
    for &eps in &settings.perturbations {
        // Â = A + ε e_i vᵀ (spectral norm of the change: ε); keep the i with the largest |K̂ v|.
        let mut best: Option<(f64, DeadbeatLaw)> = None;
        for i in 0..n {
            let a_hat = Mat::from_fn(n, n, |r, c| a[(r, c)] + if r == i { eps * v[c] } else { 0.0 });
            let law = DeadbeatLaw::from_model(a_hat.as_ref(), b.as_ref(), kappa, model.radius)?;
            kv.fill(0.0);
            mat_vec_accumulate(law.gain(), &v, &mut kv);
            let size = norm2(&kv);
            if best.as_ref().is_none_or(|(s, _)| size > *s) {
                best = Some((size, law));
            }
        }
        let Some((size, law)) = best.filter(|(s, _)| *s > 0.0) else { continue };
        let t = model.radius / size;
        let x: Vec<f64> = v.iter().map(|vi| t * vi).collect();
        model.deadbeat.input_unchecked(&x, &mut pi_true);
        law.input_unchecked(&x, &mut pi_hat);
        cases.push((eps, x, diff_norm(&pi_hat, &pi_true) / eps));
    }
    Ok((!cases.is_empty()).then_some(NullSpaceProbe { cases }))
}

/// Item `lipschitz_db` (Lemma `lem:loballipschitzDB`).
pub(crate) fn check_lipschitz_db(model: &TrueModel<'_>, settings: &CheckSettings) -> Result<CheckItem> {
    let (n, nm, km) = (model.n(), model.n() + model.inputs.m(), model.input_dim());
    let kappa = model.inputs.kappa;
    let (mut pi_true, mut pi_hat) = (vec![0.0; km], vec![0.0; km]);
    let mut worst = WorstTracker::default();
    let mut per_eps = vec![0.0_f64; settings.perturbations.len()];
    let mut count = 0;
    for mut s in states(settings, item::LIPSCHITZ_DB, n) {
        model.deadbeat.input_unchecked(&s.x, &mut pi_true);
        for (k, &eps) in settings.perturbations.iter().enumerate() {
            let delta = perturbation(&mut s.rng, n, nm, eps);
            let (a_hat, b_hat) = model.perturbed(&delta);
            DeadbeatLaw::from_model(a_hat.as_ref(), b_hat.as_ref(), kappa, model.radius)?
                .input_unchecked(&s.x, &mut pi_hat);
            let ratio = diff_norm(&pi_hat, &pi_true) / eps;
            per_eps[k] = per_eps[k].max(ratio);
            count += 1;
            worst.offer(ratio, || Worst {
                quantity: "|pi_DB(x, theta_hat) - pi_DB(x, theta*)| / ||theta_hat - theta*||_2".into(),
                value: ratio,
                bound: None,
                sample: s.index,
                sample_seed: s.seed,
                state: s.x.clone(),
                context: context([("scale", num(s.scale)), ("eps", num(eps)), ("perturbation_index", num(k as f64))]),
            });
        }
    }
    let empirical = worst.key().unwrap_or(f64::NAN);
    let sup_list = json_vec(&per_eps);
    let probe = null_space_probe(model, settings)?;
    let premise = "the paper states no value of D_DB (Lemma lem:loballipschitzDB cites Siriya et al. 2023, Lemma 1); \
                   the claim is existence, globally in x"
        .to_owned();
    let Some(probe) = probe else {
        let mut w = worst.into_worst();
        if let Some(w) = w.as_mut() {
            w.context.insert("sup_per_eps".into(), sup_list);
        }
        return Ok(CheckItem {
            name: "lipschitz_db".into(),
            label: "lem:loballipschitzDB".into(),
            verdict: Verdict::NotApplicable,
            samples: count,
            premise,
            detail: format!(
                "empirical D_DB = {empirical:.6} (sup over {count} perturbed estimates, per eps {per_eps:?}); \
                 A^kappa is nonsingular, which makes a finite D_DB exist (sat is 1-Lipschitz and |K x| >= \
                 sigma_min(K)|x| bounds the saturated branch); nothing stated to compare with"
            ),
            worst: w,
        });
    };
    let count = count + probe.cases.len();
    let (eps, x, ratio) = probe.cases.iter().min_by(|a, b| a.0.total_cmp(&b.0)).cloned().expect("non-empty probe");
    let probe_ratios: Vec<f64> = probe.cases.iter().map(|c| c.2).collect();
    let probe_eps: Vec<f64> = probe.cases.iter().map(|c| c.0).collect();
    Ok(CheckItem {
        name: "lipschitz_db".into(),
        label: "lem:loballipschitzDB".into(),
        verdict: Verdict::Violated,
        samples: count,
        premise,
        detail: format!(
            "A^kappa is singular: with v in ker A^kappa, A_hat = A + eps e_i v^T and x = t v on the saturation \
             boundary of the perturbed law, |pi_hat - pi*| = u_max - C = {:.6} while ||theta_hat - theta*|| = eps, \
             so the ratio (u_max - C)/eps = {probe_ratios:?} for eps = {probe_eps:?} is unbounded as eps -> 0: \
             no (eps_bar_2, D_DB) exists; random perturbations gave sup {empirical:.6}",
            model.radius
        ),
        worst: Some(Worst {
            quantity: "|pi_DB(x, theta_hat) - pi_DB(x, theta*)| / ||theta_hat - theta*||_2".into(),
            value: ratio,
            bound: None,
            sample: 0,
            sample_seed: 0,
            state: x,
            context: context([
                ("eps", num(eps)),
                ("construction", Value::String("null-space probe (deterministic, no RNG)".into())),
                ("probe_ratios", json_vec(&probe_ratios)),
                ("probe_eps", json_vec(&probe_eps)),
                ("random_sup", num(empirical)),
                ("random_sup_per_eps", sup_list),
            ]),
        }),
    })
}

/// Item `lipschitz_mpc` (Lemma `localxlipschitzMPC`): the empirical
/// $D_{\mathrm{MPC}}(\bar x_s)$ for each configured scale $\bar x_s$ (the sup over
/// sampled |x| ≤ x̄_s, hence non-decreasing in x̄_s by construction).
pub(crate) fn check_lipschitz_mpc(model: &TrueModel<'_>, settings: &CheckSettings) -> Result<CheckItem> {
    let (n, nm) = (model.n(), model.n() + model.inputs.m());
    let mut solver = FastSolver::default();
    let mut hat = MpcProblem::from_lifted(&model.lifted, model.cost()?)?;
    let mut worst = WorstTracker::default();
    let mut per_scale = vec![0.0_f64; settings.scales.len()];
    let (mut count, mut failures) = (0usize, 0usize);
    for mut s in states(settings, item::LIPSCHITZ_MPC, n) {
        solver.reset();
        let info = solver.solve(&model.problem, &s.x)?;
        let pi_true = solver.first_input(&model.problem).to_vec();
        for (k, &eps) in settings.perturbations.iter().enumerate() {
            let delta = perturbation(&mut s.rng, n, nm, eps);
            let (a_hat, b_hat) = model.perturbed(&delta);
            hat.set_model(a_hat.as_ref(), b_hat.as_ref())?;
            solver.reset();
            let info_hat = solver.solve(&hat, &s.x)?;
            if !info.status.is_ok() || !info_hat.status.is_ok() {
                failures += 1;
                continue;
            }
            let ratio = diff_norm(solver.first_input(&hat), &pi_true) / eps;
            let si = s.index / settings.samples;
            per_scale[si] = per_scale[si].max(ratio);
            count += 1;
            worst.offer(ratio, || Worst {
                quantity: "|pi_MPC(x, theta_hat) - pi_MPC(x, theta*)| / ||theta_hat - theta*||_2".into(),
                value: ratio,
                bound: None,
                sample: s.index,
                sample_seed: s.seed,
                state: s.x.clone(),
                context: context([("scale", num(s.scale)), ("eps", num(eps)), ("perturbation_index", num(k as f64))]),
            });
        }
    }
    // D̂_MPC(x̄_s) = sup over the samples with |x| ≤ x̄_s.
    let mut order: Vec<usize> = (0..settings.scales.len()).collect();
    order.sort_by(|&a, &b| settings.scales[a].total_cmp(&settings.scales[b]));
    let (mut run, mut table) = (0.0_f64, Vec::new());
    for &i in &order {
        run = run.max(per_scale[i]);
        table.push((settings.scales[i], run));
    }
    let mut w = worst.into_worst();
    if let Some(w) = w.as_mut() {
        w.context.insert("x_bar_s".into(), json_vec(&table.iter().map(|t| t.0).collect::<Vec<_>>()));
        w.context.insert("d_mpc".into(), json_vec(&table.iter().map(|t| t.1).collect::<Vec<_>>()));
        w.context.insert("solver_failures".into(), num(failures as f64));
    }
    let shown: Vec<String> = table.iter().map(|(x, d)| format!("{x}: {d:.4}")).collect();
    Ok(CheckItem {
        name: "lipschitz_mpc".into(),
        label: "localxlipschitzMPC".into(),
        verdict: Verdict::NotApplicable,
        samples: count,
        premise: "the paper states no value of D_MPC(x_bar_s) (Lemma localxlipschitzMPC only asserts existence)".into(),
        detail: format!(
            "empirical D_MPC(x_bar_s) = sup over |x| <= x_bar_s of |pi_MPC(x, theta_hat) - pi_MPC(x, theta*)| / \
             ||theta_hat - theta*||: {{{}}} ({count} perturbed solves, {failures} skipped for an uncertified solve); \
             nothing stated to compare with",
            shown.join(", ")
        ),
        worst: w,
    })
}
