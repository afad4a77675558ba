//! Property tests of the frame codec: valid frames of every message round-trip bit for bit;
//! random bytes and mutated frames (flipped, truncated, extended, lengths rewritten) end in a
//! clean `DecodeError` or a message, never a panic. Fixed seed and case count.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use protocol::codec::{decode, encode, run_tag};
use protocol::messages::{Command, FailureKind, FieldHeader, Reply};
use protocol::{Announced, Elements, FieldSpec, InterfaceMesh, InterfaceSpec, TimeWindow};

fn config(cases: u32) -> Config {
    Config { cases, failure_persistence: None, rng_seed: RngSeed::Fixed(0x5eed_c0de), ..Config::default() }
}

fn text() -> impl Strategy<Value = String> {
    "\\PC{0,12}"
}

fn window() -> impl Strategy<Value = TimeWindow> {
    (any::<u64>(), any::<f64>(), any::<f64>(), any::<u32>()).prop_map(|(index, start, size, iteration)| TimeWindow {
        index,
        start,
        size,
        iteration,
    })
}

fn headers() -> impl Strategy<Value = Vec<FieldHeader>> {
    prop::collection::vec(
        (text(), any::<u32>()).prop_map(|(name, len)| FieldHeader { name, len, times: Vec::new(), degree: 0 }),
        0..4,
    )
}

fn metrics() -> impl Strategy<Value = Vec<(String, f64)>> {
    prop::collection::vec((text(), any::<f64>()), 0..4)
}

fn command() -> impl Strategy<Value = Command> {
    prop_oneof![
        Just(Command::Welcome),
        text().prop_map(|reason| Command::Reject { reason }),
        Just(Command::InitialData),
        headers().prop_map(|fields| Command::Partner { fields }),
        (window(), any::<bool>(), any::<bool>(), headers()).prop_map(
            |(window, save_checkpoint, restore_checkpoint, fields)| {
                Command::Advance { window, save_checkpoint, restore_checkpoint, fields }
            }
        ),
        window().prop_map(|window| Command::Accept { window }),
        text().prop_map(|reason| Command::Finish { reason }),
        text().prop_map(|path| Command::WriteSnapshot { path }),
        text().prop_map(|path| Command::ReadSnapshot { path }),
    ]
}

fn elements() -> impl Strategy<Value = Elements> {
    prop_oneof![
        Just(Elements::None),
        prop::collection::vec(any::<[u32; 2]>(), 0..5).prop_map(Elements::Edges),
        prop::collection::vec(any::<[u32; 3]>(), 0..5).prop_map(Elements::Triangles),
        prop::collection::vec(any::<[u32; 4]>(), 0..5).prop_map(Elements::Quads),
    ]
}

fn field_spec() -> impl Strategy<Value = FieldSpec> {
    (text(), text(), any::<u8>()).prop_map(|(name, mesh, components)| FieldSpec { name, mesh, components })
}

fn interface() -> impl Strategy<Value = InterfaceSpec> {
    let mesh = (text(), any::<u8>(), prop::collection::vec(any::<f64>(), 0..12), elements())
        .prop_map(|(name, dim, coords, elements)| InterfaceMesh { name, dim, coords, elements });
    (
        prop::collection::vec(mesh, 0..3),
        prop::collection::vec(field_spec(), 0..3),
        prop::collection::vec(field_spec(), 0..3),
    )
        .prop_map(|(meshes, reads, writes)| InterfaceSpec { meshes, reads, writes })
}

fn reply() -> impl Strategy<Value = Reply> {
    let kind = prop_oneof![Just(FailureKind::BadInput), Just(FailureKind::Failed), Just(FailureKind::Protocol)];
    prop_oneof![
        (any::<u32>(), text(), text(), interface(), text(), prop::collection::vec(any::<f64>(), 0..4)).prop_map(
            |(version, run_id, name, interface, property, values)| Reply::Hello {
                version,
                run_id,
                name,
                announced: vec![Announced { name: property, mesh: "m".into(), values }],
                interface
            }
        ),
        Just(Reply::PartnerTaken),
        headers().prop_map(|fields| Reply::InitialData { fields }),
        (headers(), any::<f64>()).prop_map(|(fields, compute_seconds)| Reply::Advanced { fields, compute_seconds }),
        metrics().prop_map(|metrics| Reply::Accepted { metrics }),
        metrics().prop_map(|metrics| Reply::Finished { metrics }),
        (kind, text()).prop_map(|(kind, message)| Reply::Failed { kind, message }),
        (any::<u64>(), any::<f64>()).prop_map(|(bytes, seconds)| Reply::SnapshotWritten { bytes, seconds }),
        Just(Reply::SnapshotRead),
    ]
}

fn values() -> impl Strategy<Value = Vec<Vec<f64>>> {
    prop::collection::vec(prop::collection::vec(any::<f64>(), 0..20), 0..4)
}

