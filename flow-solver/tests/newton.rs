//! Newton on the coupled pressure-column system (newton.rs) converges quadratically on the
//! reference's substeps: cases/sandwich/reference.toml's fabric (hypoelastic, E = 1 MPa at FVF
//! 0.5, K = 1e-8 exp(-9.2103 FVF)) with its Robin interface (the core's compliance h / M_oed,
//! the core itself at rest: a spring bed), through the stroke and into the injection. So does
//! the plane-strain solid's monolithic Newton on nodes and pressures
//! (plane_strain/monolithic.rs) on cases/sandwich/reference-plane-strain.toml's substeps.

use std::path::PathBuf;

use flow_solver::{FlowSolver, Setup};

fn reference() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../cases/sandwich/reference.toml")
}

fn plane_strain_reference() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../cases/sandwich/reference-plane-strain.toml")
}

/// Observed orders log(e_{k+1} / e_k) / log(e_k / e_{k-1}) of a trial's step sizes e_k,
/// over the steps that the round-off floor `floor` (relative to the stress level) leaves
/// measurable: the step itself above it, and so the step a quadratic rate predicts from the
/// two before (e_k^3 / e_{k-1}^2, the constant e_k / e_{k-1}^2 carried one step on). A step
/// predicted below the floor comes out at the floor, whatever the method's order.
fn rates(steps: &[f64], floor: f64) -> Vec<f64> {
    let measurable = |w: &[f64]| w[2] > floor && w[1].powi(3) / (w[0] * w[0]) > floor;
    steps.windows(3).filter(|w| measurable(w)).map(|w| (w[2] / w[1]).ln() / (w[1] / w[0]).ln()).collect()
}

/// Issue 11: the observed orders exist (some substeps take three steps above round-off) and
/// the lowest is above 1.8 (Newton's 2, less what the round-off floor bends).
fn assert_quadratic(orders: &[f64]) {
    let (lowest, _) = lowest_and_mean(orders);
    assert!(lowest > 1.8, "Newton converges quadratically (order > 1.8): lowest observed {lowest}");
}

/// The lowest and the mean observed order (printed), of at least one.
fn lowest_and_mean(orders: &[f64]) -> (f64, f64) {
    assert!(!orders.is_empty(), "some substeps take three steps above round-off");
    let lowest = orders.iter().copied().fold(f64::INFINITY, f64::min);
    let mean = orders.iter().sum::<f64>() / orders.len() as f64;
    println!("observed convergence orders: {} values, mean {mean:.2}, lowest {lowest:.2}", orders.len());
    (lowest, mean)
}

#[test]
fn newton_converges_quadratically_on_the_reference_substeps() {
    let mut setup = Setup::from_scene(&reference(), "flow").expect("reference scene loads");
    assert!(setup.robin(), "the reference has the Robin interface");
    // what the reference's core announces at every vertex (core-solver's participant test):
    // its confined compliance h / M_oed, 20 mm of E = 10 MPa, nu = 0.3
    setup.set_partner_compliance(0.02 * 1.3 * 0.4 / (1.0e7 * 0.7));
    assert!(setup.interface_compliance > 0.0);
    // At the reference's 1e-8 Newton stops after two steps (its error estimate, theta times
    // the last change, is ~1e-9 by then); a tighter tolerance keeps a third step to measure
    // the order with.
    setup.numerics.solid_tolerance = 1e-13;
    // Newton itself: a Jacobian and its factorization every step, whatever the scene keeps.
    setup.numerics.steps_per_jacobian = 1;
    let mut solver = FlowSolver::new(setup).expect("solver builds");
    solver.column_newton().expect("columns solve by Newton").record();
    let rest = vec![[0.0; 3]; solver.topology().nx + 1];
    // Stroke (0 - 0.5 s) and the first 2.5 s of injection, in the reference's 0.01 s windows.
    for w in 1..=300 {
        solver.advance_to(w as f64 * 0.01, &rest).expect("advance");
    }
    let log = solver.column_newton().expect("columns").log().to_vec();
    // Steps below 1e-14 of the stress level are round-off (pressures ~1e6 Pa, 16 digits, and
    // the column solve's 1e-15 relative residual amplified by the storage term).
    let all = observed_orders("columns", &log, 1e-14, 25);
    assert_quadratic(&all);
}

