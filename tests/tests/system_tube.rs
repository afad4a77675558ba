//! The elastic tube coupled end to end by the coupler, with real processes, against the
//! iteration log that preCICE 3.4.1 wrote on the same case.

// Test helpers unwrap what the test set up: a panic there is the failed test, with its line.
#![allow(clippy::unwrap_used)]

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
    // the first windows agree exactly; later, counts at the 1e-5 threshold depend on round-off
    // (preCICE's own Python and C++ runs differ from window 26 on). How far the residuals agree
    // is measured by residuals_follow_precices_convergence_log below: they drift apart by about
    // a factor 2-10 per window, so a count flips eventually (measured: window 16; forming Q^T r
    // as one matrix product instead of column by column moved it to window 15)
    assert_eq!(ours[..15], theirs[..15]);
    let s = summary(&dir);
    assert_eq!(s["status"], "completed");
    assert_eq!(s["total_iterations"], total);
    assert!(dir.join("convergence.csv").is_file() && dir.join("series.csv").is_file());
    assert_eq!(ipc_files(), before, "the run left iceoryx2 files behind");
}

/// (window, iteration) -> (relative residual of pressure, of cross-section).
type Residuals = std::collections::BTreeMap<(u32, u32), [f64; 2]>;

fn precice_residuals() -> Residuals {
    let path = workspace().join("cases/elastic-tube-1d/reference/precice-3.4.1-python-convergence.log");
    std::fs::read_to_string(path)
        .expect("reference convergence log")
        .lines()
        .filter_map(|l| {
            let c: Vec<&str> = l.split_whitespace().collect();
            let key = (c.first()?.parse().ok()?, c.get(1)?.parse().ok()?);
            Some((key, [c.get(2)?.parse().ok()?, c.get(3)?.parse().ok()?]))
        })
        .collect()
}

fn our_residuals(dir: &Path) -> Residuals {
    let file = dir.join("convergence.csv");
    let (w, i) = (column(&file, "window"), column(&file, "iteration"));
    let (p, a) = (column(&file, "relative_pressure"), column(&file, "relative_cross_section"));
    (0..w.len()).map(|k| ((w[k] as u32, i[k] as u32), [p[k], a[k]])).collect()
}

/// Per iteration against the residuals preCICE 3.4.1 logged on the same case (measured before
/// acceleration in both). The tolerances come from the numbers:
/// - the first iteration of each of windows 1-14 and iterations 1-17 of window 1 agree to the
///   printed precision (convergence.csv has 7 significant digits, +-5e-7 relative; measured
///   at most 4e-7, on this code and before it);
/// - the later iterations of window 1 and all of windows 2 and 3 drift apart as round-off of
///   the least-squares solve is amplified by the nearly dependent columns, window by window:
///   measured at most 6.8e-4 over windows 1-3 with the Gram-Schmidt rebuild of QR2, and
///   2.0e-3 with the Givens-updated QR2 (as preCICE updates it) that replaced it, whose
///   round-off differs from preCICE's in the order of the rotations; so 3e-3 for windows 1-3.
#[test]
fn residuals_follow_precices_convergence_log() {
    let _guard = lock();
    let dir = scratch("tube-residuals");
    run(&dir, &[]);
    let (ours, theirs) = (our_residuals(&dir), precice_residuals());
    assert_eq!(theirs.len(), 854, "the reference log has every iteration");
    let relative = |key: (u32, u32)| {
        let (a, b) = (ours[&key], theirs[&key]);
        (0..2).map(|f| (a[f] - b[f]).abs() / b[f].abs()).fold(0.0, f64::max)
    };
    let printed: Vec<(u32, u32)> = (1..=14).map(|w| (w, 1)).chain((1..=17).map(|i| (1, i))).collect();
    for key in printed {
        assert!(relative(key) < 1e-6, "{key:?}: ours {:?}, preCICE {:?}", ours[&key], theirs[&key]);
    }
    for key in theirs.keys().filter(|k| k.0 <= 3) {
        assert!(ours.contains_key(key), "{key:?} missing: the iteration counts differ");
        assert!(relative(*key) < 3e-3, "{key:?}: ours {:?}, preCICE {:?}", ours[key], theirs[key]);
    }
}

