//! The elastic-tube benchmark (DESIGN.md section 6): fluid and solid participants.
//!
//! ```toml
//! [participants.fluid]
//! program = "tube-fluid"      # mesh "fluid-nodes": reads "cross-section", writes "pressure"
//! # every key is optional; the defaults are DESIGN.md 6 (preCICE's elastic-tube-1d)
//! # length = 10.0, cells = 100, inlet_velocity_mean = 10.0, inlet_velocity_amplitude = 3.0,
//! # inlet_velocity_frequency_hz = 5.0, newton_tolerance = 1e-10, max_newton_iterations = 100,
//! # time_step = 0.005 (default: none = one step per window), young_modulus = 10000.0,
//! # r0 = 0.5641895835477563, window_start_cross_section = "last-advance"
//!
//! [participants.solid]
//! program = "tube-solid"      # mesh "solid-nodes": reads "pressure", writes "cross-section" (initializes it)
//! # length = 10.0, cells = 100, young_modulus = 10000.0, r0 = 0.5641895835477563, p0 = 0.0
//! ```

pub mod config;
pub mod equations;
pub mod fluid;
pub mod linear;
pub mod mesh;
pub mod newton;
pub mod solid;

pub use config::{FluidConfig, SolidConfig, WindowStartCrossSection};
pub use fluid::{FlowState, TubeFluid, CROSS_SECTION, FLUID_MESH, PRESSURE};
pub use solid::{TubeSolid, SOLID_MESH};
