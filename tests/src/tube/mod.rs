//! The elastic-tube benchmark (DESIGN.md section 6): fluid and solid participants.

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
