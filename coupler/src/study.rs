//! `coupler study`: the base scene on a ladder of resolutions, run one after another (their
//! wall times are what the study measures), with the error of each level's key results
//! against the finest level and, where the study file gives them, against exact values
//! (docs/sweep-and-study.md).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use protocol::config::{deserialize_at, read_table, ConfigError};
use serde::{Deserialize, Serialize};

use crate::batch::{self, BatchRecord, Family, Launch, Ran};
use crate::child_runs::ChildRun;
use crate::richardson::{Extrapolation, NoExtrapolation};
use crate::slurm::{Progress, SlurmOptions};
use crate::sweep::Finished;
use crate::variants::{self, Variant, VariantError};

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
    /// The levels, coarsest first; the last is the finest, the reference of the others. At least two.
    pub levels: Vec<LevelConfig>,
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
        if config.levels.len() < 2 {
            return Err(ConfigError::invalid(
                file,
                "levels",
                config.levels.len(),
                "at least two levels (the last is the reference)",
            ));
        }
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
        for (i, l) in config.levels.iter().enumerate() {
            let entry = format!("levels.{i}");
            variants::check_label(file, &format!("{entry}.label"), &l.label)?;
            levels.push(Variant::new(file, &entry, &l.label, l.remove.clone(), &common, l.set.clone())?);
        }
        variants::check_unique(file, "levels", config.levels.iter().map(|l| l.label.as_str()))?;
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

/// |value - reference| / |reference|; `None` when either is missing or not finite.
pub fn relative_error(value: Option<f64>, reference: Option<f64>) -> Option<f64> {
    match (value, reference) {
        (Some(v), Some(r)) if v.is_finite() && r.is_finite() && r != 0.0 => Some((v - r).abs() / r.abs()),
        _ => None,
    }
}

/// One level's results: its values and their errors, per quantity in the study's order.
#[derive(Debug, Clone)]
pub struct LevelResult {
    pub run: ChildRun,
    pub values: Vec<Option<f64>>,
    /// Against the finest level (0 for the finest itself; `None` if either run failed).
    pub error_finest: Vec<Option<f64>>,
    /// Against the study's exact value, where it gives one.
    pub error_analytic: Vec<Option<f64>>,
    /// Against the Richardson-extrapolated value of the three finest levels, where there is one.
    pub error_extrapolated: Vec<Option<f64>>,
    /// Roache's grid convergence index of this level's value against its next coarser level
    /// (relative): for the two finest levels, the fine levels of the pairs that gave the order.
    pub gci: Vec<Option<f64>>,
}

/// Per quantity, the Richardson extrapolation of the three finest levels (all completed).
pub fn extrapolations(config: &StudyFile, runs: &[ChildRun]) -> Vec<Result<Extrapolation, NoExtrapolation>> {
    let finest = &runs[runs.len().saturating_sub(3)..];
    config
        .quantities
        .iter()
        .map(|q| {
            let values: Option<Vec<f64>> = finest
                .iter()
                .map(|r| if r.completed() { r.value(q).filter(|v| v.is_finite()) } else { None })
                .collect();
            match values {
                Some(v) => Extrapolation::from_levels(&v, config.refinement_ratio),
                None => Err(NoExtrapolation::TooFewLevels),
            }
        })
        .collect()
}