/// The fluid's `total_newton_iterations` counts the Newton updates of each window's accepted
/// solve (the rejected coupling iterations are not in it): 2 per window because one update
/// from the window's start leaves a relative residual between 1e-7 and 1e-4 (the step is
/// nearly linear) and the second reaches round-off, so 1e-7 and 1e-13 give 200 alike, while
/// 1e-4 lets most windows stop after one update.
#[test]
fn the_fluids_newton_counter_follows_its_tolerance() {
    let _guard = lock();
    let dir = scratch("tube-newton");
    let mut totals = Vec::new();
    for tolerance in ["1e-4", "1e-13"] {
        let out = dir.join(tolerance);
        let set = format!("participants.fluid.newton_tolerance={tolerance}");
        run(&out, &["--set", &set]);
        let per_window = column(&out.join("series.csv"), "newton_iterations");
        let total = summary(&out)["total_newton_iterations"].as_f64().expect("counter");
        assert_eq!(total, per_window.iter().sum::<f64>(), "{tolerance}: the total is the windows' sum");
        totals.push((total, per_window.len() as f64));
    }
    let ((loose, windows), (tight, _)) = (totals[0], totals[1]);
    assert_eq!(tight, 2.0 * windows, "two updates reach 1e-13");
    assert!(loose < 1.2 * windows && loose >= windows, "1e-4: {loose} updates in {windows} windows");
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

/// Issue 12: the subcycled stiff tube (E = 1e5, window 0.01 s, cross-section interpolated
/// linearly in time) converges as the fluid's substeps shrink, at first order in the substep:
/// measured 2026-12-17 over 20 windows, the largest inlet-pressure change from 2 to 4 substeps is
/// 31.1 Pa, from 4 to 8 15.5 Pa, from 8 to 16 7.8 Pa (ratio 0.50).
///
/// Its limit is not the non-subcycled run (1 step per window: max inlet pressure 892 Pa, the
/// same to 0.6 Pa as window = step = 0.0025 s): 2 substeps already give 807 Pa and the limit is
/// about 765 Pa, a gap of ~420 Pa at the pressure peaks. That gap is no discretisation error
/// and does not close when the window shrinks either (4 substeps, windows 0.01, 0.005, 0.0025 s:
/// 399, 436, 506 Pa against window = step). It is the scheme: the wall is massless
/// (a = f(p), tube-solid), and the solid takes one step per window, so the fluid reads a
/// prescribed wall motion, linear over the window, and a = f(p) holds only at window ends.
/// With a prescribed wall the fluid is incompressible within the window: the kink of the
/// linear a(t) at a window start gives the wall's acceleration to the fluid as an impulse in the
/// first substep, and the inertial pressure it causes has decayed by the window end, where the
/// solid reads p. The coupled system therefore loses the interaction of wall acceleration and
/// fluid inertia at any window size once there is more than one substep. preCICE 3 computes
/// the same for this setting (from its documented waveform behaviour; not run here): a solid
/// without substeps gives a waveform of its window-end samples only, so the fluid reads the
/// same interpolation. The subcycled run reaches the non-subcycled one only if the solid also
/// responds at the substeps and those substeps are iterated to convergence (preCICE's
/// waveform iteration with accelerated substeps: tests/tests/tube_waveform.rs, where both
/// participants subcycle and the subcycled run is the run at window = substep).
/// Convergence to the exact solution in the substeps, where the split scheme is consistent, is
/// coupler/tests/waveform_subcycling.rs (order 2.00 on the split oscillator).
#[test]
fn subcycled_stiff_tube_converges_at_first_order_in_the_substep() {
    let _guard = lock();
    let dir = scratch("tube-substeps");
    let inlet: Vec<Vec<f64>> = [1u32, 2, 4, 8]
        .iter()
        .map(|&n| {
            let out = dir.join(format!("substeps-{n}"));
            let step = format!("participants.fluid.time_step={}", 0.01 / f64::from(n));
            run(
                &out,
                &[
                    "--set",
                    "run.end_time=0.2",
                    "--set",
                    "participants.fluid.young_modulus=1e5",
                    "--set",
                    "participants.solid.young_modulus=1e5",
                    "--set",
                    &step,
                ],
            );
            let converged = column(&out.join("iterations.csv"), "converged");
            assert!(converged.len() == 20 && converged.iter().all(|&c| c == 1.0), "{n} substeps");
            column(&out.join("series.csv"), "inlet_pressure_pa")
        })
        .collect();
    let change = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    let (d12, d24, d48) = (change(&inlet[0], &inlet[1]), change(&inlet[1], &inlet[2]), change(&inlet[2], &inlet[3]));
    let scale = inlet[0].iter().fold(0.0f64, |m, p| m.max(p.abs()));
    // first order: halving the substep halves the change (measured 0.499); each window is
    // converged to relative 1e-5 only, which bounds how exactly the ratio can show
    let ratio = d48 / d24;
    assert!((0.4..0.6).contains(&ratio), "changes {d24} and {d48} Pa: ratio {ratio}");
    assert!(d48 < 0.03 * scale, "change from 4 to 8 substeps {d48} Pa (scale {scale})");
    // the step from one substep to two is the scheme's change (see above), an order of
    // magnitude above the convergence changes (measured 375 Pa against 31 Pa)
    assert!(d12 > 5.0 * d24, "1 -> 2 substeps {d12} Pa, 2 -> 4 {d24} Pa");
}

/// The Aitken comparison scene follows preCICE's rule (aitken.rs) and stagnates in window 5:
/// the factor is a one-dimensional minimal-residual step along the last residual, and there
/// the residual's change turns orthogonal to the residual (cos from 0.3-0.9 down to 1e-5,
/// measured with RUST_LOG=coupler::acceleration=trace), so the factor collapses and the
/// cross-section residual stays at 4.0e-4 relative. Windows 1-4 converge, to IQN-ILS's solution.
#[test]
fn aitken_scene_converges_four_windows_then_stops_cleanly_in_window_5() {
    let _guard = lock();
    let before = ipc_files();
    let dir = scratch("tube-aitken");
    let aitken = dir.join("aitken");
    let o = coupler(
        &["run", "cases/elastic-tube-1d/aitken.toml", "--out", aitken.to_str().unwrap()],
        Duration::from_secs(120),
    );
    assert_eq!(o.code, Some(1), "a run that does not converge exits 1: {}", o.stderr);
    assert!(o.stderr.contains("window 5") && o.stderr.contains("not converged after 200 iterations"), "{}", o.stderr);
    let converged = column(&aitken.join("iterations.csv"), "converged");
    assert_eq!(converged, [1.0; 4], "the windows before the stop converged");
    let reference = dir.join("iqn-ils");
    run(&reference, &["--set", "run.end_time=0.04"]);
    let p = |d: &Path| column(&d.join("series.csv"), "inlet_pressure_pa");
    let (a, b) = (p(&aitken), p(&reference));
    assert_eq!(a.len(), 4);
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let worst = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    // both converged to relative 1e-5 per window: the accepted states agree to that order
    assert!(worst < 1e-3 * scale, "inlet pressures differ by {worst} (scale {scale})");
    assert_eq!(ipc_files(), before, "the run left iceoryx2 files behind");
}
