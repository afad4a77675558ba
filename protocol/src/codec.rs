//! Frame layout of one message, and the only place that knows bincode.
//!
//! ```text
//! [0..4)   magic b"RTMC"
//! [4..8)   protocol version, u32 little endian
//! [8..16)  run tag (hash of the run id), u64 little endian
//! [16..20) control length in bytes, u32 little endian
//! [20..24) number of f64 values, u32 little endian
//! [24..)   control part (bincode), zero-padded to a multiple of 8
//! [..]     f64 values, native byte order (both ends are on the same machine)
//! ```
//! Decoding never panics: every length is checked against the frame.

use serde::{de::DeserializeOwned, Serialize};

use crate::PROTOCOL_VERSION;

const MAGIC: &[u8; 4] = b"RTMC";
const HEADER_LEN: usize = 24;
/// Control parts are small (meshes are the largest); bound what a decoder will allocate.
const MAX_CONTROL_BYTES: usize = 256 << 20;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DecodeError {
    #[error("frame of {0} bytes is shorter than its header")]
    Short(usize),
    #[error("not an rtm-cosim frame (bad magic)")]
    BadMagic,
    #[error("protocol version {got}, this program speaks {expected}: coupler and participants must be built from one version of rtm-cosim")]
    Version { got: u32, expected: u32 },
    #[error("message belongs to another run (tag {got:#x}, expected {expected:#x})")]
    WrongRun { got: u64, expected: u64 },
    #[error("frame lengths inconsistent: control {control} B + {values} values in {frame} B")]
    Lengths { control: usize, values: usize, frame: usize },
    #[error("control part does not decode: {0}")]
    Control(String),
}

/// A stable tag for a run id (FNV-1a), carried by every frame.
pub fn run_tag(run_id: &str) -> u64 {
    run_id.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3))
}

fn bincode_config() -> impl bincode::config::Config {
    bincode::config::standard().with_limit::<MAX_CONTROL_BYTES>()
}

fn padded(n: usize) -> usize {
    n.div_ceil(8) * 8
}

/// Encodes a control message and its field values into `frame` (cleared first).
pub fn encode<M: Serialize>(run_tag: u64, message: &M, values: &[&[f64]], frame: &mut Vec<u8>) {
    let control = bincode::serde::encode_to_vec(message, bincode_config())
        .expect("encoding an in-memory message into a Vec cannot fail");
    let count: usize = values.iter().map(|v| v.len()).sum();
    frame.clear();
    frame.extend_from_slice(MAGIC);
    frame.extend_from_slice(&PROTOCOL_VERSION.to_le_bytes());
    frame.extend_from_slice(&run_tag.to_le_bytes());
    frame.extend_from_slice(&(control.len() as u32).to_le_bytes());
    frame.extend_from_slice(&(count as u32).to_le_bytes());
    frame.extend_from_slice(&control);
    frame.resize(HEADER_LEN + padded(control.len()), 0);
    for v in values {
        frame.extend_from_slice(bytemuck::cast_slice(v));
    }
}

fn u32_at(frame: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([frame[at], frame[at + 1], frame[at + 2], frame[at + 3]])
}

/// Decodes a frame; `values` receives the field values (cleared first).
pub fn decode<M: DeserializeOwned>(expected_run: u64, frame: &[u8], values: &mut Vec<f64>) -> Result<M, DecodeError> {
    if frame.len() < HEADER_LEN {
        return Err(DecodeError::Short(frame.len()));
    }
    if &frame[0..4] != MAGIC {
        return Err(DecodeError::BadMagic);
    }
    let version = u32_at(frame, 4);
    if version != PROTOCOL_VERSION {
        return Err(DecodeError::Version { got: version, expected: PROTOCOL_VERSION });
    }
    let mut tag = [0u8; 8];
    tag.copy_from_slice(&frame[8..16]);
    let tag = u64::from_le_bytes(tag);
    if tag != expected_run {
        return Err(DecodeError::WrongRun { got: tag, expected: expected_run });
    }
    let control = u32_at(frame, 16) as usize;
    let count = u32_at(frame, 20) as usize;
    let data_start = HEADER_LEN + padded(control);
    let expected_len = count.checked_mul(8).and_then(|b| b.checked_add(data_start));
    if expected_len != Some(frame.len()) {
        return Err(DecodeError::Lengths { control, values: count, frame: frame.len() });
    }
    let (message, _) = bincode::serde::decode_from_slice(&frame[HEADER_LEN..HEADER_LEN + control], bincode_config())
        .map_err(|e| DecodeError::Control(e.to_string()))?;
    values.clear();
    let data = &frame[data_start..];
    match bytemuck::try_cast_slice::<u8, f64>(data) {
        Ok(aligned) => values.extend_from_slice(aligned),
        // shared memory is 8-aligned in practice; stay correct if it is not
        Err(_) => values.extend(data.chunks_exact(8).map(|c| f64::from_ne_bytes(c.try_into().unwrap_or([0; 8])))),
    }
    Ok(message)
}

