//! A full disk during a coupled run (issue 14): the participant that cannot write its output
//! names itself, the file and the window, removes its temporary file, and the run stops with the
//! completed windows kept and counted.
//!
//! The disk is made full for one file only: before the run, the participant's temporary name
//! for its Nth snapshot (`vtk/flow_NNNN.vtu.tmp`, `vtk/core_NNNN.vtu.tmp`), or the coupler's
//! for the summary (`summary.json.tmp`; every writer names its temporary file so, through the atomic-file crate), is made a symbolic link
//! to /dev/full, whose writes fail with ENOSPC ("No space left on device") as a full file
//! system's do. A small tmpfs would need root and mount rights, and a file size limit
//! (RLIMIT_FSIZE) also stops iceoryx2 from sizing its shared-memory segments, so neither can
//! pick which participant and which window fail.

mod common;

use std::path::Path;
use std::time::Duration;

use common::*;

/// Every file under `dir` whose name ends in `.tmp`.
fn temporaries(dir: &Path) -> Vec<String> {
    let mut found = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.to_string_lossy().ends_with(".tmp") {
                found.push(p.display().to_string());
            }
        }
    }
    found
}

/// The 2D reference for 0.3 s with a snapshot every 0.05 s, the temporary file `failing_tmp`
/// of the run folder made to fail: the coupler's outcome and the run folder.
fn run_failing(who: &str, failing_tmp: &str) -> (Outcome, std::path::PathBuf) {
    let dir = scratch(&format!("full-disk-{who}"));
    let out = dir.join("run");
    std::fs::create_dir_all(out.join("vtk")).expect("vtk folder");
    std::os::unix::fs::symlink("/dev/full", out.join(failing_tmp)).expect("link to /dev/full");
    let o = coupler(
        &[
            "run",
            "cases/sandwich/reference.toml",
            "--out",
            out.to_str().expect("UTF-8 path"),
            "--set",
            "run.end_time=0.3",
            "--set",
            "run.output_interval=0.05",
        ],
        Duration::from_secs(120),
    );
    (o, out)
}

/// A participant's temporary file `failing_tmp` in vtk/ made to fail: (exit code, status of
/// summary.json, completed windows, the run folder).
fn run_with_full_disk(participant: &str, failing_tmp: &str) -> (Option<i32>, String, u64, std::path::PathBuf) {
    let (o, out) = run_failing(participant, &format!("vtk/{failing_tmp}"));
    let s = summary(&out);
    let status = s["status"].as_str().unwrap_or_default().to_string();
    eprintln!("{participant}: exit {:?}, {status}\n{}", o.code, o.stderr);
    (o.code, status, s["windows"].as_u64().expect("windows"), out)
}

#[test]
fn a_full_disk_stops_the_run_naming_the_participant_the_file_and_the_window() {
    let _guard = lock();
    let before = ipc_files();
    // flow: snapshots at t = 0 (0000), then every 5 windows; 0003 is the state after window 15
    // core: its first snapshot is after window 1, then every 5 windows; 0002 is after window 10
    for (participant, tmp, file, window, kept) in
        [("flow", "flow_0003.vtu.tmp", "flow_0003.vtu", 15, 3), ("core", "core_0002.vtu.tmp", "core_0002.vtu", 10, 2)]
    {
        let (code, status, windows, out) = run_with_full_disk(participant, tmp);
        assert_eq!(code, Some(1), "{participant}: a failed participant is exit code 1: {status}");
        for needle in [
            format!("participant '{participant}'"),
            format!("window {window} "),
            format!("vtk/{file}"),
            "No space left on device".to_string(),
            format!("kept: the {kept} earlier snapshot(s)"),
        ] {
            assert!(status.contains(&needle), "{participant}: no \"{needle}\" in: {status}");
        }
        assert_eq!(temporaries(&out), Vec::<String>::new(), "{participant}: temporary files left");
        // the windows before the failing one are complete and kept
        assert_eq!(windows, window - 1, "{participant}: {status}");
        assert_eq!(column(&out.join("iterations.csv"), "converged").len() as u64, window - 1);
        assert_eq!(column(&out.join("series.csv"), "time_s").len() as u64, window - 1);
        // its collection lists the snapshots it kept, each on disk; the failed one is not there
        let pvd = std::fs::read_to_string(out.join(format!("vtk/{participant}.pvd"))).expect("pvd");
        assert_eq!(pvd.matches("<DataSet").count(), kept, "{pvd}");
        assert!(!out.join("vtk").join(file).exists(), "{file} written though it failed");
        let _ = std::fs::remove_dir_all(out.parent().expect("scratch"));
    }
    assert_eq!(ipc_files(), before, "iceoryx2 files left behind");
}

/// The coupler's own file: summary.json cannot be written at the end of a completed run. The
/// run exits 1 naming the file and the error, says what is lost (the summary, whose text goes
/// to the log) and what is kept (the logs of every window, the snapshots), and leaves no
/// temporary file.
#[test]
fn a_full_disk_at_the_summary_names_the_file_and_keeps_the_windows() {
    let _guard = lock();
    let before = ipc_files();
    let (o, out) = run_failing("coupler", "summary.json.tmp");
    eprintln!("coupler: exit {:?}\n{}", o.code, o.stderr);
    assert_eq!(o.code, Some(1), "{}", o.stderr);
    let windows = column(&out.join("iterations.csv"), "converged").len();
    // 0.3 s in the reference's 0.01 s windows (cases/sandwich/reference.toml), all logged
    assert_eq!(windows, 30, "{}", o.stderr);
    assert_eq!(column(&out.join("series.csv"), "time_s").len(), windows);
    for needle in [
        format!("{}: No space left on device", out.join("summary.json").display()),
        "its temporary file was removed".to_string(),
        "lost: the run's summary (status: completed".to_string(),
        format!("with the {windows} completed window(s)"),
        // the summary's text is in the log: nothing of it is lost
        "\"status\": \"completed\"".to_string(),
    ] {
        assert!(o.stderr.contains(&needle), "no \"{needle}\" in: {}", o.stderr);
    }
    assert!(!out.join("summary.json").exists());
    assert_eq!(temporaries(&out), Vec::<String>::new(), "temporary files left");
    for pvd in ["vtk/flow.pvd", "vtk/core.pvd"] {
        assert!(out.join(pvd).exists(), "{pvd} kept");
    }
    let _ = std::fs::remove_dir_all(out.parent().expect("scratch"));
    assert_eq!(ipc_files(), before, "iceoryx2 files left behind");
}
