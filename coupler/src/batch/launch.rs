//! Starting a sweep or a study: check every member's scene and the executor, run the
//! members under a new batch record, and report on what they gave.

use std::path::Path;

use crate::batch::child_runs::ChildRun;
use crate::batch::error::VariantError;
use crate::batch::record::{self, BatchRecord, Executor, Family, Ran};
use crate::batch::slurm::Progress;
use crate::batch::study::{report_study, Study, StudyReport};
use crate::batch::sweep::{report_sweep, Sweep, SweepReport};
use crate::batch::variants;

/// How to run a sweep's or study's members: the executor, where a Slurm partition came from
/// (`--partition` or the file's `slurm.partition`, for its error) and whether to return once
/// they are submitted (`--detach`, Slurm only).
pub struct Launch {
    pub executor: Executor,
    pub partition_origin: String,
    pub detach: bool,
}

/// A finished batch's report, or the Slurm job it left running (`--detach`).
pub enum Finished<R> {
    Report(R),
    Detached { job: String },
}

/// Checks the executor, makes `out` and runs every member of `family` under a new record.
fn run_family(
    family: Family,
    coupler: &Path,
    out: &Path,
    launch: Launch,
    on_done: &mut dyn FnMut(&ChildRun),
    on_progress: &mut dyn FnMut(&Progress),
) -> Result<Ran, VariantError> {
    record::check_executor(&launch.executor, &launch.partition_origin)?;
    std::fs::create_dir_all(out).map_err(|e| VariantError::Io(format!("{}: {e}", out.display())))?;
    let all: Vec<usize> = (0..family.members().len()).collect();
    let mut record =
        BatchRecord { family, coupler: coupler.to_path_buf(), executor: launch.executor, submissions: vec![] };
    record::run(&mut record, out, &all, launch.detach, on_done, on_progress)
}

/// Checks every member's scene and the executor, runs the members (`coupler` is the program
/// to run them with) into `out/<label>/`, and writes `out/table.csv` and `out/<quantity>.png`;
/// with `launch.detach` (Slurm only) returns once they are submitted.
pub fn run_sweep(
    sweep: &Sweep,
    coupler: &Path,
    out: &Path,
    launch: Launch,
    on_done: &mut dyn FnMut(&ChildRun),
    on_progress: &mut dyn FnMut(&Progress),
) -> Result<Finished<SweepReport>, VariantError> {
    variants::check_all(&sweep.file, "members", &sweep.base, &sweep.members)?;
    match run_family(Family::Sweep(sweep.clone()), coupler, out, launch, on_done, on_progress)? {
        Ran::Detached { job } => Ok(Finished::Detached { job }),
        Ran::Finished(runs) => Ok(Finished::Report(report_sweep(sweep, &runs, out)?)),
    }
}

/// Checks every level's scene and the executor, runs the levels (locally one after another,
/// on Slurm as the tasks of one array) into `out/<label>/`, and writes `out/study.csv` and
/// `out/error_vs_wall_time.png`; with `detach` (Slurm only) returns once they are submitted.
pub fn run_study(
    study: &Study,
    coupler: &Path,
    out: &Path,
    launch: Launch,
    on_done: &mut dyn FnMut(&ChildRun),
    on_progress: &mut dyn FnMut(&Progress),
) -> Result<Finished<StudyReport>, VariantError> {
    variants::check_all(&study.file, "levels", &study.base, &study.levels)?;
    match run_family(Family::Study(study.clone()), coupler, out, launch, on_done, on_progress)? {
        Ran::Detached { job } => Ok(Finished::Detached { job }),
        Ran::Finished(runs) => Ok(Finished::Report(report_study(study, &runs, out)?)),
    }
}
