//! Value types of the TOML schema that accept more than one spelling:
//! R as scalar / diagonal / matrix, per-component noise parameters as scalar
//! or vector, κ as an integer or `"auto"`.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A matrix as an array of rows (the TOML layout of docs/spec.md §8).
pub type Rows = Vec<Vec<f64>>;

/// The input weight R of eq. `MPCProblem`: `r = 0.1` (×I), `r = [0.1, 0.2]`
/// (diagonal) or `r = [[…], […]]` (the full κm × κm matrix).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(
    untagged,
    expecting = "must be a number (×I), an array of numbers (the diagonal) or an array of rows (the matrix)"
)]
pub enum Weight {
    /// r·I.
    Scalar(f64),
    /// diag(r).
    Diagonal(Vec<f64>),
    /// The full matrix.
    Matrix(Rows),
}

/// A list of numbers as written in TOML, `[1, 0.5]`.
pub fn list_text(values: &[f64]) -> String {
    let items: Vec<String> = values.iter().map(f64::to_string).collect();
    format!("[{}]", items.join(", "))
}

/// A matrix as written in TOML, `[[1, 0], [0, 1]]`.
pub fn rows_text(rows: &Rows) -> String {
    let items: Vec<String> = rows.iter().map(|r| list_text(r)).collect();
    format!("[{}]", items.join(", "))
}

/// As written in TOML: `0.1`, `[0.1, 0.2]` or `[[1, 0], [0, 1]]`.
impl std::fmt::Display for Weight {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Weight::Scalar(v) => write!(f, "{v}"),
            Weight::Diagonal(d) => f.write_str(&list_text(d)),
            Weight::Matrix(rows) => f.write_str(&rows_text(rows)),
        }
    }
}

/// A per-component noise parameter: one number for every component, or one
/// entry per state component.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged, expecting = "must be a number or an array of numbers (one per state component)")]
pub enum PerComponent {
    /// The same value for every component.
    Scalar(f64),
    /// One value per component.
    Vector(Vec<f64>),
}

impl PerComponent {
    /// The value as a vector of length `n` (a vector is returned as is; its
    /// length is checked by the caller).
    pub fn to_vec(&self, n: usize) -> Vec<f64> {
        match self {
            Self::Scalar(v) => vec![*v; n],
            Self::Vector(v) => v.clone(),
        }
    }
}

/// The lifting horizon κ: a fixed integer or `"auto"`, the reachability
/// index of (A, B) ([`lbmpc_plant::reachability_index`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Kappa {
    /// The smallest κ with rank R_κ(A,B) = n.
    #[default]
    Auto,
    /// A fixed κ (validated to be ≥ 1).
    Fixed(i64),
}

impl Serialize for Kappa {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Self::Auto => s.serialize_str("auto"),
            Self::Fixed(k) => s.serialize_i64(*k),
        }
    }
}

impl<'de> Deserialize<'de> for Kappa {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = Kappa;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("an integer κ ≥ 1 or \"auto\"")
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Kappa, E> {
                Ok(Kappa::Fixed(v))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Kappa, E> {
                Ok(Kappa::Fixed(i64::try_from(v).unwrap_or(i64::MAX)))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Kappa, E> {
                if v == "auto" { Ok(Kappa::Auto) } else { Err(E::invalid_value(serde::de::Unexpected::Str(v), &self)) }
            }
        }
        d.deserialize_any(Visitor)
    }
}
