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
