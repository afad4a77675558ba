//! Meshes from Abaqus/CalculiX input files give the same answers as the generated box.

mod common;

use common::{scene, scratch, solver};
use core_solver::calculix::{deck, DeckMaterial};
use core_solver::CoreSolver;

/// Writes the box model as a deck (nodes, elements, NSETs per face), reads it back as
/// `mesh.file`, and solves the same load: the displacements agree to round-off (1e-12 relative;
/// the deck carries 14 significant digits of the coordinates).
fn round_trip(box_core: &str, file_core: &str) {
    let boxed = solver(box_core);
    let dir = scratch("import");
    std::fs::write(dir.join("part.inp"), deck(&boxed.model, &[], DeckMaterial::Linear)).expect("write deck");
    let imported = CoreSolver::new(common::model(&scene(&dir, file_core))).expect("factorizes");
    assert_eq!(imported.model.mesh.node_count(), boxed.model.mesh.node_count());
    let load = |mut s: CoreSolver| {
        let f = s.pressure_forces(|x| 1.0e5 * (1.0 + x[0] / 0.2));
        s.solve(&f).expect("linear solve")
    };
    let (a, b) = (load(boxed), load(imported));
    let max = a.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() < 1e-12 * max.max(1e-30) + 1e-12 * max, "{x:e} vs {y:e}");
    }
}

#[test]
fn quad8_deck_round_trip() {
    let material = "material = { kind = \"linear\", e = 1.0e7, nu = 0.3 }\n";
    round_trip(
        &format!("geometry = {{ length = 0.2, height = 0.02 }}\n{material}mesh = {{ nx = 8, ny = 3, grading = 2.0 }}"),
        &format!("{material}mesh = {{ file = \"part.inp\" }}\nsupports = {{ bottom = \"symmetry\", left = \"roller\", right = \"roller\" }}"),
    );
}

/// C3D20 element records span two lines (continuation after a trailing comma).
#[test]
fn hex20_deck_round_trip() {
    let material = "material = { kind = \"linear\", e = 1.0e7, nu = 0.3 }\n";
    let supports = "supports = { bottom = \"symmetry\", left = \"roller\", right = \"roller\", front = \"roller\", back = \"roller\" }";
    round_trip(
        &format!("geometry = {{ length = 0.2, height = 0.02, width = 0.04 }}\n{material}mesh = {{ nx = 3, ny = 2, nz = 2, element = \"hex20\" }}\n{supports}"),
        &format!("{material}mesh = {{ file = \"part.inp\" }}\n{supports}"),
    );
}

/// Never panics on damaged input: every truncation of a valid deck parses or gives an error.
#[test]
fn truncated_decks_give_errors_not_panics() {
    let s = solver("geometry = { length = 0.1, height = 0.02, width = 0.02 }\nmaterial = { kind = \"linear\", e = 1.0e7, nu = 0.3 }\nmesh = { nx = 1, ny = 1, nz = 1, element = \"hex20\" }");
    let text = deck(&s.model, &[], DeckMaterial::Linear);
    let mut errors = 0;
    for cut in (0..text.len()).step_by(7) {
        if core_solver::inp::parse_mesh(&text[..cut]).is_err() {
            errors += 1;
        }
    }
    assert!(errors > 0);
}

/// Gmsh 4.1 fixtures (tests/data, made by gmsh 4.15 with transfinite, recombined, second-order
/// incomplete meshes of the same boxes and physical groups named after the faces): the
/// imported meshes give the oedometric answer s h / M_oed exactly (1e-8), and the hex20 node
/// reordering from Gmsh's convention passes the mesh validation (positive Jacobians).
#[test]
fn gmsh_meshes_give_the_oedometric_answer() {
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let m_oed = 1.0e7 * 0.7 / (1.3 * 0.4);
    for (file, supports) in [
        ("strip_quad8.msh", "supports = { bottom = \"symmetry\", left = \"roller\", right = \"roller\" }"),
        ("block_hex20.msh", "supports = { bottom = \"symmetry\", left = \"roller\", right = \"roller\", front = \"roller\", back = \"roller\" }"),
    ] {
        let dir = scratch("gmsh");
        std::fs::copy(data.join(file), dir.join(file)).expect("copy fixture");
        let mut s = CoreSolver::new(common::model(&scene(
            &dir,
            &format!("material = {{ kind = \"linear\", e = 1.0e7, nu = 0.3 }}\nmesh = {{ file = \"{file}\" }}\n{supports}"),
        )))
        .expect("factorizes");
        let f = s.pressure_forces(|_| 1.0e5);
        let u = s.solve(&f).expect("linear");
        let expected = -1.0e5 * 0.02 / m_oed;
        for uy in s.interface_values(&u).chunks(s.dim()).map(|c| c[1]) {
            assert!(((uy - expected) / expected).abs() < 1e-8, "{file}: uy {uy:e} vs {expected:e}");
        }
    }
}

/// Damaged Gmsh input gives an error, never a panic.
#[test]
fn truncated_gmsh_files_give_errors_not_panics() {
    let bytes = std::fs::read(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/block_hex20.msh"))
        .expect("fixture");
    let mut errors = 0;
    for cut in (0..bytes.len()).step_by(97) {
        if core_solver::msh::parse_mesh(&bytes[..cut]).is_err() {
            errors += 1;
        }
    }
    assert!(errors > 0);
}

/// The Gmsh hex20 block (2 x 2 x 2 cells) under a non-uniform load gives the displacements of
/// the generated box with the same cells at every node (matched by coordinates; 1e-9 of the
/// maximum): the node order conversion from Gmsh is right, not just valid.
#[test]
fn gmsh_hex20_equals_box_mesh_under_nonuniform_load() {
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let material = "material = { kind = \"linear\", e = 1.0e7, nu = 0.3 }";
    let supports = "supports = { bottom = \"symmetry\", left = \"fixed\", front = \"roller\" }";
    let dir = scratch("gmsh-vs-box");
    std::fs::copy(data.join("block_hex20.msh"), dir.join("block.msh")).expect("copy fixture");
    let gmsh = CoreSolver::new(common::model(&scene(
        &dir,
        &format!("{material}\nmesh = {{ file = \"block.msh\" }}\n{supports}"),
    )))
    .expect("factorizes");
    let boxed = solver(&format!(
        "geometry = {{ length = 0.1, height = 0.02, width = 0.04 }}\n{material}\nmesh = {{ nx = 2, ny = 2, nz = 2, element = \"hex20\" }}\n{supports}"
    ));
    assert_eq!(gmsh.model.mesh.node_count(), boxed.model.mesh.node_count());
    let load = |x: [f64; 3]| 1.0e5 * (1.0 + 5.0 * x[0] / 0.1) * (1.0 + 20.0 * x[2]);
    let solve = |mut s: CoreSolver| {
        let f = s.pressure_forces(load);
        let u = s.solve(&f).expect("linear");
        (s, u)
    };
    let ((g, ug), (b, ub)) = (solve(gmsh), solve(boxed));
    let max = ub.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    for (n, x) in b.model.mesh.coords.iter().enumerate() {
        let m = (0..g.model.mesh.node_count())
            .min_by(|&i, &j| dist(g.model.mesh.coords[i], *x).total_cmp(&dist(g.model.mesh.coords[j], *x)))
            .expect("nodes");
        assert!(dist(g.model.mesh.coords[m], *x) < 1e-12, "node {n} at {x:?} has no twin");
        for c in 0..3 {
            assert!((ub[3 * n + c] - ug[3 * m + c]).abs() < 1e-9 * max, "node {n} component {c}");
        }
    }
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}
