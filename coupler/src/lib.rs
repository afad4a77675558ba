//! The coupling process. The engine (scenes, launching, mappings, acceleration, convergence,
//! schemes, records, checkpoints, the runner) is at the top level; the batch layer that runs
//! it many times and reports on the results (bench, sweep, study) is in [`batch`].

pub mod acceleration;
pub mod announced;
pub mod batch;
pub mod checkpoint;
pub mod collection;
pub mod convergence;
pub mod coupled_state;
pub mod exchange;
pub mod mapping;
pub mod mapping_record;
pub mod observer;
pub mod peer;
pub mod plots;
pub mod precice_config;
pub mod run_folder;
pub mod runner;
pub mod scene;
pub mod scene_edit;
pub mod scheme;
pub mod strength;
mod substep_grid;
