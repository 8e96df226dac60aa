//! `sweep.csv` and `timing.csv`.
//!
//! `sweep.csv` has one row per combination, in index order:
//!
//! - `index`, then one column per swept parameter (named by its key path,
//!   values as written in the TOML: numbers, strings unquoted, arrays in
//!   TOML syntax);
//! - per [`Metric`] (`final_state_norm`, `mean_state_norm_second_half`,
//!   `final_estimation_error`, `mpc_fraction`, `switches`,
//!   `max_abs_input`): `NAME` (the ensemble mean, as in `summary.json`),
//!   `NAME_q05` and `NAME_q95` (5 % and 95 % quantiles across episodes);
//! - the [`Verdicts`] (`ew_bar`, `condition_iss_lhs`, `condition_iss`,
//!   `condition_iss_with_ew`, `horizon_n_min`, `horizon_lemma`,
//!   `corollary_xi`, `corollary_u_max_min`, `corollary_lambda_max_r_max`,
//!   `corollary_horizon_min`, `corollary_c_mpc_is_2c3`, `corollary`);
//! - `diverged`: the combination's episodes that diverged (their metrics
//!   are left out of the means and quantiles; see `run.divergence_threshold`).
//!
//! Numbers are the shortest text that reads back to the same f64
//! ([`fmt_number`]); `true`/`false` for verdicts; an empty field for a
//! quantity that does not exist. No wall time: that is in `timing.csv`
//! (`index,wall_s,steps_per_s,threads`), so `sweep.csv` depends only on the
//! config and the command-line overrides.

use std::fmt::Write as _;

use crate::sweep::record::{CombinationResult, Metric, Metrics};
use crate::sweep::verdict::Verdicts;
use lbmpc_sim::fmt_number;

// The text of a parameter value, as the CSV cells and the figures show it.
pub use crate::sweep::grid::value_text;

const VERDICT_COLUMNS: [&str; 12] = [
    "ew_bar",
    "condition_iss_lhs",
    "condition_iss",
    "condition_iss_with_ew",
    "horizon_n_min",
    "horizon_lemma",
    "corollary_xi",
    "corollary_u_max_min",
    "corollary_lambda_max_r_max",
    "corollary_horizon_min",
    "corollary_c_mpc_is_2c3",
    "corollary",
];

/// A field quoted as RFC 4180 asks when it holds a comma, a quote or a newline.
pub(crate) fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_owned() }
}

/// The header of `sweep.csv` for the swept `paths`.
pub fn header(paths: &[&str]) -> String {
    let mut cols: Vec<String> = vec!["index".to_owned()];
    cols.extend(paths.iter().map(|p| csv_field(p)));
    for m in Metric::ALL {
        cols.extend([m.name().to_owned(), format!("{}_q05", m.name()), format!("{}_q95", m.name())]);
    }
    cols.extend(VERDICT_COLUMNS.iter().map(|c| (*c).to_owned()));
    cols.push("diverged".to_owned());
    cols.join(",")
}

/// The `sweep.csv` row of one combination (without the newline).
pub fn row(index: usize, values: &[&toml::Value], metrics: &Metrics, v: &Verdicts, diverged: usize) -> String {
    let labels: Vec<String> = values.iter().map(|v| value_text(v)).collect();
    row_of_labels(index, &labels, metrics, v, diverged)
}

/// [`row`] with the parameter values as `sweep.csv` writes them (the
/// manifest's `labels`).
pub fn row_of_labels(index: usize, labels: &[String], metrics: &Metrics, v: &Verdicts, diverged: usize) -> String {
    let opt = |x: Option<f64>| x.map(fmt_number).unwrap_or_default();
    let opt_int = |x: Option<u64>| x.map(|x| x.to_string()).unwrap_or_default();
    let mut cols: Vec<String> = vec![index.to_string()];
    cols.extend(labels.iter().map(|l| csv_field(l)));
    for m in Metric::ALL {
        let s = metrics.get(m);
        // Empty when every episode diverged.
        let num = |x: f64| if x.is_nan() { String::new() } else { fmt_number(x) };
        cols.extend([num(s.mean), num(s.q05), num(s.q95)]);
    }
    cols.extend([
        opt(v.ew_bar),
        opt(v.condition_iss_lhs),
        v.condition_iss.to_string(),
        v.condition_iss_with_ew.to_string(),
        opt_int(v.horizon_n_min),
        v.horizon_lemma.to_string(),
        opt(v.corollary_xi),
        opt(v.corollary_u_max_min),
        opt(v.corollary_lambda_max_r_max),
        opt_int(v.corollary_horizon_min),
        v.corollary_c_mpc_is_2c3.to_string(),
        v.corollary.to_string(),
        diverged.to_string(),
    ]);
    debug_assert_eq!(cols.len(), 1 + labels.len() + 3 * Metric::ALL.len() + VERDICT_COLUMNS.len() + 1);
    cols.join(",")
}

/// `sweep.csv` of complete `results` (in index order).
pub fn sweep_csv(paths: &[&str], results: &[CombinationResult]) -> String {
    let mut out = header(paths);
    out.push('\n');
    for r in results {
        out.push_str(&r.row);
        out.push('\n');
    }
    out
}

/// `timing.csv`: `index,wall_s,steps_per_s,threads` (differs between runs).
pub fn timing_csv(results: &[CombinationResult]) -> String {
    let mut out = String::from("index,wall_s,steps_per_s,threads\n");
    for r in results {
        let steps = (r.episodes * r.steps) as f64;
        let rate = if r.wall_s > 0.0 { steps / r.wall_s } else { f64::INFINITY };
        let _ = writeln!(out, "{},{},{},{}", r.index, fmt_number(r.wall_s), fmt_number(rate.round()), r.threads);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_and_fields_are_written_as_in_toml_and_quoted_when_needed() {
        assert_eq!(value_text(&toml::Value::Integer(5)), "5");
        assert_eq!(value_text(&toml::Value::Float(0.5)), "0.5");
        assert_eq!(value_text(&toml::Value::Float(1e-5)), "1e-5");
        assert_eq!(value_text(&toml::Value::String("fast".into())), "fast");
        let arr = toml::Value::Array(vec![toml::Value::Float(0.1), toml::Value::Float(0.2)]);
        assert_eq!(csv_field(&value_text(&arr)), "\"[0.1, 0.2]\"");
        assert_eq!(csv_field("a\"b"), "\"a\"\"b\"");
        assert_eq!(csv_field("a,\"b"), "\"a,\"\"b\"");
        let h = header(&["controller.c", "controller.horizon"]);
        assert!(h.starts_with("index,controller.c,controller.horizon,final_state_norm,final_state_norm_q05,"), "{h}");
        assert!(h.ends_with(",corollary_c_mpc_is_2c3,corollary,diverged"), "{h}");
        assert_eq!(h.split(',').count(), 1 + 2 + 18 + 12 + 1);
    }
}
