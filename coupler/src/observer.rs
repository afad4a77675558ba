//! What watches a run: the records a scheme hands out as it goes, and the interface of those
//! who receive them (the run folder's logs, or nothing).

use protocol::{Metrics, TimeWindow};

use crate::acceleration::AccelerationStats;

/// How a window was accepted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WindowOutcome {
    /// Every convergence criterion was met, after at least `min_iterations` (implicit schemes).
    Converged,
    /// Not converged at `max_iterations`, accepted as `on_max_iterations = "accept"` asks.
    AcceptedAtMaxIterations,
    /// One pass and nothing to converge: an explicit scheme, or a single participant.
    Explicit,
}

impl WindowOutcome {
    /// Whether the window's values are what the scheme asked for (iterations.csv's `converged`).
    pub fn converged(self) -> bool {
        self != WindowOutcome::AcceptedAtMaxIterations
    }
}

/// What a finished window leaves for the logs.
#[derive(Debug, Clone)]
pub struct WindowRecord {
    pub window: TimeWindow,
    pub iterations: u32,
    pub total_iterations: u64,
    pub outcome: WindowOutcome,
    pub stats: AccelerationStats,
    /// The participants' series values, merged.
    pub metrics: Metrics,
}

/// Receives the scheme's log lines as they happen (the run folder, or nothing).
pub trait Recorder {
    /// Names of the convergence measures, once, before the first window.
    fn start(&mut self, measures: &[String]) -> std::io::Result<()>;
    fn iteration(&mut self, window: u64, iteration: u32, values: &[f64]) -> std::io::Result<()>;
    fn window(&mut self, record: &WindowRecord) -> std::io::Result<()>;
    /// How far the logs are written (bytes and rows of each), for checkpoints.
    fn log_position(&mut self) -> std::io::Result<LogPosition> {
        Ok(Default::default())
    }
}

/// How much of one log is written: bytes, and data rows (header excluded).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct LogFile {
    pub bytes: u64,
    pub rows: u64,
}

/// How far the logs are written at a checkpoint: a resumed run cuts them back to this.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LogPosition {
    /// series.csv, iterations.csv, convergence.csv.
    pub files: [LogFile; 3],
    /// The columns of series.csv (fixed by the first window).
    pub series_columns: Option<Vec<String>>,
}

/// A recorder that keeps nothing (benchmarks, tests).
pub struct NoRecorder;
impl Recorder for NoRecorder {
    fn start(&mut self, _: &[String]) -> std::io::Result<()> {
        Ok(())
    }
    fn iteration(&mut self, _: u64, _: u32, _: &[f64]) -> std::io::Result<()> {
        Ok(())
    }
    fn window(&mut self, _: &WindowRecord) -> std::io::Result<()> {
        Ok(())
    }
}
