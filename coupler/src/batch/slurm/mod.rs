//! The Slurm executor: the members of a sweep or study as the tasks of a job array (sbatch),
//! each running `coupler run` into its run folder on the shared filesystem, tracked with
//! squeue (sacct when accounting is on), the members' summaries and the exit records their
//! tasks leave (docs/sweep-and-study.md, "On a Slurm cluster").

pub mod commands;
pub mod options;
pub mod queue;
pub mod script;

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Duration;

use serde::{Deserialize, Serialize};

pub use crate::batch::error::SlurmError;
pub use options::SlurmOptions;

use crate::batch::child_runs::{self, ChildRun, Exit, Outcome};
use crate::batch::variants::Variant;
use queue::TaskState;

/// How often the queue is asked while waiting: often enough for a progress line, rarely
/// enough not to load a busy controller.
pub const POLL: Duration = Duration::from_secs(2);

/// One sbatch of a batch: its job id and the member indices that are its array tasks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Submission {
    pub job: String,
    pub tasks: Vec<usize>,
}

/// Checks, before anything is written, that Slurm can take the job: the client commands are
/// there, the controller answers, the partition exists. `origin` names where the partition
/// came from (`--partition`, or the file's `slurm.partition`).
pub fn check_cluster(options: &SlurmOptions, origin: &str) -> Result<(), SlurmError> {
    for program in ["sbatch", "squeue", "sinfo"] {
        commands::find(program)?;
    }
    let args: Vec<String> = ["--noheader", "--format=%R"].map(String::from).to_vec();
    let out = commands::run("sinfo", &args)?;
    if !out.success {
        return Err(SlurmError::Controller {
            command: commands::line("sinfo", &args),
            what: format!("said: {}", commands::said(&out)),
            conf: commands::conf(),
        });
    }
    let known: Vec<&str> = out.stdout.lines().map(str::trim).filter(|l| !l.is_empty()).collect();
    match &options.partition {
        Some(p) if !known.contains(&p.as_str()) => Err(SlurmError::UnknownPartition {
            origin: origin.to_string(),
            partition: p.clone(),
            known: known.join(", "),
        }),
        _ => Ok(()),
    }
}

/// The `--array` value of these tasks, at most `throttle` running at once.
pub fn array_spec(tasks: &[usize], throttle: Option<usize>) -> String {
    let list: Vec<String> = tasks.iter().map(|t| t.to_string()).collect();
    match throttle {
        Some(n) => format!("{}%{n}", list.join(",")),
        None => list.join(","),
    }
}

/// Writes the job script and submits the members at `tasks` as one job array.
#[allow(clippy::too_many_arguments)]
pub fn submit(
    coupler: &Path,
    base: &Path,
    members: &[Variant],
    tasks: &[usize],
    out: &Path,
    options: &SlurmOptions,
    throttle: Option<usize>,
    name: &str,
) -> Result<Submission, SlurmError> {
    let io = |what: &Path, e: std::io::Error| SlurmError::Io(format!("{}: {e}", what.display()));
    let dir = out.join("logs").join("slurm");
    std::fs::create_dir_all(&dir).map_err(|e| io(&dir, e))?;
    for &i in tasks {
        child_runs::prepare(out, &members[i]).map_err(|e| SlurmError::Io(e.to_string()))?;
        let record = script::exit_record_path(out, &members[i].label);
        if record.exists() {
            std::fs::remove_file(&record).map_err(|e| io(&record, e))?;
        }
    }
    let count = std::fs::read_dir(&dir)
        .map(|d| d.flatten().filter(|e| e.path().extension().is_some_and(|x| x == "sh")).count())
        .unwrap_or(0);
    let file = dir.join(format!("job-{}.sh", count + 1));
    std::fs::write(&file, script::job_script(coupler, base, members, tasks, out)).map_err(|e| io(&file, e))?;
    let cwd = std::env::current_dir().map_err(|e| SlurmError::Io(format!("current folder: {e}")))?;
    let mut args = vec!["--parsable".to_string(), format!("--job-name={name}")];
    args.extend(options.sbatch_args());
    args.extend([
        format!("--array={}", array_spec(tasks, throttle)),
        "--ntasks=1".into(),
        format!("--chdir={}", cwd.display()),
        format!("--output={}", dir.join("%A_%a.out").display()),
        file.display().to_string(),
    ]);
    let done = commands::run("sbatch", &args)?;
    let job = done.stdout.trim().split(';').next().unwrap_or_default().to_string();
    if !done.success || job.is_empty() || !job.chars().all(|c| c.is_ascii_digit()) {
        let said = commands::said(&done);
        let command = commands::line("sbatch", &args);
        return Err(if said.contains("Unable to contact slurm controller") {
            SlurmError::Controller { command, what: format!("said: {said}"), conf: commands::conf() }
        } else {
            SlurmError::Refused { command, said }
        });
    }
    Ok(Submission { job, tasks: tasks.to_vec() })
}

/// Where a member stands.
#[derive(Debug, Clone)]
pub enum MemberState {
    /// In no submission of this batch.
    NotSubmitted,
    Pending {
        job: String,
    },
    Running {
        job: String,
    },
    Finished(ChildRun),
}

/// A member that ended: the coupler's outcome, with Slurm's state and exit code beside a
/// failure's reason (a member Slurm killed has the coupler's reason too, or 'no summary.json').
fn finished(out: &Path, member: &Variant, job: &str, task: usize, slurm: Option<&TaskState>) -> ChildRun {
    let record = script::read_exit_record(out, &member.label);
    let exit = record.map_or(Exit::Unknown, |r| Exit::Code(r.exit_code));
    let time = record.map_or(0.0, |r| r.ended_s - r.started_s);
    let mut run = child_runs::finished(out, member, exit, time);
    if let Outcome::Failed(reason) = &mut run.outcome {
        let slurm = slurm.map_or(
            "state unknown (squeue no longer lists the task, sacct has no record)".to_string(),
            TaskState::describe,
        );
        reason.push_str(&format!(" [Slurm job {job}_{task}: {slurm}]"));
    }
    run
}

