//! The scene file: what the coupler reads of it, `--set` overrides, and validation.
//!
//! Loading is raw -> validated: TOML is parsed into a table, overrides are applied to the
//! table, serde (deny_unknown_fields) gives [`Scene`], then [`Scene::validate`] checks what
//! types cannot. Every error names the file, the key path, the value and what is allowed.
//! Participants' own keys are theirs: the coupler keeps their tables as they are and lets each
//! program check its own (see `coupler check`).

use std::collections::BTreeMap;
use std::num::NonZeroU32;
use std::path::{Path, PathBuf};

use protocol::config::{deserialize_at, read_table, ConfigError};
use serde::{Deserialize, Serialize};

use crate::acceleration::{AccelerationConfig, InvalidSetting};
use crate::convergence::ConvergenceCriterion;
use crate::mapping::{Constraint, MappingMethod};

/// `[run]`: what the run is called and how long it lasts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// Name of the run; the run folder is `runs/<name>` unless `--out` says otherwise. Required.
    pub name: String,
    /// Simulated end time, s, > 0. Required.
    pub end_time: f64,
    /// Interval between field outputs (VTU) that participants write, s, > 0; participants read
    /// it from `[run]`. Default: none (each solver then writes its first and last state).
    #[serde(default)]
    pub output_interval: Option<f64>,
    /// Write a checkpoint (`checkpoint/` in the run folder) every this many accepted windows,
    /// for `coupler run --resume`. Default 0: no checkpoints.
    #[serde(default)]
    pub checkpoint_interval: u64,
}

/// `[coupling] scheme`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum SchemeKind {
    SerialExplicit,
    ParallelExplicit,
    #[default]
    SerialImplicit,
    ParallelImplicit,
}

impl SchemeKind {
    pub fn is_implicit(self) -> bool {
        matches!(self, SchemeKind::SerialImplicit | SchemeKind::ParallelImplicit)
    }
    pub fn is_serial(self) -> bool {
        matches!(self, SchemeKind::SerialExplicit | SchemeKind::SerialImplicit)
    }
}

/// What happens when a window reaches `max_iterations` without converging.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum OnMaxIterations {
    /// Stop the run with an error naming the window (default: divergence is never hidden).
    #[default]
    Error,
    /// Accept the last iterate and go on (what preCICE does).
    Accept,
}

/// The first iterate of an implicit window: what the participant that goes first reads of the
/// data it needs before its partner has written them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Extrapolation {
    /// The accepted values of the last window (default; preCICE v3).
    #[default]
    Constant,
    /// Extrapolated linearly from the last two windows' accepted values, 2 x_n - x_{n-1}
    /// (preCICE v2's extrapolation-order 1): on a solution smooth in time the first iterate's
    /// error falls from O(window) to O(window^2), so windows that converge within their
    /// first iteration no longer need a second one.
    Linear,
}

/// One entry of `[coupling] exchange`: a field that travels from one participant to another.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExchangeConfig {
    /// Field name as both participants announce it. Required.
    pub data: String,
    /// Writing participant. Required.
    pub from: String,
    /// Reading participant. Required.
    pub to: String,
    /// Default nearest-projection.
    #[serde(default = "default_mapping")]
    pub mapping: MappingMethod,
    /// consistent (values, e.g. displacement) or conservative (sums, e.g. forces). Default consistent.
    #[serde(default = "default_constraint")]
    pub constraint: Constraint,
    /// Whether the writer's substeps travel with the window-end values (preCICE's `substeps` on
    /// an exchange). Default true, as in preCICE 3.
    #[serde(default = "default_substeps")]
    pub substeps: bool,
    /// Interpolation degree in time of the read data (preCICE's `waveform-degree`): 0 constant,
    /// 1 linear (default, as in preCICE 3), 2 or 3 B-spline through the window's samples.
    #[serde(default = "default_waveform_degree")]
    pub waveform_degree: u8,
}

fn default_substeps() -> bool {
    true
}
fn default_waveform_degree() -> u8 {
    1
}

fn default_mapping() -> MappingMethod {
    MappingMethod::NearestProjection
}
fn default_constraint() -> Constraint {
    Constraint::Consistent
}
fn default_max_iterations() -> NonZeroU32 {
    NonZeroU32::new(50).unwrap_or(NonZeroU32::MIN)
}
fn default_min_iterations() -> NonZeroU32 {
    NonZeroU32::MIN
}
fn default_timeout() -> f64 {
    600.0
}
fn default_acceleration() -> AccelerationConfig {
    AccelerationConfig::None
}

