//! Participants written against the preCICE v3 Python API (module `precice`, bindings/python)
//! coupled by the coupler from a precice-config.xml: the elastic tube in Python against
//! preCICE 3.4.1's iteration log, the same run from the imported TOML scene, Python against the
//! Rust tube, subcycling, the misuse errors, and faults. The Python interpreter with the
//! package installed is `$RTM_COSIM_PYTHON`, else `.venv-precice/bin/python` (.ci/run makes it).

// Test helpers unwrap what the test set up: a panic there is the failed test, with its line.
#![allow(clippy::unwrap_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::*;

fn python() -> PathBuf {
    let path = std::env::var_os("RTM_COSIM_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace().join(".venv-precice/bin/python"));
    assert!(
        path.is_file(),
        "{} is missing: .ci/run makes the venv with numpy and the precice package (maturin)",
        path.display()
    );
    path
}

/// A copy of cases/elastic-tube-1d/precice in a fresh folder (its rendezvous files are its own).
fn tube_case(tag: &str) -> PathBuf {
    let dir = scratch(tag);
    let case = workspace().join("cases/elastic-tube-1d/precice");
    for file in ["precice-config.xml", "fluid/fluid.py", "solid/solid.py"] {
        let to = dir.join(file);
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::copy(case.join(file), &to).unwrap();
    }
    dir
}

/// Processes this test binary started (their iceoryx2 nodes must be gone after a run).
static SPAWNED: std::sync::Mutex<Vec<u32>> = std::sync::Mutex::new(Vec::new());

fn spawn(program: &Path, args: &[&str], cwd: &Path) -> Child {
    let child = Command::new(program)
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("start {}: {e}", program.display()));
    SPAWNED.lock().unwrap_or_else(|e| e.into_inner()).push(child.id());
    child
}

