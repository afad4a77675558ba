//! Signals from outside, with real processes: a participant killed with SIGKILL or stopped with
//! SIGSTOP, the coupler killed, interrupted (SIGINT) or terminated (SIGTERM) mid-run. Each test
//! checks the exit code, the message (participant and window), that every completed window's
//! row is in series.csv, that no process of the run survives, and that iceoryx2 keeps nothing
//! of the run. Times to detection are printed (run with `--nocapture`) for the fault matrix.

// Test helpers unwrap what the test set up: a panic there is the failed test, with its line.
#![allow(clippy::unwrap_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::*;

/// Many cheap windows (about 3000 per second here): a signal always lands mid-run.
fn long_scene(dir: &Path, end_time: f64) -> PathBuf {
    cosine_pair_scene(dir, "signals", end_time, "")
}

/// A fixed-seed pseudo-random window number in `lo..hi` (splitmix64), so a failure repeats.
fn window_for(seed: u64, lo: u64, hi: u64) -> u64 {
    let mut z = seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    lo + (z ^ (z >> 31)) % (hi - lo)
}

struct Run {
    dir: PathBuf,
    child: Child,
}

impl Run {
    fn start(tag: &str, end_time: f64, extra: &[&str]) -> Run {
        let dir = scratch(tag);
        let scene = long_scene(&dir, end_time);
        Run::start_scene(dir, &scene, extra)
    }

    /// Runs `scene` into `dir/run`.
    fn start_scene(dir: PathBuf, scene: &Path, extra: &[&str]) -> Run {
        let out = dir.join("run");
        let child = Command::new(bin("coupler"))
            .args(["run", scene.to_str().unwrap(), "--out", out.to_str().unwrap()])
            .args(extra)
            .current_dir(workspace())
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start coupler");
        Run { dir, child }
    }

    fn out(&self) -> PathBuf {
        self.dir.join("run")
    }

    fn scene_arg(&self) -> String {
        self.out().join("scene.toml").display().to_string()
    }

    /// Completed windows so far (data rows of series.csv).
    fn rows(&self) -> usize {
        std::fs::read_to_string(self.out().join("series.csv")).map(|t| t.lines().count().saturating_sub(1)).unwrap_or(0)
    }

