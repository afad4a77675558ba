//! The messages exchanged between the coupler and a participant.
//!
//! Every message is one control part (small, encoded by [`crate::codec`]) and optionally field
//! values, which travel as raw `f64` slices behind it, never serialized.

use serde::{Deserialize, Serialize};

use crate::participant::{InterfaceSpec, Metrics, TimeWindow};

/// Name and value count of one field whose values follow the control part.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FieldHeader {
    pub name: String,
    pub len: u32,
}

/// Coupler -> participant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Command {
    /// The handshake was accepted.
    Welcome,
    /// The handshake was refused (version, run, interface); the participant exits.
    Reject { reason: String },
    /// Send your initial data (if any).
    InitialData,
    /// Advance one window on the fields that follow; checkpoint flags save a round trip.
    Advance { window: TimeWindow, save_checkpoint: bool, restore_checkpoint: bool, fields: Vec<FieldHeader> },
    /// The window converged.
    Accept { window: TimeWindow },
    /// The run is over; `reason` is empty for a normal end.
    Finish { reason: String },
    /// Write a snapshot of the accepted state to the file `path` (whole: temporary name, then
    /// rename). Snapshots go through files: they are megabytes and end up on disk anyway.
    WriteSnapshot { path: String },
    /// Replace the state by the snapshot in the file `path` (resumed run, before its first window).
    ReadSnapshot { path: String },
}

/// Why a participant failed, as it reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum FailureKind {
    BadInput,
    Failed,
    Protocol,
}

/// Participant -> coupler.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Reply {
    Hello { version: u32, run_id: String, name: String, interface: InterfaceSpec },
    InitialData { fields: Vec<FieldHeader> },
    Advanced { fields: Vec<FieldHeader>, compute_seconds: f64 },
    Accepted { metrics: Metrics },
    Finished { metrics: Metrics },
    /// The snapshot is on disk: its size and the time it took (encode + write), s.
    SnapshotWritten { bytes: u64, seconds: f64 },
    SnapshotRead,
    Failed { kind: FailureKind, message: String },
}