/// Start of every state snapshot (participants' and the coupler's checkpoint files).
const SNAPSHOT_MAGIC: &[u8; 4] = b"RTMS";
/// Bumped when the snapshot envelope changes.
pub const SNAPSHOT_FORMAT: u32 = 1;
/// Envelope: magic, format, kind length, payload length, checksum.
const SNAPSHOT_HEADER_LEN: usize = 4 + 4 + 4 + 8 + 8;
/// Snapshots hold whole solver states; a checksum vouches for the lengths inside, this bounds
/// what a decoder allocates for a blob that passed it anyway.
const MAX_SNAPSHOT_BYTES: usize = 1 << 34;

/// Why a snapshot blob cannot be used. Never a panic: every length is checked.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SnapshotError {
    #[error("not an rtm-cosim snapshot (bad magic or shorter than its header, {0} bytes)")]
    NotASnapshot(usize),
    #[error("snapshot format {got}, this program reads format {expected}")]
    Format { got: u32, expected: u32 },
    #[error("snapshot of '{got}', expected one of '{expected}'")]
    Kind { got: String, expected: String },
    #[error("snapshot is truncated or has trailing bytes: header says {expected} bytes, file has {got}")]
    Length { expected: u64, got: u64 },
    #[error("snapshot is corrupted: checksum {got:#018x}, expected {expected:#018x}")]
    Checksum { got: u64, expected: u64 },
    #[error("snapshot content does not decode: {0}")]
    Content(String),
}

/// What the envelope of a valid snapshot says.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SnapshotInfo {
    /// Who wrote it and the layout of its content, e.g. "tube-fluid/1".
    pub kind: String,
    pub payload_bytes: usize,
}

fn checksum(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ *b as u64).wrapping_mul(0x0100_0000_01b3))
}

fn snapshot_config() -> impl bincode::config::Config {
    bincode::config::standard().with_limit::<MAX_SNAPSHOT_BYTES>()
}

/// Encodes a state as a snapshot of `kind` (who wrote it and its layout version, e.g.
/// "flow-solver/1"): envelope with format, kind, length and checksum, then the state.
pub fn encode_snapshot<T: Serialize>(kind: &str, state: &T) -> Vec<u8> {
    let payload = bincode::serde::encode_to_vec(state, snapshot_config())
        .expect("encoding an in-memory state into a Vec cannot fail");
    let mut out = Vec::with_capacity(SNAPSHOT_HEADER_LEN + kind.len() + payload.len());
    out.extend_from_slice(SNAPSHOT_MAGIC);
    out.extend_from_slice(&SNAPSHOT_FORMAT.to_le_bytes());
    out.extend_from_slice(&(kind.len() as u32).to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&checksum(&payload).to_le_bytes());
    out.extend_from_slice(kind.as_bytes());
    out.extend_from_slice(&payload);
    out
}

fn u64_at(bytes: &[u8], at: usize) -> u64 {
    let mut b = [0u8; 8];
    b.copy_from_slice(&bytes[at..at + 8]);
    u64::from_le_bytes(b)
}

/// Checks a snapshot's envelope (magic, format, length, checksum) without decoding its content;
/// returns its kind and the payload.
pub fn verify_snapshot(bytes: &[u8]) -> Result<(SnapshotInfo, &[u8]), SnapshotError> {
    if bytes.len() < SNAPSHOT_HEADER_LEN || &bytes[0..4] != SNAPSHOT_MAGIC {
        return Err(SnapshotError::NotASnapshot(bytes.len()));
    }
    let format = u32_at(bytes, 4);
    if format != SNAPSHOT_FORMAT {
        return Err(SnapshotError::Format { got: format, expected: SNAPSHOT_FORMAT });
    }
    let kind_len = u32_at(bytes, 8) as u64;
    let payload_len = u64_at(bytes, 12);
    let expected = (SNAPSHOT_HEADER_LEN as u64).saturating_add(kind_len).saturating_add(payload_len);
    if expected != bytes.len() as u64 {
        return Err(SnapshotError::Length { expected, got: bytes.len() as u64 });
    }
    let kind_end = SNAPSHOT_HEADER_LEN + kind_len as usize;
    let payload = &bytes[kind_end..];
    let (got, stored) = (checksum(payload), u64_at(bytes, 20));
    if got != stored {
        return Err(SnapshotError::Checksum { got, expected: stored });
    }
    let kind = String::from_utf8_lossy(&bytes[SNAPSHOT_HEADER_LEN..kind_end]).into_owned();
    Ok((SnapshotInfo { kind, payload_bytes: payload.len() }, payload))
}

