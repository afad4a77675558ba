//! The batch layer: many runs of the engine and reports on their results. Bench (one scene
//! under several accelerations), sweeps (a family of variants) and studies (a ladder of
//! resolutions) run the coupler as child processes or Slurm tasks and read back what their
//! run folders hold; nothing in the engine depends on this module.

pub mod bench;
pub mod child_runs;
pub mod error;
pub mod family_plots;
pub mod launch;
pub mod quantities;
pub mod record;
pub mod slurm;
pub mod study;
pub mod sweep;
pub mod variants;
