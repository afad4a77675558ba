//! Slurm's client commands, run with a time limit: a controller that does not answer must not
//! hang the sweep. Errors say what was tried and what is missing (exit code 2).

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::batch::error::SlurmError;

/// How long one client command may take. Slurm's own MessageTimeout defaults to 10 s and a
/// client retries a few times, so a dead controller shows within this.
pub const COMMAND_LIMIT: Duration = Duration::from_secs(60);

/// What a command printed and how it ended.
pub struct Output {
    pub success: bool,
    pub stdout: String,
    pub stderr: String,
}

/// The program's path on PATH, or the error that it is missing.
pub fn find(program: &str) -> Result<PathBuf, SlurmError> {
    let path = std::env::var("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .map(|dir| dir.join(program))
        .find(|p| p.is_file())
        .ok_or_else(|| SlurmError::Missing { program: program.to_string(), path })
}

/// The command as a user would type it, for messages.
pub fn line(program: &str, args: &[String]) -> String {
    crate::batch::child_runs::shell_line(Path::new(program), args)
}

/// Runs `program args`, killing it after [`COMMAND_LIMIT`]; a command that timed out is the
/// controller not answering.
pub fn run(program: &str, args: &[String]) -> Result<Output, SlurmError> {
    let exe = find(program)?;
    let mut child = Command::new(&exe)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| SlurmError::Io(format!("cannot start {}: {e}", exe.display())))?;
    // Readers on their own threads, so that a long listing cannot fill a pipe and stall the command.
    let drain = |pipe: Option<Box<dyn Read + Send>>| {
        std::thread::spawn(move || {
            let mut text = String::new();
            if let Some(mut p) = pipe {
                let _ = p.read_to_string(&mut text);
            }
            text
        })
    };
    let out = drain(child.stdout.take().map(|p| Box::new(p) as Box<dyn Read + Send>));
    let err = drain(child.stderr.take().map(|p| Box::new(p) as Box<dyn Read + Send>));
    let started = Instant::now();
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break status,
            Ok(None) if started.elapsed() > COMMAND_LIMIT => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(SlurmError::Controller {
                    command: line(program, args),
                    what: format!("did not return within {} s", COMMAND_LIMIT.as_secs()),
                    conf: conf(),
                });
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(20)),
            Err(e) => return Err(SlurmError::Io(format!("{}: {e}", exe.display()))),
        }
    };
    Ok(Output {
        success: status.success(),
        stdout: out.join().unwrap_or_default(),
        stderr: err.join().unwrap_or_default(),
    })
}

/// The Slurm configuration the client commands read, for messages.
pub fn conf() -> String {
    std::env::var("SLURM_CONF").unwrap_or_else(|_| "unset: the clients' default /etc/slurm/slurm.conf or DNS".into())
}

/// The first lines of a command's complaint, on one line.
pub fn said(output: &Output) -> String {
    let text = if output.stderr.trim().is_empty() { &output.stdout } else { &output.stderr };
    let lines: Vec<&str> = text.lines().map(str::trim).filter(|l| !l.is_empty()).take(3).collect();
    if lines.is_empty() {
        "nothing (it failed silently)".into()
    } else {
        lines.join(" / ")
    }
}
