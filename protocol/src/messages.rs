//! The messages exchanged between the coupler and a participant.
//!
//! Every message is one control part (small, encoded by [`crate::codec`]) and optionally field
//! values, which travel as raw `f64` slices behind it, never serialized.

use serde::{Deserialize, Serialize};

use crate::participant::{Announced, Field, FieldSet, InterfaceSpec, Metrics, Sample, TimeWindow};

/// Name and value count of one field whose values follow the control part: its samples
/// before the window end (at `times`, relative to the window), then its window-end values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FieldHeader {
    pub name: String,
    /// Values per sample.
    pub len: u32,
    /// Relative times of the samples before the window end, rising in 0 ..= 1 (below 1).
    pub times: Vec<f64>,
    /// Interpolation degree in time for the reader (0 ..= 3).
    pub degree: u8,
}

/// The headers of `set` and its value slices in message order (per field: earlier samples, then
/// the window-end values).
pub fn pack(set: &FieldSet) -> (Vec<FieldHeader>, Vec<&[f64]>) {
    let headers = set
        .fields
        .iter()
        .map(|f| FieldHeader {
            name: f.name.clone(),
            len: f.values.len() as u32,
            times: f.earlier.iter().map(|s| s.time).collect(),
            degree: f.degree,
        })
        .collect();
    let slices = set
        .fields
        .iter()
        .flat_map(|f| f.earlier.iter().map(|s| s.values.as_slice()).chain(std::iter::once(f.values.as_slice())))
        .collect();
    (headers, slices)
}

/// The field `header` announces, taken from `values` at `*at` (advanced past it). The error says
/// what is wrong, for the caller to wrap.
pub fn unpack_field(header: &FieldHeader, values: &[f64], at: &mut usize) -> Result<Field, String> {
    let len = header.len as usize;
    let total = len * (header.times.len() + 1);
    let chunk = values.get(*at..*at + total).ok_or_else(|| format!("message ends inside field '{}'", header.name))?;
    let mut times = header.times.clone();
    times.push(1.0);
    crate::waveform::check_times(&times).map_err(|e| format!("field '{}': {e}", header.name))?;
    if header.degree > crate::waveform::MAX_DEGREE {
        return Err(format!(
            "field '{}': waveform degree {} above {}",
            header.name,
            header.degree,
            crate::waveform::MAX_DEGREE
        ));
    }
    *at += total;
    let mut samples = chunk.chunks_exact(len.max(1));
    let earlier = header
        .times
        .iter()
        .map(|&time| Sample { time, values: samples.next().map(<[f64]>::to_vec).unwrap_or_default() })
        .collect();
    let end = if len == 0 { Vec::new() } else { chunk[total - len..].to_vec() };
    Ok(Field { name: header.name.clone(), values: end, earlier, degree: header.degree })
}

/// Coupler -> participant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Command {
    /// The handshake was accepted.
    Welcome,
    /// The handshake was refused (version, run, interface); the participant exits.
    Reject { reason: String },
    /// The partners' announced properties on this participant's meshes, the fields that follow
    /// (after the handshake, before the first window); answered by `PartnerTaken`.
    Partner { fields: Vec<FieldHeader> },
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
    Hello {
        version: u32,
        run_id: String,
        name: String,
        interface: InterfaceSpec,
        announced: Vec<Announced>,
    },
    PartnerTaken,
    InitialData {
        fields: Vec<FieldHeader>,
    },
    Advanced {
        fields: Vec<FieldHeader>,
        compute_seconds: f64,
    },
    Accepted {
        metrics: Metrics,
    },
    Finished {
        metrics: Metrics,
    },
    /// The snapshot is on disk: its size and the time it took (encode + write), s.
    SnapshotWritten {
        bytes: u64,
        seconds: f64,
    },
    SnapshotRead,
    Failed {
        kind: FailureKind,
        message: String,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_with_samples_survive_pack_and_unpack() {
        let set = FieldSet::new().with("plain", vec![1.0, 2.0]).with_substeps(
            "stepped",
            vec![Sample { time: 0.25, values: vec![3.0] }, Sample { time: 0.5, values: vec![4.0] }],
            vec![5.0],
        );
        let (headers, slices) = pack(&set);
        assert_eq!(headers[1].times, vec![0.25, 0.5]);
        let values: Vec<f64> = slices.concat();
        assert_eq!(values, vec![1.0, 2.0, 3.0, 4.0, 5.0]);
        let mut at = 0;
        let back: Vec<Field> = headers.iter().map(|h| unpack_field(h, &values, &mut at).expect("unpack")).collect();
        assert_eq!(at, values.len());
        assert_eq!(back, set.fields);
    }

    #[test]
    fn samples_out_of_order_or_short_are_rejected() {
        let header = FieldHeader { name: "x".into(), len: 1, times: vec![0.5, 0.25], degree: 1 };
        assert!(unpack_field(&header, &[1.0, 2.0, 3.0], &mut 0).unwrap_err().contains("rise strictly"));
        let header = FieldHeader { name: "x".into(), len: 2, times: vec![0.5], degree: 1 };
        assert!(unpack_field(&header, &[1.0, 2.0, 3.0], &mut 0).unwrap_err().contains("ends inside field 'x'"));
        let header = FieldHeader { name: "x".into(), len: 1, times: vec![], degree: 4 };
        assert!(unpack_field(&header, &[1.0], &mut 0).unwrap_err().contains("degree 4"));
    }
}