fn frame_of<M: serde::Serialize>(tag: u64, message: &M, values: &[Vec<f64>]) -> Vec<u8> {
    let slices: Vec<&[f64]> = values.iter().map(Vec::as_slice).collect();
    let mut frame = Vec::new();
    encode(tag, message, &slices, &mut frame);
    frame
}

/// A change to a valid frame, applied at positions taken modulo its length.
#[derive(Debug, Clone)]
enum Mutation {
    Flip {
        at: usize,
        mask: u8,
    },
    Truncate {
        at: usize,
    },
    Extend {
        bytes: Vec<u8>,
    },
    /// Overwrites one of the header's two u32 lengths (control bytes, value count).
    Length {
        count_field: bool,
        value: u32,
    },
    Delete {
        at: usize,
    },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), 1u8..=255).prop_map(|(at, mask)| Mutation::Flip { at, mask }),
        any::<usize>().prop_map(|at| Mutation::Truncate { at }),
        prop::collection::vec(any::<u8>(), 1..16).prop_map(|bytes| Mutation::Extend { bytes }),
        (any::<bool>(), any::<u32>()).prop_map(|(count_field, value)| Mutation::Length { count_field, value }),
        any::<usize>().prop_map(|at| Mutation::Delete { at }),
    ]
}

fn mutate(frame: &mut Vec<u8>, m: &Mutation) {
    let len = frame.len().max(1);
    match m {
        Mutation::Flip { at, mask } => {
            if let Some(b) = frame.get_mut(at % len) {
                *b ^= mask;
            }
        }
        Mutation::Truncate { at } => frame.truncate(at % len),
        Mutation::Extend { bytes } => frame.extend_from_slice(bytes),
        Mutation::Length { count_field, value } => {
            let at = if *count_field { 20 } else { 16 };
            if frame.len() >= at + 4 {
                frame[at..at + 4].copy_from_slice(&value.to_le_bytes());
            }
        }
        Mutation::Delete { at } => {
            if !frame.is_empty() {
                frame.remove(at % len);
            }
        }
    }
}

fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

proptest! {
    #![proptest_config(config(10_000))]

    /// Re-encoding the decoded message gives the same bytes (NaN-safe, unlike `==` on floats).
    #[test]
    fn valid_commands_round_trip(tag in any::<u64>(), message in command(), values in values()) {
        let frame = frame_of(tag, &message, &values);
        let mut back_values = Vec::new();
        let back: Command = decode(tag, &frame, &mut back_values).expect("a valid frame decodes");
        let flat: Vec<f64> = values.concat();
        prop_assert!(same_bits(&back_values, &flat));
        prop_assert_eq!(frame_of(tag, &back, &[back_values]), frame);
    }

    #[test]
    fn valid_replies_round_trip(tag in any::<u64>(), message in reply(), values in values()) {
        let frame = frame_of(tag, &message, &values);
        let mut back_values = Vec::new();
        let back: Reply = decode(tag, &frame, &mut back_values).expect("a valid frame decodes");
        prop_assert!(same_bits(&back_values, &values.concat()));
        prop_assert_eq!(frame_of(tag, &back, &[back_values]), frame);
    }

    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..600)) {
        let mut values = Vec::new();
        let tag = run_tag("fuzz");
        let _ = decode::<Command>(tag, &bytes, &mut values);
        let _ = decode::<Reply>(tag, &bytes, &mut values);
        // behind a valid header, so that the random part reaches the control decoder
        let mut framed = frame_of(tag, &Command::Welcome, &[]);
        framed.truncate(16);
        let control = bytes.len() as u32;
        framed.extend_from_slice(&control.to_le_bytes());
        framed.extend_from_slice(&0u32.to_le_bytes());
        framed.extend_from_slice(&bytes);
        framed.resize(24 + bytes.len().div_ceil(8) * 8, 0);
        let _ = decode::<Command>(tag, &framed, &mut values);
        let _ = decode::<Reply>(tag, &framed, &mut values);
    }

    /// A mutated frame decodes to an error or to some message; a decoded one is consistent:
    /// its own frame decodes to it again.
    #[test]
    fn mutated_frames_never_panic(
        command in command(),
        reply in reply(),
        values in values(),
        mutations in prop::collection::vec(mutation(), 1..4),
    ) {
        let tag = run_tag("fuzz");
        let mut out = Vec::new();
        let mut frame = frame_of(tag, &command, &values);
        for m in &mutations {
            mutate(&mut frame, m);
        }
        if let Ok(back) = decode::<Command>(tag, &frame, &mut out) {
            let again = frame_of(tag, &back, &[out.clone()]);
            let mut out2 = Vec::new();
            let back2: Command = decode(tag, &again, &mut out2).expect("re-encoded frame decodes");
            prop_assert_eq!(frame_of(tag, &back2, &[out2]), again);
        }
        let mut frame = frame_of(tag, &reply, &values);
        for m in &mutations {
            mutate(&mut frame, m);
        }
        let _ = decode::<Reply>(tag, &frame, &mut out);
        let _ = decode::<Command>(tag, &frame, &mut out);
    }
}
