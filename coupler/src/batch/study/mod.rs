//! `coupler study`: the base scene on a ladder of resolutions, run one after another (their
//! wall times are what the study measures), with the error of each level's key results
//! against the finest level and, where the study file gives them, against exact values
//! (docs/sweep-and-study.md).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use protocol::config::{deserialize_at, read_table, ConfigError};
use serde::{Deserialize, Serialize};

pub mod report;
pub mod results;
pub mod richardson;

use crate::batch::child_runs::ChildRun;
use crate::batch::error::VariantError;
use crate::batch::slurm::SlurmOptions;
use crate::batch::variants::{self, Variant};
use results::{LevelResult, StudyResults};

/// The summary.json keys compared when a study file does not say (issue 6).
pub const DEFAULT_QUANTITIES: [&str; 3] = ["max_pressure_pa", "max_fluid_height_m", "fill_time_s"];

fn default_quantities() -> Vec<String> {
    DEFAULT_QUANTITIES.map(String::from).to_vec()
}

/// A study file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyFile {
    /// The base scene, relative to the study file's folder. Required.
    pub base: PathBuf,
    /// Plot title. Default: the study file's name.
    #[serde(default)]
    pub title: Option<String>,
    /// `KEY=VALUE` overrides of every level, applied before the level's own.
    #[serde(default)]
    pub set: Vec<String>,
    /// summary.json keys whose errors are measured.
    #[serde(default = "default_quantities")]
    pub quantities: Vec<String>,
    /// Exact values of some of the quantities (SI units): each level's error against them.
    #[serde(default)]
    pub analytic: BTreeMap<String, f64>,
    /// The levels, coarsest first; the last is the finest, the reference of the others.
    pub levels: Levels,
    /// Ratio of the spacings (mesh size, window) of consecutive levels, > 1, the same for every
    /// pair: the Richardson extrapolation of the three finest levels uses it. Default 2.
    #[serde(default = "default_refinement_ratio")]
    pub refinement_ratio: f64,
    /// What each level asks of Slurm with `--executor slurm` (the command line's options win).
    #[serde(default)]
    pub slurm: SlurmOptions,
}

fn default_refinement_ratio() -> f64 {
    2.0
}

/// A study's levels, at least two (refused when read otherwise): coarsest first, the last is
/// the reference of the others.
#[derive(Debug, Clone, Serialize)]
#[serde(transparent)]
pub struct Levels(Vec<LevelConfig>);

impl Levels {
    pub fn as_slice(&self) -> &[LevelConfig] {
        &self.0
    }
}

impl<'de> Deserialize<'de> for Levels {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let levels = Vec::<LevelConfig>::deserialize(deserializer)?;
        if levels.len() < 2 {
            return Err(serde::de::Error::invalid_length(
                levels.len(),
                &"at least two levels (the last is the reference)",
            ));
        }
        Ok(Levels(levels))
    }
}

/// One level of a study: the base with its overrides.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LevelConfig {
    /// Names the level and its run folder. Required.
    pub label: String,
    /// Key paths removed from the base before any override.
    #[serde(default)]
    pub remove: Vec<String>,
    /// `KEY=VALUE` overrides: mesh sizes, window size, ...
    #[serde(default)]
    pub set: Vec<String>,
}

/// A loaded study.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Study {
    pub file: PathBuf,
    pub base: PathBuf,
    pub config: StudyFile,
    pub levels: Vec<Variant>,
}

impl Study {
    /// Reads a study file; `cli_sets` apply to every level after the file's own `set`.
    pub fn load(file: &Path, cli_sets: &[String]) -> Result<Study, ConfigError> {
        let table = read_table(file)?;
        let config: StudyFile = deserialize_at(file, "", toml::Value::Table(table))?;
        if !(config.refinement_ratio.is_finite() && config.refinement_ratio > 1.0) {
            return Err(ConfigError::invalid(
                file,
                "refinement_ratio",
                config.refinement_ratio,
                "a finite number > 1 (coarse spacing / fine spacing of consecutive levels)",
            ));
        }
        if config.slurm.cpus_per_member == Some(0) {
            return Err(ConfigError::invalid(file, "slurm.cpus_per_member", 0, "at least 1"));
        }
        if config.quantities.is_empty() {
            return Err(ConfigError::invalid(file, "quantities", "[]", "at least one summary.json key"));
        }
        for (key, value) in &config.analytic {
            if !config.quantities.contains(key) {
                return Err(ConfigError::invalid(
                    file,
                    &format!("analytic.{key}"),
                    value,
                    &format!("a key of 'quantities' ({})", config.quantities.join(", ")),
                ));
            }
            if !(value.is_finite() && *value != 0.0) {
                return Err(ConfigError::invalid(
                    file,
                    &format!("analytic.{key}"),
                    value,
                    "a finite non-zero number (errors are relative)",
                ));
            }
        }
        let common: Vec<String> = config.set.iter().chain(cli_sets).cloned().collect();
        let mut levels = Vec::new();
        for (i, l) in config.levels.as_slice().iter().enumerate() {
            let entry = format!("levels.{i}");
            variants::check_label(file, &format!("{entry}.label"), &l.label)?;
            levels.push(Variant::new(file, &entry, &l.label, l.remove.clone(), &common, l.set.clone())?);
        }
        variants::check_unique(file, "levels", config.levels.as_slice().iter().map(|l| l.label.as_str()))?;
        let base = variants::base_path(file, &config.base);
        Ok(Study { file: file.to_path_buf(), base, config, levels })
    }

