//! The sandwich bounds (eqs. `eq:sandboundVsat`, `eq:sandboundVMPC`) and
//! the one-step decrease of Lemmas `lem:lyasat` (Y_DB, eq.
//! `eq:onestepdecrease_sat`) and `MPCwithoutterminal` (Y_MPC, eq.
//! `Y1decreasetrueparam`), for the true model and the noiseless loops.
//!
//! All costs are logarithms ([`lbmpc_mpc::CostValue`]); the inequalities are
//! evaluated as ratios to $Q\sigma(x)$, which are $O(\gamma)$ however large
//! σ(x) is, so nothing overflows at |x| ≫ 354.

use lbmpc_mpc::{FastSolver, MpcSolver};
use serde_json::Value;

use crate::check::model::TrueModel;
use crate::check::report::{CheckItem, Verdict, Worst, WorstTracker, context, leq, num, ratio_ok};
use crate::check::sampling::{StateSample, item, states};
use crate::check::settings::CheckSettings;
use crate::error::Result;

/// Running tally of one decrease check.
#[derive(Default)]
struct Decrease {
    worst: WorstTracker,
    count: usize,
    violations: usize,
    solver_failures: usize,
}

impl Decrease {
    /// Records $(Y(g(x)) - Y(x))/(Q\sigma(x))$ against `bound` from the logs.
    fn record(&mut self, s: &StateSample, ln_q_sigma: f64, ln_y0: f64, ln_y1: f64, bound: f64, next: &[f64]) {
        let (r0, r1) = ((ln_y0 - ln_q_sigma).exp(), (ln_y1 - ln_q_sigma).exp());
        let value = r1 - r0;
        self.count += 1;
        self.violations += usize::from(!leq(value, bound, r0 + r1 + 1.0 + bound.abs()));
        self.worst.offer(value - bound, || Worst {
            quantity: "(Y(g(x)) - Y(x)) / (Q sigma(x))".into(),
            value,
            bound: Some(bound),
            sample: s.index,
            sample_seed: s.seed,
            state: s.x.clone(),
            context: context([
                ("scale", num(s.scale)),
                ("ln_y_x", num(ln_y0)),
                ("ln_y_gx", num(ln_y1)),
                ("ln_q_sigma_x", num(ln_q_sigma)),
                ("g_x", Value::Array(next.iter().map(|&v| num(v)).collect())),
            ]),
        });
    }
}

