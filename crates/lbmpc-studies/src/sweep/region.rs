//! The region map of the theorem's premises (`lbmpc region`): every
//! combination of a `[sweep]` grid is evaluated for the premises of Theorem
//! `stabilitytheorem` only — no closed loop — so a map over noise,
//! excitation and tuning costs milliseconds per cell. The boundaries where
//! a premise flips are then located by bisection ([`boundary`](super::boundary)).
//!
//! Premises ([`Premise`]): Assumption 2, c_MPC − c₃ ≥ c_DB
//! (eq. `eq:hyswitchlevelsetconstants`), the horizon lemma N > 1 + γ²,
//! condition `condition_ISS` as stated and in its Ē_w form (inequality
//! `ineq:1`), the corollary's four items and the corollary as a whole.
//! Ē_w is the sweep's seeded Monte Carlo estimate ([`ew_settings`](super::ew_settings)),
//! so every verdict is reproducible.

use rayon::prelude::*;
use serde::Serialize;

use crate::sweep::grid::{SweepGrid, set_path};
use crate::sweep::table::value_text;
use crate::sweep::verdict::theorem;
use lbmpc_sim::Experiment;
use lbmpc_sim::load::config_from_table;
use lbmpc_sim::{Result, SimError};

/// One premise of the theorem or the corollary, as a column of `region.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Premise {
    /// Assumption 2: ‖A‖₂ ≤ 1 and rank R_κ(A,B) = n.
    Assumption2,
    /// c_MPC − c₃ ≥ c_DB.
    Thresholds,
    /// N > 1 + γ² (Lemmas `lem:lyasat`, `MPCwithoutterminal`).
    HorizonLemma,
    /// `condition_ISS` as stated.
    ConditionIss,
    /// `condition_ISS` with (1 + Ē_w)² (`ineq:1`).
    ConditionIssWithEw,
    /// u_max ≥ C + ln(2(1+ξ)/ξ)/(2σ_min) (eq. `eq:umax-sufficient-new`).
    CorollaryUMax,
    /// λ_max(R) ≤ ξQ/(2‖R*^†A^κ‖²) (eq. `eq:R-sufficient-new`).
    CorollaryLambdaMaxR,
    /// N ≥ the corollary's horizon (eq. `eq:N-lb-new`).
    CorollaryHorizon,
    /// c_MPC = 2c₃.
    CorollaryCMpcIs2c3,
    /// All four items of Corollary `corollarysufficientcondition`.
    Corollary,
    /// Every premise above (the configuration is certified).
    All,
}

impl Premise {
    /// Every premise, in column order.
    pub const EVERY: [Self; 11] = [
        Self::Assumption2,
        Self::Thresholds,
        Self::HorizonLemma,
        Self::ConditionIss,
        Self::ConditionIssWithEw,
        Self::CorollaryUMax,
        Self::CorollaryLambdaMaxR,
        Self::CorollaryHorizon,
        Self::CorollaryCMpcIs2c3,
        Self::Corollary,
        Self::All,
    ];

    /// The column name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Assumption2 => "assumption2",
            Self::Thresholds => "thresholds_ok",
            Self::HorizonLemma => "horizon_lemma",
            Self::ConditionIss => "condition_iss",
            Self::ConditionIssWithEw => "condition_iss_with_ew",
            Self::CorollaryUMax => "corollary_u_max_ok",
            Self::CorollaryLambdaMaxR => "corollary_lambda_max_r_ok",
            Self::CorollaryHorizon => "corollary_horizon_ok",
            Self::CorollaryCMpcIs2c3 => "corollary_c_mpc_is_2c3",
            Self::Corollary => "corollary",
            Self::All => "all",
        }
    }
}

/// The premise verdicts and the numbers behind them at one point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PremiseRow {
    /// Verdicts, in the order of [`Premise::EVERY`].
    pub holds: Vec<bool>,
    /// Monte Carlo Ē_w (`None`: infinite, e.g. Student-t noise).
    pub ew_bar: Option<f64>,
    /// Left side of `condition_ISS` as stated.
    pub condition_iss_lhs: f64,
    /// Left side with Ē_w (`None`: +∞).
    pub condition_iss_with_ew_lhs: Option<f64>,
    /// Smallest N > 1 + γ².
    pub horizon_n_min: Option<u64>,
    /// The corollary's smallest N at its ξ.
    pub corollary_horizon_min: Option<u64>,
    /// The corollary's lower bound on u_max.
    pub corollary_u_max_min: Option<f64>,
    /// The corollary's upper bound on λ_max(R).
    pub corollary_lambda_max_r_max: Option<f64>,
}

impl PremiseRow {
    /// Whether `premise` holds.
    pub fn get(&self, premise: Premise) -> bool {
        Premise::EVERY.iter().position(|p| *p == premise).is_some_and(|i| self.holds[i])
    }

