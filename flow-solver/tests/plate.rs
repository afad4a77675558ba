//! Issue 13's benchmark plate (cases/plate: 0.5 m x 0.5 m, 4 layers, a central point gate,
//! corner vents, rigid fabric) at a coarse resolution: the fill balances mass, ends when the
//! volume balance says, and the kept-factor and multigrid pressure solvers give the pressures
//! of a factorization per solve. The cost against cell count is benches/plate.rs.

mod common;

use std::path::{Path, PathBuf};

use common::gmsh_file;
use flow_solver::{FlowSolver, Setup};

/// The plate scene at `n` elements per side (4 n^2 cells) in a scratch folder, with its
/// pressure solver `solver` (the scene's is multigrid).
fn plate(n: usize, solver: &str, tag: &str) -> FlowSolver {
    let case = Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/plate");
    let dir: PathBuf = std::env::temp_dir().join(format!("flow-plate-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let mut text = std::fs::read_to_string(case.join("plate.toml")).expect("cases/plate/plate.toml");
    let scenes = "pressure_solver = \"multigrid\"";
    assert!(text.contains(scenes), "cases/plate/plate.toml sets {scenes}");
    text = text.replace(scenes, &format!("pressure_solver = \"{solver}\""));
    let scene = dir.join("plate.toml");
    std::fs::write(&scene, text).expect("scratch scene");
    gmsh_file(&case.join("plate.geo"), 2, &[("n", n as f64)], &dir.join("plate.msh"));
    let setup = Setup::from_scene(&scene, "flow").unwrap_or_else(|e| panic!("scene: {e}"));
    std::fs::remove_dir_all(&dir).ok();
    FlowSolver::new(setup).unwrap_or_else(|e| panic!("solver: {e}"))
}

/// Pore volume of the plate (0.5 m x 0.5 m x 4 mm, porosity 0.5) over the gate's rate.
const FILL_TIME: f64 = 0.25 * 0.004 * 0.5 / 5e-6;

#[test]
fn coarse_plate_fills_when_the_volume_balance_says() {
    let mut s = plate(16, "direct", "fill");
    assert_eq!(s.topology().cell_count(), 1024);
    let mut t = 0.0;
    while s.state().history.fill_end_time.is_none() && t < 1.2 * FILL_TIME {
        t += 1.0;
        let u = s.prescribed_interface(t);
        s.advance_to(t, &u).unwrap_or_else(|e| panic!("advance to {t}: {e}"));
    }
    let st = s.state();
    let end = st.history.fill_end_time.expect("the plate fills");
    let mass = s.mass_balance_error() / st.injected;
    println!(
        "plate 1024 cells: full at {end:.4} s (volume balance {FILL_TIME} s), {} substeps, mass balance {mass:.2e}, outflow {:.3e} m^3",
        st.substeps, st.outflow
    );
    // resin is conserved to round-off (sums of some 1e5 cell updates)
    assert!(mass.abs() < 1e-12, "mass balance {mass:e}");
    // the rate gate injects exactly its rate
    assert!((st.injected / (5e-6 * st.time) - 1.0).abs() < 1e-12, "injected {:e}", st.injected);
    // full when the volume balance says, to within what left the corner vents before the last
    // cell filled (measured: 1.0 % of the pore volume, the fill end 0.09 % late)
    let late = end / FILL_TIME - 1.0;
    assert!(st.outflow / s.pore_volume() < 0.02, "outflow {:e}", st.outflow);
    assert!((0.0..0.005).contains(&late), "full at {end} s");
}

/// Runs `direct` and `other` side by side for `windows` windows of 1 s; returns the largest
/// pressure difference over all windows relative to the pressure range of `direct`.
fn largest_difference(direct: &mut FlowSolver, other: &mut FlowSolver, windows: usize) -> f64 {
    let mut worst: f64 = 0.0;
    for w in 1..=windows {
        let t = w as f64;
        for s in [&mut *direct, &mut *other] {
            let u = s.prescribed_interface(t);
            s.advance_to(t, &u).unwrap_or_else(|e| panic!("advance to {t}: {e}"));
        }
        let (a, b) = (&direct.state().pressure, &other.state().pressure);
        let low = a.iter().copied().fold(f64::INFINITY, f64::min);
        let level = a.iter().fold(0.0, |m: f64, p| m.max(p - low));
        let change = a.iter().zip(b).fold(0.0, |m: f64, (x, y)| m.max((x - y).abs())) / level;
        worst = worst.max(change);
    }
    worst
}

#[test]
fn kept_factor_gives_the_pressures_of_a_factorization_per_solve() {
    let mut direct = plate(16, "direct", "direct");
    let mut kept = plate(16, "kept-factor", "kept");
    let worst = largest_difference(&mut direct, &mut kept, 30);
    let counts = kept.pressure_solves();
    println!(
        "kept factor: {} factorizations, {} solves by {} iterations, {} exact reuses; direct: {} factorizations; largest pressure difference {worst:.2e} of the pressure range",
        counts.factorizations,
        counts.iterated,
        counts.iterations,
        counts.exact_reuses,
        direct.pressure_solves().factorizations
    );
    assert!(counts.iterated > 0, "the kept factor was never iterated on");
    assert_eq!(direct.pressure_solves().iterated, 0);
    assert_eq!(direct.state().substeps, kept.state().substeps);
    // the brief's bound for a solver that changes only the algebra (CG stops at a residual of
    // 1e-13 of the coupled rows' right-hand side)
    assert!(worst < 1e-10, "pressures differ by {worst:e} of their range");
}

#[test]
fn multigrid_gives_the_pressures_of_a_factorization_per_solve() {
    let mut direct = plate(16, "direct", "direct-mg");
    let mut multigrid = plate(16, "multigrid", "multigrid");
    // the whole fill: the iterations see only the full cells, and past half of the fill more
    // than 500 of them (multigrid.rs COARSEST), so the hierarchy has levels above its dense one
    let worst = largest_difference(&mut direct, &mut multigrid, 100);
    let counts = multigrid.pressure_solves();
    println!(
        "multigrid: {} solves by {} iterations ({:.1} per solve) on {} hierarchies, {} factorizations; largest pressure difference {worst:.2e} of the pressure range",
        counts.iterated,
        counts.iterations,
        counts.iterations as f64 / counts.iterated.max(1) as f64,
        counts.hierarchies,
        counts.factorizations
    );
    assert!(counts.iterated > 0, "the multigrid solver was never used");
    // hierarchies are kept across substeps (and the bound below holds for the stale ones too)
    assert!(counts.hierarchies < counts.iterated, "{} hierarchies for {} solves", counts.hierarchies, counts.iterated);
    // every solve converged (a failed one falls back to a factorization)
    assert_eq!(counts.factorizations, 0);
    assert_eq!(direct.state().substeps, multigrid.state().substeps);
    // CG stops at ||S r|| <= 1e-12 ||S r0|| (multigrid_cg.rs, S = diag(A)^-1/2, r0 the residual
    // of the initial guess, the mean known pressure, whose error is the pressure range), which
    // bounds the error by cond(S A S) 1e-12 of the initial one. On this mesh (cells 31 mm wide,
    // 1 mm thick: vertical conductances 1e3 times the in-plane ones) the in-plane modes carry
    // 2e-3 of the unit diagonal, so lambda_min is about 2e-3 (pi / 16)^2 = 8e-5 against
    // lambda_max <= 2: cond about 3e4, a bound of 3e-8 of the range, with 3x margin for the
    // norms (2-norm bound, max-norm measured) and the substeps' accumulation.
    assert!(worst < 1e-7, "pressures differ by {worst:e} of their range");
}
