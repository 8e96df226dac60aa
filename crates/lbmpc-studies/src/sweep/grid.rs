//! The grid of a `[sweep]` table: its parameters in a fixed order, the
//! combination with a given index, and that combination's experiment.
//!
//! Overrides are applied to the TOML value tree of the base config before
//! the schema and the validation run, so a swept value is checked exactly
//! like the same value written in the file; every error is then prefixed
//! with the combination (`sweep combination 3 (controller.c = 7): …`).

use std::path::{Path, PathBuf};

use lbmpc_sim::Experiment;
use lbmpc_sim::load::{config_from_table, parse_table};
use lbmpc_sim::{Overrides, config::Config};
use lbmpc_sim::{Result, SimError, fmt_number};

/// The largest grid accepted (every combination is validated before the
/// first run, so a typo like `[1, 2, …, 100]` × 6 keys should fail fast;
/// 10⁴ combinations validate in seconds, and a larger study is several
/// sweeps).
pub const MAX_COMBINATIONS: usize = 10_000;

/// One swept parameter: a key path of the config and the values it takes.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// The key path, e.g. `controller.horizon`.
    pub path: String,
    /// The values, in the order written.
    pub values: Vec<toml::Value>,
}

/// A config with a `[sweep]` table: the base config (without `[sweep]`) and
/// the swept parameters.
///
/// **Grid order.** Parameters are sorted by key path (byte order, so
/// `controller.c` < `controller.horizon` < `run.steps`); each parameter's
/// values keep the order written. Combination `i` is the mixed-radix number
/// whose last digit belongs to the last parameter: the last parameter varies
/// fastest. A config without `[sweep]` is a grid of one combination.
#[derive(Debug, Clone)]
pub struct SweepGrid {
    /// The config file (used in messages and for the default name).
    pub file: PathBuf,
    /// The swept parameters, sorted by path.
    pub parameters: Vec<Parameter>,
    base: toml::Table,
    combinations: usize,
}

impl SweepGrid {
    /// Reads a sweep config. Checks the TOML syntax and the shape of the
    /// `[sweep]` table; the combinations are checked by
    /// [`experiment`](Self::experiment).
    pub fn load(path: &Path) -> Result<Self> {
        let text = lbmpc_sim::load::read_config_text(path)?;
        Self::from_table(parse_table(&text, path)?, path)
    }

    /// The grid of a parsed config table (the contents of `file`).
    pub fn from_table(mut base: toml::Table, file: &Path) -> Result<Self> {
        match base.get("name") {
            Some(toml::Value::String(name)) => lbmpc_sim::outdir::check_folder_name(file, "name", name)?,
            _ => {
                let stem = file.file_stem().map_or_else(|| "sweep".to_owned(), |s| s.to_string_lossy().into_owned());
                lbmpc_sim::outdir::check_folder_name(file, "file stem (no `name` given)", &stem)?;
            }
        }
        let mut parameters = Vec::new();
        match base.remove("sweep") {
            None => {}
            Some(toml::Value::Table(table)) => {
                for (path, values) in table {
                    let key = format!("sweep.{path}");
                    let values = match values {
                        toml::Value::Array(values) if !values.is_empty() => values,
                        toml::Value::Array(_) => {
                            return Err(SimError::config_key(file, key, "must list at least one value"));
                        }
                        other => {
                            return Err(SimError::config(
                                file,
                                key,
                                other,
                                "must be an array of values, e.g. [1, 2, 3]",
                            ));
                        }
                    };
                    if path.split('.').any(str::is_empty) {
                        return Err(SimError::config_key(file, key, "is not a key path like `controller.horizon`"));
                    }
                    if path == "sweep" || path.starts_with("sweep.") {
                        return Err(SimError::config_key(file, key, "a sweep cannot sweep the [sweep] table"));
                    }
                    parameters.push(Parameter { path, values });
                }
            }
            Some(other) => {
                return Err(SimError::config(file, "sweep", other, "must be a table of key path = [values]"));
            }
        }
        // toml's map may keep the written order (feature `preserve_order`);
        // sort so the grid order never depends on a cargo feature.
        parameters.sort_by(|a, b| a.path.cmp(&b.path));
        let mut combinations = 1usize;
        for p in &parameters {
            combinations =
                combinations.checked_mul(p.values.len()).filter(|&c| c <= MAX_COMBINATIONS).ok_or_else(|| {
                    SimError::config_key(
                        file,
                        "sweep",
                        format!("the grid has more than {MAX_COMBINATIONS} combinations"),
                    )
                })?;
        }
        Ok(Self { file: file.to_owned(), parameters, base, combinations })
    }

