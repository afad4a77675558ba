//! `coupler sweep`: a parameter study. A sweep file names a base scene and its members, each
//! the base with a few edits (a value for the swept key, overrides, removed tables); every
//! member is a full run in its own run folder, run in parallel child processes or as the tasks
//! of a Slurm job array (batch/record.rs). The sweep writes one PNG per quantity with the family of
//! curves over time and a table of each member's key results (docs/sweep-and-study.md).

pub mod table;

use std::path::{Path, PathBuf};

use protocol::config::{deserialize_at, read_table, ConfigError};
use serde::{Deserialize, Serialize};

use crate::batch::child_runs::ChildRun;
use crate::batch::error::VariantError;
use crate::batch::family_plots;
use crate::batch::slurm::SlurmOptions;
use crate::batch::variants::{self, Variant};
use table::SweepTable;

/// The series.csv columns plotted when a sweep file does not say.
pub const DEFAULT_PLOTS: [&str; 3] = ["max_interface_displacement_m", "max_fluid_height_m", "max_pressure_pa"];

/// The summary.json keys tabulated when a sweep file does not say (DESIGN.md 3: what users
/// look at). The run's status, windows, iterations and wall time are always tabulated.
pub const DEFAULT_TABLE: [&str; 5] =
    ["fluid_height_after_compaction_m", "max_fluid_height_m", "max_pressure_pa", "fill_time_s", "max_fvf"];

fn default_plots() -> Vec<String> {
    DEFAULT_PLOTS.map(String::from).to_vec()
}

fn default_table() -> Vec<String> {
    DEFAULT_TABLE.map(String::from).to_vec()
}

/// A sweep file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// The base scene, relative to the sweep file's folder. Required.
    pub base: PathBuf,
    /// What the sweep varies, in words (plot titles). Default: the sweep file's name.
    #[serde(default)]
    pub title: Option<String>,
    /// The key path that each member's `value` sets (a `--set` key path).
    #[serde(default)]
    pub parameter: Option<String>,
    /// `KEY=VALUE` overrides of every member, applied before the member's own.
    #[serde(default)]
    pub set: Vec<String>,
    /// series.csv columns, one PNG each with a curve per member.
    #[serde(default = "default_plots")]
    pub plots: Vec<String>,
    /// summary.json keys tabulated per member.
    #[serde(default = "default_table")]
    pub table: Vec<String>,
    /// The members, in the order of the table and the legend. At least one.
    pub members: Vec<MemberConfig>,
    /// What each member asks of Slurm with `--executor slurm` (the command line's options win).
    #[serde(default)]
    pub slurm: SlurmOptions,
}

/// One member of a sweep: the base scene with its value, removals and overrides.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MemberConfig {
    /// Names the member in the table and legend, and its run folder. Required.
    pub label: String,
    /// The value of the sweep's `parameter` for this member (any TOML value).
    #[serde(default)]
    pub value: Option<toml::Value>,
    /// Key paths removed from the base before any override (e.g. `participants.core`).
    #[serde(default)]
    pub remove: Vec<String>,
    /// `KEY=VALUE` overrides, applied after the parameter's value.
    #[serde(default)]
    pub set: Vec<String>,
}

/// A loaded sweep: the file, its base scene and one variant per member.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Sweep {
    pub file: PathBuf,
    pub base: PathBuf,
    pub config: SweepFile,
    pub members: Vec<Variant>,
}

/// TOML text of a value for a `--set` override and the table: floats exactly, in exponent
/// form when very large or small (`5e6`, `1e-9`, `0.25`), and always as a TOML float.
pub fn value_text(value: &toml::Value) -> String {
    match value {
        toml::Value::Float(f) if f.is_finite() && *f != 0.0 && !(1e-3..1e5).contains(&f.abs()) => format!("{f:e}"),
        toml::Value::Float(f) if f.is_finite() && f.fract() == 0.0 => format!("{f:.1}"),
        other => other.to_string(),
    }
}

fn check_keys(file: &Path, key: &str, keys: &[String]) -> Result<(), ConfigError> {
    match keys.iter().find(|k| k.is_empty() || !k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')) {
        Some(bad) => {
            Err(ConfigError::invalid(file, key, bad, "snake_case names of run-folder quantities (docs/run-folder.md)"))
        }
        None => Ok(()),
    }
}