/// Decodes a snapshot written by [`encode_snapshot`] with the same `kind`.
pub fn decode_snapshot<T: DeserializeOwned>(kind: &str, bytes: &[u8]) -> Result<T, SnapshotError> {
    let (info, payload) = verify_snapshot(bytes)?;
    if info.kind != kind {
        return Err(SnapshotError::Kind { got: info.kind, expected: kind.to_string() });
    }
    let (state, used) = bincode::serde::decode_from_slice(payload, snapshot_config())
        .map_err(|e| SnapshotError::Content(e.to_string()))?;
    if used != payload.len() {
        return Err(SnapshotError::Content(format!("{} bytes left over after the state", payload.len() - used)));
    }
    Ok(state)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::{Command, FieldHeader};

    #[test]
    fn round_trip_keeps_message_and_values() {
        let msg = Command::Advance {
            window: crate::TimeWindow { index: 3, start: 0.03, size: 0.01, iteration: 2 },
            save_checkpoint: false,
            restore_checkpoint: true,
            fields: vec![FieldHeader { name: "force".into(), len: 3, times: vec![0.5], degree: 1 }],
        };
        let mut frame = Vec::new();
        encode(run_tag("r"), &msg, &[&[1.0, -2.5], &[f64::MAX]], &mut frame);
        let mut values = Vec::new();
        let back: Command = decode(run_tag("r"), &frame, &mut values).unwrap();
        assert_eq!(back, msg);
        assert_eq!(values, vec![1.0, -2.5, f64::MAX]);
    }

    #[test]
    fn rejects_other_run_version_and_truncation() {
        let mut frame = Vec::new();
        encode(run_tag("a"), &Command::Welcome, &[&[1.0]], &mut frame);
        let mut v = Vec::new();
        assert!(matches!(decode::<Command>(run_tag("b"), &frame, &mut v), Err(DecodeError::WrongRun { .. })));
        for cut in 0..frame.len() {
            assert!(decode::<Command>(run_tag("a"), &frame[..cut], &mut v).is_err());
        }
        let mut wrong_version = frame.clone();
        wrong_version[4] ^= 0xff;
        assert!(matches!(decode::<Command>(run_tag("a"), &wrong_version, &mut v), Err(DecodeError::Version { .. })));
    }

    #[test]
    fn snapshot_round_trip_is_exact_and_damage_is_an_error() {
        let state = (vec![0.1_f64, -3.5e-300, f64::MAX], 7u64, Some("x".to_string()));
        let blob = encode_snapshot("test/1", &state);
        let back: (Vec<f64>, u64, Option<String>) = decode_snapshot("test/1", &blob).expect("round trip");
        assert_eq!(
            back.0.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            state.0.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
        assert_eq!((back.1, back.2), (state.1, state.2.clone()));
        assert!(matches!(
            decode_snapshot::<(Vec<f64>, u64, Option<String>)>("other/1", &blob),
            Err(SnapshotError::Kind { .. })
        ));
        for cut in 0..blob.len() {
            assert!(decode_snapshot::<(Vec<f64>, u64, Option<String>)>("test/1", &blob[..cut]).is_err());
        }
        // every single-byte change is caught: by the envelope or by the checksum
        for at in 0..blob.len() {
            let mut bad = blob.clone();
            bad[at] ^= 0x5a;
            assert!(decode_snapshot::<(Vec<f64>, u64, Option<String>)>("test/1", &bad).is_err(), "byte {at}");
        }
    }

    /// A valid envelope around arbitrary bytes (so the content decoder itself is exercised).
    fn envelope(kind: &str, payload: &[u8]) -> Vec<u8> {
        let mut out = Vec::new();
        out.extend_from_slice(SNAPSHOT_MAGIC);
        out.extend_from_slice(&SNAPSHOT_FORMAT.to_le_bytes());
        out.extend_from_slice(&(kind.len() as u32).to_le_bytes());
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        out.extend_from_slice(&checksum(payload).to_le_bytes());
        out.extend_from_slice(kind.as_bytes());
        out.extend_from_slice(payload);
        out
    }

    proptest::proptest! {
        #![proptest_config(proptest::test_runner::Config {
            cases: 2000,
            failure_persistence: None,
            rng_seed: proptest::test_runner::RngSeed::Fixed(0x5eed_5a7e),
            ..proptest::test_runner::Config::default()
        })]

        /// Arbitrary content in a checksummed envelope: a clean error or a value, never a panic
        /// or a huge allocation (lengths inside are bounded by the codec's limit and the input).
        #[test]
        fn arbitrary_snapshot_content_never_panics(payload in proptest::collection::vec(proptest::prelude::any::<u8>(), 0..300)) {
            let blob = envelope("k/1", &payload);
            let _ = decode_snapshot::<(Vec<f64>, Option<String>, Vec<(f64, String)>)>("k/1", &blob);
            let _ = decode_snapshot::<std::collections::VecDeque<Vec<f64>>>("k/1", &blob);
            let _ = verify_snapshot(&payload);
        }
    }
}
