//! Reading one's own part of a scene file, with errors that name the file, the key path,
//! the bad value and what is allowed.

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;

/// Keys of a `[participants.NAME]` table that belong to the coupler (how to launch it), not to
/// the participant's own configuration.
pub const LAUNCH_KEYS: [&str; 5] = ["program", "args", "timeout", "started_by", "workdir"];

/// A scene error. `Display` gives one line a user can act on.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    #[error("{file}: cannot read: {reason}")]
    Io { file: PathBuf, reason: String },
    #[error("{file}: TOML syntax error: {reason}")]
    Syntax { file: PathBuf, reason: String },
    /// Wrong type, unknown key, unknown variant: serde's message, with the key path.
    #[error("{file}: key '{key}': {reason}")]
    Schema { file: PathBuf, key: String, reason: String },
    /// A participant program rejected its own section; its message names file, key and value.
    #[error("participant '{participant}': {message}")]
    Rejected { participant: String, message: String },
    /// A value that parsed but is not allowed.
    #[error("{file}: {setting}")]
    Invalid { file: PathBuf, setting: InvalidSetting },
}

impl ConfigError {
    /// Builds an `Invalid` error; `allowed` says what would be accepted.
    pub fn invalid(file: &Path, key: &str, value: impl std::fmt::Display, allowed: &str) -> Self {
        InvalidSetting::new(key, value, allowed).in_file(file)
    }
}

/// A setting that parsed but is not allowed: the one type for every such check, in the
/// coupler and in the participants. `key` is relative to the table that was checked (e.g.
/// `filter.limit`) until the caller places it with [`InvalidSetting::under`] and
/// [`InvalidSetting::in_file`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("key '{key}' = {value}: {allowed}")]
pub struct InvalidSetting {
    pub key: String,
    pub value: String,
    /// What would be accepted.
    pub allowed: String,
}

impl InvalidSetting {
    pub fn new(key: impl Into<String>, value: impl std::fmt::Display, allowed: impl Into<String>) -> Self {
        Self { key: key.into(), value: value.to_string(), allowed: allowed.into() }
    }

    /// The same setting with its key inside `table` (`table.key`; `table` alone for an empty key).
    pub fn under(mut self, table: &str) -> Self {
        self.key = if self.key.is_empty() { table.to_string() } else { format!("{table}.{}", self.key) };
        self
    }

    /// The scene error: this setting in `file`.
    pub fn in_file(self, file: &Path) -> ConfigError {
        ConfigError::Invalid { file: file.to_path_buf(), setting: self }
    }

    /// The scene error for a setting of the table `section` of `file`.
    pub fn in_scene(&self, file: &Path, section: &str) -> ConfigError {
        self.clone().under(section).in_file(file)
    }
}

/// Reads and parses a TOML file into a table.
pub fn read_table(path: &Path) -> Result<toml::Table, ConfigError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| ConfigError::Io { file: path.to_path_buf(), reason: e.to_string() })?;
    text.parse::<toml::Table>()
        .map_err(|e| ConfigError::Syntax { file: path.to_path_buf(), reason: e.to_string().trim().to_string() })
}

/// Deserializes `value` into `T`; errors carry `prefix.path.inside`.
pub fn deserialize_at<T: DeserializeOwned>(file: &Path, prefix: &str, value: toml::Value) -> Result<T, ConfigError> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let inner = e.path().to_string();
        let key = match (prefix.is_empty(), inner.as_str()) {
            (true, _) => inner.clone(),
            (false, ".") => prefix.to_string(),
            (false, _) => format!("{prefix}.{inner}"),
        };
        ConfigError::Schema { file: file.to_path_buf(), key, reason: e.into_inner().to_string() }
    })
}

/// The `[participants.NAME]` table of a scene, launch keys removed, deserialized into `T`
/// (which should be `#[serde(deny_unknown_fields)]`).
pub fn participant_section<T: DeserializeOwned>(scene: &Path, name: &str) -> Result<T, ConfigError> {
    let table = read_table(scene)?;
    let key = format!("participants.{name}");
    let mut section =
        table.get("participants").and_then(|p| p.get(name)).and_then(|s| s.as_table()).cloned().ok_or_else(|| {
            ConfigError::Schema { file: scene.to_path_buf(), key: key.clone(), reason: "missing table".to_string() }
        })?;
    for k in LAUNCH_KEYS {
        section.remove(k);
    }
    deserialize_at(scene, &key, toml::Value::Table(section))
}
