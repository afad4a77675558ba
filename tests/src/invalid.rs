//! A semantic config error found by validation, before it is placed in its scene file.

use std::path::Path;

use protocol::config::ConfigError;

/// A value that parsed but is not allowed; `key` is relative to the participant's table.
#[derive(Debug, Clone, PartialEq)]
pub struct InvalidValue {
    pub key: String,
    pub value: String,
    pub allowed: String,
}

impl InvalidValue {
    pub fn new(key: impl Into<String>, value: impl std::fmt::Display, allowed: impl Into<String>) -> Self {
        Self { key: key.into(), value: value.to_string(), allowed: allowed.into() }
    }

    /// The error with the file and the full key path `section.key`.
    pub fn in_scene(&self, file: &Path, section: &str) -> ConfigError {
        ConfigError::invalid(file, &format!("{section}.{}", self.key), &self.value, &self.allowed)
    }
}

/// `Ok` if `value` is finite and > 0.
pub fn positive(key: &str, value: f64) -> Result<(), InvalidValue> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(InvalidValue::new(key, value, "a finite number > 0"))
    }
}

/// `Ok` if `value` is finite.
pub fn finite(key: &str, value: f64) -> Result<(), InvalidValue> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(InvalidValue::new(key, value, "a finite number"))
    }
}
