//! Editing a scene table before it is checked: removing keys (`--remove`, a sweep member that
//! drops the core) and then applying `--set` overrides, so that a derived scene is the base
//! file plus a list of edits that a user can repeat on the command line.

use std::path::Path;

use protocol::config::{read_table, ConfigError};

use crate::scene::{apply_overrides, Scene};

/// Whether `key` is `prefix` or lies inside it (`participants.core.mesh.nx` inside
/// `participants.core`; not inside `participants.co`).
pub fn is_within(key: &str, prefix: &str) -> bool {
    key == prefix || key.strip_prefix(prefix).is_some_and(|rest| rest.starts_with('.'))
}

/// Removes each dotted key path (tables by key, arrays by index) from `table`. A path that is
/// not there is an error: a misspelt removal would otherwise pass silently.
pub fn remove_keys(file: &Path, table: &mut toml::Table, keys: &[String]) -> Result<(), ConfigError> {
    for key in keys {
        let parts: Vec<&str> = key.split('.').collect();
        let removed = match parts.as_slice() {
            [last] => table.remove(*last).is_some(),
            [head, rest @ ..] => table.get_mut(*head).is_some_and(|v| remove_below(v, rest)),
            [] => false,
        };
        if !removed {
            return Err(ConfigError::invalid(file, "--remove", key, "a dotted key path present in the scene"));
        }
    }
    Ok(())
}

/// Removes `parts` below `value`; false when the path is not there.
fn remove_below(value: &mut toml::Value, parts: &[&str]) -> bool {
    let index = |part: &str| part.parse::<usize>().ok();
    match (parts, value) {
        ([last], toml::Value::Table(t)) => t.remove(*last).is_some(),
        ([last], toml::Value::Array(a)) => match index(last) {
            Some(i) if i < a.len() => {
                a.remove(i);
                true
            }
            _ => false,
        },
        ([head, rest @ ..], toml::Value::Table(t)) => t.get_mut(*head).is_some_and(|v| remove_below(v, rest)),
        ([head, rest @ ..], toml::Value::Array(a)) => {
            index(head).and_then(|i| a.get_mut(i)).is_some_and(|v| remove_below(v, rest))
        }
        _ => false,
    }
}

/// A scene file as a table: TOML as it is, a preCICE configuration (`.xml`) imported.
pub fn read_scene_table(file: &Path) -> Result<toml::Table, ConfigError> {
    if crate::precice_config::is_precice_config(file) {
        crate::precice_config::import(file).map_err(crate::precice_config::PreciceConfigError::into_config_error)
    } else {
        read_table(file)
    }
}

/// Loads a scene with `removes` applied first, then `overrides` (`KEY=VALUE`), then checks it.
pub fn load_edited(file: &Path, removes: &[String], overrides: &[String]) -> Result<Scene, ConfigError> {
    let mut table = read_scene_table(file)?;
    remove_keys(file, &mut table, removes)?;
    apply_overrides(file, &mut table, overrides)?;
    Scene::from_table(file, table)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> toml::Table {
        text.parse().expect("test TOML")
    }

    #[test]
    fn removes_tables_values_and_array_entries() {
        let mut t = table("a = 1\n[b]\nc = 2\nd = [10, 20, 30]\n[b.e]\nf = 3\n");
        let keys = ["a", "b.e", "b.d.1"].map(String::from);
        remove_keys(Path::new("s.toml"), &mut t, &keys).expect("all present");
        assert_eq!(t, table("[b]\nc = 2\nd = [10, 30]\n"));
    }

    #[test]
    fn a_missing_key_is_an_error_naming_it() {
        for key in ["x", "b.x", "b.c.x", "b.d.3", "b.d.y"] {
            let mut t = table("[b]\nc = 2\nd = [1]\n");
            let err = remove_keys(Path::new("s.toml"), &mut t, &[key.to_string()]).expect_err(key);
            let text = err.to_string();
            assert!(text.contains("s.toml") && text.contains("--remove") && text.contains(key), "{text}");
        }
    }

    #[test]
    fn within_means_the_key_or_below_it() {
        assert!(is_within("participants.core", "participants.core"));
        assert!(is_within("participants.core.mesh.nx", "participants.core"));
        assert!(!is_within("participants.core2.mesh", "participants.core"));
        assert!(!is_within("participants", "participants.core"));
    }
}
