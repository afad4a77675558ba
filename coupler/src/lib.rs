//! The coupling process: scenes, launching, mappings, acceleration, convergence, schemes, logs.

pub mod acceleration;
pub mod convergence;
pub mod mapping;
