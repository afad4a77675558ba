//! `coupler sweep` and `coupler study` with `--executor slurm` on a single-node Slurm cluster
//! the test starts itself (common/slurm_cluster.rs), against the local executor on the same
//! files: the rigid-core flow scene (cases/sandwich/rigid-core.toml) made small, 20 x 1 cells,
//! 11 s. Needs `cargo build --release -p coupler -p flow-solver -p system-tests` and Debian's
//! slurm-wlm and munge (.ci/run installs them and sets RTM_REQUIRE_SLURM; elsewhere the Slurm
//! tests skip with a loud message when Slurm is not installed). The last test, `--collect` and
//! `--retry-failed` of a local sweep, needs no Slurm.

mod common;
#[path = "common/slurm_cluster.rs"]
mod slurm_cluster;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{bin, scratch, workspace};
use slurm_cluster::Cluster;

struct Outcome {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

/// Runs the coupler with these Slurm settings (`SLURM_CONF`, and `PATH` when given), killed
/// after `limit`.
fn coupler(args: &[&str], conf: &Path, path: Option<&str>, limit: Duration) -> Outcome {
    let mut command = Command::new(bin("coupler"));
    command
        .args(args)
        .current_dir(workspace())
        .env("SLURM_CONF", conf)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    if let Some(p) = path {
        command.env("PATH", p);
    }
    let mut child = command.spawn().expect("start coupler");
    let started = Instant::now();
    while child.try_wait().expect("poll coupler").is_none() {
        if started.elapsed() > limit {
            let _ = child.kill();
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().expect("coupler output");
    Outcome {
        code: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

fn rigid_core() -> PathBuf {
    workspace().join("cases/sandwich/rigid-core.toml")
}

/// Outlet pressure (Pa) and mu u L of the rigid core (DESIGN.md 5), as in system_sweep.rs.
const P_OUT: f64 = 1.0e5;
const MU_U_L: f64 = 0.1 * 0.01 * 0.2;

/// Four members; `slow` has 1000 x 4 cells and 0.005 s windows (a few seconds), long enough to
/// be cancelled while it runs.
fn sweep_file(dir: &Path) -> PathBuf {
    let file = dir.join("permeability.toml");
    std::fs::write(
        &file,
        format!(
            r#"
base = "{base}"
parameter = "participants.flow.permeability.c0"
set = ["run.end_time=11.0", "run.output_interval=11.0", "participants.flow.mesh.nx=20", "participants.flow.mesh.ny=1", "coupling.window=0.05"]
members = [
  {{ label = "K1e-7", value = 1.0e-7 }},
  {{ label = "K2e-8", value = 2.0e-8 }},
  {{ label = "K1e-8", value = 1.0e-8 }},
  {{ label = "slow", value = 5.0e-9, set = ["participants.flow.mesh.nx=1000", "participants.flow.mesh.ny=4", "coupling.window=0.005"] }},
]
"#,
            base = rigid_core().display()
        ),
    )
    .expect("write sweep");
    file
}

/// A CSV as rows of (column -> cell), without the columns of wall time, which no two runs share.
fn table(file: &Path) -> Vec<BTreeMap<String, String>> {
    let mut reader = csv::Reader::from_path(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    let header: Vec<String> = reader.headers().expect("header").iter().map(String::from).collect();
    reader
        .records()
        .map(|r| {
            header
                .iter()
                .cloned()
                .zip(r.expect("row").iter().map(String::from))
                .filter(|(k, _)| !k.contains("wall_time"))
                .collect()
        })
        .collect()
}

/// Every file under `dir`, relative to it.
fn listing(dir: &Path) -> Vec<PathBuf> {
    fn walk(root: &Path, dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())).flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                out.push(p.strip_prefix(root).expect("under root").to_path_buf());
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

/// A summary without what measures time (wall time and the timings).
fn summary_without_times(dir: &Path) -> serde_json::Value {
    let mut s = common::summary(dir);
    let map = s.as_object_mut().expect("summary object");
    map.remove("wall_time_s");
    map.remove("timings");
    s
}

/// Waits until `ready` (polled every 200 ms), failing after `limit`.
fn wait_until(limit: Duration, what: &str, mut ready: impl FnMut() -> bool) {
    let started = Instant::now();
    while !ready() {
        assert!(started.elapsed() < limit, "{what}: not within {} s", limit.as_secs());
        std::thread::sleep(Duration::from_millis(200));
    }
}

fn task_state(cluster: &Cluster, job: &str, task: usize) -> String {
    let out = cluster.client(
        "squeue",
        &["--array", "--noheader", "--states=all", &format!("--jobs={job}"), "--Format=ArrayTaskID:|,State:|"],
    );
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    text.lines()
        .find_map(|l| l.strip_prefix(&format!("{task}|")))
        .map(|s| s.trim_end_matches('|').to_string())
        .unwrap_or_default()
}

#[test]
fn slurm_runs_the_members_of_a_sweep_and_a_study_as_the_local_executor_does() {
    if !slurm_cluster::available() {
        return;
    }
    let _ = bin("flow-solver");
    let cluster = Cluster::start("sweep");
    let conf = cluster.conf.clone();
    let dir = scratch("slurm");
    let sweep = sweep_file(&dir);
    let run = |args: &[&str], limit: u64| coupler(args, &conf, None, Duration::from_secs(limit));
    let s = |p: &Path| p.to_string_lossy().into_owned();

    let local = dir.join("local");
    let outcome = run(&["sweep", &s(&sweep), "--jobs", "2", "--out", &s(&local)], 120);
    assert_eq!(outcome.code, Some(0), "{}\n{}", outcome.stdout, outcome.stderr);
    let expected = table(&local.join("table.csv"));

    // A 4-task job array, one task at a time (2 cores per member on the 2-CPU node).
    let slurm = dir.join("slurm");
    let outcome = run(&["sweep", &s(&sweep), "--executor", "slurm", "--out", &s(&slurm)], 180);
    assert_eq!(outcome.code, Some(0), "{}\n{}\n{}", outcome.stdout, outcome.stderr, cluster.log("slurmctld.log"));
    assert!(
        outcome.stderr.contains("slurm: 0 pending, 0 running, 4 completed, 0 failed"),
        "progress from squeue:\n{}",
        outcome.stderr
    );
    assert_eq!(table(&slurm.join("table.csv")), expected, "the same table, to the last digit, as the local executor's");
    for row in &expected {
        let label = &row["member"];
        let (a, b) = (local.join(label), slurm.join(label));
        assert_eq!(listing(&a), listing(&b), "{label}: the same run folder");
        for file in ["scene.toml", "series.csv", "iterations.csv"] {
            assert_eq!(
                std::fs::read(a.join(file)).ok(),
                std::fs::read(b.join(file)).ok(),
                "{label}: {file} byte for byte"
            );
        }
        assert_eq!(summary_without_times(&a), summary_without_times(&b), "{label}: summary.json but for its times");
        let log = |out: &Path| std::fs::read_to_string(out.join("logs").join(format!("{label}.log"))).expect("log");
        let first = |text: String, out: &Path| text.lines().next().unwrap_or_default().replace(&s(out), "OUT");
        assert_eq!(
            first(log(&local), &local),
            first(log(&slurm), &slurm),
            "{label}: the same command line heads the log"
        );
    }
    // Darcy (DESIGN.md 5): max pressure - p_out = mu u L / K(0.5), K = c0 exp(-9.2103 * 0.5);
    // 1e-6 as in system_sweep.rs (the flow solver agrees to 5e-12 on this mesh family).
    for row in &expected[..3] {
        let c0: f64 = row["value"].parse().expect("c0");
        let dp = row["max_pressure_pa"].parse::<f64>().expect("pressure") - P_OUT;
        let exact = MU_U_L / (c0 * (-9.2103f64 * 0.5).exp());
        assert!(((dp - exact) / exact).abs() < 1e-6, "{}: dp {dp} Pa, Darcy {exact} Pa", row["member"]);
    }

    // Detached: cancel the slow member while it runs; the others finish.
    let detached = dir.join("detached");
    let outcome = run(&["sweep", &s(&sweep), "--executor", "slurm", "--detach", "--out", &s(&detached)], 60);
    assert_eq!(outcome.code, Some(0), "{}\n{}", outcome.stdout, outcome.stderr);
    let job: String = outcome
        .stdout
        .split("Slurm job ")
        .nth(1)
        .map(|t| t.chars().take_while(char::is_ascii_digit).collect())
        .unwrap_or_default();
    assert!(!job.is_empty(), "the job id is printed: {}", outcome.stdout);
    wait_until(Duration::from_secs(120), "the slow member runs", || task_state(&cluster, &job, 3) == "RUNNING");
    // past its start-up (its run folder begun), so that the coupler itself sees the signal
    wait_until(Duration::from_secs(30), "the slow member's run folder", || {
        detached.join("slow").join("scene.toml").exists()
    });
    assert!(cluster.client("scancel", &[&format!("{job}_3")]).status.success(), "scancel");
    wait_until(Duration::from_secs(60), "the cancelled member ends", || task_state(&cluster, &job, 3) == "CANCELLED");
    wait_until(Duration::from_secs(60), "the others end", || {
        (0..3).all(|t| task_state(&cluster, &job, t) == "COMPLETED")
    });
    let outcome = run(&["sweep", "--collect", &s(&detached)], 60);
    assert_eq!(outcome.code, Some(1), "a cancelled member fails the sweep\n{}\n{}", outcome.stdout, outcome.stderr);
    let rows = table(&detached.join("table.csv"));
    assert_eq!(rows[..3], expected[..3], "the others finished as with the local executor");
    assert!(
        rows[3]["status"].contains(&format!("[Slurm job {job}_3: CANCELLED, exit code")),
        "Slurm's state beside the coupler's reason: {}",
        rows[3]["status"]
    );
    assert!(outcome.stdout.contains("CANCELLED"), "{}", outcome.stdout);

    let kept = std::fs::metadata(detached.join("K1e-7/summary.json")).and_then(|m| m.modified()).expect("summary time");
    let outcome = run(&["sweep", "--retry-failed", &s(&detached)], 180);
    assert_eq!(outcome.code, Some(0), "{}\n{}", outcome.stdout, outcome.stderr);
    assert!(outcome.stderr.contains("retrying 1 of 4 members: slow"), "{}", outcome.stderr);
    let after =
        std::fs::metadata(detached.join("K1e-7/summary.json")).and_then(|m| m.modified()).expect("summary time");
    assert_eq!(kept, after, "a completed member is not run again");
    assert_eq!(table(&detached.join("table.csv")), expected, "after the retry, the local executor's table");
    let outcome = run(&["sweep", "--collect", &s(&detached)], 60);
    assert_eq!(outcome.code, Some(0), "{}\n{}", outcome.stdout, outcome.stderr);
    assert_eq!(table(&detached.join("table.csv")), expected, "--collect gives the same table");

    // A partition the cluster does not have: exit 2 with the ones it has, nothing submitted.
    let outcome =
        run(&["sweep", &s(&sweep), "--executor", "slurm", "--partition", "gpu", "--out", &s(&dir.join("gpu"))], 60);
    assert_eq!(outcome.code, Some(2), "{}", outcome.stderr);
    assert!(outcome.stderr.contains("--partition = 'gpu'") && outcome.stderr.contains("debug"), "{}", outcome.stderr);
    assert!(!dir.join("gpu").exists(), "nothing written");

    // A study: its levels as one array; the same study.csv but for wall times.
    let study = dir.join("study.toml");
    std::fs::write(
        &study,
        format!(
            "base = \"{}\"\nset = [\"run.end_time=11.0\", \"run.output_interval=11.0\", \"participants.flow.mesh.ny=1\", \"coupling.window=0.05\"]\n[[levels]]\nlabel = \"nx10\"\nset = [\"participants.flow.mesh.nx=10\"]\n[[levels]]\nlabel = \"nx20\"\nset = [\"participants.flow.mesh.nx=20\"]\n",
            rigid_core().display()
        ),
    )
    .expect("write study");
    let (a, b) = (dir.join("study-local"), dir.join("study-slurm"));
    let outcome = run(&["study", &s(&study), "--out", &s(&a)], 60);
    assert_eq!(outcome.code, Some(0), "{}", outcome.stderr);
    let outcome = run(&["study", &s(&study), "--executor", "slurm", "--out", &s(&b)], 120);
    assert_eq!(outcome.code, Some(0), "{}\n{}", outcome.stdout, outcome.stderr);
    assert_eq!(table(&a.join("study.csv")), table(&b.join("study.csv")), "the same study.csv but for wall times");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn slurm_that_cannot_take_the_job_exits_2_with_what_was_tried() {
    if !slurm_cluster::available() {
        return;
    }
    let _ = bin("flow-solver");
    let dir = scratch("slurm-bad");
    let sweep = sweep_file(&dir);
    let s = |p: &Path| p.to_string_lossy().into_owned();
    // a controller nobody runs: this host, a port nothing listens on
    let port = std::net::TcpListener::bind("127.0.0.1:0").and_then(|l| l.local_addr()).map(|a| a.port()).expect("port");
    let host = String::from_utf8_lossy(&Command::new("hostname").arg("-s").output().expect("hostname").stdout)
        .trim()
        .to_string();
    let dead = dir.join("dead.conf");
    std::fs::write(
        &dead,
        format!("ClusterName=dead\nSlurmctldHost={host}\nSlurmctldPort={port}\nAuthType=auth/munge\nNodeName={host} CPUs=2\nPartitionName=debug Nodes=ALL Default=YES\n"),
    )
    .expect("dead conf");
    let out = dir.join("out");
    let outcome = coupler(
        &["sweep", &s(&sweep), "--executor", "slurm", "--out", &s(&out)],
        &dead,
        None,
        Duration::from_secs(120),
    );
    assert_eq!(outcome.code, Some(2), "{}", outcome.stderr);
    assert!(
        outcome.stderr.contains("controller does not answer")
            && outcome.stderr.contains("sinfo")
            && outcome.stderr.contains(&s(&dead)),
        "what was tried (sinfo), what is missing (the controller of SLURM_CONF): {}",
        outcome.stderr
    );
    // no Slurm on PATH (the coupler finds the flow solver beside itself)
    let outcome = coupler(
        &["sweep", &s(&sweep), "--executor", "slurm", "--out", &s(&out)],
        &dead,
        Some("/nonexistent"),
        Duration::from_secs(60),
    );
    assert_eq!(outcome.code, Some(2), "{}", outcome.stderr);
    assert!(outcome.stderr.contains("`sbatch`: not found on PATH (/nonexistent)"), "{}", outcome.stderr);
    assert!(!out.exists(), "nothing ran, nothing written");
    // Slurm's options without Slurm
    let outcome = coupler(&["sweep", &s(&sweep), "--detach", "--out", &s(&out)], &dead, None, Duration::from_secs(60));
    assert_eq!(outcome.code, Some(2), "{}", outcome.stderr);
    assert!(outcome.stderr.contains("need --executor slurm"), "{}", outcome.stderr);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Needs no Slurm: the local executor's batch record serves `--collect` and `--retry-failed` too.
#[test]
fn a_local_sweep_is_collected_and_only_its_failed_member_retried() {
    let _ = bin("flow-solver");
    let dir = scratch("local-retry");
    let sweep = dir.join("two.toml");
    std::fs::write(
        &sweep,
        format!(
            r#"
base = "{base}"
set = ["run.end_time=11.0", "run.output_interval=11.0", "participants.flow.mesh.nx=20", "participants.flow.mesh.ny=1", "coupling.window=0.05"]
members = [
  {{ label = "fine" }},
  {{ label = "collapsing", set = ["participants.flow.mould.stroke=0.005"] }},
]
"#,
            base = rigid_core().display()
        ),
    )
    .expect("write sweep");
    let s = |p: &Path| p.to_string_lossy().into_owned();
    let out = dir.join("out");
    let none = dir.join("no-slurm.conf");
    let run = |args: &[&str]| coupler(args, &none, None, Duration::from_secs(60));
    let outcome = run(&["sweep", &s(&sweep), "--out", &s(&out)]);
    assert_eq!(outcome.code, Some(1), "the collapsing member fails\n{}", outcome.stderr);
    let expected = table(&out.join("table.csv"));
    assert_eq!(expected[0]["status"], "completed");
    assert!(expected[1]["status"].contains("collapses"), "{}", expected[1]["status"]);

    let outcome = run(&["sweep", "--collect", &s(&out)]);
    assert_eq!(outcome.code, Some(1), "{}", outcome.stderr);
    assert_eq!(table(&out.join("table.csv")), expected, "collected from the run folders alone");

    let kept = std::fs::metadata(out.join("fine/summary.json")).and_then(|m| m.modified()).expect("summary time");
    let outcome = run(&["sweep", "--retry-failed", &s(&out)]);
    assert_eq!(outcome.code, Some(1), "it collapses again\n{}", outcome.stderr);
    assert!(outcome.stderr.contains("retrying 1 of 2 members: collapsing"), "{}", outcome.stderr);
    assert_eq!(
        std::fs::metadata(out.join("fine/summary.json")).and_then(|m| m.modified()).expect("summary time"),
        kept,
        "not rerun"
    );
    assert_eq!(table(&out.join("table.csv")), expected);

    // a folder that is no batch's, and a sweep's folder given to `coupler study`
    let outcome = run(&["sweep", "--collect", &s(&dir)]);
    assert_eq!(outcome.code, Some(2), "{}", outcome.stderr);
    assert!(outcome.stderr.contains("batch.json"), "{}", outcome.stderr);
    let outcome = run(&["study", "--collect", &s(&out)]);
    assert_eq!(outcome.code, Some(2), "{}", outcome.stderr);
    assert!(outcome.stderr.contains("the folder of a sweep"), "{}", outcome.stderr);
    let _ = std::fs::remove_dir_all(&dir);
}
