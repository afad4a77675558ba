//! The coupling process: scenes, launching, mappings, acceleration, convergence, schemes, logs.

pub mod acceleration;
pub mod batch;
pub mod bench;
pub mod checkpoint;
pub mod child_runs;
pub mod convergence;
pub mod exchange;
pub mod family_plots;
pub mod mapping;
pub mod peer;
pub mod plots;
pub mod precice_config;
pub mod quantities;
pub mod richardson;
pub mod run_folder;
pub mod runner;
pub mod scene;
pub mod scene_edit;
pub mod scheme;
pub mod slurm;
pub mod strength;
pub mod study;
pub mod study_report;
pub mod sweep;
pub mod sweep_table;
pub mod variants;