/// Waits for every child (killing all after `limit`: no unbounded waits) and collects them.
fn wait_all(children: Vec<Child>, limit: Duration) -> Vec<Outcome> {
    let started = Instant::now();
    let mut children: Vec<Option<Child>> = children.into_iter().map(Some).collect();
    let mut done: Vec<Option<Outcome>> = children.iter().map(|_| None).collect();
    while done.iter().any(Option::is_none) {
        for (slot, out) in children.iter_mut().zip(done.iter_mut()) {
            let finished = slot.as_mut().is_some_and(|c| c.try_wait().ok().flatten().is_some());
            if finished || (started.elapsed() > limit && slot.is_some()) {
                let mut child = slot.take().unwrap();
                let _ = child.kill();
                let o = child.wait_with_output().expect("output");
                *out = Some(Outcome {
                    code: o.status.code(),
                    stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
                    stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
                    elapsed: started.elapsed(),
                });
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    done.into_iter().map(Option::unwrap).collect()
}

/// `coupler run SCENE` in `case` with the fluid and solid scripts started by the user in their
/// folders (the solid only with `Some` arguments: else the coupler starts it); returns the
/// outcomes of coupler, fluid, solid.
fn coupled(
    case: &Path,
    scene: &str,
    coupler_args: &[&str],
    fluid_args: &[&str],
    solid_args: Option<&[&str]>,
) -> (Outcome, Outcome, Outcome) {
    let mut args = vec!["run", scene, "--out", "run"];
    args.extend_from_slice(coupler_args);
    let coupler = spawn(&bin("coupler"), &args, case);
    let python = python();
    let mut children = vec![coupler];
    let fluid: Vec<&str> = ["fluid.py"].into_iter().chain(fluid_args.iter().copied()).collect();
    children.push(spawn(&python, &fluid, &case.join("fluid")));
    if let Some(solid_args) = solid_args {
        let solid: Vec<&str> = ["solid.py"].into_iter().chain(solid_args.iter().copied()).collect();
        children.push(spawn(&python, &solid, &case.join("solid")));
    }
    // about 5 s on an idle machine; generous for a loaded one
    let mut outs = wait_all(children, Duration::from_secs(300)).into_iter();
    let (c, f) = (outs.next().unwrap(), outs.next().unwrap());
    let s = outs.next().unwrap_or(Outcome {
        code: None,
        stdout: String::new(),
        stderr: String::new(),
        elapsed: Duration::ZERO,
    });
    (c, f, s)
}

/// The tolerances system_tube.rs holds the Rust tube to (issue 2).
fn assert_like_precice(ours: &[u32], what: &str) {
    let theirs = precice_iterations();
    assert_eq!(ours.len(), 100, "{what}");
    let total: u32 = ours.iter().sum();
    // issue 2: 854 +/- 3 % iterations in 100 windows (preCICE's Python participants)
    assert!((828..=880).contains(&total), "{what}: total {total}");
    // issue 2: per-window counts within +/- 1 in at least 90 % of the windows
    let close = ours.iter().zip(&theirs).filter(|(a, b)| a.abs_diff(**b) <= 1).count();
    assert!(close >= 90, "{what}: {close} of 100 windows within +/- 1");
    // the first windows agree exactly; round-off decides counts at the 1e-5 threshold later
    // (measured: the Rust tube agrees in 15, this Python tube with numpy in 14: window 15 takes
    // 8 iterations against preCICE's 9 with one BLAS thread, 9 with OpenBLAS's threads)
    assert_eq!(ours[..14], theirs[..14], "{what}");
}

/// No iceoryx2 node of a process this test started is left (other helpers' and tests' runs on
/// the machine may add and remove files meanwhile, so only our processes' nodes are attributable;
/// a node's details file names its process).
fn assert_clean(before: &std::collections::BTreeSet<PathBuf>) {
    let ours = SPAWNED.lock().unwrap_or_else(|e| e.into_inner()).clone();
    let left: Vec<String> = ipc_files()
        .difference(before)
        .filter(|p| p.file_name().is_some_and(|n| n == "iox2_node.details"))
        .filter_map(|p| std::fs::read_to_string(p).ok())
        .filter_map(|text| text.lines().find_map(|l| l.strip_prefix("process = ")?.trim().parse::<u32>().ok()))
        .filter(|pid| ours.contains(pid))
        .map(|pid| pid.to_string())
        .collect();
    assert!(left.is_empty(), "iceoryx2 nodes of processes {left:?} were left behind");
}

fn assert_ok(o: &Outcome, who: &str) {
    assert_eq!(o.code, Some(0), "{who} failed:\n{}\n{}", o.stdout, o.stderr);
}

#[test]
fn python_tube_from_the_xml_and_from_the_imported_scene_matches_precice() {
    let _guard = lock();
    let before = ipc_files();
    let case = tube_case("precice-tube");
    let (c, f, s) = coupled(&case, "precice-config.xml", &[], &[], Some(&[]));
    assert_ok(&c, "coupler");
    assert_ok(&f, "fluid");
    assert_ok(&s, "solid");
    // m2n and log are read and ignored, with a note
    assert!(
        c.stderr.contains("<m2n:sockets> is read and ignored") && c.stderr.contains("<log> is read and ignored"),
        "{}",
        c.stderr
    );
    let from_xml = iterations(&case.join("run"));
    assert_like_precice(&from_xml, "from the XML");
    assert_eq!(summary(&case.join("run"))["status"], "completed");
    assert!(!case.join("precice-run").exists(), "the rendezvous files were left behind");
    assert_clean(&before);

    let import =
        wait_all(vec![spawn(&bin("coupler"), &["import", "precice-config.xml"], &case)], Duration::from_secs(30))
            .remove(0);
    assert_ok(&import, "coupler import");
    std::fs::write(case.join("scene.toml"), &import.stdout).unwrap();
    std::fs::remove_dir_all(case.join("run")).unwrap();
    let (c, f, s) = coupled(&case, "scene.toml", &[], &[], Some(&[]));
    for (o, who) in [(&c, "coupler"), (&f, "fluid"), (&s, "solid")] {
        assert_ok(o, who);
    }
    // the same participants and settings: the same iterations, window by window
    assert_eq!(iterations(&case.join("run")), from_xml);
    assert_clean(&before);
}

#[test]
fn python_fluid_against_the_rust_solid_and_a_python_solid_that_the_coupler_starts() {
    let _guard = lock();
    let before = ipc_files();
    let case = tube_case("precice-mixed");
    let import =
        wait_all(vec![spawn(&bin("coupler"), &["import", "precice-config.xml"], &case)], Duration::from_secs(30))
            .remove(0);
    assert_ok(&import, "coupler import");
    std::fs::write(case.join("scene.toml"), &import.stdout).unwrap();
    // the Rust tube's solid announces the same mesh and data names (DESIGN.md 6)
    let rust_solid =
        ["--remove", "participants.solid.started_by", "--set", "participants.solid.program=\"tube-solid\""];
    let (c, f, _) = coupled(&case, "scene.toml", &rust_solid, &[], None);
    assert_ok(&c, "coupler");
    assert_ok(&f, "fluid");
    assert_like_precice(&iterations(&case.join("run")), "Python fluid, Rust solid");
    std::fs::remove_dir_all(case.join("run")).unwrap();

    // `program` as a command line, run in its working directory relative to the scene
    let program = format!("participants.solid.program=\"{} solid.py ../precice-config.xml\"", python().display());
    let launched = [
        "--remove",
        "participants.solid.started_by",
        "--set",
        &program,
        "--set",
        "participants.solid.workdir=\"solid\"",
        "--set",
        "run.end_time=0.16",
    ];
    let (c, f, _) = coupled(&case, "scene.toml", &launched, &[], None);
    assert_ok(&c, "coupler");
    assert_ok(&f, "fluid");
    // 16 windows (0.15 s would end in a window shortened by round-off); the first 14 take as
    // many iterations as preCICE's, as in the full runs above
    let ours = iterations(&case.join("run"));
    assert_eq!(ours.len(), 16);
    assert_eq!(ours[..14], precice_iterations()[..14], "Python solid started by the coupler");
    let log = std::fs::read_to_string(case.join("run/logs/solid.log")).unwrap_or_default();
    assert!(c.stderr.is_empty() || !c.stderr.contains("error"), "{}", c.stderr);
    assert!(!log.contains("Traceback"), "{log}");
    assert_clean(&before);
}

/// A stiffer tube (E = 1e5) with the fluid subcycling at a quarter window (system_tube.rs
/// explains why E = 1e4 is too strongly coupled for that), once with the cross-section
/// constant over the window (waveform-degree 0) and once interpolated linearly in time
/// (preCICE's default 1): the Python fluid reads through the `precice` API what the Rust fluid
/// reads through the protocol with `time_step`, so each Python run must follow the Rust run of
/// the same degree, and the two degrees must differ (system_tube.rs: 1344 Pa against 787 Pa).
#[test]
fn subcycling_at_a_quarter_window_reads_data_interpolated_as_configured() {
    let _guard = lock();
    let before = ipc_files();
    let case = tube_case("precice-subcycling");
    // 30 windows keep the test short (the subcycled Python fluid costs 4 steps per iteration)
    let xml = std::fs::read_to_string(case.join("precice-config.xml"))
        .unwrap()
        .replace("<max-time value=\"1.0\" />", "<max-time value=\"0.3\" />");
    let constant = xml.replace(
        "<data:scalar name=\"cross-section\" />",
        "<data:scalar name=\"cross-section\" waveform-degree=\"0\" />",
    );
    assert_ne!(constant, xml);
    let mut inlet_pressures = Vec::new();
    for (config, degree) in [(&constant, 0), (&xml, 1)] {
        std::fs::write(case.join("precice-config.xml"), config).unwrap();
        let _ = std::fs::remove_dir_all(case.join("run"));
        let stiff = ["--young-modulus", "1e5"];
        let fluid = ["--young-modulus", "1e5", "--time-step", "0.0025", "--series", "series.csv"];
        let (c, f, s) = coupled(&case, "precice-config.xml", &[], &fluid, Some(&stiff));
        for (o, who) in [(&c, "coupler"), (&f, "fluid"), (&s, "solid")] {
            assert_ok(o, who);
        }
        // 30 windows of 4 steps
        assert!(f.stdout.contains("120 steps"), "{}", f.stdout);
        let rust = case.join(format!("rust-{degree}"));
        let o = coupler(
            &[
                "run",
                "cases/elastic-tube-1d/iqn-ils.toml",
                "--out",
                rust.to_str().unwrap(),
                "--set",
                "participants.fluid.young_modulus=1e5",
                "--set",
                "participants.solid.young_modulus=1e5",
                "--set",
                "participants.fluid.time_step=0.0025",
                "--set",
                "run.end_time=0.3",
                "--set",
                &format!("coupling.exchange.1.waveform_degree={degree}"),
            ],
            Duration::from_secs(300),
        );
        assert_eq!(o.code, Some(0), "{}", o.stderr);
        let (ours, theirs) = (iterations(&case.join("run")), iterations(&rust));
        let (to, tt): (u32, u32) = (ours.iter().sum(), theirs.iter().sum());
        // the same equations and settings; numpy and faer round off differently, which moves
        // counts at the 1e-5 threshold (as the stub solid does in system_tube.rs: 2 %; measured
        // here: degree 0 within 2 %, degree 1 165 against 174, 5.2 %, while the inlet pressures
        // of that run agree to 5.8e-6 of their scale)
        assert!(to.abs_diff(tt) <= tt * 6 / 100, "degree {degree}, totals: Python {to}, Rust {tt}");
        assert_eq!(ours.len(), 30);
        let close = ours.iter().zip(&theirs).filter(|(a, b)| a.abs_diff(**b) <= 1).count();
        assert!(close >= 27, "degree {degree}: {close} of 30 windows within +/- 1");
        let pp = column(&case.join("fluid/series.csv"), "inlet_pressure_pa");
        let pr = column(&rust.join("series.csv"), "inlet_pressure_pa");
        assert_eq!(pp.len(), pr.len());
        let scale = pr.iter().fold(0.0f64, |m, p| m.max(p.abs()));
        let worst = pp.iter().zip(&pr).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        // both converged to relative 1e-5 per window: the accepted states agree to that order
        assert!(worst < 1e-3 * scale, "degree {degree}: inlet pressures differ by {worst} (scale {scale})");
        inlet_pressures.push((pp, scale));
    }
    // the interpolated reads are not the constant ones: the runs differ far above the 1e-3
    // agreement of each with its Rust twin
    let ((p0, s0), (p1, _)) = (&inlet_pressures[0], &inlet_pressures[1]);
    let apart = p0.iter().zip(p1).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(apart > 1e-2 * s0, "degree 0 and 1 differ by only {apart} (scale {s0})");
    assert_clean(&before);
}

/// Writes the case's precice-config.xml with `edits` (text and replacement; each must occur).
fn edit_config(case: &Path, edits: &[(&str, &str)]) {
    let path = case.join("precice-config.xml");
    let mut xml = std::fs::read_to_string(&path).unwrap();
    for (from, to) in edits {
        assert!(xml.contains(from), "the tube configuration has no {from}");
        xml = xml.replace(from, to);
    }
    std::fs::write(path, xml).unwrap();
}

/// `coupler bench` on a preCICE configuration, its Python participants started by the coupler
/// from command lines in their folders: the table reports the runs in the bench folder, and the
/// scene's variant takes preCICE's iterations in the first windows.
#[test]
fn bench_on_a_precice_configuration_with_python_participants() {
    let _guard = lock();
    let before = ipc_files();
    let case = tube_case("precice-bench");
    // 10 windows keep the three runs (reference, scene, IQN-IMVJ) short
    edit_config(&case, &[("<max-time value=\"1.0\" />", "<max-time value=\"0.1\" />")]);
    let python = python();
    let program =
        |who: &str| format!("participants.{who}.program=\"{} {who}.py ../precice-config.xml\"", python.display());
    let (fluid, solid) = (program("fluid"), program("solid"));
    let args = [
        "bench",
        "precice-config.xml",
        "--acceleration",
        "scene,iqn-imvj",
        "--out",
        "bench",
        "--remove",
        "participants.fluid.started_by",
        "--set",
        &fluid,
        "--set",
        "participants.fluid.workdir=\"fluid\"",
        "--remove",
        "participants.solid.started_by",
        "--set",
        &solid,
        "--set",
        "participants.solid.workdir=\"solid\"",
    ];
    let o = wait_all(vec![spawn(&bin("coupler"), &args, &case)], Duration::from_secs(300)).remove(0);
    assert_ok(&o, "coupler bench");
    let bench = case.join("bench");
    for (label, folder) in [("scene", "0-scene"), ("iqn-imvj", "1-iqn-imvj")] {
        let row = o.stdout.lines().find(|l| l.split_whitespace().next() == Some(label)).unwrap_or_else(|| {
            panic!("no row {label}:\n{}", o.stdout);
        });
        let cols: Vec<&str> = row.split_whitespace().collect();
        let ours = iterations(&bench.join(folder));
        let total: u32 = ours.iter().sum();
        // windows and total iterations as the run folder has them, and the run completed
        assert_eq!((cols[1], cols[2]), ("10", total.to_string().as_str()), "{label}: {row}");
        assert_eq!(cols.last().copied(), Some("completed"), "{label}: {row}");
        if label == "scene" {
            assert_eq!(ours, precice_iterations()[..10], "the scene's variant against preCICE's log");
        }
    }
    // the reference (limits / 100) needs more iterations than the scene
    let reference: u32 = iterations(&bench.join("reference")).iter().sum();
    let scene: u32 = iterations(&bench.join("0-scene")).iter().sum();
    assert!(reference > scene, "reference {reference}, scene {scene}");
    assert_clean(&before);
}

/// The XML's parallel-implicit scheme with both data accelerated (IQN-ILS, value
/// preconditioner) on the Python tube, against the Rust tube on the imported scene.
#[test]
fn parallel_implicit_python_tube_from_the_xml_follows_the_rust_tube() {
    let _guard = lock();
    let before = ipc_files();
    let case = tube_case("precice-parallel");
    edit_config(
        &case,
        &[
            ("<coupling-scheme:serial-implicit>", "<coupling-scheme:parallel-implicit>"),
            ("</coupling-scheme:serial-implicit>", "</coupling-scheme:parallel-implicit>"),
            ("<max-iterations value=\"40\" />", "<max-iterations value=\"100\" />"),
            ("<max-time value=\"1.0\" />", "<max-time value=\"0.3\" />"),
            (
                "<data name=\"cross-section\" mesh=\"solid-nodes\" />\n      <initial",
                "<data name=\"cross-section\" mesh=\"solid-nodes\" />\n      <data name=\"pressure\" mesh=\"solid-nodes\" />\n      <initial",
            ),
            ("<preconditioner type=\"constant\" />", "<preconditioner type=\"value\" />"),
        ],
    );
    let (c, f, s) = coupled(&case, "precice-config.xml", &[], &["--series", "series.csv"], Some(&[]));
    for (o, who) in [(&c, "coupler"), (&f, "fluid"), (&s, "solid")] {
        assert_ok(o, who);
    }
    let import =
        wait_all(vec![spawn(&bin("coupler"), &["import", "precice-config.xml"], &case)], Duration::from_secs(30))
            .remove(0);
    assert_ok(&import, "coupler import");
    std::fs::write(case.join("scene.toml"), &import.stdout).unwrap();
    let rust = case.join("rust");
    let o = coupler(
        &[
            "run",
            case.join("scene.toml").to_str().unwrap(),
            "--out",
            rust.to_str().unwrap(),
            "--remove",
            "participants.fluid.started_by",
            "--set",
            "participants.fluid.program=\"tube-fluid\"",
            "--remove",
            "participants.solid.started_by",
            "--set",
            "participants.solid.program=\"tube-solid\"",
        ],
        Duration::from_secs(300),
    );
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    let (ours, theirs) = (iterations(&case.join("run")), iterations(&rust));
    assert_eq!((ours.len(), theirs.len()), (30, 30));
    let (to, tt): (u32, u32) = (ours.iter().sum(), theirs.iter().sum());
    // numpy and faer round off differently, which moves counts at the 1e-5 threshold (the
    // subcycling test above: up to 5.2 %; measured here 336 against 341)
    assert!(to.abs_diff(tt) <= tt * 6 / 100, "totals: Python {to}, Rust {tt}");
    let pp = column(&case.join("fluid/series.csv"), "inlet_pressure_pa");
    let pr = column(&rust.join("series.csv"), "inlet_pressure_pa");
    assert_eq!(pp.len(), pr.len());
    let scale = pr.iter().fold(0.0f64, |m, p| m.max(p.abs()));
    let worst = pp.iter().zip(&pr).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    // both converged to relative 1e-5 per window: the accepted states agree to that order
    // (measured 4.9e-3 Pa of 284 Pa)
    assert!(worst < 1e-3 * scale, "inlet pressures differ by {worst} (scale {scale})");
    assert_clean(&before);
}

fn misuse(config: &Path, case: &str) -> Outcome {
    let script = workspace().join("tests/python/misuse.py");
    let cwd = config.parent().unwrap();
    wait_all(
        vec![spawn(&python(), &[script.to_str().unwrap(), config.to_str().unwrap(), case], cwd)],
        Duration::from_secs(60),
    )
    .remove(0)
}

#[test]
fn misuse_raises_the_errors_precice_users_know() {
    let _guard = lock();
    let before = ipc_files();
    let case = tube_case("precice-misuse");
    let config = case.join("precice-config.xml");
    for (what, needle) in [
        ("write-before-initialize", "writeData(...) of data \"pressure\" cannot be called before initialize()"),
        ("unknown-data", "This participant does not use Data \"velocity\", but attempted to read it"),
        ("vertex-out-of-range", "invalid Vertex ID (101) of mesh \"solid-nodes\""),
        ("unknown-participant", "specified in the constructor of the preCICE interface as \"Fluid\", is not defined"),
    ] {
        let o = misuse(&config, what);
        assert_eq!(o.code, Some(0), "{what}: {}{}", o.stdout, o.stderr);
        assert!(o.stdout.contains(needle), "{what}: {}", o.stdout);
    }
    // advance past the end: two windows, then one advance too many
    let xml =
        std::fs::read_to_string(&config).unwrap().replace("<max-time value=\"1.0\" />", "<max-time value=\"0.02\" />");
    std::fs::write(&config, xml).unwrap();
    let coupler = spawn(&bin("coupler"), &["run", "precice-config.xml", "--out", "run"], &case);
    let fluid = spawn(&python(), &["fluid.py"], &case.join("fluid"));
    let script = workspace().join("tests/python/misuse.py");
    let solid =
        spawn(&python(), &[script.to_str().unwrap(), "../precice-config.xml", "advance-past-end"], &case.join("solid"));
    let outs = wait_all(vec![coupler, fluid, solid], Duration::from_secs(60));
    assert_ok(&outs[0], "coupler");
    assert_ok(&outs[1], "fluid");
    assert_eq!(outs[2].code, Some(0), "{}{}", outs[2].stdout, outs[2].stderr);
    assert!(outs[2].stdout.contains("advance() cannot be called after the coupling has ended"), "{}", outs[2].stdout);
    assert_eq!(summary(&case.join("run"))["windows"], 2);
    assert_clean(&before);
}

#[test]
fn tags_the_coupler_cannot_honour_exit_2_with_tag_line_and_what_is_supported() {
    let case = tube_case("precice-unsupported");
    let xml = std::fs::read_to_string(case.join("precice-config.xml")).unwrap();
    let check = |text: &str| {
        std::fs::write(case.join("precice-config.xml"), text).unwrap();
        wait_all(vec![spawn(&bin("coupler"), &["check", "precice-config.xml"], &case)], Duration::from_secs(30))
            .remove(0)
    };
    let o = check(&xml);
    assert_ok(&o, "coupler check");
    assert!(o.stdout.contains("ok (2 participants)"), "{}", o.stdout);
    let line_of = |text: &str, needle: &str| 1 + text[..text.find(needle).unwrap()].matches('\n').count();
    let rbf = "<mapping:rbf-thin-plate-splines direction=\"read\" from=\"solid-nodes\" to=\"fluid-nodes\" constraint=\"consistent\" />";
    let cases = [
        (
            xml.replace(
                "<mapping:nearest-neighbor direction=\"read\"",
                &format!("{rbf}\n    <mapping:nearest-neighbor direction=\"read\""),
            ),
            "mapping:rbf-thin-plate-splines",
            "mapping:nearest-neighbor, mapping:nearest-projection",
        ),
        (xml.replace("acceleration:IQN-ILS", "acceleration:IQN-IMVJ"), "acceleration:IQN-IMVJ", "acceleration:IQN-ILS"),
        (
            xml.replace("coupling-scheme:serial-implicit", "coupling-scheme:multi"),
            "coupling-scheme:multi",
            "serial-implicit",
        ),
        (
            xml.replace(
                "<max-iterations value=\"40\" />",
                "<max-iterations value=\"40\" />\n    <extrapolation-order value=\"1\" />",
            ),
            "extrapolation-order",
            "max-iterations",
        ),
    ];
    for (text, tag, supported) in cases {
        let o = check(&text);
        assert_eq!(o.code, Some(2), "{tag}: {}", o.stderr);
        let line = format!("on line {}", line_of(&text, &format!("<{tag}")));
        assert!(
            o.stderr.contains(tag) && o.stderr.contains(&line) && o.stderr.contains(supported),
            "{tag}: {}",
            o.stderr
        );
    }
    // a value that is not allowed names the attribute
    let o = check(&xml.replace(
        "constraint=\"consistent\" />\n  </participant>",
        "constraint=\"scaled-consistent-surface\" />\n  </participant>",
    ));
    assert_eq!(o.code, Some(2), "{}", o.stderr);
    assert!(o.stderr.contains("constraint") && o.stderr.contains("scaled-consistent-surface"), "{}", o.stderr);
}

#[test]
fn a_python_participant_that_dies_hangs_or_exits_early_stops_the_run_cleanly() {
    let _guard = lock();
    for (fault, expect) in [("die", "ended"), ("hang", "no reply within"), ("exit", "without finalize()")] {
        let before = ipc_files();
        let case = tube_case(&format!("precice-fault-{fault}"));
        let solid = ["--fault", fault, "--fault-window", "3"];
        let (c, f, s) = coupled(&case, "precice-config.xml", &["--set", "coupling.timeout=3"], &[], Some(&solid));
        assert_eq!(c.code, Some(1), "{fault}: {}", c.stderr);
        assert!(c.stderr.contains("'solid'") && c.stderr.contains(expect), "{fault}: {}", c.stderr);
        // the two windows before the fault are kept
        assert_eq!(summary(&case.join("run"))["windows"], 2, "{fault}");
        // the fluid learns that the run stopped and exits non-zero, naming why
        assert_ne!(f.code, Some(0), "{fault}: {}", f.stderr);
        // a hung participant ends by itself once the coupler is gone
        assert!(s.elapsed < Duration::from_secs(60), "{fault}: the solid took {:?}", s.elapsed);
        assert!(!case.join("precice-run").exists(), "{fault}: rendezvous files left behind");
        assert_clean(&before);
    }
}