impl Sweep {
    /// Reads a sweep file; `cli_sets` (the command line's `--set`) apply to every member after
    /// the file's own `set`. Only the sweep file is checked here; [`run_sweep`] checks the scenes.
    pub fn load(file: &Path, cli_sets: &[String]) -> Result<Sweep, ConfigError> {
        let table = read_table(file)?;
        let config: SweepFile = deserialize_at(file, "", toml::Value::Table(table))?;
        if config.members.is_empty() {
            return Err(ConfigError::invalid(file, "members", "[]", "at least one member"));
        }
        if config.slurm.cpus_per_member == Some(0) {
            return Err(ConfigError::invalid(file, "slurm.cpus_per_member", 0, "at least 1"));
        }
        check_keys(file, "plots", &config.plots)?;
        check_keys(file, "table", &config.table)?;
        let common: Vec<String> = config.set.iter().chain(cli_sets).cloned().collect();
        let mut members = Vec::new();
        for (i, m) in config.members.iter().enumerate() {
            let entry = format!("members.{i}");
            variants::check_label(file, &format!("{entry}.label"), &m.label)?;
            let mut own = Vec::new();
            match (&config.parameter, &m.value) {
                (Some(p), Some(v)) => own.push(format!("{p}={}", value_text(v))),
                (None, Some(v)) => {
                    return Err(ConfigError::invalid(
                        file,
                        &format!("{entry}.value"),
                        v,
                        "no value without a sweep 'parameter' (or use 'set')",
                    ))
                }
                _ => {}
            }
            own.extend(m.set.iter().cloned());
            members.push(Variant::new(file, &entry, &m.label, m.remove.clone(), &common, own)?);
        }
        variants::check_unique(file, "members", config.members.iter().map(|m| m.label.as_str()))?;
        let base = variants::base_path(file, &config.base);
        Ok(Sweep { file: file.to_path_buf(), base, config, members })
    }

    /// Keeps only the members with these labels (the command line's `--only`, in the file's
    /// order); none keeps all. A label that is not a member's is an error that lists them.
    pub fn only(&mut self, labels: &[String]) -> Result<(), ConfigError> {
        if labels.is_empty() {
            return Ok(());
        }
        if let Some(unknown) = labels.iter().find(|l| !self.members.iter().any(|m| &m.label == *l)) {
            let known: Vec<&str> = self.members.iter().map(|m| m.label.as_str()).collect();
            return Err(ConfigError::invalid(
                &self.file,
                "--only",
                unknown,
                &format!("a member's label: {}", known.join(", ")),
            ));
        }
        let keep: Vec<bool> = self.members.iter().map(|m| labels.contains(&m.label)).collect();
        let mut kept = keep.iter();
        self.members.retain(|_| *kept.next().unwrap_or(&false));
        let mut kept = keep.iter();
        self.config.members.retain(|_| *kept.next().unwrap_or(&false));
        Ok(())
    }

    /// The title of plots and the table: the file's `title`, else its name.
    pub fn title(&self) -> String {
        self.config
            .title
            .clone()
            .unwrap_or_else(|| self.file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default())
    }

    /// The text of a member's parameter value, if it has one.
    pub fn member_value(&self, index: usize) -> Option<String> {
        self.config.members.get(index)?.value.as_ref().map(value_text)
    }
}

/// What a sweep leaves: the members' outcomes, the table as text, the PNGs written.
pub struct SweepReport {
    pub runs: Vec<ChildRun>,
    pub table: String,
    pub plots: Vec<PathBuf>,
}

impl SweepReport {
    pub fn failed(&self) -> usize {
        self.runs.iter().filter(|r| !r.completed()).count()
    }
}