/// `[coupling]`: how the participants are coupled.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CouplingConfig {
    /// serial-explicit | parallel-explicit | serial-implicit | parallel-implicit. Default serial-implicit.
    #[serde(default)]
    pub scheme: SchemeKind,
    /// The participant that advances first in serial schemes; the other is the second, whose
    /// written data are accelerated. Required with two participants.
    #[serde(default)]
    pub first: Option<String>,
    /// Time-window size, s, > 0. Required. Participants may subcycle inside a window.
    pub window: f64,
    /// Coupling iterations per window at most (implicit schemes), >= 1 (0 is refused when the
    /// scene is read). Default 50.
    #[serde(default = "default_max_iterations")]
    pub max_iterations: NonZeroU32,
    /// Coupling iterations per window at least, 1 ..= max_iterations. Default 1.
    #[serde(default = "default_min_iterations")]
    pub min_iterations: NonZeroU32,
    /// error | accept. Default error.
    #[serde(default)]
    pub on_max_iterations: OnMaxIterations,
    /// constant | linear: the first iterate of each window (implicit schemes). Default constant.
    #[serde(default)]
    pub extrapolation: Extrapolation,
    /// Convergence criteria, all must hold (implicit schemes need at least one).
    #[serde(default)]
    pub convergence: Vec<ConvergenceCriterion>,
    /// Acceleration of the implicit iteration. Default none (plain fixed point).
    #[serde(default = "default_acceleration")]
    pub acceleration: AccelerationConfig,
    /// The exchanged fields.
    #[serde(default)]
    pub exchange: Vec<ExchangeConfig>,
    /// Longest wait for any one reply of a participant, s, > 0. Default 600.
    #[serde(default = "default_timeout")]
    pub timeout: f64,
}

/// Who starts a participant's process.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum StartedBy {
    /// The coupler starts `program` (default).
    #[default]
    Coupler,
    /// The user starts it on their own, as with preCICE; the coupler waits for it.
    User,
}

/// How a participant's process comes to be.
#[derive(Debug, Clone, PartialEq)]
pub enum Start {
    /// The coupler starts the program.
    Program {
        /// A project binary name (found next to the coupler), a path, or a program on PATH.
        program: String,
        /// Arguments placed before the standard ones: the words after the program in a
        /// `program` command line, then `args`.
        args: Vec<String>,
        /// Working directory of the process, relative to the scene's folder; default: the
        /// coupler's own.
        workdir: Option<PathBuf>,
    },
    /// The user starts it; the coupler waits for its handshake, the rendezvous file in the
    /// scene's folder tells it the run.
    User,
}

/// `[participants.NAME]`: the launch keys the coupler owns; the rest belongs to the program.
#[derive(Debug, Clone, PartialEq)]
pub struct ParticipantConfig {
    pub start: Start,
    /// Longest wait for one reply of this participant, s; default `coupling.timeout`.
    pub timeout: Option<f64>,
}

/// A loaded and validated scene.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The file it came from (for error messages).
    pub file: PathBuf,
    pub run: RunConfig,
    pub coupling: CouplingConfig,
    pub participants: BTreeMap<String, ParticipantConfig>,
    /// The whole table after overrides, written to the run folder as the scene of record.
    pub table: toml::Table,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScene {
    run: RunConfig,
    coupling: CouplingConfig,
    participants: BTreeMap<String, toml::Table>,
}

#[derive(Deserialize, Clone)]
#[serde(deny_unknown_fields)]
struct RawLaunch {
    program: Option<String>,
    #[serde(default)]
    args: Vec<String>,
    timeout: Option<f64>,
    #[serde(default)]
    started_by: StartedBy,
    workdir: Option<PathBuf>,
}