/// The three items `sandwich`, `decrease_db`, `decrease_mpc` from one pass
/// over the sampled states (the solve at x is shared).
pub(crate) fn check_lyapunov(model: &TrueModel<'_>, settings: &CheckSettings) -> Result<[CheckItem; 3]> {
    let (n, km) = (model.n(), model.input_dim());
    let problem = &model.problem;
    let ln_gamma = model.ln_gamma();
    let bound = model.decrease_bound();
    let mut solver = FastSolver::default();
    let (mut u, mut next) = (vec![0.0; km], vec![0.0; n]);

    let mut sandwich = WorstTracker::default();
    let (mut sw_count, mut sw_viol, mut sw_fail) = (0usize, [0usize; 3], 0usize);
    let (mut db, mut mpc) = (Decrease::default(), Decrease::default());

    for s in states(settings, item::LYAPUNOV, n) {
        let ln_qs = problem.lower_bound(&s.x)?.log_value;
        let ln_db = problem.deadbeat_cost(&s.x)?.log_value;
        solver.reset();
        let info = solver.solve(problem, &s.x)?;
        let ln_mpc = info.log_value;
        sw_fail += usize::from(!info.status.is_ok());

        // Qσ ≤ Y_MPC ≤ Y_DB ≤ γQσ as three ratios that must be ≤ 1.
        let ratios = [(ln_qs - ln_mpc).exp(), (ln_mpc - ln_db).exp(), (ln_db - ln_gamma - ln_qs).exp()];
        sw_count += 1;
        for (v, r) in sw_viol.iter_mut().zip(ratios) {
            *v += usize::from(!ratio_ok(r));
        }
        let key = ratios.iter().copied().fold(f64::NEG_INFINITY, |a, b| if b.is_nan() { f64::NAN } else { a.max(b) });
        sandwich.offer(key, || Worst {
            quantity: "max(Q sigma / Y_MPC, Y_MPC / Y_DB, Y_DB / (gamma Q sigma))".into(),
            value: key,
            bound: Some(1.0),
            sample: s.index,
            sample_seed: s.seed,
            state: s.x.clone(),
            context: context([
                ("scale", num(s.scale)),
                ("q_sigma_over_y_mpc", num(ratios[0])),
                ("y_mpc_over_y_db", num(ratios[1])),
                ("y_db_over_gamma_q_sigma", num(ratios[2])),
                ("ln_q_sigma", num(ln_qs)),
                ("ln_y_mpc", num(ln_mpc)),
                ("ln_y_db", num(ln_db)),
                ("solver_status", Value::String(info.status.as_str().into())),
            ]),
        });

        // Lemma lem:lyasat: x⁺ = g_sat(x); the rollout from x⁺ is the shifted one.
        model.g_sat(&s.x, &mut u, &mut next);
        let ln_db1 = problem.deadbeat_cost(&next)?.log_value;
        db.record(&s, ln_qs, ln_db, ln_db1, bound, &next);

        // Lemma MPCwithoutterminal: x⁺ = A^κ x + R* π_MPC(x); the solver warm-starts
        // from the shifted solution.
        model.step(&s.x, solver.first_input(problem), &mut next);
        let info1 = solver.solve(problem, &next)?;
        let failed = !info.status.is_ok() || !info1.status.is_ok();
        mpc.solver_failures += usize::from(failed);
        mpc.record(&s, ln_qs, ln_mpc, info1.log_value, bound, &next);
    }

    let a2 = &model.assumption2;
    let a2_text = format!("Assumption 2 ({})", if a2.holds { "holds" } else { "fails" });
    let sw_total: usize = sw_viol.iter().sum();
    let sw_verdict = if !a2.holds {
        Verdict::NotApplicable
    } else if sw_total > 0 {
        Verdict::Violated
    } else {
        Verdict::Holds
    };
    let sandwich_item = CheckItem {
        name: "sandwich".into(),
        label: "eq:sandboundVMPC".into(),
        verdict: sw_verdict,
        samples: sw_count,
        premise: format!("{a2_text}; gamma = {:.6}", model.constants.gamma),
        detail: format!(
            "Q sigma(x) <= Y_MPC(x) <= Y_DB(x) <= gamma Q sigma(x) (true model): violations \
             [lower, middle, upper] = {sw_viol:?} of {sw_count}; the middle one is a solver check \
             (the deadbeat sequence is feasible); {sw_fail} solves not certified optimal"
        ),
        worst: sandwich.into_worst(),
    };

    let h = model.constants.horizon_lemma();
    let premise_ok = a2.holds && h.holds;
    let premise = format!(
        "{a2_text}; N = {} > 1 + gamma^2 = {:.6} ({})",
        model.inputs.horizon,
        h.bound,
        if h.holds { "holds" } else { "fails" }
    );
    let decrease_item = |d: Decrease, name: &str, label: &str, what: &str| {
        let verdict = if !premise_ok {
            Verdict::NotApplicable
        } else if d.violations > 0 {
            Verdict::Violated
        } else {
            Verdict::Holds
        };
        let worst_value = d.worst.key().map_or(f64::NAN, |k| k + bound);
        CheckItem {
            name: name.into(),
            label: label.into(),
            verdict,
            samples: d.count,
            premise: premise.clone(),
            detail: format!(
                "{what}(g(x)) - {what}(x) <= (-1 + gamma^2/(N-1)) Q sigma(x) = {bound:.6} Q sigma(x): \
                 {} of {} states violate it; the largest observed (Y(g(x)) - Y(x))/(Q sigma(x)) is {worst_value}{}",
                d.violations,
                d.count,
                if d.solver_failures > 0 {
                    format!("; {} samples had a solve not certified optimal", d.solver_failures)
                } else {
                    String::new()
                }
            ),
            worst: d.worst.into_worst(),
        }
    };
    Ok([
        sandwich_item,
        decrease_item(db, "decrease_db", "lem:lyasat", "Y_DB"),
        decrease_item(mpc, "decrease_mpc", "MPCwithoutterminal", "Y_MPC"),
    ])
}
