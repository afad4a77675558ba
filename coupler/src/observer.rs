//! What watches a run: the events a scheme hands out as it goes, and the one interface of
//! everything that receives them (the run folder's logs, the checkpointer, the strength watch,
//! the progress bar, a test's collector).

use protocol::{Metrics, TimeWindow};

use crate::acceleration::AccelerationStats;
use crate::coupled_state::SchemeState;
use crate::peer::{Peer, PeerError};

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

/// Why a run stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason<'a> {
    /// Every window up to the end time was accepted.
    EndTime,
    /// A termination request (SIGINT 130, SIGTERM 143): the exit code it asks for.
    Terminated(i32),
    /// Something failed: the scheme's one-line diagnosis.
    Failed(&'a str),
}

/// What a run tells its observers, in this order: `Started`, then per window `WindowStarted`,
/// `Iterated` per measured iteration (implicit schemes), `Accepted`; `Finished` at the end.
#[derive(Debug, Clone, Copy)]
pub enum RunEvent<'a> {
    /// The run begins: the names of the convergence measures (the convergence log's columns),
    /// and whether it goes on from a checkpoint (its logs already have their headers).
    Started { measures: &'a [String], resumed: bool },
    /// A window's first iteration is about to start.
    WindowStarted(TimeWindow),
    /// One coupling iteration was measured: the measures' values, in `Started`'s order.
    Iterated { window: TimeWindow, measures: &'a [f64], converged: bool },
    /// A window was accepted, with its outcome in the record.
    Accepted(&'a WindowRecord),
    /// The run stopped; sent after a failure too (the error itself is the scheme's result).
    Finished(StopReason<'a>),
}

/// Why an observer could not do its part; the scheme stops the run with it.
#[derive(Debug, thiserror::Error)]
pub enum ObserverError {
    #[error("writing the run's logs: {0}")]
    Output(#[from] std::io::Error),
    /// `window` counts accepted windows (the checkpoint's number).
    #[error("checkpoint after window {window}: {reason}")]
    Checkpoint { window: u64, reason: String },
    /// A participant did not write its snapshot; `time` is the end of the last accepted window.
    #[error("checkpoint after window {window}: {source}")]
    Snapshot { window: u64, time: f64, source: PeerError },
}

/// Watches a run. Every observer sees every event; those it has no use for it ignores.
pub trait Observer {
    fn observe(&mut self, event: &RunEvent<'_>, run: &mut RunAccess<'_, '_, '_>) -> Result<(), ObserverError>;

    /// How far this observer's logs are written (bytes and rows of each), if it keeps the run's
    /// logs: a checkpoint records it, and a resumed run cuts the logs back to it.
    fn log_position(&mut self) -> std::io::Result<Option<LogPosition>> {
        Ok(None)
    }
}

/// What an observer may use of the run while it handles an event: the participants (their
/// snapshots), the coupled state after an accepted window, and the other observers' log
/// positions.
pub struct RunAccess<'a, 'o, 'q> {
    peers: &'a mut [Box<dyn Peer + 'q>],
    state: Option<&'a dyn Fn() -> SchemeState>,
    others: [&'a mut [&'o mut dyn Observer]; 2],
}

impl<'q> RunAccess<'_, '_, 'q> {
    pub fn peers(&mut self) -> &mut [Box<dyn Peer + 'q>] {
        self.peers
    }

    /// The coupled state after the window just accepted (`Accepted` events only; built on
    /// request, so that observers which do not save it cost nothing).
    pub fn state(&self) -> Option<SchemeState> {
        self.state.map(|state| state())
    }

    /// The log position of the other observer that keeps the run's logs (the run folder), or
    /// an empty one when none does.
    pub fn log_position(&mut self) -> std::io::Result<LogPosition> {
        for group in &mut self.others {
            for observer in group.iter_mut() {
                if let Some(position) = observer.log_position()? {
                    return Ok(position);
                }
            }
        }
        Ok(LogPosition::default())
    }
}

/// Tells every observer `event`, in order. `state` builds the coupled state (accepted windows).
pub fn notify(
    observers: &mut [&mut dyn Observer],
    event: &RunEvent<'_>,
    peers: &mut [Box<dyn Peer + '_>],
    state: Option<&dyn Fn() -> SchemeState>,
) -> Result<(), ObserverError> {
    for i in 0..observers.len() {
        let (before, rest) = observers.split_at_mut(i);
        let Some((me, after)) = rest.split_first_mut() else { break };
        let mut run = RunAccess { peers: &mut *peers, state, others: [before, after] };
        me.observe(event, &mut run)?;
    }
    Ok(())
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

/// An observer that calls `F` with every accepted window (progress displays, tests).
pub struct OnAccepted<F>(pub F);

impl<F: FnMut(&WindowRecord)> Observer for OnAccepted<F> {
    fn observe(&mut self, event: &RunEvent<'_>, _: &mut RunAccess<'_, '_, '_>) -> Result<(), ObserverError> {
        if let RunEvent::Accepted(record) = event {
            (self.0)(record);
        }
        Ok(())
    }
}

/// An observer that watches nothing (batch members, benchmarks).
pub struct NoObserver;

impl Observer for NoObserver {
    fn observe(&mut self, _: &RunEvent<'_>, _: &mut RunAccess<'_, '_, '_>) -> Result<(), ObserverError> {
        Ok(())
    }
}
