//! The coupling process: scenes, launching, mappings, acceleration, convergence, schemes, logs.

pub mod acceleration;
pub mod convergence;
pub mod mapping;
pub mod scene;
pub mod peer;
pub mod exchange;
pub mod scheme;
pub mod strength;
pub mod run_folder;
pub mod runner;
pub mod checkpoint;
pub mod bench;
pub mod plots;
pub mod scene_edit;
pub mod variants;
pub mod child_runs;
pub mod batch;
pub mod slurm;
pub mod quantities;
pub mod family_plots;
pub mod sweep;
pub mod sweep_table;
pub mod study;
pub mod study_report;
pub mod richardson;
pub mod precice_config;