/// Applies `KEY=VALUE` overrides to a table. KEY is a dotted path (array entries by index,
/// e.g. `coupling.convergence.0.limit`); VALUE is TOML (`0.005`, `"iqn-ils"`, `[1, 2]`), and a
/// bare word that is not TOML is taken as a string.
pub fn apply_overrides(file: &Path, table: &mut toml::Table, overrides: &[String]) -> Result<(), ConfigError> {
    for item in overrides {
        let (key, raw) = item
            .split_once('=')
            .ok_or_else(|| ConfigError::invalid(file, "--set", item, "KEY=VALUE with a dotted key path"))?;
        let key = key.trim();
        let value = parse_value(raw.trim());
        set_path(table, key, value).map_err(|allowed| ConfigError::invalid(file, key, raw, &allowed))?;
    }
    Ok(())
}

fn parse_value(raw: &str) -> toml::Value {
    format!("v = {raw}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.to_string()))
}

fn set_path(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err("a dotted key path without empty parts".into());
    }
    let (last, inner) = parts.split_last().ok_or("a non-empty key")?;
    let Some((head, rest)) = inner.split_first() else {
        table.insert(last.to_string(), value);
        return Ok(());
    };
    let mut here = table.entry(head.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
    for part in rest {
        here = step_into(here, part)?;
    }
    match here {
        toml::Value::Table(t) => {
            t.insert(last.to_string(), value);
            Ok(())
        }
        toml::Value::Array(a) => {
            let i: usize = last.parse().map_err(|_| format!("an array index, not '{last}'"))?;
            let len = a.len();
            let slot = a.get_mut(i).ok_or(format!("an index below {len}"))?;
            *slot = value;
            Ok(())
        }
        _ => Err(format!("a path to a table or array ('{last}' is inside a plain value)")),
    }
}

fn step_into<'a>(here: &'a mut toml::Value, part: &str) -> Result<&'a mut toml::Value, String> {
    match here {
        toml::Value::Table(t) => {
            Ok(t.entry(part.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new())))
        }
        toml::Value::Array(a) => {
            let len = a.len();
            let i: usize = part.parse().map_err(|_| format!("an array index, not '{part}'"))?;
            a.get_mut(i).ok_or(format!("an index below {len}"))
        }
        _ => Err(format!("a path through tables ('{part}' is inside a plain value)")),
    }
}

/// The launch keys of one participant as a [`Start`]: a `program` may be a command line (words
/// split as a POSIX shell does, without expansions).
fn start_of(file: &Path, key: &str, name: &str, launch: RawLaunch) -> Result<Start, ConfigError> {
    if launch.started_by == StartedBy::User {
        for (k, given) in [
            ("program", launch.program.is_some()),
            ("args", !launch.args.is_empty()),
            ("workdir", launch.workdir.is_some()),
        ] {
            if given {
                return Err(ConfigError::invalid(
                    file,
                    &format!("{key}.{k}"),
                    "(set)",
                    "no program keys with started_by = \"user\" (the user starts it)",
                ));
            }
        }
        return Ok(Start::User);
    }
    let line = match (launch.program, name) {
        (Some(p), _) => p,
        (None, "flow") => "flow-solver".to_string(),
        (None, "core") => "core-solver".to_string(),
        (None, _) => {
            return Err(ConfigError::invalid(
                file,
                &format!("{key}.program"),
                "(missing)",
                "a program name or path (only 'flow' and 'core' have defaults), or started_by = \"user\"",
            ))
        }
    };
    let words = shlex::split(&line).filter(|w| !w.is_empty());
    let Some((program, rest)) = words.as_ref().and_then(|w| w.split_first()) else {
        return Err(ConfigError::invalid(
            file,
            &format!("{key}.program"),
            &line,
            "a program, optionally followed by its arguments, with balanced quotes",
        ));
    };
    let args = rest.iter().cloned().chain(launch.args).collect();
    Ok(Start::Program { program: program.clone(), args, workdir: launch.workdir })
}

fn invalid_setting(file: &Path, prefix: &str, e: InvalidSetting) -> ConfigError {
    e.under(prefix).in_file(file)
}

impl Scene {
    /// Reads, overrides, deserializes and validates a scene.
    pub fn load(file: &Path, overrides: &[String]) -> Result<Scene, ConfigError> {
        let mut table = read_table(file)?;
        apply_overrides(file, &mut table, overrides)?;
        Self::from_table(file, table)
    }