/// The errors of every level from the runs (in the levels' order, the finest last).
pub fn level_results(config: &StudyFile, runs: &[ChildRun]) -> Vec<LevelResult> {
    let value = |run: &ChildRun, q: &str| if run.completed() { run.value(q) } else { None };
    let finest = runs.last();
    let extrapolated = extrapolations(config, runs);
    runs.iter()
        .enumerate()
        .map(|(i, run)| {
            let values: Vec<Option<f64>> = config.quantities.iter().map(|q| value(run, q)).collect();
            let error_finest = config
                .quantities
                .iter()
                .zip(&values)
                .map(|(q, v)| relative_error(*v, finest.and_then(|f| value(f, q))))
                .collect();
            let error_analytic = config
                .quantities
                .iter()
                .zip(&values)
                .map(|(q, v)| relative_error(*v, config.analytic.get(q).copied()))
                .collect();
            let error_extrapolated = values
                .iter()
                .zip(&extrapolated)
                .map(|(v, e)| relative_error(*v, e.as_ref().ok().map(|e| e.value)))
                .collect();
            // Roache's GCI belongs to the fine level of each pair of the three finest levels,
            // where the observed order was measured
            let coarser = i.checked_sub(1).filter(|_| i + 2 >= runs.len()).map(|c| &runs[c]);
            let gci = config
                .quantities
                .iter()
                .zip(&values)
                .zip(&extrapolated)
                .map(|((q, v), e)| match (v, coarser.and_then(|c| value(c, q)), e) {
                    (Some(fine), Some(coarse), Ok(e)) => e.gci(*fine, coarse),
                    _ => None,
                })
                .collect();
            LevelResult { run: run.clone(), values, error_finest, error_analytic, error_extrapolated, gci }
        })
        .collect()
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

/// Checks every level's scene and the executor, runs the levels (locally one after another,
/// on Slurm as the tasks of one array) into `out/<label>/`, and writes `out/study.csv` and
/// `out/error_vs_wall_time.png`; with `detach` (Slurm only) returns once they are submitted.
pub fn run_study(
    study: &Study,
    coupler: &Path,
    out: &Path,
    launch: Launch,
    on_done: &mut dyn FnMut(&ChildRun),
    on_progress: &mut dyn FnMut(&Progress),
) -> Result<Finished<StudyReport>, VariantError> {
    variants::check_all(&study.file, "levels", &study.base, &study.levels)?;
    batch::check_executor(&launch.executor, &launch.partition_origin)?;
    std::fs::create_dir_all(out).map_err(|e| VariantError::Io(format!("{}: {e}", out.display())))?;
    let mut record = BatchRecord {
        family: Family::Study(study.clone()),
        coupler: coupler.to_path_buf(),
        executor: launch.executor,
        submissions: vec![],
    };
    let all: Vec<usize> = (0..study.levels.len()).collect();
    match batch::run(&mut record, out, &all, launch.detach, on_done, on_progress)? {
        Ran::Detached { job } => Ok(Finished::Detached { job }),
        Ran::Finished(runs) => Ok(Finished::Report(report_study(study, &runs, out)?)),
    }
}

/// Writes `out/study.csv` and the plot of these runs (one per level, coarsest first).
pub fn report_study(study: &Study, runs: &[ChildRun], out: &Path) -> Result<StudyReport, VariantError> {
    let levels = level_results(&study.config, runs);
    crate::study_report::write_csv(&study.config, &levels, &out.join("study.csv"))?;
    let plot =
        crate::study_report::plot_errors(&study.config, &levels, &study.title(), &out.join("error_vs_wall_time.png"));
    Ok(StudyReport { table: crate::study_report::text(&study.config, &levels), levels, plot })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::child_runs::Outcome;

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

    fn run(label: &str, completed: bool, pressure: f64, fill: Option<f64>) -> ChildRun {
        let summary = serde_json::json!({ "max_pressure_pa": pressure, "fill_time_s": fill, "wall_time_s": 1.0 });
        ChildRun {
            label: label.into(),
            dir: label.into(),
            outcome: if completed { Outcome::Completed } else { Outcome::Failed("diverged".into()) },
            summary: summary.as_object().cloned(),
            process_time_s: 1.0,
        }
    }

    #[test]
    fn errors_are_relative_to_the_finest_level_and_the_exact_values() {
        let config: StudyFile = toml::from_str(
            "base = \"r\"\nquantities = [\"max_pressure_pa\", \"fill_time_s\"]\n[analytic]\nfill_time_s = 10.0\n[[levels]]\nlabel = \"a\"\n",
        )
        .expect("config");
        let runs = [run("a", true, 2.2e6, Some(10.5)), run("b", false, 2.0e6, Some(10.0)), run("c", true, 2.0e6, None)];
        let results = level_results(&config, &runs);
        let close = |a: Option<f64>, b: f64| a.is_some_and(|a| (a - b).abs() < 1e-12);
        assert!(close(results[0].error_finest[0], 0.1), "{:?}", results[0].error_finest);
        assert_eq!(results[0].error_finest[1], None, "the finest never filled");
        assert!(close(results[0].error_analytic[1], 0.05));
        assert_eq!(results[0].error_analytic[0], None, "no exact pressure given");
        assert_eq!(results[1].values, [None, None], "a failed level has no values");
        assert!(close(results[2].error_finest[0], 0.0));
    }
}
