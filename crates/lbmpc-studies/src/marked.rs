//! Numbers that may be beyond f64 or undefined, written with an explicit
//! marker instead of JSON's `null` (serde_json's rendering of a non-finite
//! f64): a finite value is a JSON number, +∞ and −∞ are strings that say
//! why, NaN (undefined) is the string `"undefined"`.

use serde::{Deserialize, Deserializer, Serializer};

/// +∞ of a cost beyond the range of f64 (its logarithm is given beside it).
pub const OVERFLOW: &str = "+∞ (overflow)";
/// +∞ of a quantity that diverged episodes made infinite.
pub const DIVERGED: &str = "+∞ (diverged)";
/// −∞ of a signed value beyond the range of f64 (its logarithm is given beside it).
pub const NEGATIVE_OVERFLOW: &str = "−∞ (overflow)";
/// −∞: the logarithm of a zero cost.
pub const LOG_OF_ZERO: &str = "−∞ (zero)";
/// NaN: no value is defined (e.g. a mean over no episode).
pub const UNDEFINED: &str = "undefined";

/// The marker of a non-finite `v` whose +∞ means `infinite`.
fn marker(v: f64, infinite: &'static str) -> &'static str {
    if v.is_nan() {
        UNDEFINED
    } else if v > 0.0 {
        infinite
    } else {
        LOG_OF_ZERO
    }
}

/// `v` for a terminal: `finite(v)` when finite, else its marker.
pub fn text(v: f64, infinite: &'static str, finite: impl Fn(f64) -> String) -> String {
    if v.is_finite() { finite(v) } else { marker(v, infinite).to_owned() }
}

fn number<S: Serializer>(v: f64, infinite: &'static str, s: S) -> Result<S::Ok, S::Error> {
    if v.is_finite() { s.serialize_f64(v) } else { s.serialize_str(marker(v, infinite)) }
}

/// `serialize_with` for a cost or a logarithm that may overflow f64.
pub fn overflow<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    number(*v, OVERFLOW, s)
}

/// `serialize_with` for a signed value (a regret) that may overflow f64 on
/// either side.
pub fn signed_overflow<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    if *v == f64::NEG_INFINITY { s.serialize_str(NEGATIVE_OVERFLOW) } else { number(*v, OVERFLOW, s) }
}

/// `serialize_with` for a tube number that diverged episodes may make +∞.
pub fn diverged<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    number(*v, DIVERGED, s)
}

/// `serialize_with` for a count that is undefined when `None`.
pub fn undefined_if_none<S: Serializer>(v: &Option<usize>, s: S) -> Result<S::Ok, S::Error> {
    match v {
        Some(n) => serde::Serialize::serialize(n, s),
        None => s.serialize_str(UNDEFINED),
    }
}

/// `deserialize_with` reading back what the serializers above write: a
/// number, or one of the markers (NaN for [`UNDEFINED`]).
pub fn read<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Marked {
        Number(f64),
        Marker(String),
    }
    match Marked::deserialize(d)? {
        Marked::Number(v) => Ok(v),
        Marked::Marker(m) => match m.as_str() {
            OVERFLOW | DIVERGED => Ok(f64::INFINITY),
            NEGATIVE_OVERFLOW | LOG_OF_ZERO => Ok(f64::NEG_INFINITY),
            UNDEFINED => Ok(f64::NAN),
            other => Err(serde::de::Error::custom(format!(
                "{other:?} is neither a number nor one of the markers {OVERFLOW:?}, {DIVERGED:?}, \
                 {NEGATIVE_OVERFLOW:?}, {LOG_OF_ZERO:?}, {UNDEFINED:?}"
            ))),
        },
    }
}

#[cfg(test)]
mod tests {
    #[derive(serde::Serialize)]
    struct Costs(#[serde(serialize_with = "super::overflow")] f64);
    #[derive(serde::Serialize)]
    struct Regret(#[serde(serialize_with = "super::signed_overflow")] f64);

    #[test]
    fn non_finite_numbers_become_markers() {
        let json = |v| serde_json::to_string(&Costs(v)).unwrap();
        assert_eq!(json(1.5), "1.5");
        assert_eq!(json(f64::INFINITY), "\"+∞ (overflow)\"");
        assert_eq!(json(f64::NEG_INFINITY), "\"−∞ (zero)\"");
        assert_eq!(json(f64::NAN), "\"undefined\"");
        let signed = |v| serde_json::to_string(&Regret(v)).unwrap();
        assert_eq!((signed(-2.0).as_str(), signed(f64::NEG_INFINITY).as_str()), ("-2.0", "\"−∞ (overflow)\""));
        assert_eq!(signed(f64::INFINITY), "\"+∞ (overflow)\"");
        assert_eq!(super::text(f64::INFINITY, super::DIVERGED, |v| format!("{v}")), "+∞ (diverged)");
    }

    #[derive(serde::Deserialize)]
    struct Read(#[serde(deserialize_with = "super::read")] f64);

    #[test]
    fn markers_read_back_as_the_numbers_they_stand_for() {
        let read = |text: &str| serde_json::from_str::<Read>(text).map(|r| r.0);
        assert_eq!(read("2.5").unwrap().to_bits(), 2.5f64.to_bits());
        for v in [f64::INFINITY, f64::NEG_INFINITY, -3.0] {
            let json = serde_json::to_string(&Regret(v)).unwrap();
            assert_eq!(read(&json).unwrap().to_bits(), v.to_bits(), "{json}");
        }
        assert!(read("\"undefined\"").unwrap().is_nan());
        assert_eq!(read("\"+∞ (diverged)\"").unwrap().to_bits(), f64::INFINITY.to_bits());
        assert!(read("\"big\"").unwrap_err().to_string().contains("neither a number"));
    }
}
