//! Checks of a flat `kind = "..."` table against the keys its kind takes.
//!
//! The scene's tagged settings (acceleration, restart, preconditioner) are read as one flat
//! table of optional keys, because serde's internally tagged enums buffer the table and lose
//! the key path of an error inside it. These checks then give what the tagged enum's
//! `deny_unknown_fields` and required fields gave.

/// A key the table's kind does not take, or a key it requires that is missing.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KindKeyError {
    #[error("unknown field `{key}` for kind \"{kind}\", expected {}", expected(allowed))]
    Foreign { kind: &'static str, key: &'static str, allowed: &'static [&'static str] },
    #[error("missing field `{key}` (kind \"{kind}\" requires it)")]
    Missing { kind: &'static str, key: &'static str },
}

fn expected(allowed: &[&str]) -> String {
    match allowed {
        [] => "no other key than `kind`".to_string(),
        _ => format!("one of `kind`, {}", allowed.iter().map(|k| format!("`{k}`")).collect::<Vec<_>>().join(", ")),
    }
}

/// Fails on the first key in `given` (name, present) that is present but not in `allowed`.
pub fn check_keys(
    kind: &'static str,
    given: &[(&'static str, bool)],
    allowed: &'static [&'static str],
) -> Result<(), KindKeyError> {
    match given.iter().find(|(key, present)| *present && !allowed.contains(key)) {
        Some((key, _)) => Err(KindKeyError::Foreign { kind, key, allowed }),
        None => Ok(()),
    }
}

/// The value of a key that `kind` requires.
pub fn required<T>(kind: &'static str, key: &'static str, value: Option<T>) -> Result<T, KindKeyError> {
    value.ok_or(KindKeyError::Missing { kind, key })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_key_of_another_kind_is_named_with_the_allowed_ones() {
        let e = check_keys("rs-0", &[("chunk_size", true), ("truncation", true)], &["chunk_size"]).unwrap_err();
        assert_eq!(e.to_string(), "unknown field `truncation` for kind \"rs-0\", expected one of `kind`, `chunk_size`");
        assert!(check_keys("rs-0", &[("chunk_size", true), ("truncation", false)], &["chunk_size"]).is_ok());
        assert_eq!(
            required::<u8>("constant", "relaxation", None).unwrap_err().to_string(),
            "missing field `relaxation` (kind \"constant\" requires it)"
        );
    }
}
