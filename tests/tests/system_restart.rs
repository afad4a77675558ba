//! Checkpoint and restart with real processes (issue 7): a run interrupted with SIGINT and
//! resumed with `coupler run --resume` ends with the same files as an uninterrupted run; a
//! finished run can be extended; a missing, corrupted or mismatched checkpoint is a clean
//! input error (exit code 2). Each test checks that iceoryx2 keeps nothing of its runs.
//!
//! Why "the same" means byte-identical here: a resumed run starts from the f64 bit patterns of
//! the snapshots and then does the same operations in the same order as the uninterrupted run
//! (solvers, mappings, QR of the same quasi-Newton columns), so even its round-off is the same.
//! Any difference at all would be a state the snapshots miss, so the tolerance is zero.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::*;

/// Run names of this file start with this; their iceoryx2 services carry it.
const RUN_PREFIX: &str = "restart-";
const LIMIT: Duration = Duration::from_secs(120);

fn run_args(scene: &str, out: &Path, name: &str, sets: &[&str]) -> Vec<String> {
    let mut args = vec!["run".to_string(), scene.to_string(), "--out".into(), out.display().to_string()];
    for set in [format!("run.name={RUN_PREFIX}{name}")].iter().map(String::as_str).chain(sets.iter().copied()) {
        args.push("--set".into());
        args.push(set.to_string());
    }
    args
}

fn coupler_with(args: &[String]) -> Outcome {
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    coupler(&refs, LIMIT)
}

fn resume(out: &Path, sets: &[&str]) -> Outcome {
    let mut args = vec!["run".to_string(), "--resume".into(), out.display().to_string()];
    for set in sets {
        args.push("--set".into());
        args.push(set.to_string());
    }
    coupler_with(&args)
}

/// The window of the checkpoint in `out`, if one is complete.
fn checkpoint_window(out: &Path) -> Option<u64> {
    let text = std::fs::read_to_string(out.join("checkpoint/manifest.json")).ok()?;
    serde_json::from_str::<serde_json::Value>(&text).ok()?["window"].as_u64()
}

