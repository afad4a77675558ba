//! The contract between the coupler and its participants.
//!
//! Solvers implement [`Participant`]; [`serve`] runs the message loop over the iceoryx2
//! transport on the participant side, and [`connection::ParticipantLink`] is the coupler's end.
//! Nothing outside this crate imports iceoryx2.

pub mod cli;
pub mod config;
pub mod mesh;
pub mod participant;
pub mod waveform;

pub use mesh::{Elements, InterfaceMesh};
pub use participant::{
    Announced, Field, FieldSet, FieldSpec, InterfaceSpec, Metrics, Participant, ParticipantError, Sample, TimeWindow,
};

/// Bumped whenever a message layout or the handshake changes; checked at the handshake.
/// 4: the Hello carries the participant's announced properties, `Command::Partner` hands over
/// the partners' (issue 14).
pub const PROTOCOL_VERSION: u32 = 4;
pub mod serve;
pub use serve::{participant_main, run_participant, serve, ServeError};
pub mod codec;
pub mod connection;
pub mod messages;
pub mod rendezvous;
pub mod transport;
