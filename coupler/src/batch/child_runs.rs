//! Runs variants of a scene as child processes of `coupler run`, at most `jobs` at a time, each
//! into its own run folder `OUT/<label>/`, with its output in `OUT/logs/<label>.log`. A member
//! that fails does not stop the others; its outcome says why.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::batch::error::VariantError;
use crate::batch::variants::Variant;

/// How a member's run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    Completed,
    /// The run's one-line reason (summary.json's `status`, else the coupler's error message).
    Failed(String),
}

/// A finished member: where its results are and what they are.
#[derive(Debug, Clone)]
pub struct ChildRun {
    pub label: String,
    /// The member's run folder.
    pub dir: PathBuf,
    pub outcome: Outcome,
    /// The member's `summary.json`, if it wrote one.
    pub summary: Option<serde_json::Map<String, serde_json::Value>>,
    /// Wall time of the child process, s (launch to exit).
    pub process_time_s: f64,
}

impl ChildRun {
    /// A number of the summary (`None` when absent, `null` or not a number).
    pub fn value(&self, key: &str) -> Option<f64> {
        self.summary.as_ref()?.get(key)?.as_f64()
    }

    pub fn completed(&self) -> bool {
        self.outcome == Outcome::Completed
    }
}

/// The log file of a member.
pub fn log_path(out: &Path, label: &str) -> PathBuf {
    out.join("logs").join(format!("{label}.log"))
}

/// One argument as a POSIX shell reads it back (single-quoted unless it is plain).
pub fn shell_quote(a: &str) -> String {
    if !a.is_empty() && a.chars().all(|c| c.is_ascii_alphanumeric() || "-_./=:,+".contains(c)) {
        a.to_string()
    } else {
        format!("'{}'", a.replace('\'', "'\\''"))
    }
}

/// A command line as a user would type it (arguments with spaces or quotes single-quoted).
pub fn shell_line(program: &Path, args: &[String]) -> String {
    std::iter::once(program.display().to_string())
        .chain(args.iter().map(|a| shell_quote(a)))
        .collect::<Vec<_>>()
        .join(" ")
}

fn io_error(what: &Path, e: std::io::Error) -> VariantError {
    VariantError::Io(format!("{}: {e}", what.display()))
}

/// Readies a member's folders before it runs, whoever runs it: a stale summary or series of an
/// earlier sweep must not stand for this run, and the logs folder must exist.
pub fn prepare(out: &Path, variant: &Variant) -> Result<(), VariantError> {
    let dir = out.join(&variant.label);
    for stale in ["summary.json", "series.csv"] {
        let file = dir.join(stale);
        if file.exists() {
            std::fs::remove_file(&file).map_err(|e| io_error(&file, e))?;
        }
    }
    let logs = out.join("logs");
    std::fs::create_dir_all(&logs).map_err(|e| io_error(&logs, e))
}

/// The first line of a member's log: the `coupler run` command line that repeats it by hand.
pub fn log_header(coupler: &Path, base: &Path, variant: &Variant, out: &Path) -> String {
    format!("$ {}", shell_line(coupler, &variant.run_args(base, &out.join(&variant.label))))
}

fn start(coupler: &Path, base: &Path, variant: &Variant, out: &Path) -> Result<Child, VariantError> {
    let io = io_error;
    prepare(out, variant)?;
    let dir = out.join(&variant.label);
    let log = log_path(out, &variant.label);
    let args = variant.run_args(base, &dir);
    let mut file = File::create(&log).map_err(|e| io(&log, e))?;
    writeln!(file, "{}", log_header(coupler, base, variant, out)).map_err(|e| io(&log, e))?;
    let stderr = file.try_clone().map_err(|e| io(&log, e))?;
    Command::new(coupler)
        .args(&args)
        .stdin(Stdio::null())
        .stdout(file)
        .stderr(stderr)
        .spawn()
        .map_err(|e| VariantError::Io(format!("cannot start {}: {e}", coupler.display())))
}

/// The last `error:` line the child printed, without the prefix.
fn last_error(log: &Path) -> Option<String> {
    let text = std::fs::read_to_string(log).ok()?;
    text.lines().rev().find_map(|l| l.strip_prefix("error: ")).map(|l| l.trim().to_string())
}

/// How a member's `coupler run` process ended, as far as its executor knows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Exit {
    Code(i32),
    Signal,
    /// Nobody recorded it (a member collected from its folder alone, or killed with its wrapper).
    Unknown,
}

