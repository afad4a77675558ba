//! How a participant that the user started finds the coupler's run, and how the coupler
//! watches it: files in `precice-run/` beside the configuration (preCICE's exchange directory
//! has the same name and role). The coupler writes `rtm-cosim.run` (run id and its pid); each
//! participant answers with `<name>.pid` (its pid and the run id). A participant the coupler
//! starts itself gets the same facts from environment variables instead.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Environment variables the coupler sets for every participant it starts.
pub const ENV_RUN_ID: &str = "RTM_COSIM_RUN_ID";
pub const ENV_COUPLER_PID: &str = "RTM_COSIM_COUPLER_PID";
pub const ENV_PARTICIPANT: &str = "RTM_COSIM_PARTICIPANT";

const RUN_FILE: &str = "rtm-cosim.run";

/// The run a participant joins.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunInfo {
    pub run_id: String,
    pub coupler_pid: u32,
}

#[derive(Debug, thiserror::Error)]
pub enum RendezvousError {
    #[error("cannot write {path}: {reason}")]
    Write { path: PathBuf, reason: String },
    #[error("no coupler run appeared in {dir} within {seconds:.0} s (start `coupler run` on the same configuration)")]
    NoRun { dir: PathBuf, seconds: f64 },
}

/// The folder of the rendezvous files for a configuration or scene file.
pub fn folder(config_file: &Path) -> PathBuf {
    let dir = config_file.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    dir.join("precice-run")
}

fn write(path: &Path, text: &str) -> Result<(), RendezvousError> {
    let fail = |e: std::io::Error| RendezvousError::Write { path: path.to_path_buf(), reason: e.to_string() };
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(fail)?;
    }
    atomic_file::write(path, text.as_bytes()).map_err(fail)
}

/// Whether process `pid` runs (not ended, not a zombie waiting for its parent).
pub fn is_alive(pid: u32) -> bool {
    let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else { return false };
    // the state follows the command name in parentheses, which may itself contain ')'
    let state = stat.rsplit_once(')').and_then(|(_, rest)| rest.split_whitespace().next());
    !matches!(state, Some("Z" | "X") | None)
}

/// Coupler side: announces `run_id` in `dir`, removing answers left by earlier runs of `names`.
pub fn announce(dir: &Path, run_id: &str, names: &[&str]) -> Result<PathBuf, RendezvousError> {
    for name in names {
        let _ = std::fs::remove_file(dir.join(format!("{name}.pid")));
    }
    let path = dir.join(RUN_FILE);
    write(&path, &format!("run_id={run_id}\ncoupler_pid={}\n", std::process::id()))?;
    Ok(path)
}

/// Coupler side: the pid that participant `name` of `run_id` wrote, once it has.
pub fn participant_pid(dir: &Path, name: &str, run_id: &str) -> Option<u32> {
    let text = std::fs::read_to_string(dir.join(format!("{name}.pid"))).ok()?;
    let (pid, run) = text.trim().split_once(' ')?;
    (run == run_id).then(|| pid.parse().ok()).flatten()
}

/// Coupler side: removes the run's files (at its end, whatever the outcome).
pub fn withdraw(dir: &Path, names: &[&str]) {
    let _ = std::fs::remove_file(dir.join(RUN_FILE));
    for name in names {
        let _ = std::fs::remove_file(dir.join(format!("{name}.pid")));
    }
    let _ = std::fs::remove_dir(dir);
}

fn read_run(dir: &Path) -> Option<RunInfo> {
    let text = std::fs::read_to_string(dir.join(RUN_FILE)).ok()?;
    let value = |key: &str| text.lines().find_map(|l| l.strip_prefix(key)?.strip_prefix('=').map(str::to_string));
    Some(RunInfo { run_id: value("run_id")?, coupler_pid: value("coupler_pid")?.parse().ok()? })
}

/// Participant side: the run to join. From the environment when the coupler started this
/// process, else from the rendezvous folder of `config_file`, waiting up to `wait` for a live
/// coupler to announce one; then this process's pid is written for the coupler to watch.
pub fn join(config_file: &Path, name: &str, wait: Duration) -> Result<RunInfo, RendezvousError> {
    if let (Ok(run_id), Ok(pid)) = (std::env::var(ENV_RUN_ID), std::env::var(ENV_COUPLER_PID)) {
        if let Ok(coupler_pid) = pid.parse() {
            return Ok(RunInfo { run_id, coupler_pid });
        }
    }
    let dir = folder(config_file);
    let deadline = Instant::now() + wait;
    loop {
        if let Some(run) = read_run(&dir).filter(|r| is_alive(r.coupler_pid)) {
            write(&dir.join(format!("{name}.pid")), &format!("{} {}\n", std::process::id(), run.run_id))?;
            return Ok(run);
        }
        if Instant::now() > deadline {
            return Err(RendezvousError::NoRun { dir, seconds: wait.as_secs_f64() });
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}
