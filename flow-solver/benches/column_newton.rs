//! The cost of the columns' Newton per substep and its parts, on the reference's fabric
//! (cases/sandwich/reference.toml, its Robin interface with the core at rest: a spring bed):
//! the 0.5 s stroke and 2 s of injection in 0.01 s windows.
//!   cargo bench -p flow-solver --bench column_newton
//! Another scene, window size or window count: SCENE=path.toml WINDOW=0.005 WINDOWS=3100
//! (the whole reference is WINDOWS=1550).

use std::path::PathBuf;
use std::time::Instant;

use flow_solver::{FlowSolver, Setup};

fn main() {
    let scene = std::env::var_os("SCENE")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../cases/sandwich/reference.toml"));
    let window: f64 = std::env::var("WINDOW").ok().and_then(|w| w.parse().ok()).unwrap_or(0.01);
    let setup = Setup::from_scene(&scene, "flow").expect("reference scene loads");
    let mut solver = FlowSolver::new(setup).expect("solver builds");
    solver.column_newton().expect("columns solve by Newton").record();
    let rest = vec![[0.0; 3]; solver.topology().nx + 1];
    let windows: usize = std::env::var("WINDOWS").ok().and_then(|w| w.parse().ok()).unwrap_or(250);
    let start = Instant::now();
    for w in 1..=windows {
        solver.advance_to(w as f64 * window, &rest).expect("advance");
    }
    let wall = start.elapsed();
    let newton = solver.column_newton().expect("columns");
    let t = newton.timings;
    let per = |d: std::time::Duration, n: usize| 1e6 * d.as_secs_f64() / n.max(1) as f64;
    println!("command: cargo bench -p flow-solver --bench column_newton");
    println!(
        "{windows} windows, {} substeps, {} Newton iterations ({:.2} per substep), {} factorizations ({:.2} per substep; numerics.steps_per_jacobian = {})",
        t.trials,
        t.iterations,
        t.iterations as f64 / t.trials as f64,
        t.factorizations,
        t.factorizations as f64 / t.trials as f64,
        solver.setup().numerics.steps_per_jacobian
    );
    println!(
        "unknowns factorized together: {:.1} per factorization of {} cells (the rest are identity rows)",
        t.factorized_unknowns as f64 / t.factorizations.max(1) as f64,
        solver.topology().cell_count()
    );
    println!("wall {:.3} s, {:.1} us per substep", wall.as_secs_f64(), per(wall, t.trials));
    println!(
        "per Newton iteration (us): columns {:.1}, assembly {:.1}; per factorization: jacobian {:.1}; per iteration: factorization or kept-factor solve {:.1}",
        per(t.columns, t.iterations),
        per(t.assembly, t.iterations),
        per(t.jacobian, t.factorizations),
        per(t.factorization, t.iterations)
    );
    println!(
        "per substep (us): columns {:.1}, assembly {:.1}, jacobian {:.1}, factorizations and solves {:.1}",
        per(t.columns, t.trials),
        per(t.assembly, t.trials),
        per(t.jacobian, t.trials),
        per(t.factorization, t.trials)
    );
    println!("per substep (us): fluxes and limits {:.1}", per(t.fluxes, t.trials));
    // The last Jacobian again, factorized and solved alone (its values are kept).
    let repeats = 2000;
    let n = solver.topology().cell_count();
    let system = &mut solver.column_newton().expect("columns").system;
    let start = Instant::now();
    for _ in 0..repeats {
        let mut rhs = vec![1.0; n];
        system.factorize_and_solve(&mut rhs).expect("factorizes");
    }
    println!(
        "LU of the last Jacobian ({n} cells, {} coupled, {} entries, {} in L and U): {:.1} us per factorization and solve",
        system.coupled_count(),
        system.entries(),
        system.factor_entries(),
        per(start.elapsed(), repeats)
    );
}
