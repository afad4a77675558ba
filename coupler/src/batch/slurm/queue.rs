//! What Slurm says of the tasks of a job array: squeue (which keeps finished jobs for
//! MinJobAge, 300 s by default, also without accounting) and sacct (when accounting is on).
//! Both are asked for delimited fields (`squeue --Format` with `|` suffixes, `sacct --parsable2`).

use std::collections::BTreeMap;

use super::commands;
use crate::batch::error::SlurmError;

/// A task's state as Slurm names it (`PENDING`, `RUNNING`, `COMPLETED`, `CANCELLED`,
/// `TIMEOUT`, `NODE_FAIL`, ...) and its exit code `code:signal`, when known.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskState {
    pub state: String,
    pub exit: Option<(i32, i32)>,
}

/// States after which Slurm runs nothing more of the task.
const TERMINAL: [&str; 10] = [
    "COMPLETED",
    "CANCELLED",
    "FAILED",
    "TIMEOUT",
    "NODE_FAIL",
    "OUT_OF_MEMORY",
    "PREEMPTED",
    "BOOT_FAIL",
    "DEADLINE",
    "REVOKED",
];

impl TaskState {
    pub fn is_terminal(&self) -> bool {
        TERMINAL.contains(&self.state.as_str())
    }

    pub fn is_pending(&self) -> bool {
        self.state == "PENDING" || self.state.starts_with("REQUEUE")
    }

    /// `CANCELLED, exit code 0:15` as in the table's reason.
    pub fn describe(&self) -> String {
        match self.exit {
            Some((code, signal)) => format!("{}, exit code {code}:{signal}", self.state),
            None => self.state.clone(),
        }
    }
}

/// The squeue fields asked for: array job, task, state, exit status (a wait(2) status).
pub const SQUEUE_FORMAT: &str = "ArrayJobID:|,ArrayTaskID:|,State:|,exit_code:|";

/// Parses `squeue --array --noheader --Format=SQUEUE_FORMAT`: task index -> state, for `job`.
pub fn parse_squeue(job: &str, text: &str) -> BTreeMap<usize, TaskState> {
    let mut tasks = BTreeMap::new();
    for line in text.lines() {
        let fields: Vec<&str> = line.split('|').map(str::trim).collect();
        let [array_job, task, state, status, ..] = fields[..] else { continue };
        let (Ok(task), true) = (task.parse::<usize>(), array_job == job) else { continue };
        // Before a task has ended its status is 0, which says nothing yet.
        let status: Option<i32> = status.parse().ok();
        let ended = TERMINAL.contains(&state);
        let exit = status.filter(|_| ended).map(|s| ((s >> 8) & 0xff, s & 0x7f));
        tasks.insert(task, TaskState { state: state.to_string(), exit });
    }
    tasks
}

/// Parses `sacct --parsable2 --noheader --format=JobID,State,ExitCode`: the array tasks'
/// own lines (`12_3`), not their steps (`12_3.batch`); `CANCELLED by 0` becomes `CANCELLED`.
pub fn parse_sacct(job: &str, text: &str) -> BTreeMap<usize, TaskState> {
    let mut tasks = BTreeMap::new();
    for line in text.lines() {
        let fields: Vec<&str> = line.split('|').collect();
        let [id, state, exit, ..] = fields[..] else { continue };
        let Some((array_job, task)) = id.split_once('_') else { continue };
        let (Ok(task), true) = (task.parse::<usize>(), array_job == job) else { continue };
        let exit = exit.split_once(':').and_then(|(c, s)| Some((c.parse().ok()?, s.parse().ok()?)));
        let state = state.split_whitespace().next().unwrap_or_default().to_string();
        tasks.insert(task, TaskState { state, exit });
    }
    tasks
}

/// What Slurm knows of the `tasks` of `job` now: squeue's view, completed by sacct's for tasks
/// squeue no longer lists (sacct failing, as without accounting, just adds nothing).
pub fn task_states(job: &str, tasks_wanted: &[usize]) -> Result<BTreeMap<usize, TaskState>, SlurmError> {
    let args: Vec<String> =
        ["--array", "--noheader", "--states=all", &format!("--jobs={job}"), &format!("--Format={SQUEUE_FORMAT}")]
            .map(String::from)
            .to_vec();
    let out = commands::run("squeue", &args)?;
    let mut tasks = if out.success {
        parse_squeue(job, &out.stdout)
    } else if out.stderr.contains("Invalid job id") {
        // the controller has forgotten the job (older than MinJobAge)
        BTreeMap::new()
    } else {
        return Err(SlurmError::Controller {
            command: commands::line("squeue", &args),
            what: format!("said: {}", commands::said(&out)),
            conf: commands::conf(),
        });
    };
    if tasks_wanted.iter().any(|t| !tasks.contains_key(t)) && commands::find("sacct").is_ok() {
        let args: Vec<String> =
            ["--parsable2", "--noheader", &format!("--jobs={job}"), "--format=JobID,State,ExitCode"]
                .map(String::from)
                .to_vec();
        if let Ok(out) = commands::run("sacct", &args) {
            if out.success {
                for (task, state) in parse_sacct(job, &out.stdout) {
                    tasks.entry(task).or_insert(state);
                }
            }
        }
    }
    Ok(tasks)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Printed by squeue 22.05 for a 4-task array: task 3 cancelled while pending, 2 and 1
    /// exited with 2 and 1 (wait statuses 512, 256), and a task of another job.
    const SQUEUE: &str =
        "1|3|CANCELLED|0|\n1|0|COMPLETED|0|\n1|2|FAILED|512|\n1|1|RUNNING|0|\n7|0|PENDING|0|\n1|5|TIMEOUT|15|\n";

    #[test]
    fn squeue_lines_give_state_and_exit_code_per_task() {
        let tasks = parse_squeue("1", SQUEUE);
        assert_eq!(tasks.keys().copied().collect::<Vec<_>>(), [0, 1, 2, 3, 5]);
        assert_eq!(tasks[&2], TaskState { state: "FAILED".into(), exit: Some((2, 0)) });
        assert_eq!(tasks[&5].describe(), "TIMEOUT, exit code 0:15");
        assert_eq!(tasks[&1].exit, None, "a running task has no exit code yet");
        assert!(tasks[&3].is_terminal() && !tasks[&1].is_terminal());
    }

    #[test]
    fn sacct_lines_skip_steps_and_other_jobs() {
        let text = "12_0|COMPLETED|0:0\n12_0.batch|COMPLETED|0:0\n12_1|CANCELLED by 0|0:15\n12_[2-3]|PENDING|0:0\n13_0|FAILED|1:0\n";
        let tasks = parse_sacct("12", text);
        assert_eq!(tasks.keys().copied().collect::<Vec<_>>(), [0, 1]);
        assert_eq!(tasks[&1].describe(), "CANCELLED, exit code 0:15");
    }
}
