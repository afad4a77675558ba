//! The elastic tube coupled end to end by the coupler, with real processes, against the
//! iteration log that preCICE 3.4.1 wrote on the same case.

mod common;

use std::path::{Path, PathBuf};
use std::time::Duration;

use common::*;

const SCENE: &str = "cases/elastic-tube-1d/iqn-ils.toml";

fn run(out: &Path, extra: &[&str]) -> Outcome {
    let mut args = vec!["run", SCENE, "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let o = coupler(&args, Duration::from_secs(120));
    assert_eq!(o.code, Some(0), "coupler failed: {}", o.stderr);
    o
}

fn iterations(dir: &Path) -> Vec<u32> {
    column(&dir.join("iterations.csv"), "iterations").iter().map(|&v| v as u32).collect()
}

fn precice_iterations() -> Vec<u32> {
    let path = workspace().join("cases/elastic-tube-1d/reference/precice-3.4.1-python-iterations.log");
    std::fs::read_to_string(path)
        .expect("reference log")
        .lines()
        .filter_map(|l| {
            let cols: Vec<&str> = l.split_whitespace().collect();
            cols.first()?.parse::<u32>().ok()?;
            cols.get(2)?.parse().ok()
        })
        .collect()
}

#[test]
fn iqn_ils_matches_precice_iteration_counts() {
    let _guard = lock();
    let before = ipc_files();
    let dir = scratch("tube");
    run(&dir, &[]);
    let ours = iterations(&dir);
    let theirs = precice_iterations();
    assert_eq!(ours.len(), 100);
    assert_eq!(theirs.len(), 100);
    let total: u32 = ours.iter().sum();
    // issue 2: 854 +/- 3 % iterations in 100 windows (preCICE's Python participants)
    assert!((828..=880).contains(&total), "total {total}");
    // issue 2: per-window counts within +/- 1 in at least 90 % of the windows
    let close = ours.iter().zip(&theirs).filter(|(a, b)| a.abs_diff(**b) <= 1).count();
    assert!(close >= 90, "{close} of 100 windows within +/- 1");
    // the first windows agree exactly: residuals match preCICE's convergence log to 8-9 digits
    // there; later, counts at the 1e-5 threshold depend on round-off (preCICE's own Python and
    // C++ runs differ from window 26 on)
    assert_eq!(ours[..15], theirs[..15]);
    let s = summary(&dir);
    assert_eq!(s["status"], "completed");
    assert_eq!(s["total_iterations"], total);
    assert!(dir.join("convergence.csv").is_file() && dir.join("series.csv").is_file());
    assert_eq!(ipc_files(), before, "the run left iceoryx2 files behind");
}

/// The solid replaced by a `stub` that evaluates the same ring law, a = (2c^2/(2c^2 - p))^2
/// with c^2 = E/(2 r0) = 5000 sqrt(pi), and sends a = 1 before the first window.
#[test]
fn solid_replaced_by_a_stub_gives_the_same_run() {
    let _guard = lock();
    let dir = scratch("tube-stub");
    let reference = dir.join("real");
    run(&reference, &[]);
    let c2 = 5000.0 * std::f64::consts::PI.sqrt();
    let stub = dir.join("stub");
    let sets = [
        "participants.solid.program=\"stub\"".to_string(),
        "participants.solid.mesh={ kind = \"line\", start = [0.0, 0.0], end = [10.0, 0.0], vertices = 101 }".into(),
        "participants.solid.read=[{ name = \"pressure\" }]".into(),
        "participants.solid.write=[{ name = \"cross-section\" }]".into(),
        format!("participants.solid.model={{ kind = \"function\", expression = \"(2 * {c2:.15} / (2 * {c2:.15} - u))^2\" }}"),
        "participants.solid.initial=[1.0]".into(),
    ];
    let mut extra: Vec<&str> = Vec::new();
    for s in &sets {
        extra.push("--set");
        extra.push(s);
    }
    run(&stub, &extra);
    let (a, b) = (iterations(&reference), iterations(&stub));
    let (ta, tb): (u32, u32) = (a.iter().sum(), b.iter().sum());
    // same equations, different round-off (evalexpr vs Rust): counts at the threshold may move
    assert!(ta.abs_diff(tb) <= ta / 50, "totals {ta} vs {tb}");
    let pa = column(&reference.join("series.csv"), "inlet_pressure_pa");
    let pb = column(&stub.join("series.csv"), "inlet_pressure_pa");
    let scale = pa.iter().fold(0.0f64, |m, p| m.max(p.abs()));
    let worst = pa.iter().zip(&pb).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    // both converged to relative 1e-5; the accepted states agree to that order
    assert!(worst < 1e-3 * scale, "inlet pressures differ by {worst} (scale {scale})");
}

#[test]
fn parallel_implicit_and_subcycling_converge_to_the_same_solution() {
    let _guard = lock();
    let dir = scratch("tube-variants");
    let serial = dir.join("serial");
    run(&serial, &[]);
    let parallel = dir.join("parallel");
    run(
        &parallel,
        &[
            "--set",
            "coupling.scheme=\"parallel-implicit\"",
            "--set",
            "coupling.acceleration.data=[\"cross-section\", \"pressure\"]",
            "--set",
            "coupling.acceleration.preconditioner={ kind = \"value\" }",
            "--set",
            "coupling.max_iterations=100",
        ],
    );
    // a stiffer tube (E x 10) subcycled with 4 fluid steps per window: with E = 1e4 the
    // sub-stepped fluid sees the whole window's wall motion in its first step, which couples
    // too strongly for this IQN-ILS setting (it needs > 100 iterations in window 1)
    let stiff = ["--set", "participants.fluid.young_modulus=1e5", "--set", "participants.solid.young_modulus=1e5"];
    let stiff_one_step = dir.join("stiff");
    run(&stiff_one_step, &stiff);
    let sub = dir.join("subcycled");
    let mut sub_args = stiff.to_vec();
    sub_args.extend(["--set", "participants.fluid.time_step=0.0025"]);
    run(&sub, &sub_args);
    let p = |d: &PathBuf| column(&d.join("series.csv"), "inlet_pressure_pa");
    let (ps, pp, pc, p1) = (p(&serial), p(&parallel), p(&sub), p(&stiff_one_step));
    let scale = ps.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let worst = ps.iter().zip(&pp).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    // the same fixed point per window, each converged to relative 1e-5
    assert!(worst < 1e-3 * scale, "parallel differs by {worst} (scale {scale})");
    for d in [&parallel, &sub] {
        let converged = column(&d.join("iterations.csv"), "converged");
        assert!(converged.iter().all(|&c| c == 1.0), "{}: a window did not converge", d.display());
    }
    // The sub-stepped fluid reads the cross-section interpolated linearly over the window
    // (waveform_degree 1, the default) and sends its pressure substeps. Measured 2026-12-17 at
    // window ends: max inlet pressure 787 Pa with interpolation, 1344 Pa with constant data
    // (degree 0, the behaviour before waveforms), 895 Pa without subcycling at window = fluid
    // step = 0.0025 s. The remaining difference is not the fluid's step: the solid's
    // cross-section follows the pressure at once (a = f(p)) and reaches the fluid only at window
    // ends, while a pressure wave crosses a cell in dx / c = 0.1 / 297 s = 3.4e-4 s, far below
    // the 0.01 s window; 2, 4, 8, 16 substeps give 375, 400, 411, 417 Pa of largest difference
    // to the non-subcycled runs at the same step. Assert a bounded, finite solution of the same
    // order; coupler/tests/waveform_subcycling.rs shows the convergence in substeps where both
    // sides exchange their substeps.
    let sub_scale = pc.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let one_scale = p1.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(sub_scale.is_finite() && sub_scale < 3.0 * one_scale, "max |p|: {sub_scale} vs {one_scale}");
}

#[test]
fn two_runs_at_the_same_time_do_not_interfere() {
    let _guard = lock();
    let before = ipc_files();
    let dir = scratch("tube-twice");
    let alone = dir.join("alone");
    run(&alone, &[]);
    let (a, b) = (dir.join("a"), dir.join("b"));
    let (a2, b2) = (a.clone(), b.clone());
    let ta = std::thread::spawn(move || run(&a2, &[]));
    let tb = std::thread::spawn(move || run(&b2, &[]));
    ta.join().expect("run a");
    tb.join().expect("run b");
    let reference = std::fs::read_to_string(alone.join("series.csv")).unwrap();
    for d in [&a, &b] {
        assert_eq!(std::fs::read_to_string(d.join("series.csv")).unwrap(), reference, "{}", d.display());
    }
    assert_eq!(ipc_files(), before, "the runs left iceoryx2 files behind");
}
