//! CalculiX as a real peer: the same mesh, material, supports and a non-uniform interface load,
//! solved by `ccx`; displacements must agree at every interface node within 0.1 % of the maximum
//! (the criterion; both use the same element families with full integration, so the
//! difference is round-off and ccx's 2D-to-3D expansion).

mod common;

use common::{scratch, solver};
use core_solver::calculix::{deck, run, DeckMaterial};
use core_solver::CoreSolver;

fn compare(s: &mut CoreSolver, tag: &str) {
    let length = 0.2;
    // Pressure rising along x with a bump: nothing symmetric for errors to hide behind.
    let forces = s.pressure_forces(|x| 1.0e5 * (1.0 + 2.0 * x[0] / length) + 5.0e4 * (std::f64::consts::PI * x[0] / length).sin());
    let ours = s.solve(&forces).expect("linear solve");
    let dim = s.dim();
    let theirs = run(&scratch(tag), &deck(&s.model, &forces, DeckMaterial::Linear), dim, s.model.mesh.node_count())
        .unwrap_or_else(|e| panic!("{e}"));
    let (a, b) = (s.interface_values(&ours), s.interface_values(&theirs));
    let max = b.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let worst = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    eprintln!("{tag}: max |u| {max:.6e} m, worst interface difference {:.3e} of max", worst / max);
    assert!(worst <= 1e-3 * max, "{tag}: worst {worst:e} vs max {max:e}");
}

#[test]
fn plane_strain_quad8_matches_calculix_cpe8() {
    let mut s = solver(
        "geometry = { length = 0.2, height = 0.02 }\nmaterial = { kind = \"linear\", e = 1.0e7, nu = 0.3 }\n\
         mesh = { nx = 40, ny = 6, grading = 2.0 }\nsupports = { bottom = \"symmetry\", left = \"roller\", right = \"roller\" }",
    );
    compare(&mut s, "ccx-2d");
}

#[test]
fn hex20_matches_calculix_c3d20() {
    let mut s = solver(
        "geometry = { length = 0.2, height = 0.02, width = 0.05 }\nmaterial = { kind = \"linear\", e = 1.0e7, nu = 0.3 }\n\
         mesh = { nx = 12, ny = 3, nz = 3, element = \"hex20\", grading = 1.5 }\n\
         supports = { bottom = \"symmetry\", left = \"fixed\", right = \"roller\", front = \"roller\" }",
    );
    compare(&mut s, "ccx-3d");
}
