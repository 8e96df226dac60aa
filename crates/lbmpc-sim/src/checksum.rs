//! The checksum of the JSON files lbmpc writes for itself and reads back
//! (a shard's `shard.json`, a sweep's `sweep.json` and each combination's
//! `result.json`).
//!
//! The checksum is the last key of the file's JSON object,
//! `"checksum": "fnv1a64:<16 hex digits>"`, the 64-bit FNV-1a hash of the
//! file's bytes without that key (the same pretty JSON, ending in `\n}`).
//! It detects a file that was cut short, corrupted or edited after lbmpc
//! wrote it; it is no signature (anyone can recompute it), so the readers
//! also check every field against its range.
//!
//! ```
//! use lbmpc_sim::checksum::{seal, unseal};
//! let sealed = seal("{\n  \"count\": 2\n}");
//! assert!(sealed.ends_with("\"\n}\n"));
//! assert_eq!(unseal(&sealed).unwrap(), "{\n  \"count\": 2\n}");
//! let edited = sealed.replace("\"count\": 2", "\"count\": 0");
//! assert!(unseal(&edited).unwrap_err().contains("checksum"));
//! ```

use crate::platform::Fnv;

/// The key of the checksum.
pub const KEY: &str = "checksum";

/// The separator before the checksum key in a pretty-printed object.
const LEAD: &str = ",\n  \"checksum\": \"fnv1a64:";

fn digest(bytes: &[u8]) -> u64 {
    let mut h = Fnv::new();
    h.bytes(bytes);
    h.finish()
}

/// `json` (a pretty-printed JSON object, as `serde_json::to_string_pretty`
/// writes it) with the checksum as its last key, and a final newline.
pub fn seal(json: &str) -> String {
    let body = json.trim_end_matches('\n');
    let Some(open) = body.strip_suffix("\n}") else {
        // Not a non-empty pretty object: nothing to seal it into.
        return format!("{body}\n");
    };
    format!("{open}{LEAD}{:016x}\"\n}}\n", digest(body.as_bytes()))
}

/// The text of a file written by [`seal`] without its checksum, or why it
/// cannot be trusted (no checksum, a malformed one, or one that does not
/// match: the file changed after lbmpc wrote it).
pub fn unseal(text: &str) -> Result<String, String> {
    let body = text.strip_suffix('\n').unwrap_or(text);
    let Some(at) = body.rfind(LEAD) else {
        return Err(format!(
            "{KEY}: missing (a file lbmpc writes always ends with one; an older lbmpc wrote none: run it again)"
        ));
    };
    let tail = &body[at + LEAD.len()..];
    let stored = tail
        .strip_suffix("\"\n}")
        .filter(|hex| hex.len() == 16)
        .and_then(|hex| u64::from_str_radix(hex, 16).ok())
        .ok_or_else(|| format!("{KEY}: malformed (expected \"fnv1a64:\" and 16 hex digits as the last key)"))?;
    let original = format!("{}\n}}", &body[..at]);
    let actual = digest(original.as_bytes());
    if actual != stored {
        return Err(format!(
            "{KEY}: fnv1a64:{stored:016x} does not match the contents (fnv1a64:{actual:016x}): the file was \
             changed or damaged after lbmpc wrote it"
        ));
    }
    Ok(original)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sealed_object_unseals_to_itself_and_any_change_is_caught() {
        let json = serde_json::to_string_pretty(&serde_json::json!({"a": 1, "b": [1.5, null], "c": "x"})).unwrap();
        let sealed = seal(&json);
        assert_eq!(unseal(&sealed).unwrap(), json);
        assert!(serde_json::from_str::<serde_json::Value>(&sealed).unwrap()[KEY].as_str().unwrap().len() == 24);
        // Every single-byte change of the body is caught.
        let bytes = sealed.as_bytes();
        for i in 0..sealed.rfind(LEAD).unwrap() {
            let mut changed = bytes.to_vec();
            changed[i] ^= 0x01;
            let Ok(text) = String::from_utf8(changed) else { continue };
            assert!(unseal(&text).is_err(), "byte {i}");
        }
        assert!(unseal(&json).unwrap_err().contains("missing"));
        assert!(unseal(&sealed.replace("fnv1a64:", "fnv1a64:zz")).unwrap_err().contains("malformed"));
        assert!(unseal(&sealed[..sealed.len() - 3]).is_err());
    }
}