/// The reference's stroke and first 1.5 s of injection at Newton tolerance 1e-12, with
/// `steps_per_jacobian` steps per factorization: the pressures at the end and the counts of
/// steps and factorizations.
fn run_kept_factor(steps_per_jacobian: usize) -> (Vec<f64>, usize, usize) {
    let mut setup = Setup::from_scene(&reference(), "flow").expect("reference scene loads");
    setup.numerics.solid_tolerance = 1e-12;
    setup.numerics.steps_per_jacobian = steps_per_jacobian;
    let mut solver = FlowSolver::new(setup).expect("solver builds");
    solver.column_newton().expect("columns solve by Newton").record();
    let rest = vec![[0.0; 3]; solver.topology().nx + 1];
    for w in 1..=200 {
        solver.advance_to(w as f64 * 0.01, &rest).expect("advance");
    }
    let t = solver.column_newton().expect("columns").timings;
    (solver.state().pressure.clone(), t.iterations, t.factorizations)
}

#[test]
fn a_kept_factor_reaches_newtons_solution_with_fewer_factorizations() {
    let (newton, newton_steps, newton_factors) = run_kept_factor(1);
    let (kept, kept_steps, kept_factors) = run_kept_factor(2);
    println!("Newton: {newton_steps} steps, {newton_factors} factorizations; kept factor (2 steps each): {kept_steps} steps, {kept_factors} factorizations");
    assert_eq!(newton_steps, newton_factors, "Newton factorizes every step");
    assert!(kept_factors < newton_factors, "the kept factor saves factorizations: {kept_factors} vs {newton_factors}");
    // Both stop within 1e-12 of the stress level (~1e6 Pa) per substep; 1e-10 relative leaves
    // room for 200 windows of such differences carried by the time stepping (measured 8.6e-15).
    let scale = newton.iter().fold(0.0, |m: f64, p| m.max(p.abs()));
    let difference = newton.iter().zip(&kept).fold(0.0, |m: f64, (a, b)| m.max((a - b).abs()));
    println!("largest pressure difference {:.3e} of {scale:.4e} Pa", difference);
    assert!(difference <= 1e-10 * scale, "the same solution: difference {difference:e} Pa of {scale:e} Pa");
}

/// Prints a trial log's summary and every `every`-th trial's steps and rates; returns the
/// observed orders above the round-off floor `floor`.
fn observed_orders(what: &str, log: &[Vec<f64>], floor: f64, every: usize) -> Vec<f64> {
    let iterations: Vec<usize> = log.iter().map(|s| s.len()).collect();
    let mean = iterations.iter().sum::<usize>() as f64 / iterations.len().max(1) as f64;
    println!(
        "{what}: {} substeps, Newton steps per substep: mean {mean:.2}, max {}",
        log.len(),
        iterations.iter().max().unwrap_or(&0)
    );
    for (k, steps) in log.iter().enumerate().filter(|(k, _)| k % every == 0) {
        println!(
            "substep {k}: steps {:?} rates {:.2?}",
            steps.iter().map(|s| format!("{s:.2e}")).collect::<Vec<_>>(),
            rates(steps, floor)
        );
    }
    let mut lowest: Vec<(f64, usize)> =
        log.iter().enumerate().flat_map(|(k, steps)| rates(steps, floor).into_iter().map(move |r| (r, k))).collect();
    lowest.sort_by(|a, b| a.0.total_cmp(&b.0));
    for &(r, k) in lowest.iter().take(8) {
        println!(
            "low order {r:.2} at substep {k}: steps {:?}",
            log[k].iter().map(|s| format!("{s:.2e}")).collect::<Vec<_>>()
        );
    }
    log.iter().flat_map(|steps| rates(steps, floor)).collect()
}

