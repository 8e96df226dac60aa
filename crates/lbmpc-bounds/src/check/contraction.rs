//! Eq. `temp2` (proof of Lemma `lem:lyasat`): the saturated deadbeat loop
//! contracts $e^{|x|} - 1$ by the factor p.

use lbmpc_plant::matrix::norm2;
use serde_json::Value;

use crate::check::model::TrueModel;
use crate::check::report::{CheckItem, Verdict, Worst, WorstTracker, context, num, ratio_ok};
use crate::check::sampling::{item, ln_expm1, states};
use crate::check::settings::CheckSettings;

/// Checks $e^{|g^{\mathrm{sat}}(x)|} - 1 \le p\,(e^{|x|} - 1)$ (eq. `temp2`)
/// for the true model, with
/// $g^{\mathrm{sat}}(x) = A^\kappa x + \mathcal{R}_*\mathrm{sat}_{u_{\max}-C}(-\mathcal{R}_*^\dagger A^\kappa x)$
/// one lifted (κ-step) noiseless step. Compared in log form:
/// $\ln(e^{|g|}-1) - \ln p - \ln(e^{|x|}-1) \le \ln(1 + 10^{-9})$.
pub(crate) fn check_temp2(model: &TrueModel<'_>, settings: &CheckSettings) -> CheckItem {
    let (n, km) = (model.n(), model.input_dim());
    let ln_p = model.constants.p.ln();
    let (mut u, mut g) = (vec![0.0; km], vec![0.0; n]);
    let mut worst = WorstTracker::default();
    let (mut count, mut violations, mut saturated) = (0usize, 0usize, 0usize);
    for s in states(settings, item::TEMP2, n) {
        let sat = model.g_sat(&s.x, &mut u, &mut g);
        let ratio = (ln_expm1(norm2(&g)) - ln_p - ln_expm1(s.scale)).exp();
        count += 1;
        saturated += usize::from(sat);
        violations += usize::from(!ratio_ok(ratio));
        worst.offer(ratio, || Worst {
            quantity: "(e^|g_sat(x)| - 1) / (p (e^|x| - 1))".into(),
            value: ratio,
            bound: Some(1.0),
            sample: s.index,
            sample_seed: s.seed,
            state: s.x.clone(),
            context: context([("scale", num(s.scale)), ("g_norm", num(norm2(&g))), ("saturated", Value::Bool(sat))]),
        });
    }
    let a2 = &model.assumption2;
    let verdict = if !a2.holds {
        Verdict::NotApplicable
    } else if violations > 0 {
        Verdict::Violated
    } else {
        Verdict::Holds
    };
    CheckItem {
        name: "temp2".into(),
        label: "temp2".into(),
        verdict,
        samples: count,
        premise: format!(
            "Assumption 2: ||A||_2 = {:.6} <= 1 and rank R_kappa(A,B) = n ({})",
            a2.a_norm,
            if a2.holds { "holds" } else { "fails" }
        ),
        detail: format!(
            "e^|g_sat(x)| - 1 <= p (e^|x| - 1) with p = {:.6}: {violations} of {count} states violate it \
             ({saturated} with a saturated deadbeat input); worst ratio {:.12}",
            model.constants.p,
            worst.key().unwrap_or(f64::NAN)
        ),
        worst: worst.into_worst(),
    }
}