    /// The number of combinations (the product of the value counts; 1
    /// without parameters).
    pub fn combinations(&self) -> usize {
        self.combinations
    }

    /// The sweep's name: the config's `name`, else the file stem.
    pub fn name(&self) -> String {
        match self.base.get("name") {
            Some(toml::Value::String(name)) => name.clone(),
            _ => self.file.file_stem().map_or_else(|| "sweep".to_owned(), |s| s.to_string_lossy().into_owned()),
        }
    }

    /// The base config without `[sweep]`, as a TOML table.
    pub fn base(&self) -> &toml::Table {
        &self.base
    }

    /// The value index of every parameter in combination `index`
    /// (< [`combinations`](Self::combinations)), last parameter fastest.
    pub fn digits(&self, index: usize) -> Vec<usize> {
        let mut rest = index;
        let mut digits = vec![0; self.parameters.len()];
        for (d, p) in digits.iter_mut().zip(&self.parameters).rev() {
            *d = rest % p.values.len();
            rest /= p.values.len();
        }
        digits
    }

    /// The (path, value) pairs of combination `index`.
    pub fn assignment(&self, index: usize) -> Vec<(&str, &toml::Value)> {
        self.parameters.iter().zip(self.digits(index)).map(|(p, d)| (p.path.as_str(), &p.values[d])).collect()
    }

    /// `path = value, …` of combination `index` (values in TOML syntax), or
    /// `base config` without parameters.
    pub fn assignment_text(&self, index: usize) -> String {
        let pairs: Vec<String> = self.assignment(index).iter().map(|(p, v)| format!("{p} = {v}")).collect();
        if pairs.is_empty() { "base config".to_owned() } else { pairs.join(", ") }
    }

    fn combination_error(&self, index: usize, e: &SimError) -> SimError {
        SimError::SweepCombination {
            file: self.file.clone(),
            index,
            assignment: self.assignment_text(index),
            reason: e.without_file(),
        }
    }

    /// An error about combination `index` with `reason`.
    pub(crate) fn error_at(&self, index: usize, reason: impl Into<String>) -> SimError {
        SimError::SweepCombination {
            file: self.file.clone(),
            index,
            assignment: self.assignment_text(index),
            reason: reason.into(),
        }
    }

    /// The config of combination `index`: the base table with each swept
    /// path set, through the schema (unknown keys and wrong types are errors
    /// naming the path and the combination).
    pub fn config(&self, index: usize) -> Result<Config> {
        let mut table = self.base.clone();
        for (path, value) in self.assignment(index) {
            set_path(&mut table, path, value.clone())
                .map_err(|reason| self.combination_error(index, &SimError::config_key(&self.file, path, reason)))?;
        }
        config_from_table(table, &self.file).map_err(|e| self.combination_error(index, &e))
    }

    /// The validated experiment of combination `index`, with `overrides`
    /// (`--episodes`, `--steps`) applied; its name is `NAME #INDEX: ASSIGNMENT`.
    pub fn experiment(&self, index: usize, overrides: &Overrides) -> Result<Experiment> {
        let config = self.config(index)?;
        let mut exp = Experiment::from_config(config, &self.file).map_err(|e| self.combination_error(index, &e))?;
        exp.apply(overrides)?;
        exp.name = if self.parameters.is_empty() {
            exp.name
        } else {
            format!("{} #{index}: {}", exp.name, self.assignment_text(index))
        };
        Ok(exp)
    }
}