/// Writes `out/table.csv` and the plots of these runs (one per member, in the sweep's order).
pub fn report_sweep(sweep: &Sweep, runs: &[ChildRun], out: &Path) -> Result<SweepReport, VariantError> {
    let values: Vec<Option<String>> = (0..runs.len()).map(|i| sweep.member_value(i)).collect();
    let table = SweepTable::new(sweep.config.parameter.as_deref(), &values, &sweep.config.table, runs);
    table.write_csv(&out.join("table.csv"))?;
    let plots = family_plots::plot_members(runs, &sweep.config.plots, &sweep.title(), out);
    Ok(SweepReport { runs: runs.to_vec(), table: table.text(), plots })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sweep_file(text: &str) -> (tempdir::Dir, PathBuf) {
        let dir = tempdir::Dir::new();
        let file = dir.path.join("sweep.toml");
        std::fs::write(&file, text).expect("write sweep file");
        (dir, file)
    }

    /// A folder removed at the end of the test.
    mod tempdir {
        pub struct Dir {
            pub path: std::path::PathBuf,
        }
        impl Dir {
            pub fn new() -> Dir {
                use std::sync::atomic::{AtomicUsize, Ordering};
                static COUNT: AtomicUsize = AtomicUsize::new(0);
                let n = COUNT.fetch_add(1, Ordering::Relaxed);
                let path = std::env::temp_dir().join(format!("coupler-sweep-unit-{}-{n}", std::process::id()));
                std::fs::create_dir_all(&path).expect("temp dir");
                Dir { path }
            }
        }
        impl Drop for Dir {
            fn drop(&mut self) {
                let _ = std::fs::remove_dir_all(&self.path);
            }
        }
    }

    const FOAM: &str = r#"
base = "../reference.toml"
title = "foam modulus"
parameter = "participants.core.material.e"
set = ["run.end_time=1.0"]
members = [
  { label = "5MPa", value = 5.0e6 },
  { label = "rigid", remove = ["participants.core", "coupling.exchange"], set = ['coupling.scheme="serial-explicit"'] },
]
"#;

    #[test]
    fn members_are_the_base_with_value_removals_and_overrides() {
        let (_dir, file) = sweep_file(FOAM);
        let sweep = Sweep::load(&file, &["coupling.window=0.02".to_string()]).expect("valid sweep");
        assert_eq!(sweep.base, file.parent().expect("folder").join("../reference.toml"));
        assert_eq!(
            sweep.members[0].sets,
            ["run.end_time=1.0", "coupling.window=0.02", "participants.core.material.e=5e6"]
        );
        assert!(sweep.members[0].removes.is_empty());
        assert_eq!(sweep.members[1].removes, ["participants.core", "coupling.exchange"]);
        assert_eq!(
            sweep.members[1].sets,
            ["run.end_time=1.0", "coupling.window=0.02", "coupling.scheme=\"serial-explicit\""]
        );
        assert_eq!(sweep.member_value(0).as_deref(), Some("5e6"));
        assert_eq!(sweep.member_value(1), None);
        assert_eq!(sweep.config.plots, DEFAULT_PLOTS);
        assert_eq!(sweep.title(), "foam modulus");
    }

    #[test]
    fn only_keeps_the_named_members_and_rejects_unknown_labels() {
        let (_dir, file) = sweep_file(FOAM);
        let mut sweep = Sweep::load(&file, &[]).expect("valid sweep");
        sweep.only(&["rigid".to_string()]).expect("a member's label");
        assert_eq!(sweep.members.iter().map(|m| m.label.as_str()).collect::<Vec<_>>(), ["rigid"]);
        // the parameter values stay with their members
        assert_eq!(sweep.member_value(0), None);
        let mut sweep = Sweep::load(&file, &[]).expect("valid sweep");
        let err = sweep.only(&["10MPa".to_string()]).expect_err("not a member").to_string();
        assert!(
            err.contains("sweep.toml")
                && err.contains("--only")
                && err.contains("10MPa")
                && err.contains("5MPa, rigid"),
            "{err}"
        );
        assert_eq!(sweep.members.len(), 2, "an error keeps the members");
    }

    #[test]
    fn a_rigid_member_of_the_reference_has_the_flow_solver_alone() {
        let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/sandwich/reference.toml");
        let removes = ["participants.core", "coupling.exchange", "coupling.convergence", "coupling.acceleration"];
        let rigid = Variant::new(
            &base,
            "members.0",
            "rigid",
            removes.map(String::from).to_vec(),
            &[],
            vec!["participants.flow.mesh.nx=20".into()],
        )
        .expect("valid variant");
        let scene = rigid.scene(&base).expect("rigid member loads");
        assert_eq!(scene.participants.keys().collect::<Vec<_>>(), ["flow"]);
        assert_eq!(scene.table["participants"]["flow"]["mesh"]["nx"].as_integer(), Some(20));
    }

    #[test]
    fn values_are_written_as_toml_floats_exactly() {
        let text = |v: toml::Value| value_text(&v);
        assert_eq!(text(toml::Value::Float(5.0e6)), "5e6");
        assert_eq!(text(toml::Value::Float(1.0e-9)), "1e-9");
        assert_eq!(text(toml::Value::Float(0.25)), "0.25");
        assert_eq!(text(toml::Value::Float(2.0)), "2.0");
        assert_eq!(text(toml::Value::Float(0.1 + 0.2)), "0.30000000000000004");
        assert_eq!(text(toml::Value::Integer(20)), "20");
        assert_eq!(text(toml::Value::String("rigid".into())), "\"rigid\"");
        for v in [5.0e6, 1.0e-9, 0.25, 2.0, 0.1 + 0.2, -3.5e-7] {
            let back: toml::Table = format!("v = {}", text(toml::Value::Float(v))).parse().expect("TOML");
            assert_eq!(back["v"].as_float(), Some(v), "{v} round-trips as a float");
        }
    }

    #[test]
    fn bad_sweep_files_name_the_key_and_value() {
        let cases = [
            ("members = [{ label = \"a\" }]", "base"),
            ("base = \"r.toml\"\nmembers = []", "members"),
            ("base = \"r.toml\"\nmembers = [{ label = \"a b\" }]", "members.0.label"),
            ("base = \"r.toml\"\nmembers = [{ label = \"a\" }, { label = \"a\" }]", "members.1.label"),
            ("base = \"r.toml\"\nmembers = [{ label = \"a\", value = 1.0 }]", "members.0.value"),
            ("base = \"r.toml\"\nmembers = [{ label = \"a\", colour = 1 }]", "members"),
            ("base = \"r.toml\"\nplots = [\"max pressure\"]\nmembers = [{ label = \"a\" }]", "plots"),
            (
                "base = \"r.toml\"\nmembers = [{ label = \"a\", remove = [\"participants.core\"], set = [\"participants.core.mesh.nx=2\"] }]",
                "members.0.set",
            ),
        ];
        for (text, key) in cases {
            let (_dir, file) = sweep_file(text);
            let err = Sweep::load(&file, &[]).expect_err(text).to_string();
            assert!(err.contains("sweep.toml") && err.contains(key), "{text}\n-> {err}");
        }
    }
}
