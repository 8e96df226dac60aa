//! What the numerical verification reports: one [`CheckItem`] per checked
//! statement, with a [`Verdict`] and the [`Worst`] case found.

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

/// The relative round-off allowance of every inequality check: $a \le b$ is
/// accepted when $a - b \le 10^{-9}\,s$, where $s$ is the sum of the
/// magnitudes of the terms compared (for a ratio $a/b \le 1$: $a/b \le 1 + 10^{-9}$).
///
/// It is a constant, not a setting, on purpose: it covers f64 round-off and
/// the MPC solver's convergence tolerance (≈1e-11 relative in the inputs),
/// nothing else, and is never widened to make an item pass.
pub const ROUND_OFF_RTOL: f64 = 1e-9;

/// The outcome of one check.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// No sample contradicts the statement (a Monte Carlo check can only
    /// falsify; "holds" means "not falsified by these samples").
    Holds,
    /// A sample contradicts the statement; [`CheckItem::worst`] is the worst
    /// one found, reproducible from the printed seed.
    Violated,
    /// The statement's premise fails (e.g. N ≤ 1 + γ²), or the paper states
    /// no value to compare with; the observed numbers are still reported.
    NotApplicable,
}

impl Verdict {
    /// The snake_case name used in JSON (`"holds"`, `"violated"`, `"not_applicable"`).
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Holds => "holds",
            Self::Violated => "violated",
            Self::NotApplicable => "not_applicable",
        }
    }
}

/// The worst case of an item: the sample whose checked quantity is closest
/// to (or furthest beyond) its bound.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Worst {
    /// What `value` is, e.g. `"(e^|g(x)| - 1) / (p (e^|x| - 1))"`.
    pub quantity: String,
    /// The checked quantity at the worst sample (JSON `null` if not finite).
    pub value: f64,
    /// The bound `value` is compared with (`None` where the paper states none).
    pub bound: Option<f64>,
    /// Index of the sample within the item.
    pub sample: usize,
    /// The seed of that sample's RNG ([`sample_seed`](crate::sample_seed));
    /// for item `non_asymp_bound`, whose samples are closed-loop episodes,
    /// the base seed of the episode streams (`sample` is the episode).
    pub sample_seed: u64,
    /// The state x of the worst sample (empty where none applies).
    pub state: Vec<f64>,
    /// Further item-specific numbers (scale, ε, mode, t, …).
    pub context: Map<String, Value>,
}

/// One checked statement of the paper.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckItem {
    /// Machine name, e.g. `"temp2"`, `"sandwich"`, `"decrease_mpc"`.
    pub name: String,
    /// The paper's label of the statement, e.g. `"lem:lyasat"`.
    pub label: String,
    /// The outcome.
    pub verdict: Verdict,
    /// The worst case found (`None` if nothing was evaluated).
    pub worst: Option<Worst>,
    /// Number of evaluated cases.
    pub samples: usize,
    /// The statement's premise and whether it holds.
    pub premise: String,
    /// What was checked and what was found, in one or two sentences.
    pub detail: String,
}

/// The result of [`run_checks`](crate::run_checks). Serializes to the JSON of
/// `lbmpc check --json`: `{"seed", "round_off_rtol", "items": [{"name",
/// "verdict", "worst", "samples", …}]}`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckReport {
    /// The master seed used.
    pub seed: u64,
    /// [`ROUND_OFF_RTOL`].
    pub round_off_rtol: f64,
    /// One entry per checked statement, in the order of the table in
    /// [`check`](crate::check).
    pub items: Vec<CheckItem>,
}

impl CheckReport {
    /// The item called `name`, if present.
    pub fn item(&self, name: &str) -> Option<&CheckItem> {
        self.items.iter().find(|i| i.name == name)
    }
}

/// Keeps the sample with the largest key (NaN counts as +∞: a NaN in a
/// check is a defect and must surface as the worst case).
#[derive(Debug, Default)]
pub(crate) struct WorstTracker {
    best: Option<(f64, Worst)>,
}

impl WorstTracker {
    pub(crate) fn offer(&mut self, key: f64, make: impl FnOnce() -> Worst) {
        let key = if key.is_nan() { f64::INFINITY } else { key };
        if self.best.as_ref().is_none_or(|(k, _)| key > *k) {
            self.best = Some((key, make()));
        }
    }

    pub(crate) fn key(&self) -> Option<f64> {
        self.best.as_ref().map(|(k, _)| *k)
    }

    pub(crate) fn into_worst(self) -> Option<Worst> {
        self.best.map(|(_, w)| w)
    }
}

/// A JSON number (`null` if not finite, as serde_json does for f64).
pub(crate) fn num(v: f64) -> Value {
    serde_json::Number::from_f64(v).map_or(Value::Null, Value::Number)
}

/// Builds a context map from `(key, value)` pairs.
pub(crate) fn context<const K: usize>(pairs: [(&str, Value); K]) -> Map<String, Value> {
    pairs.into_iter().map(|(k, v)| (k.to_owned(), v)).collect()
}

/// $a \le b$ up to [`ROUND_OFF_RTOL`] relative to `scale` (the sum of the
/// magnitudes of the terms); NaN never passes.
pub(crate) fn leq(a: f64, b: f64, scale: f64) -> bool {
    a - b <= ROUND_OFF_RTOL * scale
}

/// A ratio $a/b \le 1$ up to [`ROUND_OFF_RTOL`]; NaN never passes.
pub(crate) fn ratio_ok(ratio: f64) -> bool {
    ratio <= 1.0 + ROUND_OFF_RTOL
}