    /// The premises of an experiment (lbmpc-bounds' `theorem_report` with
    /// the sweep's Ē_w settings).
    pub fn of(exp: &Experiment) -> std::result::Result<Self, String> {
        let r = theorem(exp)?;
        let c = &r.corollary;
        let mut holds = vec![
            r.assumptions.holds,
            r.thresholds_ok,
            r.horizon_lemma.holds,
            r.condition_iss.holds,
            r.condition_iss_with_ew.holds,
            c.u_max_ok,
            c.lambda_max_r_ok,
            c.horizon_ok,
            c.c_mpc_is_2c3,
            c.holds,
        ];
        holds.push(holds[0] && holds[1] && holds[2] && holds[4] && c.holds);
        Ok(Self {
            holds,
            ew_bar: r.condition_iss_with_ew.ew_bar,
            condition_iss_lhs: r.condition_iss.lhs,
            condition_iss_with_ew_lhs: r.condition_iss_with_ew.lhs,
            horizon_n_min: r.horizon_lemma.n_min,
            corollary_horizon_min: c.horizon_min,
            corollary_u_max_min: c.u_max_min,
            corollary_lambda_max_r_max: c.lambda_max_r_max,
        })
    }
}

/// The experiment of `grid`'s base config with `assignment` (key path,
/// value) set on the value tree, validated like any config; errors name the
/// file, the assignment and the reason.
pub fn experiment_at(grid: &SweepGrid, assignment: &[(String, toml::Value)]) -> Result<Experiment> {
    let text = || assignment.iter().map(|(p, v)| format!("{p} = {v}")).collect::<Vec<_>>().join(", ");
    let fail = |reason: String| SimError::Config {
        file: grid.file.clone(),
        key: format!("region point ({})", text()),
        value: None,
        reason,
    };
    let mut table = grid.base().clone();
    for (path, value) in assignment {
        set_path(&mut table, path, value.clone()).map_err(|r| fail(format!("{path}: {r}")))?;
    }
    let config = config_from_table(table, &grid.file).map_err(|e| fail(e.without_file()))?;
    Experiment::from_config(config, &grid.file).map_err(|e| fail(e.without_file()))
}

/// The premises at `assignment` ([`experiment_at`], [`PremiseRow::of`]).
pub fn premises_at(grid: &SweepGrid, assignment: &[(String, toml::Value)]) -> Result<PremiseRow> {
    let exp = experiment_at(grid, assignment)?;
    PremiseRow::of(&exp).map_err(|reason| SimError::Config {
        file: grid.file.clone(),
        key: format!("region point ({})", exp.name),
        value: None,
        reason,
    })
}

/// The (path, value) pairs of combination `index`, owned.
pub(crate) fn owned_assignment(grid: &SweepGrid, index: usize) -> Vec<(String, toml::Value)> {
    grid.assignment(index).into_iter().map(|(p, v)| (p.to_owned(), v.clone())).collect()
}

/// The premises of every combination of `grid`, in index order (evaluated
/// in parallel on the current rayon pool; the result does not depend on it).
pub fn region_rows(grid: &SweepGrid) -> Result<Vec<PremiseRow>> {
    (0..grid.combinations()).into_par_iter().map(|i| premises_at(grid, &owned_assignment(grid, i))).collect()
}

fn opt_f(v: Option<f64>) -> String {
    v.map_or_else(String::new, lbmpc_sim::fmt_number)
}

fn opt_u(v: Option<u64>) -> String {
    v.map_or_else(String::new, |v| v.to_string())
}

/// `region.csv`: `index`, the swept parameters, one column per
/// [`Premise`] (`true`/`false`), then `ew_bar`, `condition_iss_lhs`,
/// `condition_iss_with_ew_lhs`, `horizon_n_min`, `corollary_horizon_min`,
/// `corollary_u_max_min`, `corollary_lambda_max_r_max` (empty: does not exist).
pub fn region_csv(grid: &SweepGrid, rows: &[PremiseRow]) -> String {
    let mut out: Vec<String> = vec!["index".into()];
    out.extend(grid.parameters.iter().map(|p| p.path.clone()));
    out.extend(Premise::EVERY.iter().map(|p| p.name().to_owned()));
    out.extend(
        [
            "ew_bar",
            "condition_iss_lhs",
            "condition_iss_with_ew_lhs",
            "horizon_n_min",
            "corollary_horizon_min",
            "corollary_u_max_min",
            "corollary_lambda_max_r_max",
        ]
        .map(str::to_owned),
    );
    let mut csv = out.join(",") + "\n";
    for (i, row) in rows.iter().enumerate() {
        let mut cells = vec![i.to_string()];
        cells.extend(grid.assignment(i).iter().map(|(_, v)| crate::sweep::table::csv_field(&value_text(v))));
        cells.extend(row.holds.iter().map(|b| b.to_string()));
        cells.extend([
            opt_f(row.ew_bar),
            lbmpc_sim::fmt_number(row.condition_iss_lhs),
            opt_f(row.condition_iss_with_ew_lhs),
            opt_u(row.horizon_n_min),
            opt_u(row.corollary_horizon_min),
            opt_f(row.corollary_u_max_min),
            opt_f(row.corollary_lambda_max_r_max),
        ]);
        csv.push_str(&cells.join(","));
        csv.push('\n');
    }
    csv
}
