//! Scenes derived from one base scene by a list of edits: the members of a sweep and the levels
//! of a study. A variant is the base file, the keys it removes and the `KEY=VALUE` overrides it
//! sets, so it runs as `coupler run BASE --remove K... --set KEY=VALUE...` and a user can repeat
//! any member by hand.

use std::path::{Path, PathBuf};

use protocol::config::ConfigError;

use crate::batch::error::VariantError;
use crate::runner::{check_participants, RunError};
use crate::scene::Scene;
use crate::scene_edit::{is_within, load_edited};

/// One derived scene.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Variant {
    /// Names the variant in tables and plots and is its run folder's name.
    pub label: String,
    /// Key paths removed from the base, before any override.
    pub removes: Vec<String>,
    /// `KEY=VALUE` overrides, applied in order after the removals.
    pub sets: Vec<String>,
}

impl Variant {
    /// A variant of `common` overrides (those of the whole sweep or study, and the command
    /// line's) followed by its own. A common override inside a table the variant removes does
    /// not apply to it (a rigid-core member has no core mesh to set); an own override there is
    /// an error, since the removal would be undone.
    pub fn new(
        file: &Path,
        entry: &str,
        label: &str,
        removes: Vec<String>,
        common: &[String],
        own: Vec<String>,
    ) -> Result<Variant, ConfigError> {
        let key_of = |set: &str| set.split_once('=').map_or(set, |(k, _)| k).trim().to_string();
        let removed = |set: &str| removes.iter().any(|r| is_within(&key_of(set), r));
        if let Some(set) = own.iter().find(|s| removed(s)) {
            return Err(ConfigError::invalid(
                file,
                &format!("{entry}.set"),
                set,
                "a key outside the tables this entry removes (the override would re-create them)",
            ));
        }
        let sets = common.iter().filter(|s| !removed(s)).cloned().chain(own).collect();
        Ok(Variant { label: label.to_string(), removes, sets })
    }

    /// The variant's scene, loaded and checked by the coupler.
    pub fn scene(&self, base: &Path) -> Result<Scene, ConfigError> {
        load_edited(base, &self.removes, &self.sets)
    }

    /// The arguments of `coupler` that run this variant into `dir`.
    pub fn run_args(&self, base: &Path, dir: &Path) -> Vec<String> {
        let mut args = vec!["run".to_string(), base.display().to_string(), "--out".into(), dir.display().to_string()];
        for r in &self.removes {
            args.extend(["--remove".to_string(), r.clone()]);
        }
        for s in &self.sets {
            args.extend(["--set".to_string(), s.clone()]);
        }
        args
    }
}

/// A label that is a folder name on every system: letters, digits, `-`, `_`, `.`, not starting
/// with `.`, at most 60 characters; not `logs` and not ending in `.csv` or `.png`, the names of
/// the sweep's and study's own outputs beside the run folders.
pub fn check_label(file: &Path, key: &str, label: &str) -> Result<(), ConfigError> {
    let fine = !label.is_empty()
        && label.len() <= 60
        && !label.starts_with('.')
        && label.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
        && label != "logs"
        && !label.ends_with(".csv")
        && !label.ends_with(".png");
    if fine {
        Ok(())
    } else {
        Err(ConfigError::invalid(
            file,
            key,
            label,
            "1 to 60 letters, digits, '-', '_' or '.', not starting with '.', not 'logs', not ending in .csv or .png (it names the run folder)",
        ))
    }
}

/// Labels must differ: each names a run folder.
pub fn check_unique<'a>(file: &Path, entries: &str, labels: impl Iterator<Item = &'a str>) -> Result<(), ConfigError> {
    let mut seen = std::collections::BTreeSet::new();
    for (i, label) in labels.enumerate() {
        if !seen.insert(label) {
            return Err(ConfigError::invalid(
                file,
                &format!("{entries}.{i}.label"),
                label,
                "a label no other entry has",
            ));
        }
    }
    Ok(())
}

/// The base scene named in a sweep or study file, relative to that file's folder.
pub fn base_path(file: &Path, base: &Path) -> PathBuf {
    match file.parent() {
        Some(dir) if base.is_relative() => dir.join(base),
        _ => base.to_path_buf(),
    }
}