/// Sets the dotted `path` in `table` to `value`, creating missing tables.
pub(crate) fn set_path(table: &mut toml::Table, path: &str, value: toml::Value) -> std::result::Result<(), String> {
    let segments: Vec<&str> = path.split('.').collect();
    let (last, parents) = segments.split_last().ok_or_else(|| "is empty".to_owned())?;
    let mut current = table;
    for (depth, segment) in parents.iter().enumerate() {
        let entry = current.entry(segment.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        current = match entry {
            toml::Value::Table(t) => t,
            other => {
                return Err(format!(
                    "cannot be overridden: `{}` is not a table (it holds a value of type {})",
                    segments[..=depth].join("."),
                    other.type_str()
                ));
            }
        };
    }
    current.insert(last.to_string(), value);
    Ok(())
}

/// A parameter value as shown in `sweep.csv` and in figures: numbers via
/// [`fmt_number`], strings without quotes, anything else in TOML syntax.
pub fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::Float(f) => fmt_number(*f),
        toml::Value::String(s) => s.clone(),
        toml::Value::Boolean(b) => b.to_string(),
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(text: &str) -> SweepGrid {
        let file = Path::new("configs/sweeps/x.toml");
        SweepGrid::from_table(parse_table(text, file).unwrap(), file).unwrap()
    }

    #[test]
    fn the_grid_is_sorted_by_path_and_the_last_parameter_varies_fastest() {
        let g = grid("[sweep]\n\"run.steps\" = [10, 20]\n\"controller.horizon\" = [2, 5, 10]\n");
        let paths: Vec<&str> = g.parameters.iter().map(|p| p.path.as_str()).collect();
        assert_eq!(paths, ["controller.horizon", "run.steps"]);
        assert_eq!(g.combinations(), 6);
        let all: Vec<String> = (0..6).map(|i| g.assignment_text(i)).collect();
        assert_eq!(all[0], "controller.horizon = 2, run.steps = 10");
        assert_eq!(all[1], "controller.horizon = 2, run.steps = 20");
        assert_eq!(all[2], "controller.horizon = 5, run.steps = 10");
        assert_eq!(all[5], "controller.horizon = 10, run.steps = 20");
        assert_eq!(g.digits(3), vec![1, 1]);
        assert_eq!(grid("[system]\na = [[1.0]]\nb = [[1.0]]").combinations(), 1);
    }

    #[test]
    fn overrides_create_missing_tables_and_refuse_to_descend_into_values() {
        let mut t = toml::Table::new();
        set_path(&mut t, "bounds.xi", toml::Value::Float(0.01)).unwrap();
        assert_eq!(t["bounds"]["xi"].as_float(), Some(0.01));
        t.insert("controller".into(), toml::Value::Table(toml::Table::new()));
        set_path(&mut t, "controller.c", toml::Value::Integer(2)).unwrap();
        let err = set_path(&mut t, "controller.c.x", toml::Value::Integer(1)).unwrap_err();
        assert_eq!(err, "cannot be overridden: `controller.c` is not a table (it holds a value of type integer)");
    }

    #[test]
    fn malformed_sweep_tables_are_rejected_with_the_key() {
        let file = Path::new("x.toml");
        let err = |text: &str| SweepGrid::from_table(parse_table(text, file).unwrap(), file).unwrap_err().to_string();
        assert_eq!(err("[sweep]\n\"controller.c\" = []"), "x.toml: sweep.controller.c: must list at least one value");
        assert!(err("[sweep]\n\"controller.c\" = 3").contains("sweep.controller.c = 3: must be an array"));
        assert!(err("sweep = 3").contains("sweep = 3: must be a table"));
        assert!(err("[sweep]\n\"controller..c\" = [1]").contains("is not a key path"));
        assert!(err("[sweep]\n\"sweep.x\" = [1]").contains("cannot sweep the [sweep] table"));
        let big: String = (0..5).map(|k| format!("\"p.k{k}\" = [1,2,3,4,5,6,7,8,9,10]\n")).collect();
        assert!(err(&format!("[sweep]\n{big}")).contains("more than 10000 combinations"));
    }
}
