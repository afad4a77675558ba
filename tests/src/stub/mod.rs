//! The stub participant (program `stub`): stands in for either side of a coupling.
//!
//! ```toml
//! [participants.core]
//! program = "stub"
//! # kind = "line" (Edges), "points" (no elements) or "box-face" (3D, Quads); name defaults to "stub-nodes"
//! mesh = { kind = "line", name = "core-top", start = [0.0, 0.02], end = [0.2, 0.02], vertices = 101 }
//! read = [{ name = "pressure" }]
//! write = [{ name = "displacement", components = 2 }]
//! # displacement = -compliance * pressure * outward normal (m/Pa; h / M_oed for the foam core);
//! # reading { name = "force", components = 2 }: compliance * force / tributary length
//! model = { kind = "spring-bed", compliance = 4e-9 }
//! # faults = { error_at_window = 3 }   # or exit_at_window (+ exit_code), nan_at_window, short_write_at_window,
//! #                                       hang_at_window, abort_at_window
//! ```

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
