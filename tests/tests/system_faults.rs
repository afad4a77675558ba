//! A participant that fails or dies mid-run, and scenes with mistakes: the coupler stops
//! cleanly, names what went wrong, keeps what was written, leaves no shared memory behind.

mod common;

use std::path::Path;
use std::time::Duration;

use common::*;

fn pair_scene(dir: &Path, faults: &str) -> std::path::PathBuf {
    cosine_pair_scene(dir, "faulty", 10.0, &format!("faults = {faults}"))
}

fn no_orphans(dir: &Path) {
    // the participants were started with the scene in the run folder: none may survive
    let needle = dir.join("run/scene.toml").display().to_string();
    let ps = std::process::Command::new("ps").args(["-eo", "args"]).output().expect("ps");
    let listing = String::from_utf8_lossy(&ps.stdout);
    assert!(!listing.lines().any(|l| l.contains(&needle)), "a participant outlived the coupler");
}

#[test]
fn a_participant_error_stops_the_run_and_names_it() {
    let _guard = lock();
    for (faults, expect) in [
        ("{ error_at_window = 3 }", "reported failure"),
        ("{ exit_at_window = 3, exit_code = 7 }", "exit code 7"),
        ("{ abort_at_window = 3 }", "killed by signal"),
        ("{ nan_at_window = 3 }", "not finite"),
        (
            "{ short_write_at_window = 3 }",
            "wrote 2 values of 'x', but mesh 'stub-nodes' announced 3 vertices x 1 components",
        ),
    ] {
        let before = ipc_files();
        let dir = scratch("fault");
        let scene = pair_scene(&dir, faults);
        let out = dir.join("run");
        let o = coupler(&["run", scene.to_str().unwrap(), "--out", out.to_str().unwrap()], Duration::from_secs(30));
        assert_eq!(o.code, Some(1), "{faults}: {}", o.stderr);
        assert!(o.stderr.contains("'b'") && o.stderr.contains(expect), "{faults}: {}", o.stderr);
        // the stub counts windows from 0 (index 3), the coupler's logs and messages from 1
        assert!(o.stderr.contains("window 4 (t = 3.000000 s)"), "{faults}: {}", o.stderr);
        // issue 2: the coupler exits within 2 s of the failure (the whole run is shorter)
        assert!(o.elapsed < Duration::from_secs(2), "{faults}: took {:?}", o.elapsed);
        // the three completed windows are kept
        assert_eq!(column(&out.join("series.csv"), "time_s"), vec![1.0, 2.0, 3.0], "{faults}");
        let s = summary(&out);
        assert!(s["status"].as_str().unwrap_or("").contains("window 4"), "{faults}: {s}");
        assert_eq!(s["windows"], 3);
        no_orphans(&dir);
        assert_eq!(ipc_files(), before, "{faults}: iceoryx2 files left behind");
    }
}

#[test]
fn bad_scenes_exit_with_code_2_and_name_the_problem() {
    // a run launches the participants whose sections are fine before one rejects its own
    let _guard = lock();
    let before = ipc_files();
    let dir = scratch("bad-scenes");
    let good = std::fs::read_to_string(pair_scene(&dir, "{}")).unwrap();
    let cases = [
        ("unknown key", good.replace("window = 1.0", "window = 1.0\nwindwo = 2.0"), "windwo"),
        ("wrong type", good.replace("window = 1.0", "window = \"fast\""), "coupling.window"),
        ("bad value", good.replace("window = 1.0", "window = -1.0"), "coupling.window"),
        ("unknown scheme", good.replace("\"serial-implicit\"", "\"serial-magic\""), "serial-magic"),
        ("unknown program", good.replace("program = \"stub\"", "program = \"no-such-solver\""), "no-such-solver"),
        ("participant key", good.replace("faults = {}", "faults = {}\nmodle = 3"), "modle"),
        ("syntax", good.replace("[run]", "[run"), "syntax"),
    ];
    for (what, text, needle) in cases {
        let path = dir.join(format!("{}.toml", what.replace(' ', "-")));
        std::fs::write(&path, text).unwrap();
        for command in ["check", "run"] {
            let mut args = vec![command, path.to_str().unwrap()];
            if command == "run" {
                args.extend(["--out", "/tmp/rtm-bad-scene-out"]);
            }
            let o = coupler(&args, Duration::from_secs(30));
            assert_eq!(o.code, Some(2), "{what} ({command}): {}", o.stderr);
            assert!(
                o.stderr.contains(needle) && o.stderr.contains(path.to_str().unwrap()),
                "{what} ({command}): {}",
                o.stderr
            );
        }
    }
    let missing = dir.join("missing.toml");
    let o = coupler(&["run", missing.to_str().unwrap()], Duration::from_secs(30));
    assert_eq!(o.code, Some(2));
    assert!(o.stderr.contains("missing.toml"), "{}", o.stderr);
    let o = coupler(
        &["check", dir.join("unknown-key.toml").to_str().unwrap(), "--set", "coupling.window"],
        Duration::from_secs(30),
    );
    assert_eq!(o.code, Some(2), "--set without a value: {}", o.stderr);
    assert_eq!(ipc_files(), before, "iceoryx2 files left behind");
}