    /// Waits until `n` windows are complete; panics (after killing the run) if that takes too long.
    fn wait_rows(&mut self, n: u64) {
        let started = Instant::now();
        while (self.rows() as u64) < n {
            if started.elapsed() > Duration::from_secs(30) || self.child.try_wait().ok().flatten().is_some() {
                let _ = self.child.kill();
                panic!("the run did not reach window {n}: {} rows", self.rows());
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// The pid of participant `name`, found by its command line (scene of this run folder).
    fn participant_pid(&self, name: &str) -> String {
        let pattern = format!("--scene {} --name {name} ", self.scene_arg());
        let o = Command::new("pgrep").args(["-f", "--", &pattern]).output().expect("pgrep");
        let pids = String::from_utf8_lossy(&o.stdout).trim().to_string();
        assert!(!pids.is_empty() && !pids.contains('\n'), "participant '{name}': pgrep found {pids:?}");
        pids
    }

    /// Waits (bounded) for the coupler to exit; returns its exit code and stderr.
    fn finish(mut self, limit: Duration) -> (Option<i32>, String, Duration, PathBuf) {
        let started = Instant::now();
        while self.child.try_wait().expect("poll coupler").is_none() {
            if started.elapsed() > limit {
                let _ = self.child.kill();
                break;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        let elapsed = started.elapsed();
        let out = self.child.wait_with_output().expect("coupler output");
        (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned(), elapsed, self.dir)
    }
}

fn signal(sig: &str, pid: &str) {
    let status = Command::new("kill").args([sig, pid]).status().expect("kill");
    assert!(status.success(), "kill {sig} {pid} failed");
}

/// Processes whose command line names the run folder's scene, i.e. the run's participants.
fn survivors(dir: &Path) -> Vec<String> {
    let needle = dir.join("run/scene.toml").display().to_string();
    let ps = Command::new("ps").args(["-eo", "pid,stat,args"]).output().expect("ps");
    String::from_utf8_lossy(&ps.stdout).lines().filter(|l| l.contains(&needle)).map(str::to_string).collect()
}

/// Names of the iceoryx2 services that exist now (from their static configs).
fn service_names() -> Vec<String> {
    let entries = std::fs::read_dir("/tmp/iceoryx2/services").into_iter().flatten().flatten();
    entries
        .filter_map(|e| std::fs::read_to_string(e.path()).ok())
        .filter_map(|t| {
            t.lines().find_map(|l| l.strip_prefix("service_name = ").map(|n| n.trim_matches('"').to_string()))
        })
        .collect()
}

/// Processes of the iceoryx2 nodes whose folders exist now (from their details files).
fn node_processes() -> Vec<u32> {
    let entries = std::fs::read_dir("/tmp/iceoryx2/nodes").into_iter().flatten().flatten();
    entries
        .filter_map(|e| std::fs::read_to_string(e.path().join("iox2_node.details")).ok())
        .filter_map(|t| {
            t.split("process = ").nth(1).and_then(|r| r.split_whitespace().next()).and_then(|p| p.parse().ok())
        })
        .collect()
}

/// Nothing of this file's runs stays in iceoryx2: the listing equals the one from before the
/// run. Other programs on the machine may run at the same time (other developers' runs, which
/// the test lock does not cover); then the check is: no service of a run named "signals" and
/// no node of a dead process (every run cleans dead nodes up at its end).
fn nothing_left(before: &std::collections::BTreeSet<PathBuf>) {
    let now = ipc_files();
    if &now == before {
        return;
    }
    let foreign = service_names().iter().any(|n| !n.starts_with("rtm-cosim/signals-"))
        || before.iter().any(|p| p.starts_with("/tmp/iceoryx2/services") && !now.contains(p));
    let added: Vec<_> = now.difference(before).collect();
    let removed: Vec<_> = before.difference(&now).collect();
    assert!(foreign, "iceoryx2 files changed: added {added:?}, removed {removed:?}");
    let ours: Vec<String> = service_names().into_iter().filter(|n| n.starts_with("rtm-cosim/signals-")).collect();
    assert!(ours.is_empty(), "services of the run left behind: {ours:?}");
    let dead: Vec<u32> =
        node_processes().into_iter().filter(|pid| !Path::new(&format!("/proc/{pid}")).exists()).collect();
    assert!(dead.is_empty(), "nodes of dead processes left behind: {dead:?}");
    eprintln!("note: another program used iceoryx2 during the test; checked ownership instead of the listing");
}

/// The completed windows' rows are all there, in order, and the summary counts them.
fn completed_windows_kept(out: &Path) -> usize {
    let times = column(&out.join("series.csv"), "time_s");
    let expected: Vec<f64> = (1..=times.len()).map(|w| w as f64).collect();
    assert_eq!(times, expected, "series.csv misses or repeats a window");
    let s = summary(out);
    assert_eq!(s["windows"].as_u64(), Some(times.len() as u64), "summary: {s}");
    times.len()
}

#[test]
fn a_participant_killed_with_sigkill_is_named_with_its_signal_and_window() {
    let _guard = lock();
    for (seed, name) in [(7u64, "a"), (8, "b")] {
        let before = ipc_files();
        let at = window_for(seed, 5, 400);
        let mut run = Run::start(&format!("sigkill-{name}"), 100_000.0, &[]);
        run.wait_rows(at);
        let pid = run.participant_pid(name);
        signal("-9", &pid);
        let (code, stderr, detection, dir) = run.finish(Duration::from_secs(30));
        eprintln!("SIGKILL '{name}' after window {at}: coupler exited after {detection:?}");
        assert_eq!(code, Some(1), "{stderr}");
        let rows = completed_windows_kept(&dir.join("run"));
        assert!(rows as u64 >= at, "{rows} rows, killed after {at}");
        // the window that was running when the participant died is the one after the last row
        let window = format!("window {} (t = {}.000000 s)", rows + 1, rows);
        assert!(
            stderr.contains(&format!("participant '{name}'"))
                && stderr.contains("killed by signal 9")
                && stderr.contains(&window),
            "expected '{name}', signal 9 and {window}: {stderr}"
        );
        let status = summary(&dir.join("run"))["status"].as_str().unwrap_or("").to_string();
        assert!(status.contains("killed by signal 9") && status.contains(&window), "{status}");
        // issue 7: a dead participant stops the run within 2 s
        assert!(detection < Duration::from_secs(2), "took {detection:?}");
        assert!(survivors(&dir).is_empty(), "left running: {:?}", survivors(&dir));
        nothing_left(&before);
    }
}

/// SIGTERM or SIGINT sent to a participant itself (not to the coupler): the participant stops
/// with 128 + signal, and the coupler reports that exit like any other.
#[test]
fn a_participant_terminated_by_a_signal_exits_with_128_plus_signal() {
    let _guard = lock();
    for (seed, sig, code) in [(23u64, "-TERM", 143), (29, "-INT", 130)] {
        let before = ipc_files();
        let at = window_for(seed, 5, 400);
        let mut run = Run::start(&format!("participant{sig}"), 100_000.0, &[]);
        run.wait_rows(at);
        let pid = run.participant_pid("b");
        signal(sig, &pid);
        let (status, stderr, detection, dir) = run.finish(Duration::from_secs(30));
        eprintln!("{sig} to 'b' after window {at}: coupler exited after {detection:?}");
        assert_eq!(status, Some(1), "{stderr}");
        let rows = completed_windows_kept(&dir.join("run"));
        let window = format!("window {} (t = {}.000000 s)", rows + 1, rows);
        assert!(
            stderr.contains("participant 'b'")
                && stderr.contains(&format!("exit code {code}"))
                && stderr.contains(&window),
            "{sig}: expected 'b', exit code {code} and {window}: {stderr}"
        );
        assert!(detection < Duration::from_secs(2), "took {detection:?}");
        assert!(survivors(&dir).is_empty(), "left running: {:?}", survivors(&dir));
        nothing_left(&before);
    }
}

#[test]
fn a_stopped_participant_ends_the_run_after_the_timeout() {
    let _guard = lock();
    let before = ipc_files();
    let at = window_for(11, 5, 400);
    let mut run = Run::start("sigstop", 100_000.0, &["--set", "coupling.timeout=1.0"]);
    run.wait_rows(at);
    let pid = run.participant_pid("b");
    signal("-STOP", &pid);
    let (code, stderr, detection, dir) = run.finish(Duration::from_secs(30));
    eprintln!("SIGSTOP 'b' after window {at}: coupler exited after {detection:?}");
    // a stopped process must not outlive the run even if the coupler failed to kill it
    if !survivors(&dir).is_empty() {
        signal("-CONT", &pid);
        signal("-9", &pid);
    }
    assert_eq!(code, Some(1), "{stderr}");
    let rows = completed_windows_kept(&dir.join("run"));
    let window = format!("window {} (t = {}.000000 s)", rows + 1, rows);
    assert!(
        stderr.contains("participant 'b'") && stderr.contains("no reply within 1.0 s") && stderr.contains(&window),
        "expected 'b', the timeout and {window}: {stderr}"
    );
    // the hung participant is killed, not asked to finish: the coupler exits within 2 s of
    // the timeout, as it does after a death (issue 7)
    assert!(detection < Duration::from_secs(3), "took {detection:?} with a 1 s timeout");
    assert!(survivors(&dir).is_empty(), "left running: {:?}", survivors(&dir));
    nothing_left(&before);
}

#[test]
fn participants_exit_on_their_own_when_the_coupler_is_killed() {
    let _guard = lock();
    let before = ipc_files();
    let at = window_for(13, 5, 400);
    let mut run = Run::start("coupler-sigkill", 100_000.0, &[]);
    run.wait_rows(at);
    let pids = [run.participant_pid("a"), run.participant_pid("b")];
    signal("-9", &run.child.id().to_string());
    let killed = Instant::now();
    let (code, _, _, dir) = run.finish(Duration::from_secs(5));
    assert_eq!(code, None, "the coupler was killed by a signal");
    // issue 7: the participants notice within 2 s (they poll their parent every 20 ms)
    while !survivors(&dir).is_empty() && killed.elapsed() < Duration::from_secs(3) {
        std::thread::sleep(Duration::from_millis(10));
    }
    eprintln!("coupler SIGKILL after window {at}: participants {pids:?} gone after {:?}", killed.elapsed());
    assert!(survivors(&dir).is_empty(), "orphans 3 s after the coupler died: {:?}", survivors(&dir));
    // the killed coupler's shared memory stays until a new node cleans up dead nodes: the next
    // run does, and then nothing of either run is left
    let next = Run::start("after-coupler-sigkill", 3.0, &[]);
    let (code, stderr, _, next_dir) = next.finish(Duration::from_secs(30));
    assert_eq!(code, Some(0), "{stderr}");
    assert_eq!(completed_windows_kept(&next_dir.join("run")), 3);
    nothing_left(&before);
}

/// The coupler killed while a participant is inside a long step (the stub hangs in `advance`):
/// the participant does not wait for its step to end to notice.
#[test]
fn a_participant_busy_in_a_step_exits_when_the_coupler_is_killed() {
    let _guard = lock();
    let before = ipc_files();
    let dir = scratch("coupler-sigkill-mid-step");
    let mut text = std::fs::read_to_string(long_scene(&dir, 100.0)).unwrap();
    text.push_str("faults = { hang_at_window = 5 }\n");
    std::fs::write(dir.join("scene.toml"), text).unwrap();
    let mut run = Run::start_scene(dir.clone(), &dir.join("scene.toml"), &[]);
    let log = run.out().join("logs/b.log");
    let started = Instant::now();
    while !std::fs::read_to_string(&log).unwrap_or_default().contains("hanging") {
        assert!(started.elapsed() < Duration::from_secs(10), "the stub did not reach its hang");
        std::thread::sleep(Duration::from_millis(5));
    }
    signal("-9", &run.child.id().to_string());
    let killed = Instant::now();
    let _ = run.child.wait();
    while !survivors(&dir).is_empty() && killed.elapsed() < Duration::from_secs(3) {
        std::thread::sleep(Duration::from_millis(10));
    }
    eprintln!("coupler SIGKILL during a step: participants gone after {:?}", killed.elapsed());
    let left = survivors(&dir);
    for line in &left {
        if let Some(pid) = line.split_whitespace().next() {
            signal("-9", pid);
        }
    }
    assert!(left.is_empty(), "orphans 3 s after the coupler died: {left:?}");
    let next = Run::start("after-mid-step-sigkill", 3.0, &[]);
    let (code, stderr, _, _) = next.finish(Duration::from_secs(30));
    assert_eq!(code, Some(0), "{stderr}");
    nothing_left(&before);
}

/// SIGINT (Ctrl-C) and SIGTERM to the coupler: exit 128 + signal, completed windows kept,
/// the summary says why the run stopped, nothing left running or in shared memory.
fn termination(sig: &str, name: &str, code_expected: i32, seed: u64) {
    let _guard = lock();
    let before = ipc_files();
    let at = window_for(seed, 5, 400);
    let mut run = Run::start(&format!("coupler{sig}"), 100_000.0, &[]);
    run.wait_rows(at);
    signal(sig, &run.child.id().to_string());
    let (code, stderr, detection, dir) = run.finish(Duration::from_secs(30));
    eprintln!("{sig} to the coupler after window {at}: exited after {detection:?}");
    assert_eq!(code, Some(code_expected), "{stderr}");
    let rows = completed_windows_kept(&dir.join("run"));
    assert!(rows as u64 >= at);
    let window = format!("window {} (t = {}.000000 s)", rows + 1, rows);
    assert!(stderr.contains(&format!("termination request ({name})")) && stderr.contains(&window), "{stderr}");
    let status = summary(&dir.join("run"))["status"].as_str().unwrap_or("").to_string();
    assert!(status.contains(&format!("termination request ({name})")) && status.contains(&window), "{status}");
    assert!(detection < Duration::from_secs(2), "took {detection:?}");
    assert!(survivors(&dir).is_empty(), "left running: {:?}", survivors(&dir));
    nothing_left(&before);
}

#[test]
fn sigint_to_the_coupler_exits_130_and_keeps_the_completed_windows() {
    termination("-INT", "SIGINT", 130, 17);
}

#[test]
fn sigterm_to_the_coupler_exits_143_and_keeps_the_completed_windows() {
    termination("-TERM", "SIGTERM", 143, 19);
}

/// Ctrl-C while the coupler waits for a participant's handshake (here a program that never
/// sends one): exit code 130 as during the run, the participant stopped, nothing left.
#[test]
fn sigint_while_a_participant_starts_exits_130() {
    let _guard = lock();
    let before = ipc_files();
    let dir = scratch("sigint-launch");
    let text = std::fs::read_to_string(long_scene(&dir, 10.0)).unwrap().replacen(
        "[participants.a]\nprogram = \"stub\"",
        "[participants.a]\nprogram = \"sh\"\nargs = [\"-c\", \"while :; do sleep 0.05; done\"]",
        1,
    );
    assert!(text.contains("while :"));
    std::fs::write(dir.join("scene.toml"), text).unwrap();
    let run = Run::start_scene(dir.clone(), &dir.join("scene.toml"), &[]);
    // the silent participant is running: the coupler waits for its handshake
    let started = Instant::now();
    while survivors(&dir).is_empty() {
        assert!(started.elapsed() < Duration::from_secs(10), "the participant did not start");
        std::thread::sleep(Duration::from_millis(5));
    }
    signal("-INT", &run.child.id().to_string());
    let (code, stderr, detection, _) = run.finish(Duration::from_secs(30));
    eprintln!("SIGINT during the handshake: exited after {detection:?}");
    assert_eq!(code, Some(130), "{stderr}");
    assert!(stderr.contains("participant 'a'") && stderr.contains("termination request (SIGINT)"), "{stderr}");
    let s = summary(&dir.join("run"));
    assert!(s["status"].as_str().unwrap_or("").contains("termination request (SIGINT)"), "{s}");
    assert_eq!(s["windows"], 0);
    assert!(survivors(&dir).is_empty(), "left running: {:?}", survivors(&dir));
    nothing_left(&before);
}