/// Checks every variant before anything runs: the coupler's part of each derived scene, and
/// each participant's own section (`--check`), so that a bad sweep stops with exit code 2.
pub fn check_all(file: &Path, entry: &str, base: &Path, variants: &[Variant]) -> Result<(), VariantError> {
    for (i, v) in variants.iter().enumerate() {
        let derived = |source: RunError| VariantError::Derived {
            file: file.to_path_buf(),
            entry: format!("{entry}.{i}"),
            label: v.label.clone(),
            source: Box::new(source),
        };
        let scene = v.scene(base).map_err(|e| derived(RunError::Scene(e)))?;
        let tmp = std::env::temp_dir().join(format!("coupler-variant-{}-{i}.toml", std::process::id()));
        let text = toml::to_string(&scene.table).map_err(|e| VariantError::Io(e.to_string()))?;
        std::fs::write(&tmp, text).map_err(|e| VariantError::Io(format!("{}: {e}", tmp.display())))?;
        let checked = check_participants(&scene, &tmp);
        let _ = std::fs::remove_file(&tmp);
        checked.map_err(derived)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strings(items: &[&str]) -> Vec<String> {
        items.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn common_overrides_come_first_and_skip_removed_tables() {
        let common = strings(&["run.end_time=1.0", "participants.core.mesh.nx=50"]);
        let v = Variant::new(
            Path::new("s.toml"),
            "members.0",
            "rigid",
            strings(&["participants.core"]),
            &common,
            strings(&["participants.flow.mesh.nx=20"]),
        )
        .expect("valid");
        assert_eq!(v.sets, strings(&["run.end_time=1.0", "participants.flow.mesh.nx=20"]));
        let kept = Variant::new(Path::new("s.toml"), "members.1", "soft", vec![], &common, vec![]).expect("valid");
        assert_eq!(kept.sets, common);
    }

    #[test]
    fn an_own_override_inside_a_removed_table_is_an_error() {
        let err = Variant::new(
            Path::new("s.toml"),
            "members.2",
            "rigid",
            strings(&["participants.core"]),
            &[],
            strings(&["participants.core.material.e = 1e6"]),
        )
        .expect_err("re-creates the core");
        let text = err.to_string();
        assert!(
            text.contains("s.toml") && text.contains("members.2.set") && text.contains("participants.core.material.e"),
            "{text}"
        );
    }

    #[test]
    fn run_args_repeat_the_variant_on_the_command_line() {
        let v =
            Variant { label: "a".into(), removes: strings(&["participants.core"]), sets: strings(&["run.end_time=1"]) };
        assert_eq!(
            v.run_args(Path::new("cases/x.toml"), Path::new("out/a")),
            strings(&[
                "run",
                "cases/x.toml",
                "--out",
                "out/a",
                "--remove",
                "participants.core",
                "--set",
                "run.end_time=1"
            ])
        );
    }

    #[test]
    fn labels_are_folder_names_and_unique() {
        for good in ["5MPa", "rigid", "k_1e-10", "fvf0.25"] {
            check_label(Path::new("s.toml"), "members.0.label", good).expect(good);
        }
        for bad in
            ["", "a/b", "..", ".hidden", "two words", &"x".repeat(61), "logs", "table.csv", "max_pressure_pa.png"]
        {
            let err = check_label(Path::new("s.toml"), "members.0.label", bad).expect_err(bad);
            assert!(err.to_string().contains("members.0.label"), "{err}");
        }
        let err = check_unique(Path::new("s.toml"), "members", ["a", "b", "a"].into_iter()).expect_err("duplicate");
        assert!(err.to_string().contains("members.2.label"), "{err}");
    }

    #[test]
    fn the_base_is_relative_to_the_file() {
        assert_eq!(
            base_path(Path::new("cases/sandwich/sweeps/a.toml"), Path::new("../reference.toml")),
            Path::new("cases/sandwich/sweeps/../reference.toml")
        );
        assert_eq!(base_path(Path::new("a.toml"), Path::new("/abs/ref.toml")), Path::new("/abs/ref.toml"));
        assert_eq!(base_path(Path::new("a.toml"), Path::new("ref.toml")), Path::new("ref.toml"));
    }
}
