//! The batch script of a job array: task N runs member N exactly as the local executor does
//! (same `coupler run` command line, run folder and log), then records how it exited, since
//! without accounting Slurm forgets a job's exit code after MinJobAge.

use std::fmt::Write;
use std::path::Path;

use crate::batch::child_runs::{self, shell_quote};
use crate::batch::variants::Variant;

/// The record a task leaves when its `coupler run` ends, `OUT/logs/slurm/<label>.exit.json`.
#[derive(Debug, Clone, Copy, serde::Deserialize)]
pub struct ExitRecord {
    pub exit_code: i32,
    pub started_s: f64,
    pub ended_s: f64,
}

pub fn exit_record_path(out: &Path, label: &str) -> std::path::PathBuf {
    out.join("logs").join("slurm").join(format!("{label}.exit.json"))
}

pub fn read_exit_record(out: &Path, label: &str) -> Option<ExitRecord> {
    let text = std::fs::read_to_string(exit_record_path(out, label)).ok()?;
    serde_json::from_str(&text).ok()
}

/// The script for the members at `tasks` (indices into `members`, which are the task ids).
pub fn job_script(coupler: &Path, base: &Path, members: &[Variant], tasks: &[usize], out: &Path) -> String {
    let mut s = String::from(
        "#!/bin/bash\n# Written by coupler (--executor slurm): array task N runs member N as the local executor\n# would, into the same run folder and log, and records its exit code.\ncase \"${SLURM_ARRAY_TASK_ID:-}\" in\n",
    );
    for &i in tasks {
        let v = &members[i];
        let args = v.run_args(base, &out.join(&v.label));
        let command: Vec<String> =
            std::iter::once(coupler.display().to_string()).chain(args).map(|a| shell_quote(&a)).collect();
        let header = child_runs::log_header(coupler, base, v, out);
        let _ = writeln!(
            s,
            "  {i}) label={}\n     header={}\n     set -- {} ;;",
            shell_quote(&v.label),
            shell_quote(&header),
            command.join(" ")
        );
    }
    let logs = shell_quote(&out.join("logs").display().to_string());
    let _ = write!(
        s,
        r#"  *) echo "error: no member for array task ${{SLURM_ARRAY_TASK_ID:-unset}}" >&2; exit 2 ;;
esac
log={logs}/"$label".log
record={logs}/slurm/"$label".exit.json
started=$(date +%s.%N)
printf '%s\n' "$header" > "$log"
# scancel and the time limit signal every process of the task: the coupler stops as on
# Ctrl-C and this shell, ignoring the signal, waits for it and records how it ended.
trap ':' TERM INT
"$@" >> "$log" 2>&1
code=$?
printf '{{"exit_code": %d, "started_s": %s, "ended_s": %s}}\n' "$code" "$started" "$(date +%s.%N)" > "$record"
exit "$code"
"#
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_task_repeats_the_local_command_line() {
        let members = vec![
            Variant { label: "soft".into(), removes: vec![], sets: vec!["x.e=5e6".into()] },
            Variant { label: "rigid".into(), removes: vec!["participants.core".into()], sets: vec!["s='a b'".into()] },
        ];
        let script = job_script(Path::new("/opt/coupler"), Path::new("cases/r.toml"), &members, &[1], Path::new("out"));
        assert!(!script.contains("soft"), "only the tasks asked for:\n{script}");
        assert!(script.contains("  1) label=rigid\n"), "{script}");
        assert!(
            script.contains("set -- /opt/coupler run cases/r.toml --out out/rigid --remove participants.core --set 's='\\''a b'\\''' ;;"),
            "{script}"
        );
        // the log's first line is the local executor's
        let header =
            child_runs::log_header(Path::new("/opt/coupler"), Path::new("cases/r.toml"), &members[1], Path::new("out"));
        assert!(script.contains(&format!("header={}", shell_quote(&header))), "{script}");
    }
}
