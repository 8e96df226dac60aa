//! Where each premise flips: bisection between neighbouring grid values.
//!
//! For every numeric swept parameter p, every line of the grid along p
//! (the other parameters at their grid values) and every pair of
//! neighbouring values of p where a [`Premise`] changes verdict, the flip
//! is bisected — geometrically when both ends are positive, else
//! arithmetically — until the bracket [lo, hi] is at most
//! [`BoundaryOptions::rtol`] · max(|lo|, |hi|) wide (integer parameters
//! such as `controller.horizon`: until hi − lo = 1, so the bracket is
//! exact). Both ends are evaluated points with different verdicts, so
//! the boundary lies in [lo, hi] — or, where a verdict flips more than once
//! in between, at least one boundary does. Every evaluation is seeded (Ē_w
//! uses the sweep's Ē_w settings), so boundaries are reproducible to the
//! bit; near a boundary of the Ē_w form the Monte Carlo error of Ē_w (its
//! standard error is in `lbmpc bounds`) limits what the bracket means.
//!
//! c_MPC = 2c₃ is an equality, not a region; it is not bisected.

use std::path::Path;

use rayon::prelude::*;
use serde::Serialize;

use crate::sweep::grid::SweepGrid;
use crate::sweep::region::{Premise, PremiseRow, owned_assignment, premises_at, region_csv};
use crate::sweep::table::{csv_field, value_text};
use lbmpc_sim::fmt_number;
use lbmpc_sim::{Result, SimError};

/// The largest number of bisection steps (a bracket shrinks by at least
/// half per step, so 200 reaches any f64 tolerance).
const MAX_STEPS: usize = 200;

/// How finely to bisect.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundaryOptions {
    /// Relative width of the final bracket, in (0, 1).
    pub rtol: f64,
}

impl Default for BoundaryOptions {
    fn default() -> Self {
        Self { rtol: 1e-3 }
    }
}

/// One located flip of one premise.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Boundary {
    /// The premise.
    pub premise: Premise,
    /// The bisected parameter.
    pub parameter: String,
    /// The other parameters, `path = value` in grid order.
    pub fixed: Vec<(String, String)>,
    /// The lower end of the final bracket.
    pub lo: f64,
    /// The upper end.
    pub hi: f64,
    /// The premise's verdict at `lo`.
    pub holds_at_lo: bool,
    /// The premise's verdict at `hi`.
    pub holds_at_hi: bool,
    /// Bisection steps taken.
    pub steps: usize,
}

impl Boundary {
    /// The bracket's midpoint (geometric when both ends are positive).
    pub fn point(&self) -> f64 {
        if self.lo > 0.0 { (self.lo * self.hi).sqrt() } else { 0.5 * (self.lo + self.hi) }
    }
}

/// A parameter's numeric values, and whether they are integers.
fn numeric(values: &[toml::Value]) -> Option<(Vec<f64>, bool)> {
    let ints = values.iter().all(toml::Value::is_integer);
    let nums: Option<Vec<f64>> = values
        .iter()
        .map(|v| match v {
            toml::Value::Integer(i) => Some(*i as f64),
            toml::Value::Float(f) => Some(*f),
            _ => None,
        })
        .collect();
    nums.map(|n| (n, ints))
}

/// One bisection task: the line's assignment, the parameter's position in
/// it, the two grid values and their verdicts.
struct Task {
    premise: Premise,
    base: Vec<(String, toml::Value)>,
    slot: usize,
    integer: bool,
    a: (f64, bool),
    b: (f64, bool),
}

fn value_of(x: f64, integer: bool) -> toml::Value {
    if integer { toml::Value::Integer(x.round() as i64) } else { toml::Value::Float(x) }
}

