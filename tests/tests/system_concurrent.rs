//! Eight coupled runs at the same time on this 2-core machine (issue 7): each has its own run
//! id (its iceoryx2 services carry it) and its own run folder, and each must end exactly like
//! the same run alone. Byte-identical logs are the right test: a run that saw another run's
//! messages, or lost or reordered one, would take other iterations or values; timing does not
//! enter the numbers (the logs hold no wall times). All waits are bounded.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::*;

const RUN_PREFIX: &str = "concurrent-";
/// Generous: 8 runs share 2 cores with the other tests of the machine.
const LIMIT: Duration = Duration::from_secs(300);

/// One kind of run: the elastic tube (IQN-ILS, 100 windows) or the cosine fixed point of two
/// stubs (Aitken, 200 windows).
#[derive(Clone, Copy)]
enum Case {
    Tube,
    CosineStubs,
}

impl Case {
    fn scene(self, dir: &Path) -> PathBuf {
        match self {
            Case::Tube => workspace().join("cases/elastic-tube-1d/iqn-ils.toml"),
            Case::CosineStubs => cosine_pair_scene(dir, "cosine", 200.0, ""),
        }
    }
}

fn start(case: Case, dir: &Path, name: &str) -> Child {
    std::fs::create_dir_all(dir).expect("run dir");
    let scene = case.scene(dir);
    Command::new(bin("coupler"))
        .args(["run", &scene.display().to_string(), "--out", &dir.join("run").display().to_string()])
        .args(["--set", &format!("run.name={RUN_PREFIX}{name}")])
        .current_dir(workspace())
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start coupler")
}

/// Waits for all children, bounded by one deadline; returns exit codes and stderr.
fn wait_all(children: Vec<Child>) -> Vec<(Option<i32>, String)> {
    let deadline = Instant::now() + LIMIT;
    let mut children: Vec<Option<Child>> = children.into_iter().map(Some).collect();
    let mut results: Vec<Option<(Option<i32>, String)>> = vec![None; children.len()];
    while results.iter().any(Option::is_none) {
        for (slot, result) in children.iter_mut().zip(results.iter_mut()).filter(|(_, r)| r.is_none()) {
            let child = slot.as_mut().expect("running child");
            let timed_out = Instant::now() > deadline;
            if timed_out {
                let _ = child.kill();
            }
            if timed_out || child.try_wait().expect("poll coupler").is_some() {
                let out = slot.take().expect("child").wait_with_output().expect("coupler output");
                *result = Some((out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned()));
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    results.into_iter().map(|r| r.expect("result")).collect()
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Names of the iceoryx2 services that exist now.
fn services() -> Vec<String> {
    let entries = std::fs::read_dir("/tmp/iceoryx2/services").into_iter().flatten().flatten();
    entries
        .filter_map(|e| std::fs::read_to_string(e.path()).ok())
        .filter_map(|t| {
            t.lines().find_map(|l| l.strip_prefix("service_name = ").map(|n| n.trim_matches('"').to_string()))
        })
        .collect()
}

#[test]
fn eight_runs_at_once_end_exactly_like_one_run_alone() {
    let _guard = lock();
    let dir = scratch("concurrent");
    let cases = [Case::Tube, Case::CosineStubs];
    let mut alone = Vec::new();
    for (k, case) in cases.iter().enumerate() {
        let started = Instant::now();
        let result = wait_all(vec![start(*case, &dir.join(format!("alone-{k}")), &format!("alone-{k}"))]);
        assert_eq!(result[0].0, Some(0), "run alone: {}", result[0].1);
        eprintln!("case {k} alone: {:.2} s", started.elapsed().as_secs_f64());
        alone.push(dir.join(format!("alone-{k}/run")));
    }
    let started = Instant::now();
    let children: Vec<Child> =
        (0..8).map(|i| start(cases[i % 2], &dir.join(format!("together-{i}")), &format!("together-{i}"))).collect();
    let results = wait_all(children);
    eprintln!("8 runs at once: {:.2} s", started.elapsed().as_secs_f64());
    for (i, (code, stderr)) in results.iter().enumerate() {
        assert_eq!(*code, Some(0), "run {i} of 8: {stderr}");
        let out = dir.join(format!("together-{i}/run"));
        for log in ["series.csv", "iterations.csv", "convergence.csv"] {
            assert!(read(&out.join(log)) == read(&alone[i % 2].join(log)), "run {i}: {log} differs from the run alone");
        }
        let s = summary(&out);
        assert_eq!(s["status"], "completed", "run {i}: {s}");
    }
    let left: Vec<String> =
        services().into_iter().filter(|n| n.starts_with(&format!("rtm-cosim/{RUN_PREFIX}"))).collect();
    assert!(left.is_empty(), "iceoryx2 services of the runs left behind: {left:?}");
}