    /// Deserializes and validates a scene table (`file` is named in errors).
    pub fn from_table(file: &Path, table: toml::Table) -> Result<Scene, ConfigError> {
        let raw: RawScene = deserialize_at(file, "", toml::Value::Table(table.clone()))?;
        let mut participants = BTreeMap::new();
        for (name, section) in &raw.participants {
            let key = format!("participants.{name}");
            let launch_keys: toml::Table = protocol::config::LAUNCH_KEYS
                .iter()
                .filter_map(|k| section.get(*k).map(|v| (k.to_string(), v.clone())))
                .collect();
            let launch: RawLaunch = deserialize_at(file, &key, toml::Value::Table(launch_keys))?;
            let start = start_of(file, &key, name, launch.clone())?;
            if let Some(t) = launch.timeout {
                if !(t.is_finite() && t > 0.0) {
                    return Err(ConfigError::invalid(
                        file,
                        &format!("{key}.timeout"),
                        t,
                        "a positive finite number of seconds",
                    ));
                }
            }
            participants.insert(name.clone(), ParticipantConfig { start, timeout: launch.timeout });
        }
        let scene = Scene { file: file.to_path_buf(), run: raw.run, coupling: raw.coupling, participants, table };
        scene.validate()?;
        Ok(scene)
    }

    /// The participants in coupling order: the first, then the second (if any).
    pub fn order(&self) -> Vec<String> {
        let mut names: Vec<String> = self.participants.keys().cloned().collect();
        if let Some(first) = &self.coupling.first {
            names.sort_by_key(|n| n != first);
        }
        names
    }

    /// The acceleration's field names against the fields it will accelerate (as Scheme::new
    /// picks them: in serial-implicit schemes what the second participant writes, in parallel-
    /// implicit ones every exchanged field), so that a misspelt name is bad input found before
    /// any participant starts.
    fn validate_accelerated_names(&self) -> Result<(), ConfigError> {
        let c = &self.coupling;
        let second = self.order().get(1).cloned().unwrap_or_default();
        let accelerated: Vec<&str> =
            c.exchange.iter().filter(|e| !c.scheme.is_serial() || e.from == second).map(|e| e.data.as_str()).collect();
        let allowed = if c.scheme.is_serial() {
            format!(
                "a field the second participant '{second}' writes (serial-implicit accelerates those): {}",
                accelerated.join(", ")
            )
        } else {
            format!("an exchanged field: {}", accelerated.join(", "))
        };
        let (data, preconditioner) = c.acceleration.data_and_preconditioner();
        for (i, name) in data.iter().enumerate() {
            if !accelerated.contains(&name.as_str()) {
                return Err(ConfigError::invalid(
                    &self.file,
                    &format!("coupling.acceleration.data[{i}]"),
                    format!("\"{name}\""),
                    &allowed,
                ));
            }
        }
        if let Some(crate::acceleration::PreconditionerConfig::Constant { scaling }) = preconditioner {
            let primary: Vec<&str> =
                if data.is_empty() { accelerated.clone() } else { data.iter().map(String::as_str).collect() };
            for name in scaling.keys() {
                if !primary.contains(&name.as_str()) {
                    return Err(ConfigError::invalid(
                        &self.file,
                        &format!("coupling.acceleration.preconditioner.scaling.{name}"),
                        format!("\"{name}\""),
                        &format!("a primary field (listed in `data`): {}", primary.join(", ")),
                    ));
                }
            }
        }
        Ok(())
    }

