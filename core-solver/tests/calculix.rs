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
    let forces = s.pressure_forces(|x| {
        1.0e5 * (1.0 + 2.0 * x[0] / length) + 5.0e4 * (std::f64::consts::PI * x[0] / length).sin()
    });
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

/// The demonstrator's core (cases/sandwich-3d/core.msh, 10-node tetrahedra from Gmsh) under a
/// radial pressure profile, as a point gate at the centre gives, on its top face and chamfers:
/// mould under it (roller along z), symmetry planes x = 0 and y = 0. CalculiX C3D10 on the same
/// mesh and nodal loads: the largest displacement and five probes (the geometry's vertices on
/// the loaded surface and the outer corner) within 0.5 % (the criterion; both use the
/// 4-point rule, so what differs is round-off of the two solvers).
#[test]
fn tet10_matches_calculix_c3d10_on_the_demonstrator_core() {
    let mesh = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/sandwich-3d/core.msh");
    let started = std::time::Instant::now();
    let mut s = solver(&format!(
        "material = {{ kind = \"linear\", e = 1.0e7, nu = 0.3 }}\nmesh = {{ file = \"{}\" }}\n\
         supports = {{ bottom = {{ normal = [0, 0, 1] }}, symmetry-x = \"symmetry\", symmetry-y = \"symmetry\" }}\n\
         interface = \"interface\"",
        mesh.display()
    ));
    let setup = started.elapsed().as_secs_f64();
    let radius = (0.15_f64.powi(2) + 0.1_f64.powi(2)).sqrt();
    let forces = s.pressure_forces(|x| 1.0e5 * (1.0 - 0.6 * (x[0] * x[0] + x[1] * x[1]) / (radius * radius)));
    let ours = s.solve(&forces).expect("linear solve");
    let started = std::time::Instant::now();
    let nodes = s.model.mesh.node_count();
    let theirs = run(&scratch("ccx-tet10"), &deck(&s.model, &forces, DeckMaterial::Linear), 3, nodes)
        .unwrap_or_else(|e| panic!("{e}"));
    let ccx = started.elapsed().as_secs_f64();
    eprintln!(
        "{nodes} nodes, {} free dofs: read + assemble + factorize {setup:.2} s; ccx {ccx:.2} s",
        s.model.dofs.free_count()
    );
    let magnitude = |u: &[f64], n: usize| (u[3 * n].powi(2) + u[3 * n + 1].powi(2) + u[3 * n + 2].powi(2)).sqrt();
    let max_of = |u: &[f64]| (0..nodes).map(|n| magnitude(u, n)).fold(0.0, f64::max);
    let (a, b) = (max_of(&ours), max_of(&theirs));
    eprintln!("max |u|: ours {a:.6e} m, ccx {b:.6e} m, difference {:.2e}", (a - b).abs() / b);
    assert!((a - b).abs() <= 5e-3 * b, "max |u| {a:e} vs {b:e}");
    let probes = [[0.0, 0.0, 0.02], [0.14, 0.0, 0.02], [0.14, 0.09, 0.02], [0.0, 0.09, 0.02], [0.15, 0.1, 0.01]];
    for p in probes {
        let n = (0..nodes)
            .find(|&n| s.model.mesh.coords[n].iter().zip(&p).all(|(x, y)| (x - y).abs() < 1e-9))
            .expect("a node at each geometry vertex");
        let d =
            (0..3).map(|c| (ours[3 * n + c] - theirs[3 * n + c]).powi(2)).sum::<f64>().sqrt() / magnitude(&theirs, n);
        eprintln!("probe {p:?}: |u| {:.6e} m, difference {d:.2e}", magnitude(&theirs, n));
        assert!(d <= 5e-3, "probe {p:?}: {d:e}");
    }
}