/// The member's `summary.json`, if it wrote a readable one.
pub fn read_summary(dir: &Path) -> Option<serde_json::Map<String, serde_json::Value>> {
    std::fs::read_to_string(dir.join("summary.json")).ok().and_then(|t| serde_json::from_str(&t).ok())
}

/// Whether a member's folder holds a completed run (what `--retry-failed` keeps).
pub fn has_completed_summary(out: &Path, label: &str) -> bool {
    read_summary(&out.join(label)).is_some_and(|s| s.get("status").and_then(|v| v.as_str()) == Some("completed"))
}

/// A member that ended: its outcome from its summary, its exit and its log.
pub fn finished(out: &Path, variant: &Variant, exit: Exit, process_time_s: f64) -> ChildRun {
    let dir = out.join(&variant.label);
    let summary = read_summary(&dir);
    let status = summary.as_ref().and_then(|s| s.get("status")).and_then(|s| s.as_str()).map(str::to_string);
    let outcome = match (exit, status) {
        (Exit::Code(0) | Exit::Unknown, Some(s)) if s == "completed" => Outcome::Completed,
        (_, Some(s)) if s != "completed" => Outcome::Failed(s),
        _ => {
            let exit = match exit {
                Exit::Code(c) => format!("exit code {c}"),
                Exit::Signal => "killed by a signal".to_string(),
                Exit::Unknown => "exit code unknown".to_string(),
            };
            let log = log_path(out, &variant.label);
            if !log.exists() {
                return ChildRun {
                    label: variant.label.clone(),
                    dir,
                    outcome: Outcome::Failed("never started (no log)".into()),
                    summary,
                    process_time_s,
                };
            }
            let why = last_error(&log).unwrap_or_else(|| "no summary.json".into());
            Outcome::Failed(format!("{why} ({exit}; see {})", log.display()))
        }
    };
    ChildRun { label: variant.label.clone(), dir, outcome, summary, process_time_s }
}

/// Runs every variant with `coupler run` (the program at `coupler`), at most `jobs` at once,
/// and returns their outcomes in the variants' order. `on_done` sees each member as it ends.
pub fn run_all(
    coupler: &Path,
    base: &Path,
    variants: &[Variant],
    out: &Path,
    jobs: usize,
    on_done: &mut dyn FnMut(&ChildRun),
) -> Result<Vec<ChildRun>, VariantError> {
    let mut results: Vec<Option<ChildRun>> = vec![None; variants.len()];
    let mut running: Vec<(usize, Child, Instant)> = Vec::new();
    let mut next = 0;
    while next < variants.len() || !running.is_empty() {
        while running.len() < jobs.max(1) && next < variants.len() {
            match start(coupler, base, &variants[next], out) {
                Ok(child) => running.push((next, child, Instant::now())),
                Err(e) => return Err(stop(running, e)),
            }
            next += 1;
        }
        let mut still = Vec::with_capacity(running.len());
        let mut failure = None;
        for (i, mut child, started) in running {
            match child.try_wait() {
                Ok(Some(status)) => {
                    let exit = status.code().map_or(Exit::Signal, Exit::Code);
                    let run = finished(out, &variants[i], exit, started.elapsed().as_secs_f64());
                    on_done(&run);
                    results[i] = Some(run);
                }
                Ok(None) => still.push((i, child, started)),
                Err(e) => failure = Some(VariantError::Io(format!("member '{}': {e}", variants[i].label))),
            }
        }
        if let Some(e) = failure {
            return Err(stop(still, e));
        }
        running = still;
        std::thread::sleep(Duration::from_millis(20));
    }
    Ok(results.into_iter().flatten().collect())
}

/// Kills the members still running (the sweep cannot go on) and passes the error on.
fn stop(running: Vec<(usize, Child, Instant)>, e: VariantError) -> VariantError {
    for (_, mut child, _) in running {
        let _ = child.kill();
        let _ = child.wait();
    }
    e
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn command_lines_quote_what_a_shell_would_split() {
        let args = ["run", "a b.toml", "--set", "x={ kind = \"rigid\" }", "--set", "run.end_time=1"].map(String::from);
        assert_eq!(
            shell_line(Path::new("coupler"), &args),
            "coupler run 'a b.toml' --set 'x={ kind = \"rigid\" }' --set run.end_time=1"
        );
    }
}
