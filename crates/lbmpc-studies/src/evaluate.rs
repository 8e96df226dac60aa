//! `lbmpc evaluate`: both control laws at one state for a fixed estimate
//! θ̂ (`[estimate]`, else the true θ*), docs/spec.md §9.

use lbmpc_mpc::{MpcProblem, MpcSolver, Solver, SolverKind, SolverSettings};
use serde::Serialize;

use lbmpc_sim::Experiment;
use lbmpc_sim::{Result, SimError};

use crate::marked;

/// The deadbeat part of an evaluation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeadbeatEval {
    /// π_DB(x, θ̂, C) (κm values).
    pub u: Vec<f64>,
    /// Y_DB(θ̂, x) (eq. `eq:Y2hat`); +∞ when it exceeds f64 (JSON:
    /// `"+∞ (overflow)"`, [`crate::marked`]).
    #[serde(serialize_with = "marked::overflow")]
    pub cost: f64,
    /// ln Y_DB, finite where `cost` overflows (−∞ for Y_DB = 0; +∞ only
    /// where the predicted states themselves overflow f64).
    #[serde(serialize_with = "marked::overflow")]
    pub log_cost: f64,
}

/// The MPC part of an evaluation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MpcEval {
    /// û_0, …, û_{N−1} (N·κm values, stage-major).
    pub u: Vec<f64>,
    /// Y_MPC(θ̂, x); +∞ when it exceeds f64 (JSON: `"+∞ (overflow)"`).
    #[serde(serialize_with = "marked::overflow")]
    pub value: f64,
    /// ln Y_MPC, finite where `value` overflows (markers as `log_cost`).
    #[serde(serialize_with = "marked::overflow")]
    pub log_value: f64,
    /// The solver status (`"solved"`, `"value_overflow"`, …).
    pub status: &'static str,
    /// Solver iterations.
    pub iterations: usize,
    /// The solver used.
    pub solver: SolverKind,
}

/// The result of `lbmpc evaluate`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    /// The state x.
    pub state: Vec<f64>,
    /// `"estimate"` if `[estimate]` was used, else `"true"` (θ̂ = θ*).
    pub theta: &'static str,
    /// κ.
    pub kappa: usize,
    /// N.
    pub horizon: usize,
    /// The exact lower bound Qσ(x) ≤ Y_MPC; +∞ when it exceeds f64 (JSON:
    /// `"+∞ (overflow)"`).
    #[serde(serialize_with = "marked::overflow")]
    pub lower_bound: f64,
    /// ln Qσ(x) (−∞ at x = 0).
    #[serde(serialize_with = "marked::overflow")]
    pub log_lower_bound: f64,
    /// The deadbeat law and its cost.
    pub deadbeat: DeadbeatEval,
    /// The MPC solution.
    pub mpc: MpcEval,
}

/// Evaluates π_DB, Y_DB and the MPC problem at `state`, with the config's
/// solver unless `solver` overrides it.
pub fn evaluate(exp: &Experiment, state: &[f64], solver: Option<SolverKind>) -> Result<Evaluation> {
    let usage = |reason: String| SimError::Usage { option: "--state".into(), reason };
    if state.len() != exp.n() {
        return Err(usage(format!("has {} components, the system has n = {}", state.len(), exp.n())));
    }
    if let Some(i) = state.iter().position(|v| !v.is_finite()) {
        return Err(usage(format!("component {} = {} is not finite", i + 1, state[i])));
    }
    let (a, b, theta) = match &exp.estimate {
        Some((a, b)) => (a.as_ref(), b.as_ref(), "estimate"),
        None => (exp.plant.a(), exp.plant.b(), "true"),
    };
    let spec = &exp.controller;
    let internal = |e: lbmpc_mpc::MpcError| SimError::config_key(&exp.file, "controller", e.to_string());
    let cost = lbmpc_sim::mpc_cost(spec).map_err(internal)?;
    // A model error is the estimate's (e.g. one whose lifted model Â^κ
    // overflows f64) when `[estimate]` gave it.
    let section = if exp.estimate.is_some() { "estimate" } else { "controller" };
    let problem =
        MpcProblem::new(a, b, spec.kappa, cost).map_err(|e| SimError::config_key(&exp.file, section, e.to_string()))?;
    let mut u_db = vec![0.0; problem.input_dim()];
    problem.deadbeat().input(state, &mut u_db).map_err(|e| internal(e.into()))?;
    let y_db = problem.deadbeat_cost(state).map_err(internal)?;
    let lower = problem.lower_bound(state).map_err(internal)?;
    let kind = solver.unwrap_or(spec.solver.kind);
    let mut solver = Solver::new(&SolverSettings { kind, ..spec.solver }).map_err(internal)?;
    let info = solver.solve(&problem, state).map_err(internal)?;
    Ok(Evaluation {
        state: state.to_vec(),
        theta,
        kappa: spec.kappa,
        horizon: spec.horizon,
        lower_bound: lower.value(),
        log_lower_bound: lower.log_value,
        deadbeat: DeadbeatEval { u: u_db, cost: y_db.value(), log_cost: y_db.log_value },
        mpc: MpcEval {
            u: solver.inputs().to_vec(),
            value: info.cost().value(),
            log_value: info.log_value,
            status: info.status.as_str(),
            iterations: info.iterations,
            solver: kind,
        },
    })
}

impl Evaluation {
    /// A human-readable table.
    pub fn table(&self) -> String {
        let fmt_vec = |v: &[f64]| v.iter().map(|x| format!("{x:.6}")).collect::<Vec<_>>().join(", ");
        let fmt_cost = |v: f64, log: f64| {
            let ln = marked::text(log, marked::OVERFLOW, |l| format!("{l:.6}"));
            if v.is_finite() {
                format!("{v:.9e}")
            } else {
                format!("{}, ln = {ln}", marked::text(v, marked::OVERFLOW, |_| String::new()))
            }
        };
        let p = self.deadbeat.u.len();
        let mut s = String::new();
        s.push_str(&format!("state x            [{}]\n", fmt_vec(&self.state)));
        s.push_str(&format!("model θ̂            {} (κ = {}, N = {})\n", self.theta, self.kappa, self.horizon));
        s.push_str(&format!("lower bound Qσ(x)  {}\n", fmt_cost(self.lower_bound, self.log_lower_bound)));
        s.push_str(&format!("deadbeat π_DB(x)   [{}]\n", fmt_vec(&self.deadbeat.u)));
        s.push_str(&format!("deadbeat Y_DB      {}\n", fmt_cost(self.deadbeat.cost, self.deadbeat.log_cost)));
        let solver = self.mpc.solver.as_str();
        s.push_str(&format!("MPC solver         {solver}: {}, {} iterations\n", self.mpc.status, self.mpc.iterations));
        s.push_str(&format!("MPC Y_MPC          {}\n", fmt_cost(self.mpc.value, self.mpc.log_value)));
        for (i, u) in self.mpc.u.chunks(p.max(1)).enumerate() {
            s.push_str(&format!("MPC û_{i:<2}           [{}]\n", fmt_vec(u)));
        }
        s
    }
}