/// Starts a run, waits (bounded) until a checkpoint of window `at_least` or later is complete,
/// then sends `signal` (e.g. "-INT" like a user pressing Ctrl-C). Returns exit code and stderr.
fn interrupt_after_checkpoint(args: &[String], out: &Path, at_least: u64, signal: &str) -> (Option<i32>, String) {
    let mut child = Command::new(bin("coupler"))
        .args(args)
        .current_dir(workspace())
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start coupler");
    let started = Instant::now();
    while checkpoint_window(out).is_none_or(|w| w < at_least) {
        if started.elapsed() > LIMIT || child.try_wait().expect("poll coupler").is_some() {
            let _ = child.kill();
            panic!("no checkpoint of window {at_least} while the run ran (it ended or took too long)");
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    let status = Command::new("kill").args([signal, &child.id().to_string()]).status().expect("kill");
    assert!(status.success());
    let deadline = Instant::now() + LIMIT;
    while child.try_wait().expect("poll coupler").is_none() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(2));
    }
    let _ = child.kill();
    let output = child.wait_with_output().expect("coupler output");
    (output.status.code(), String::from_utf8_lossy(&output.stderr).into_owned())
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The logs of two run folders are byte for byte the same (see the file comment for why).
fn same_logs(a: &Path, b: &Path) {
    for log in ["series.csv", "iterations.csv", "convergence.csv"] {
        let (x, y) = (read(&a.join(log)), read(&b.join(log)));
        if x != y {
            let (tx, ty) = (String::from_utf8_lossy(&x), String::from_utf8_lossy(&y));
            let line = tx.lines().zip(ty.lines()).position(|(p, q)| p != q);
            panic!("{log} differs (first at line {line:?}; {} vs {} lines)", tx.lines().count(), ty.lines().count());
        }
    }
}

/// The VTU/PVD output of two run folders is the same set of files with the same contents.
fn same_vtk(a: &Path, b: &Path) {
    let names = |d: &Path| -> Vec<String> {
        let mut n: Vec<String> = std::fs::read_dir(d.join("vtk"))
            .expect("vtk/")
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        n.sort();
        n
    };
    let (na, nb) = (names(a), names(b));
    assert_eq!(na, nb, "vtk/ holds other files");
    assert!(na.iter().any(|n| n.ends_with(".pvd")), "no PVD in {na:?}");
    for n in &na {
        assert!(read(&a.join("vtk").join(n)) == read(&b.join("vtk").join(n)), "vtk/{n} differs");
    }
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

/// No service of this file's runs is left (other programs may use iceoryx2 at the same time,
/// so the check is by name, not by the whole listing).
fn nothing_left_of_the_runs() {
    let ours: Vec<String> =
        services().into_iter().filter(|n| n.starts_with(&format!("rtm-cosim/{RUN_PREFIX}"))).collect();
    assert!(ours.is_empty(), "iceoryx2 services of the runs left behind: {ours:?}");
}

fn summary_u64(out: &Path, key: &str) -> u64 {
    let s = summary(out);
    s[key].as_u64().unwrap_or_else(|| panic!("summary has no {key}: {s}"))
}

/// Uninterrupted and interrupted-then-resumed runs of one scene; returns (full, resumed) folders
/// and the window the resumed run started from.
fn interrupted_and_full(tag: &str, scene: &str, sets: &[&str], at_least: u64) -> (PathBuf, PathBuf, u64) {
    let dir = scratch(tag);
    let (full, cut) = (dir.join("full"), dir.join("cut"));
    let o = coupler_with(&run_args(scene, &full, tag, sets));
    assert_eq!(o.code, Some(0), "uninterrupted run: {}", o.stderr);
    let (code, stderr) = interrupt_after_checkpoint(&run_args(scene, &cut, tag, sets), &cut, at_least, "-INT");
    assert_eq!(code, Some(130), "SIGINT must stop the run with 130: {stderr}");
    let from = checkpoint_window(&cut).expect("checkpoint after the interruption");
    let windows = summary_u64(&full, "windows");
    assert!(from >= at_least && from < windows, "checkpoint at window {from} of {windows}");
    let o = resume(&cut, &[]);
    assert_eq!(o.code, Some(0), "resumed run: {}", o.stderr);
    assert_eq!(summary_u64(&cut, "resumed_from_window"), from);
    (full, cut, from)
}

#[test]
fn elastic_tube_interrupted_by_sigint_and_resumed_matches_the_uninterrupted_run() {
    let _guard = lock();
    // 500 windows (about 2 s here) with checkpoints every 10: Ctrl-C lands mid-run
    let sets = ["run.end_time=5.0", "run.checkpoint_interval=10"];
    let (full, cut, from) = interrupted_and_full("tube", "cases/elastic-tube-1d/iqn-ils.toml", &sets, 10);
    eprintln!("tube: resumed from window {from}");
    same_logs(&full, &cut);
    for key in ["windows", "total_iterations", "max_iterations"] {
        assert_eq!(summary_u64(&full, key), summary_u64(&cut, key), "summary {key}");
    }
    // run-wide extremes the participants keep in their snapshots
    for key in ["max_inlet_pressure_pa", "run_min_cross_section_m2", "total_newton_iterations"] {
        assert_eq!(summary(&full)[key], summary(&cut)[key], "summary {key}");
    }
    nothing_left_of_the_runs();
}

#[test]
fn sandwich_interrupted_after_the_stroke_and_resumed_matches_the_uninterrupted_run() {
    let _guard = lock();
    // flow-solver + core-solver (IQN-ILS, non-matching meshes); the stroke ends at 0.5 s =
    // window 50, the checkpoint resumed from is at window 75 or later; VTU every 0.5 s
    let sets = ["run.end_time=2.0", "run.checkpoint_interval=25"];
    let (full, cut, from) = interrupted_and_full("sandwich", "cases/sandwich/reference.toml", &sets, 75);
    eprintln!("sandwich: resumed from window {from}");
    same_logs(&full, &cut);
    same_vtk(&full, &cut);
    for key in ["fill_time_s", "max_pressure_pa", "fluid_height_after_compaction_m", "max_fvf"] {
        assert_eq!(summary(&full)[key], summary(&cut)[key], "summary {key}");
    }
    nothing_left_of_the_runs();
}

#[test]
fn aitken_stub_pair_interrupted_and_resumed_matches_the_uninterrupted_run() {
    let _guard = lock();
    // x = cos(x) between two stubs, Aitken (its factor is the state), 3000 windows of 1 s
    let scene = cosine_pair_scene(&scratch("stubs-scene"), "stubs", 3000.0, "");
    let sets = ["run.checkpoint_interval=100"];
    let (full, cut, from) = interrupted_and_full("stubs", &scene.display().to_string(), &sets, 100);
    eprintln!("stubs: resumed from window {from}");
    same_logs(&full, &cut);
    nothing_left_of_the_runs();
}

#[test]
fn a_coupler_killed_with_sigkill_resumes_from_its_last_checkpoint() {
    let _guard = lock();
    // no chance to flush or clean up: the logs hold what each window flushed, the checkpoint
    // what its renames published, and the participants exit on their own
    let dir = scratch("sigkill");
    let (full, cut) = (dir.join("full"), dir.join("cut"));
    let scene = "cases/elastic-tube-1d/iqn-ils.toml";
    let sets = ["run.end_time=5.0", "run.checkpoint_interval=10"];
    let o = coupler_with(&run_args(scene, &full, "sigkill", &sets));
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    let (code, _) = interrupt_after_checkpoint(&run_args(scene, &cut, "sigkill", &sets), &cut, 20, "-KILL");
    assert_eq!(code, None, "killed by a signal");
    assert!(!cut.join("summary.json").exists(), "a killed coupler writes no summary");
    let from = checkpoint_window(&cut).expect("checkpoint");
    let o = resume(&cut, &[]);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    eprintln!("sigkill: resumed from window {from}");
    assert_eq!(summary_u64(&cut, "resumed_from_window"), from);
    same_logs(&full, &cut);
    nothing_left_of_the_runs();
}

#[test]
fn a_finished_run_extended_with_a_later_end_time_matches_one_long_run() {
    let _guard = lock();
    let dir = scratch("extend");
    let (long, short) = (dir.join("long"), dir.join("short"));
    let scene = "cases/elastic-tube-1d/iqn-ils.toml";
    let o = coupler_with(&run_args(scene, &long, "extend", &["run.end_time=0.5"]));
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    // checkpoints at 10 and 20 of 25 windows: the resume cuts windows 21-25 from the logs and redoes them
    let o = coupler_with(&run_args(scene, &short, "extend", &["run.end_time=0.25", "run.checkpoint_interval=10"]));
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    assert_eq!(checkpoint_window(&short), Some(20));
    let o = resume(&short, &["run.end_time=0.5", "run.checkpoint_interval=0"]);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    same_logs(&long, &short);
    let scene_of_record = std::fs::read_to_string(short.join("scene.toml")).expect("scene.toml");
    assert!(scene_of_record.contains("end_time = 0.5"), "scene of record keeps the new end time:\n{scene_of_record}");
    nothing_left_of_the_runs();
}

#[test]
fn resume_errors_name_the_problem_and_exit_with_2() {
    let _guard = lock();
    let dir = scratch("errors");
    let scene = "cases/elastic-tube-1d/iqn-ils.toml";
    let plain = dir.join("plain");
    let o = coupler_with(&run_args(scene, &plain, "errors", &["run.end_time=0.05"]));
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    let o = resume(&plain, &[]);
    assert_eq!(o.code, Some(2), "{}", o.stderr);
    assert!(o.stderr.contains("no checkpoint") && o.stderr.contains("run.checkpoint_interval"), "{}", o.stderr);

    let checked = dir.join("checked");
    let o = coupler_with(&run_args(scene, &checked, "errors", &["run.end_time=0.1", "run.checkpoint_interval=5"]));
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    let changed = resume(&checked, &["coupling.window=0.02"]);
    assert_eq!(changed.code, Some(2), "{}", changed.stderr);
    assert!(
        changed.stderr.contains("coupling.window is 0.02") && changed.stderr.contains("0.01"),
        "{}",
        changed.stderr
    );

    for file in ["fluid.snapshot", "coupler.state"] {
        let path = checked.join("checkpoint").join(file);
        let good = read(&path);
        let mut bad = good.clone();
        let middle = bad.len() / 2;
        bad[middle] ^= 0x10;
        std::fs::write(&path, &bad).expect("damage");
        let o = resume(&checked, &[]);
        assert_eq!(o.code, Some(2), "{file}: {}", o.stderr);
        assert!(o.stderr.contains(file) && o.stderr.contains("corrupted"), "{file}: {}", o.stderr);
        std::fs::write(&path, &good).expect("repair");
    }
    // a coupler state of another format (an earlier build's): refused by name, not as corrupt
    let state = checked.join("checkpoint").join("coupler.state");
    let good = read(&state);
    std::fs::write(&state, protocol::codec::encode_snapshot("coupler/1", &(1u64, 2.0f64))).expect("older state");
    let o = resume(&checked, &[]);
    assert_eq!(o.code, Some(2), "{}", o.stderr);
    assert!(o.stderr.contains("another build") && o.stderr.contains("'coupler/1'"), "{}", o.stderr);
    std::fs::write(&state, &good).expect("repair");
    // a run whose last window was shortened (10.5 s of 1 s windows) cannot be extended from it
    let odd = dir.join("odd");
    let stubs = cosine_pair_scene(&dir, "odd", 10.5, "");
    let o = coupler_with(&run_args(&stubs.display().to_string(), &odd, "errors", &["run.checkpoint_interval=11"]));
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    let o = resume(&odd, &["run.end_time=20.0"]);
    assert_eq!(o.code, Some(2), "{}", o.stderr);
    assert!(o.stderr.contains("ended at 10.5 s") && o.stderr.contains("window 11 ends at 11 s"), "{}", o.stderr);

    // logs cut short behind the checkpoint's back
    let series = checked.join("series.csv");
    let whole = read(&series);
    std::fs::write(&series, &whole[..whole.len() / 3]).expect("cut series.csv");
    let o = resume(&checked, &[]);
    assert_eq!(o.code, Some(2), "{}", o.stderr);
    assert!(o.stderr.contains("series.csv") && o.stderr.contains("the checkpoint was taken at"), "{}", o.stderr);
    std::fs::write(&series, &whole).expect("repair series.csv");

    // the repaired checkpoint resumes (nothing left to do: the run had ended), and nothing was launched before
    let o = resume(&checked, &[]);
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    assert_eq!(summary_u64(&checked, "windows"), 10);
    nothing_left_of_the_runs();
}