    fn validate(&self) -> Result<(), ConfigError> {
        let f = &self.file;
        let c = &self.coupling;
        let positive = |key: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ConfigError::invalid(f, key, v, "a positive finite number"))
            }
        };
        positive("run.end_time", self.run.end_time)?;
        positive("coupling.window", c.window)?;
        positive("coupling.timeout", c.timeout)?;
        if let Some(i) = self.run.output_interval {
            positive("run.output_interval", i)?;
        }
        if self.run.name.is_empty() || self.run.name.contains(['/', '\\']) {
            return Err(ConfigError::invalid(f, "run.name", &self.run.name, "a non-empty name without slashes"));
        }
        let n = self.participants.len();
        if !(1..=2).contains(&n) {
            return Err(ConfigError::invalid(f, "participants", n, "one participant (no coupling) or two"));
        }
        if c.min_iterations > c.max_iterations {
            return Err(ConfigError::invalid(
                f,
                "coupling.min_iterations",
                c.min_iterations,
                &format!("an integer in 1 ..= max_iterations ({})", c.max_iterations),
            ));
        }
        if c.extrapolation != Extrapolation::Constant && !c.scheme.is_implicit() {
            return Err(ConfigError::invalid(
                f,
                "coupling.extrapolation",
                "linear",
                "\"constant\" with an explicit scheme (one pass per window); \"linear\" needs serial-implicit or parallel-implicit",
            ));
        }
        let names: Vec<&str> = self.participants.keys().map(String::as_str).collect();
        let allowed = format!("one of the participants: {}", names.join(", "));
        if n == 2 {
            match &c.first {
                Some(first) if self.participants.contains_key(first) => {}
                Some(first) => return Err(ConfigError::invalid(f, "coupling.first", first, &allowed)),
                None => return Err(ConfigError::invalid(f, "coupling.first", "(missing)", &allowed)),
            }
        }
        for (i, e) in c.exchange.iter().enumerate() {
            // routes, convergence criteria and the acceleration find their data by name
            if let Some(j) = c.exchange[..i].iter().position(|earlier| earlier.data == e.data) {
                return Err(ConfigError::invalid(
                    f,
                    &format!("coupling.exchange.{i}.data"),
                    format!("\"{}\"", e.data),
                    &format!("a name no other exchange has (coupling.exchange.{j} has it)"),
                ));
            }
            if e.waveform_degree > protocol::waveform::MAX_DEGREE {
                return Err(ConfigError::invalid(
                    f,
                    &format!("coupling.exchange.{i}.waveform_degree"),
                    e.waveform_degree,
                    &format!("0 (constant), 1 (linear) ..= {} (B-spline)", protocol::waveform::MAX_DEGREE),
                ));
            }
            for (what, who) in [("from", &e.from), ("to", &e.to)] {
                if !self.participants.contains_key(who) {
                    return Err(ConfigError::invalid(f, &format!("coupling.exchange.{i}.{what}"), who, &allowed));
                }
            }
            // A participant may get its own data back as the coupler's acceleration combined
            // them (the flow solver's Robin reference traction): unmapped.
            if e.from == e.to && e.mapping != crate::mapping::MappingMethod::NearestNeighbor {
                return Err(ConfigError::invalid(
                    f,
                    &format!("coupling.exchange.{i}.mapping"),
                    "nearest-projection",
                    "nearest-neighbor (the identity) when 'from' and 'to' are the same participant",
                ));
            }
        }
        let exchanged: Vec<&str> = c.exchange.iter().map(|e| e.data.as_str()).collect();
        for (i, crit) in c.convergence.iter().enumerate() {
            crit.validate().map_err(|e| invalid_setting(f, &format!("coupling.convergence.{i}"), e))?;
            if !exchanged.contains(&crit.data.as_str()) {
                return Err(ConfigError::invalid(
                    f,
                    &format!("coupling.convergence.{i}.data"),
                    &crit.data,
                    &format!("an exchanged field: {}", exchanged.join(", ")),
                ));
            }
        }
        c.acceleration.validate().map_err(|e| invalid_setting(f, "coupling.acceleration", e))?;
        if n == 2 && c.scheme.is_implicit() {
            self.validate_accelerated_names()?;
        }
        if n == 2 && c.scheme.is_implicit() && c.convergence.is_empty() {
            return Err(ConfigError::invalid(
                f,
                "coupling.convergence",
                "[]",
                "at least one criterion for an implicit scheme",
            ));
        }
        // In a serial scheme the first participant starts each window from the second one's
        // last values, so in iteration 1 its output equals what it sent before: a criterion on
        // its data alone would pass at once with the window unconverged.
        if n == 2 && c.scheme.is_serial() && c.scheme.is_implicit() {
            let first_only =
                |data: &str| c.exchange.iter().filter(|e| e.data == data).all(|e| Some(&e.from) == c.first.as_ref());
            if c.convergence.iter().all(|crit| first_only(&crit.data)) {
                let data: Vec<&str> = c.convergence.iter().map(|crit| crit.data.as_str()).collect();
                return Err(ConfigError::invalid(
                    f,
                    "coupling.convergence",
                    format!("[{}]", data.join(", ")),
                    "at least one criterion on data that the second participant writes (serial schemes: the first participant's data alone look converged in iteration 1)",
                ));
            }
        }
        Ok(())
    }
}