/// Acceleration field names are checked against the fields the scheme will accelerate when
/// the scene is read: bad input (exit 2) from `check` and from `run` before anything starts
/// (no run folder is made), not a setup failure after the launch.
#[test]
fn acceleration_data_that_no_exchange_has_is_rejected_before_the_launch() {
    let _guard = lock();
    let dir = scratch("bad-acceleration-data");
    let cases = [
        ("misspelt", vec!["coupling.acceleration.data=[\"cross-sectin\"]"], "cross-sectin"),
        // serial-implicit accelerates what the second participant (solid) writes
        ("first participant's field", vec!["coupling.acceleration.data=[\"pressure\"]"], "'solid'"),
        (
            "parallel",
            vec![
                "coupling.scheme=\"parallel-implicit\"",
                "coupling.acceleration.data=[\"cross-section\", \"presure\"]",
            ],
            "presure",
        ),
        (
            "preconditioner scaling",
            vec!["coupling.acceleration.preconditioner={ kind = \"constant\", scaling = { pressure = 2.0 } }"],
            "scaling.pressure",
        ),
    ];
    for (what, sets, needle) in cases {
        for command in ["check", "run"] {
            let out = dir.join(format!("{}-{command}", what.replace(' ', "-")));
            let out_arg = out.to_string_lossy().into_owned();
            let mut args = vec![command, "cases/elastic-tube-1d/iqn-ils.toml"];
            if command == "run" {
                args.extend(["--out", out_arg.as_str()]);
            }
            for s in &sets {
                args.extend(["--set", s]);
            }
            let o = coupler(&args, Duration::from_secs(30));
            assert_eq!(o.code, Some(2), "{what} ({command}): {}", o.stderr);
            assert!(
                o.stderr.contains(needle) && o.stderr.contains("coupling.acceleration"),
                "{what} ({command}): {}",
                o.stderr
            );
            assert!(!out.exists(), "{what}: the run started ({} exists)", out.display());
        }
    }
}

/// Every scene error that needs no participant's answer is found when the scene is read: exit 2
/// from `check` and from `run`, naming the key, before any participant starts. A started
/// participant would have its log in the run folder's `logs/`, so no run folder means none ran.
#[test]
fn scene_errors_are_found_before_any_participant_starts() {
    let _guard = lock();
    let dir = scratch("bad-scene-before-launch");
    let cases: [(&str, &[&str], &str); 6] = [
        (
            "exchange data twice",
            &["coupling.exchange.1.data=\"pressure\"", "coupling.convergence.1.data=\"pressure\""],
            "coupling.exchange.1.data",
        ),
        ("exchange to nobody", &["coupling.exchange.0.to=\"wall\""], "coupling.exchange.0.to"),
        (
            "convergence data not exchanged",
            &["coupling.convergence.0.data=\"velocity\""],
            "coupling.convergence.0.data",
        ),
        (
            "own data through a projection",
            &["coupling.exchange.0.to=\"fluid\"", "coupling.exchange.0.mapping=\"nearest-projection\""],
            "coupling.exchange.0.mapping",
        ),
        ("zero max_iterations", &["coupling.max_iterations=0"], "coupling.max_iterations"),
        ("unknown mapping", &["coupling.exchange.1.mapping=\"rbf\""], "coupling.exchange[1].mapping"),
    ];
    for (what, sets, needle) in cases {
        for command in ["check", "run"] {
            let out = dir.join(format!("{}-{command}", what.replace(' ', "-")));
            let out_arg = out.to_string_lossy().into_owned();
            let mut args = vec![command, "cases/elastic-tube-1d/iqn-ils.toml"];
            if command == "run" {
                args.extend(["--out", out_arg.as_str()]);
            }
            for s in sets {
                args.extend(["--set", s]);
            }
            let o = coupler(&args, Duration::from_secs(30));
            assert_eq!(o.code, Some(2), "{what} ({command}): {}", o.stderr);
            assert!(o.stderr.contains(needle) && o.stderr.contains("iqn-ils.toml"), "{what} ({command}): {}", o.stderr);
            assert!(!out.exists(), "{what}: the run started ({} exists)", out.display());
        }
    }
}

#[test]
fn a_hung_participant_is_stopped_after_the_timeout() {
    let _guard = lock();
    let before = ipc_files();
    let dir = scratch("hang");
    let scene = pair_scene(&dir, "{ hang_at_window = 2 }");
    let out = dir.join("run");
    let o = coupler(
        &["run", scene.to_str().unwrap(), "--out", out.to_str().unwrap(), "--set", "coupling.timeout=1.0"],
        Duration::from_secs(30),
    );
    assert_eq!(o.code, Some(1), "{}", o.stderr);
    assert!(
        o.stderr.contains("'b'") && o.stderr.contains("no reply within 1.0 s") && o.stderr.contains("window 3"),
        "{}",
        o.stderr
    );
    assert_eq!(column(&out.join("series.csv"), "time_s"), vec![1.0, 2.0]);
    no_orphans(&dir);
    assert_eq!(ipc_files(), before, "iceoryx2 files left behind");
}
