//! The stub participant (program `stub`): stands in for either side of a coupling.

pub mod config;
pub mod expression;
pub mod faults;
pub mod mesh;
pub mod model;
pub mod participant;
pub mod replay;

pub use config::{FaultSpec, FieldDecl, MeshSpec, ModelSpec, StubConfig};
pub use participant::StubParticipant;
pub use replay::replay_header;
