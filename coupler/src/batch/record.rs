//! How the members of a sweep or study are run: by an executor, local child processes (the
//! default) or a Slurm job array, into the same run folders. A batch leaves its record in
//! `OUT/logs/batch.json` (the family, the program, the executor, the Slurm jobs), from which
//! `--collect` tabulates whatever has finished and `--retry-failed` reruns the rest.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::batch::child_runs::{self, ChildRun, Exit, Outcome};
use crate::batch::error::VariantError;
use crate::batch::slurm::{self, MemberState, Progress, SlurmOptions, Submission};
use crate::batch::study::Study;
use crate::batch::sweep::Sweep;
use crate::batch::variants::Variant;

/// Who runs the members.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Executor {
    /// Child processes of this coupler, at most `jobs` at a time.
    Local { jobs: usize },
    /// A Slurm job array, at most `throttle` tasks running at once when given.
    Slurm { options: SlurmOptions, throttle: Option<usize> },
}

/// What the members belong to.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Family {
    Sweep(Sweep),
    Study(Study),
}

impl Family {
    pub fn file(&self) -> &Path {
        match self {
            Family::Sweep(s) => &s.file,
            Family::Study(s) => &s.file,
        }
    }
    pub fn base(&self) -> &Path {
        match self {
            Family::Sweep(s) => &s.base,
            Family::Study(s) => &s.base,
        }
    }
    pub fn members(&self) -> &[Variant] {
        match self {
            Family::Sweep(s) => &s.members,
            Family::Study(s) => &s.levels,
        }
    }
    /// The Slurm job's name: `coupler-<file name>`.
    fn job_name(&self) -> String {
        format!("coupler-{}", self.file().file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default())
    }
}

/// Everything needed to collect or retry a batch later.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct BatchRecord {
    pub family: Family,
    /// The coupler that runs the members (on a cluster: on a path every node sees).
    pub coupler: PathBuf,
    pub executor: Executor,
    /// The Slurm jobs, oldest first; a member's latest is the one that counts.
    #[serde(default)]
    pub submissions: Vec<Submission>,
}

pub fn record_path(out: &Path) -> PathBuf {
    out.join("logs").join("batch.json")
}

impl BatchRecord {
    pub fn load(out: &Path) -> Result<BatchRecord, VariantError> {
        let file = record_path(out);
        let text = std::fs::read_to_string(&file).map_err(|e| {
            VariantError::Io(format!(
                "{}: {e} (not the output folder of a sweep or study started by this coupler)",
                file.display()
            ))
        })?;
        serde_json::from_str(&text).map_err(|e| VariantError::Io(format!("{}: {e}", file.display())))
    }

    pub fn save(&self, out: &Path) -> Result<(), VariantError> {
        let file = record_path(out);
        let io = |e: &dyn std::fmt::Display| VariantError::Io(format!("{}: {e}", file.display()));
        std::fs::create_dir_all(out.join("logs")).map_err(|e| io(&e))?;
        let text = serde_json::to_string_pretty(self).map_err(|e| io(&e))?;
        std::fs::write(&file, text).map_err(|e| io(&e))
    }
}

/// What running a batch gave.
pub enum Ran {
    /// Every member asked for ended (in the members' order).
    Finished(Vec<ChildRun>),
    /// Submitted to Slurm and not waited for (`--detach`).
    Detached { job: String },
}

/// The checks an executor makes before anything is written (`origin` names where a Slurm
/// partition came from, for the error).
pub fn check_executor(executor: &Executor, origin: &str) -> Result<(), VariantError> {
    match executor {
        Executor::Local { .. } => Ok(()),
        Executor::Slurm { options, .. } => Ok(slurm::check_cluster(options, origin)?),
    }
}

/// Runs the members at `tasks` (indices into the family's members) with the record's
/// executor, keeping the record up to date in `out`.
pub fn run(
    record: &mut BatchRecord,
    out: &Path,
    tasks: &[usize],
    detach: bool,
    on_done: &mut dyn FnMut(&ChildRun),
    on_progress: &mut dyn FnMut(&Progress),
) -> Result<Ran, VariantError> {
    let members = record.family.members().to_vec();
    let base = record.family.base().to_path_buf();
    match record.executor.clone() {
        Executor::Local { jobs } => {
            // from now on these members are this machine's, whatever Slurm ran of them before
            for s in &mut record.submissions {
                s.tasks.retain(|t| !tasks.contains(t));
            }
            record.save(out)?;
            let chosen: Vec<Variant> = tasks.iter().map(|&i| members[i].clone()).collect();
            Ok(Ran::Finished(child_runs::run_all(&record.coupler, &base, &chosen, out, jobs, on_done)?))
        }
        Executor::Slurm { options, throttle } => {
            let submission = slurm::submit(
                &record.coupler,
                &base,
                &members,
                tasks,
                out,
                &options,
                throttle,
                &record.family.job_name(),
            )?;
            let job = submission.job.clone();
            record.submissions.push(submission);
            record.save(out)?;
            if detach {
                return Ok(Ran::Detached { job });
            }
            Ok(Ran::Finished(slurm::wait(out, &members, &record.submissions, tasks, on_done, on_progress)?))
        }
    }
}

/// Every member as it stands now: those that ended with their outcome; the others failed
/// with where they are ('not finished: Slurm job 12 PENDING', 'not run').
pub fn collect(record: &BatchRecord, out: &Path) -> Result<Vec<ChildRun>, VariantError> {
    let members = record.family.members();
    let states = slurm_states(record, out)?;
    Ok(members
        .iter()
        .zip(states)
        .map(|(member, state)| {
            let unfinished = |why: String| ChildRun {
                label: member.label.clone(),
                dir: out.join(&member.label),
                outcome: Outcome::Failed(why),
                summary: None,
                process_time_s: 0.0,
            };
            match state {
                MemberState::Finished(run) => run,
                MemberState::Pending { job } => unfinished(format!("not finished: Slurm job {job} has it PENDING")),
                MemberState::Running { job } => unfinished(format!("not finished: Slurm job {job} has it RUNNING")),
                // run here, or never: its folder says which
                MemberState::NotSubmitted if child_runs::log_path(out, &member.label).exists() => {
                    child_runs::finished(out, member, Exit::Unknown, 0.0)
                }
                MemberState::NotSubmitted => unfinished("not run".into()),
            }
        })
        .collect())
}

/// The Slurm states of the members (every one `NotSubmitted` when Slurm ran none of them,
/// so that a local batch is collected without asking Slurm).
fn slurm_states(record: &BatchRecord, out: &Path) -> Result<Vec<MemberState>, VariantError> {
    if record.submissions.iter().all(|s| s.tasks.is_empty()) {
        return Ok(vec![MemberState::NotSubmitted; record.family.members().len()]);
    }
    Ok(slurm::member_states(out, record.family.members(), &record.submissions)?)
}

/// The members `--retry-failed` reruns: those without a completed summary that Slurm is not
/// still running or about to run.
pub fn to_retry(record: &BatchRecord, out: &Path) -> Result<Vec<usize>, VariantError> {
    let states = slurm_states(record, out)?;
    Ok(record
        .family
        .members()
        .iter()
        .zip(states)
        .enumerate()
        .filter(|(_, (m, state))| {
            !child_runs::has_completed_summary(out, &m.label)
                && !matches!(state, MemberState::Pending { .. } | MemberState::Running { .. })
        })
        .map(|(i, _)| i)
        .collect())
}