/// The state of every member now, from its latest submission.
pub fn member_states(
    out: &Path,
    members: &[Variant],
    submissions: &[Submission],
) -> Result<Vec<MemberState>, SlurmError> {
    let mut states: BTreeMap<&str, BTreeMap<usize, TaskState>> = BTreeMap::new();
    for s in submissions {
        if !states.contains_key(s.job.as_str()) {
            states.insert(&s.job, queue::task_states(&s.job, &s.tasks)?);
        }
    }
    Ok(members
        .iter()
        .enumerate()
        .map(|(i, member)| {
            let Some(sub) = submissions.iter().rev().find(|s| s.tasks.contains(&i)) else {
                return MemberState::NotSubmitted;
            };
            let job = sub.job.clone();
            let slurm = states.get(sub.job.as_str()).and_then(|t| t.get(&i));
            let recorded = script::exit_record_path(out, &member.label).exists();
            match slurm {
                Some(t) if t.is_terminal() => MemberState::Finished(finished(out, member, &job, i, Some(t))),
                Some(t) if t.is_pending() && !recorded => MemberState::Pending { job },
                Some(_) => MemberState::Running { job },
                None => MemberState::Finished(finished(out, member, &job, i, None)),
            }
        })
        .collect())
}

/// Counts of the members waited for, for the progress line.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Progress {
    pub pending: usize,
    pub running: usize,
    pub completed: usize,
    pub failed: usize,
}

impl std::fmt::Display for Progress {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} pending, {} running, {} completed, {} failed",
            self.pending, self.running, self.completed, self.failed
        )
    }
}

/// Waits until the members at `tasks` have finished, calling `on_done` once per member as it
/// ends and `on_progress` when the counts change; returns their runs in `tasks`' order.
pub fn wait(
    out: &Path,
    members: &[Variant],
    submissions: &[Submission],
    tasks: &[usize],
    on_done: &mut dyn FnMut(&ChildRun),
    on_progress: &mut dyn FnMut(&Progress),
) -> Result<Vec<ChildRun>, SlurmError> {
    let mut done: BTreeMap<usize, ChildRun> = BTreeMap::new();
    let mut shown = None;
    loop {
        let states = member_states(out, members, submissions)?;
        let mut progress = Progress::default();
        for &i in tasks {
            match &states[i] {
                MemberState::Pending { .. } | MemberState::NotSubmitted => progress.pending += 1,
                MemberState::Running { .. } => progress.running += 1,
                MemberState::Finished(run) => {
                    if run.completed() {
                        progress.completed += 1;
                    } else {
                        progress.failed += 1;
                    }
                    if let std::collections::btree_map::Entry::Vacant(slot) = done.entry(i) {
                        on_done(run);
                        slot.insert(run.clone());
                    }
                }
            }
        }
        if shown != Some(progress) {
            on_progress(&progress);
            shown = Some(progress);
        }
        if done.len() == tasks.len() {
            return Ok(tasks.iter().filter_map(|i| done.remove(i)).collect());
        }
        std::thread::sleep(POLL);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_member_slurm_killed_has_both_reasons() {
        let out = std::env::temp_dir().join(format!("coupler-slurm-unit-{}", std::process::id()));
        let member = Variant { label: "m".into(), removes: vec![], sets: vec![] };
        std::fs::create_dir_all(out.join("logs")).expect("logs");
        std::fs::write(child_runs::log_path(&out, "m"), "$ coupler run ...\n").expect("log");
        // the node died: no summary, no exit record
        let node_fail = TaskState { state: "NODE_FAIL".into(), exit: Some((0, 0)) };
        let run = finished(&out, &member, "12", 3, Some(&node_fail));
        let Outcome::Failed(reason) = &run.outcome else { panic!("a killed member failed") };
        assert!(
            reason.starts_with("no summary.json (exit code unknown;")
                && reason.ends_with("[Slurm job 12_3: NODE_FAIL, exit code 0:0]"),
            "{reason}"
        );
        // the coupler stopped on the time limit's SIGTERM and said so in its summary
        std::fs::create_dir_all(out.join("m")).expect("run folder");
        std::fs::write(out.join("m/summary.json"), r#"{"status": "stopped by a termination request (SIGTERM)"}"#)
            .expect("summary");
        let timeout = TaskState { state: "TIMEOUT".into(), exit: Some((143, 0)) };
        let run = finished(&out, &member, "12", 3, Some(&timeout));
        assert_eq!(
            run.outcome,
            Outcome::Failed(
                "stopped by a termination request (SIGTERM) [Slurm job 12_3: TIMEOUT, exit code 143:0]".into()
            )
        );
        // a completed member stays completed whatever Slurm says of the script after it
        std::fs::write(out.join("m/summary.json"), r#"{"status": "completed"}"#).expect("summary");
        assert!(finished(&out, &member, "12", 3, Some(&timeout)).completed());
        let _ = std::fs::remove_dir_all(&out);
    }

    #[test]
    fn arrays_list_the_tasks_with_an_optional_throttle() {
        assert_eq!(array_spec(&[0, 1, 2, 3], None), "0,1,2,3");
        assert_eq!(array_spec(&[1, 3], Some(1)), "1,3%1");
    }
}