    pub fn title(&self) -> String {
        self.config
            .title
            .clone()
            .unwrap_or_else(|| self.file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default())
    }
}

/// What a study leaves: the levels' results, the table as text, the plot if one was drawn.
pub struct StudyReport {
    pub levels: Vec<LevelResult>,
    pub table: String,
    pub plot: Option<PathBuf>,
}

impl StudyReport {
    pub fn failed(&self) -> usize {
        self.levels.iter().filter(|l| !l.run.completed()).count()
    }
}

/// Writes `out/study.csv` and the plot of these runs (one per level, coarsest first).
pub fn report_study(study: &Study, runs: &[ChildRun], out: &Path) -> Result<StudyReport, VariantError> {
    let c = &study.config;
    let results = StudyResults::new(&c.quantities, &c.analytic, c.refinement_ratio, runs);
    report::write_csv(&results, &out.join("study.csv"))?;
    let plot = report::plot_errors(&results, &study.title(), &out.join("error_vs_wall_time.png"));
    Ok(StudyReport { table: report::text(&results), levels: results.levels, plot })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(text: &str, tag: &str) -> PathBuf {
        let file = std::env::temp_dir().join(format!("coupler-study-unit-{}-{tag}.toml", std::process::id()));
        std::fs::write(&file, text).expect("write study file");
        file
    }

    #[test]
    fn levels_are_the_base_with_common_then_own_overrides() {
        let file = write(
            "base = \"rigid-core.toml\"\nset = [\"run.end_time=11\"]\n[analytic]\nfill_time_s = 10.0\n[[levels]]\nlabel = \"coarse\"\nset = [\"participants.flow.mesh.nx=10\"]\n[[levels]]\nlabel = \"fine\"\nset = [\"participants.flow.mesh.nx=40\"]\n",
            "good",
        );
        let study = Study::load(&file, &["coupling.window=0.05".into()]).expect("valid study");
        let _ = std::fs::remove_file(&file);
        assert_eq!(study.levels[0].sets, ["run.end_time=11", "coupling.window=0.05", "participants.flow.mesh.nx=10"]);
        assert_eq!(study.levels[1].label, "fine");
        assert_eq!(study.config.quantities, DEFAULT_QUANTITIES);
        assert_eq!(study.config.analytic.get("fill_time_s"), Some(&10.0));
    }

    #[test]
    fn bad_study_files_name_the_key_and_value() {
        let two = "[[levels]]\nlabel = \"a\"\n[[levels]]\nlabel = \"b\"\n";
        let cases = [
            ("base = \"r.toml\"\n[[levels]]\nlabel = \"a\"\n".to_string(), "levels"),
            (format!("base = \"r.toml\"\n[analytic]\nwall_time_s = 1.0\n{two}"), "analytic.wall_time_s"),
            (format!("base = \"r.toml\"\n[analytic]\nfill_time_s = 0.0\n{two}"), "analytic.fill_time_s"),
            (format!("base = \"r.toml\"\nquantities = []\n{two}"), "quantities"),
            (format!("base = \"r.toml\"\nresolution = 3\n{two}"), "resolution"),
            ("base = \"r.toml\"\n[[levels]]\nlabel = \"a\"\n[[levels]]\nlabel = \"a\"\n".to_string(), "levels.1.label"),
        ];
        for (i, (text, key)) in cases.iter().enumerate() {
            let file = write(text, &format!("bad{i}"));
            let err = Study::load(&file, &[]).expect_err(text).to_string();
            let _ = std::fs::remove_file(&file);
            assert!(err.contains(&file.display().to_string()) && err.contains(key), "{text}\n-> {err}");
        }
    }

    #[test]
    fn fewer_than_two_levels_are_refused_by_their_type() {
        for (text, n) in
            [("base = \"r.toml\"\n[[levels]]\nlabel = \"a\"\n", 1), ("base = \"r.toml\"\nlevels = []\n", 0)]
        {
            let file = write(text, &format!("levels{n}"));
            let err = Study::load(&file, &[]).expect_err(text).to_string();
            let _ = std::fs::remove_file(&file);
            let expected =
                format!("key 'levels': invalid length {n}, expected at least two levels (the last is the reference)");
            assert!(err.starts_with(&file.display().to_string()) && err.contains(&expected), "{text}\n-> {err}");
        }
    }
}