fn bisect(grid: &SweepGrid, task: &Task, options: &BoundaryOptions) -> Result<Boundary> {
    let (mut a, mut b) = (task.a, task.b);
    let mut assignment = task.base.clone();
    let mut steps = 0;
    let done = |a: f64, b: f64| {
        if task.integer { (a - b).abs() <= 1.0 } else { (a - b).abs() <= options.rtol * a.abs().max(b.abs()) }
    };
    while !done(a.0, b.0) && steps < MAX_STEPS {
        let mid = if task.integer {
            ((a.0 + b.0) / 2.0).floor()
        } else if a.0 > 0.0 && b.0 > 0.0 {
            (a.0 * b.0).sqrt()
        } else {
            0.5 * (a.0 + b.0)
        };
        assignment[task.slot].1 = value_of(mid, task.integer);
        let holds = premises_at(grid, &assignment)?.get(task.premise);
        if holds == a.1 {
            a = (mid, holds)
        } else {
            b = (mid, holds)
        }
        steps += 1;
    }
    let ((lo, holds_at_lo), (hi, holds_at_hi)) = if a.0 <= b.0 { (a, b) } else { (b, a) };
    let fixed = task
        .base
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != task.slot)
        .map(|(_, (p, v))| (p.clone(), value_text(v)))
        .collect();
    Ok(Boundary {
        premise: task.premise,
        parameter: task.base[task.slot].0.clone(),
        fixed,
        lo,
        hi,
        holds_at_lo,
        holds_at_hi,
        steps,
    })
}

/// Every flip of every premise (except c_MPC = 2c₃) along every numeric
/// parameter of `grid`, bisected; `rows` are the grid's premises
/// ([`region_rows`](super::region::region_rows)). Ordered by parameter,
/// line, grid interval and premise; evaluated in parallel on the current
/// rayon pool (the result does not depend on it).
pub fn boundaries(grid: &SweepGrid, rows: &[PremiseRow], options: &BoundaryOptions) -> Result<Vec<Boundary>> {
    let mut tasks = Vec::new();
    for (slot, param) in grid.parameters.iter().enumerate() {
        let Some((values, integer)) = numeric(&param.values) else { continue };
        for index in 0..grid.combinations() {
            let digits = grid.digits(index);
            if digits[slot] + 1 >= values.len() {
                continue;
            }
            // index + stride is the neighbour along `slot` (last parameter fastest).
            let stride: usize = grid.parameters[slot + 1..].iter().map(|p| p.values.len()).product();
            let next = index + stride;
            for premise in Premise::EVERY.into_iter().filter(|p| *p != Premise::CorollaryCMpcIs2c3) {
                let (ha, hb) = (rows[index].get(premise), rows[next].get(premise));
                if ha != hb {
                    tasks.push(Task {
                        premise,
                        base: owned_assignment(grid, index),
                        slot,
                        integer,
                        a: (values[digits[slot]], ha),
                        b: (values[digits[slot] + 1], hb),
                    });
                }
            }
        }
    }
    tasks.par_iter().map(|t| bisect(grid, t, options)).collect()
}

/// `boundary.csv`: `premise, parameter, fixed, lo, hi, holds_at_lo,
/// holds_at_hi, steps` (`fixed`: `path = value; …` of the other parameters).
pub fn boundary_csv(boundaries: &[Boundary]) -> String {
    let mut csv = String::from("premise,parameter,fixed,lo,hi,holds_at_lo,holds_at_hi,steps\n");
    for b in boundaries {
        let fixed: Vec<String> = b.fixed.iter().map(|(p, v)| format!("{p} = {v}")).collect();
        csv.push_str(&format!(
            "{},{},{},{},{},{},{},{}\n",
            b.premise.name(),
            b.parameter,
            csv_field(&fixed.join("; ")),
            fmt_number(b.lo),
            fmt_number(b.hi),
            b.holds_at_lo,
            b.holds_at_hi,
            b.steps
        ));
    }
    csv
}

/// Writes `DIR/region.csv`, `DIR/boundary.csv` and (two parameters)
/// `DIR/region.svg`; returns the files written.
/// The figure comes from `figures` ([`StudyFigures::region`](crate::StudyFigures::region)).
pub fn write_region(
    grid: &SweepGrid,
    rows: &[PremiseRow],
    boundaries: &[Boundary],
    dir: &Path,
    figures: &dyn crate::figures::StudyFigures,
) -> Result<Vec<std::path::PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| SimError::io(dir, "cannot create the output directory", e))?;
    let mut files = vec![dir.join("region.csv"), dir.join("boundary.csv")];
    lbmpc_sim::write_atomic(&files[0], region_csv(grid, rows).as_bytes())?;
    lbmpc_sim::write_atomic(&files[1], boundary_csv(boundaries).as_bytes())?;
    if grid.parameters.len() == 2 {
        let path = dir.join("region.svg");
        if let Some(svg) = figures.region(grid, rows, boundaries, &path)? {
            lbmpc_sim::write_atomic(&path, svg.as_bytes())?;
            files.push(path);
        }
    }
    Ok(files)
}
