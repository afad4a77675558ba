//! Running a scene with the flow solver alone (rigid or prescribed interface), driving the
//! participant through the same trait calls the coupler makes: one explicit window after the
//! other, `coupling.window` long, until `run.end_time`.

use std::io::Write;
use std::path::{Path, PathBuf};

use protocol::cli::ParticipantArgs;
use protocol::config::ConfigError;
use protocol::{FieldSet, Metrics, Participant, ParticipantError, TimeWindow};

use crate::participant::FlowParticipant;

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("at t = {time} s: {source}")]
    Participant { time: f64, source: ParticipantError },
    #[error("{path}: {reason}")]
    Io { path: PathBuf, reason: String },
}

impl RunError {
    /// 2 for bad input (scene values, a cell collapsing under the prescribed motion), else 1.
    pub fn exit_code(&self) -> u8 {
        match self {
            RunError::Config(_) | RunError::Participant { source: ParticipantError::BadInput(_), .. } => 2,
            _ => 1,
        }
    }
}

/// `run.end_time` and `coupling.window` of a scene, both required.
pub fn run_times(scene: &Path) -> Result<(f64, f64), ConfigError> {
    let table = protocol::config::read_table(scene)?;
    let number = |section: &str, key: &str| -> Result<Option<f64>, ConfigError> {
        match table.get(section).and_then(|s| s.get(key)) {
            None => Ok(None),
            Some(v) => match v.as_float().or_else(|| v.as_integer().map(|i| i as f64)) {
                Some(x) if x > 0.0 && x.is_finite() => Ok(Some(x)),
                _ => Err(ConfigError::invalid(scene, &format!("{section}.{key}"), v, "must be a number > 0 (s)")),
            },
        }
    };
    let required = |section: &str, key: &str| {
        number(section, key)?.ok_or_else(|| ConfigError::Schema {
            file: scene.to_path_buf(),
            key: format!("{section}.{key}"),
            reason: "missing (s)".into(),
        })
    };
    // required, as the coupler's scene requires them: both runners walk the same window grid
    Ok((required("run", "end_time")?, required("coupling", "window")?))
}

/// The arguments the coupler would pass, for running in-process (optional flags left unset).
pub fn participant_args(scene: &Path, name: &str, out: &Path) -> ParticipantArgs {
    use clap::Parser;
    #[derive(Parser)]
    struct Wrapper {
        #[command(flatten)]
        args: ParticipantArgs,
    }
    let line = [
        "flow-solver",
        "--scene",
        &scene.display().to_string(),
        "--name",
        name,
        "--run-id",
        "standalone",
        "--out",
        &out.display().to_string(),
    ]
    .map(String::from);
    Wrapper::parse_from(line).args
}

/// Runs the scene; writes `OUT/series.csv` (one row per window, flushed as it goes) and the VTU
/// files, and returns the summary values. On an error the outputs so far are kept.
pub fn run_scene(scene: &Path, name: &str, out: &Path) -> Result<Metrics, RunError> {
    let (end_time, window) = run_times(scene)?;
    let args = participant_args(scene, name, out);
    let mut participant = FlowParticipant::from_args(&args)?;
    std::fs::create_dir_all(out).map_err(|e| RunError::Io { path: out.into(), reason: e.to_string() })?;
    let csv_path = out.join("series.csv");
    let io = |e: std::io::Error| RunError::Io { path: csv_path.clone(), reason: e.to_string() };
    let mut csv = std::io::BufWriter::new(std::fs::File::create(&csv_path).map_err(io)?);
    let fail = |p: &mut FlowParticipant, time: f64, source: ParticipantError| {
        let _ = p.finish();
        RunError::Participant { time, source }
    };
    participant.initial_data().map_err(|e| RunError::Participant { time: 0.0, source: e })?;
    for w in TimeWindow::grid(end_time, window) {
        let (index, start) = (w.index, w.start);
        if let Err(e) = participant.advance(&w, &FieldSet::new()) {
            let _ = csv.flush();
            return Err(fail(&mut participant, start, e));
        }
        let row = match participant.accept_window(&w) {
            Ok(r) => r,
            Err(e) => return Err(fail(&mut participant, w.end(), e)),
        };
        if index == 0 {
            let header: Vec<&str> = std::iter::once("time_s").chain(row.iter().map(|(k, _)| k.as_str())).collect();
            writeln!(csv, "{}", header.join(",")).map_err(io)?;
        }
        let values: Vec<String> =
            std::iter::once(w.end()).chain(row.iter().map(|(_, v)| *v)).map(|v| format!("{v:e}")).collect();
        writeln!(csv, "{}", values.join(",")).map_err(io)?;
    }
    csv.flush().map_err(io)?;
    participant.finish().map_err(|e| RunError::Participant { time: end_time, source: e })
}