#[test]
fn plane_strain_newton_converges_quadratically_on_the_reference_substeps() {
    let mut setup = Setup::from_scene(&plane_strain_reference(), "flow").expect("plane-strain reference loads");
    // A tighter tolerance than the reference's 1e-8, as for the columns: a third step above
    // round-off to measure the order with.
    setup.numerics.solid_tolerance = 1e-13;
    let mut solver = FlowSolver::new(setup).expect("solver builds");
    solver.plane_strain_newton().expect("plane strain solves by Newton").record();
    // The core at rest (a rigid bed): the stroke (0 - 0.5 s) and the first 0.5 s of
    // injection, in the reference's 0.01 s windows.
    let rest = vec![[0.0; 3]; solver.topology().nx + 1];
    for w in 1..=100 {
        solver.advance_to(w as f64 * 0.01, &rest).expect("advance");
    }
    let log = solver.plane_strain_newton().expect("plane strain").log().to_vec();
    // The floor: the plane-strain forces' round-off leaves steps of 4e-14 to 3e-13 of the
    // stress level where a quadratic rate predicts far less (measured, issue 11: substep 69,
    // steps 4.0e-3, 7.0e-8, 1.1e-13, where 2e-17 was due; substep 77: 3.2e-13 where 1.4e-14
    // was due). On that substep the Jacobian matches central differences of the residual to
    // 8.8e-9 (src/plane_strain/monolithic.rs, its unit test). With the floor at 1e-12, 3x
    // above those, 13 orders stay measurable (lowest 2.03, mean 2.10); at 1e-14 the lowest was
    // 1.22, the floor's, not Newton's. A linear rate would still show: its predicted third step
    // is not below the floor.
    let all = observed_orders("plane strain", &log, 1e-12, 10);
    assert_quadratic(&all);
}

/// The reference's stroke and first 2 s of injection with the columns' first iterate and stop
/// rule `first_iterate`, `predicted_stop`: the pressures at the end, Newton steps per substep.
fn run_start(first_iterate: &str, predicted_stop: bool) -> (Vec<f64>, f64) {
    let scene = std::fs::read_to_string(reference()).expect("reference scene");
    let numerics = format!(
        "numerics = {{ solid_tolerance = 1.0e-8, first_iterate = \"{first_iterate}\", predicted_stop = {predicted_stop} }}"
    );
    let edited = scene.replace("numerics = { solid_tolerance = 1.0e-8 }", &numerics);
    assert_ne!(edited, scene, "the reference's numerics line is where the test expects it");
    let dir =
        std::env::temp_dir().join(format!("flow-newton-start-{}-{first_iterate}-{predicted_stop}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let file = dir.join("reference.toml");
    std::fs::write(&file, edited).expect("scene");
    let mut setup = Setup::from_scene(&file, "flow").expect("edited reference loads");
    let _ = std::fs::remove_dir_all(&dir);
    setup.set_partner_compliance(0.02 * 1.3 * 0.4 / (1.0e7 * 0.7));
    let mut solver = FlowSolver::new(setup).expect("solver builds");
    solver.column_newton().expect("columns").record();
    let rest = vec![[0.0; 3]; solver.topology().nx + 1];
    for w in 1..=250 {
        solver.advance_to(w as f64 * 0.01, &rest).expect("advance");
    }
    let t = solver.column_newton().expect("columns").timings;
    (solver.state().pressure.clone(), t.iterations as f64 / t.trials as f64)
}

/// Issue 11 (speed): the extrapolated first iterate and the predicted stop take fewer Newton
/// steps to the same pressures. Measured: 1.82 steps per substep from the start pressures,
/// 1.32 with both; the largest pressure difference 2.9e-5 Pa of 2.2e5 Pa (1.3e-10).
#[test]
fn the_extrapolated_start_and_the_predicted_stop_take_fewer_steps_to_the_same_pressures() {
    let (start, start_steps) = run_start("start", false);
    let (fast, fast_steps) = run_start("extrapolated", true);
    let scale = start.iter().fold(0.0, |m: f64, p| m.max(p.abs()));
    let difference = start.iter().zip(&fast).fold(0.0, |m: f64, (a, b)| m.max((a - b).abs()));
    println!(
        "steps per substep {start_steps:.2} -> {fast_steps:.2}; pressure difference {difference:.3e} of {scale:.4e} Pa"
    );
    // Each substep stops within its tolerance 1e-8 of the stress level (the prediction: a
    // tenth of it); 250 windows of such differences, carried by the time stepping, stay within
    // 1e-7 of it.
    assert!(difference <= 1e-7 * scale, "difference {difference:e} Pa of {scale:e} Pa");
    assert!(fast_steps < 0.8 * start_steps, "{fast_steps} against {start_steps} steps per substep");
}
