//! Newton on the coupled pressure-column system (newton.rs) converges quadratically on the
//! reference's substeps: cases/sandwich/reference.toml's fabric (hypoelastic, E = 1 MPa at FVF
//! 0.5, K = 1e-8 exp(-9.2103 FVF)) with its Robin interface (the core's compliance h / M_oed,
//! the core itself at rest: a spring bed), through the stroke and into the injection.

use std::path::PathBuf;

use flow_solver::{FlowSolver, Setup};

fn reference() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../cases/sandwich/reference.toml")
}

/// Observed orders log(e_{k+1} / e_k) / log(e_k / e_{k-1}) of a trial's step sizes e_k,
/// over the steps still above the round-off floor `floor` (relative to the stress level).
fn rates(steps: &[f64], floor: f64) -> Vec<f64> {
    steps.windows(3).filter(|w| w[2] > floor).map(|w| (w[2] / w[1]).ln() / (w[1] / w[0]).ln()).collect()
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
    let all: Vec<f64> = log.iter().flat_map(|steps| rates(steps, 1e-14)).collect();
    let iterations: Vec<usize> = log.iter().map(|s| s.len()).collect();
    let mean = iterations.iter().sum::<usize>() as f64 / iterations.len() as f64;
    println!(
        "{} substeps, Newton steps per substep: mean {mean:.2}, max {}",
        log.len(),
        iterations.iter().max().unwrap_or(&0)
    );
    for (k, steps) in log.iter().enumerate().filter(|(k, _)| k % 25 == 0) {
        println!(
            "substep {k}: steps {:?} rates {:.2?}",
            steps.iter().map(|s| format!("{s:.2e}")).collect::<Vec<_>>(),
            rates(steps, 1e-14)
        );
    }
    assert!(!all.is_empty(), "some substeps take three steps above round-off");
    let lowest = all.iter().copied().fold(f64::INFINITY, f64::min);
    let mean_rate = all.iter().sum::<f64>() / all.len() as f64;
    println!("observed convergence orders: {} values, mean {mean_rate:.2}, lowest {lowest:.2}", all.len());
    assert!(lowest > 1.8, "Newton converges quadratically (order > 1.8): lowest observed {lowest}");
}
