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
    #[error("protocol version {got}, this program speaks {expected}")]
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
            fields: vec![FieldHeader { name: "force".into(), len: 3 }],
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
}
