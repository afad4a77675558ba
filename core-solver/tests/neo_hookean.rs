//! The neo-Hookean core: exact large-strain confined compression, the small-load limit, Newton's
//! quadratic convergence, and CalculiX with NLGEOM and the same law.

mod common;

use common::{scratch, solver};
use core_solver::calculix::{deck, run, DeckMaterial};
use core_solver::hyperelastic::NeoHookean;

const E: f64 = 1.0e7;
const NU: f64 = 0.3;

fn core(kind: &str, mesh: &str, extra: &str) -> String {
    format!(
        "geometry = {{ length = 0.2, height = 0.02{} }}\nmaterial = {{ kind = \"{kind}\", e = {E}, nu = {NU} }}\n{mesh}\n{extra}",
        if mesh.contains("hex20") { ", width = 0.05" } else { "" }
    )
}

/// First Piola-Kirchhoff P_yy in uniaxial strain F = diag(1, l, 1) of W = mu/2 (J^-2/3 I1 - 3)
/// + K/2 (J-1)^2: P = F S with S_yy = mu J^-2/3 (1 - I1 / (3 l^2)) + K (J - 1) J / l^2, J = l.
fn confined_p_yy(law: &NeoHookean, l: f64) -> f64 {
    let i1 = 2.0 + l * l;
    let s_yy = law.mu * l.powf(-2.0 / 3.0) * (1.0 - i1 / (3.0 * l * l)) + law.bulk * (l - 1.0) / l;
    l * s_yy
}

/// The stretch at which P_yy = -s, by bisection (P_yy is monotonic in l on (0.3, 1)).
fn confined_stretch(law: &NeoHookean, s: f64) -> f64 {
    let (mut lo, mut hi) = (0.3, 1.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if confined_p_yy(law, mid) + s > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Confined compression to 20 % strain under a dead pressure: the deformation is homogeneous,
/// so the elements reproduce it exactly and Newton converges to the closed form (1e-8 relative:
/// the Newton tolerance 1e-10 on forces plus round-off).
#[test]
fn large_confined_compression_matches_closed_form() {
    let law = NeoHookean::from_e_nu(E, NU);
    let s = 3.0e6;
    let expected = (confined_stretch(&law, s) - 1.0) * 0.02;
    assert!(expected < -0.003, "a large strain case (> 15 %): {expected}");
    for mesh in [
        "mesh = { nx = 6, ny = 3, grading = 2.0 }\nsupports = { bottom = \"symmetry\", left = \"roller\", right = \"roller\" }",
        "mesh = { nx = 3, ny = 2, nz = 2, element = \"hex20\" }\nsupports = { bottom = \"symmetry\", left = \"roller\", right = \"roller\", front = \"roller\", back = \"roller\" }",
    ] {
        let mut sv = solver(&core("neo-hookean", mesh, "newton = { load_steps = 3 }"));
        let f = sv.pressure_forces(|_| s);
        let u = sv.solve(&f).expect("converges");
        let dim = sv.dim();
        for uy in sv.interface_values(&u).chunks(dim).map(|c| c[1]) {
            assert!(((uy - expected) / expected).abs() < 1e-8, "uy {uy:e} vs {expected:e}");
        }
    }
}

/// Small load (strain 1e-7): the nonlinear answer equals the linear one up to terms of the order
/// of the strain, far inside the 1e-6 relative.
#[test]
fn small_load_reduces_to_linear() {
    let mesh = "mesh = { nx = 10, ny = 4 }\nsupports = { bottom = \"symmetry\", left = \"fixed\", right = \"roller\" }";
    let load = |x: [f64; 3]| 1.0 * (1.0 + 3.0 * x[0] / 0.2);
    let mut linear = solver(&core("linear", mesh, ""));
    let mut neo = solver(&core("neo-hookean", mesh, ""));
    let (fl, fn_) = (linear.pressure_forces(load), neo.pressure_forces(load));
    let ul = linear.solve(&fl).expect("linear");
    let un = neo.solve(&fn_).expect("newton");
    let max = ul.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let worst = ul.iter().zip(&un).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(worst < 1e-6 * max, "difference {:.3e} of max", worst / max);
}

/// Newton converges quadratically: once the relative residual r_k is small (< 1e-2), each
/// iteration at least nearly squares it, ln r_{k+1} / ln r_k >= 1.8, as long as r_{k+1} is
/// above round-off (1e-13). A consistent tangent is what makes this hold.
#[test]
fn newton_converges_quadratically() {
    let mesh = "mesh = { nx = 10, ny = 4 }\nsupports = { bottom = \"symmetry\", left = \"fixed\", right = \"roller\" }";
    let mut sv = solver(&core("neo-hookean", mesh, "newton = { tolerance = 1e-14, max_iterations = 40 }"));
    let f = sv.pressure_forces(|x| 1.5e6 * (1.0 + x[0] / 0.2));
    if let Err(e) = sv.solve(&f) {
        // Tolerance 1e-14 sits at round-off; the rates below are what is checked.
        eprintln!("stopped: {e}");
    }
    let report = sv.last_report().expect("newton ran").clone();
    let rel: Vec<f64> = report.residuals.iter().map(|r| r / report.reference).collect();
    eprintln!("relative residuals {rel:?}");
    let rates: Vec<f64> =
        rel.windows(2).filter(|w| w[0] < 1e-2 && w[1] > 1e-13).map(|w| w[1].ln() / w[0].ln()).collect();
    assert!(!rates.is_empty(), "no iterations in the asymptotic range: {rel:?}");
    for r in rates {
        assert!(r >= 1.8, "rate {r} ({rel:?})");
    }
}

/// CalculiX with NLGEOM and *HYPERELASTIC, NEO HOOKE (C10 = mu/2, D1 = 2/K) under the same
/// nodal dead loads: interface displacements agree within 1 % of the maximum (the issue's
/// criterion; ccx's increments converge to its own tolerance, 5e-3 on forces by default).
#[test]
fn matches_calculix_nlgeom_neo_hooke() {
    let mesh = "mesh = { nx = 20, ny = 4, grading = 2.0 }\nsupports = { bottom = \"symmetry\", left = \"roller\", right = \"roller\" }";
    let mut sv = solver(&core("neo-hookean", mesh, "newton = { load_steps = 2 }"));
    let f =
        sv.pressure_forces(|x| 1.0e6 * (1.0 + 2.0 * x[0] / 0.2) + 5.0e5 * (std::f64::consts::PI * x[0] / 0.2).sin());
    let ours = sv.solve(&f).expect("converges");
    let theirs =
        run(&scratch("ccx-nlgeom"), &deck(&sv.model, &f, DeckMaterial::NeoHookeNlgeom), 2, sv.model.mesh.node_count())
            .unwrap_or_else(|e| panic!("{e}"));
    let (a, b) = (sv.interface_values(&ours), sv.interface_values(&theirs));
    let max = b.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let worst = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    eprintln!(
        "NLGEOM: max |u| {max:.6e} m ({:.1} % strain), worst difference {:.3e} of max",
        100.0 * max / 0.02,
        worst / max
    );
    assert!(max > 0.05 * 0.02, "a large-strain case");
    assert!(worst <= 1e-2 * max, "worst {worst:e} vs max {max:e}");
}

/// A load that compresses the core to half its height, given in one step (load_steps = 1):
/// the solver cuts the increment where Newton fails and still reaches the closed form (1e-8).
#[test]
fn large_load_in_one_step_is_reached_by_cutting_increments() {
    let law = NeoHookean::from_e_nu(E, NU);
    let s = 2.0e7;
    let stretch = confined_stretch(&law, s);
    assert!(stretch < 0.6, "stretch {stretch}");
    let expected = (stretch - 1.0) * 0.02;
    let mut sv = solver(&core(
        "neo-hookean",
        "mesh = { nx = 4, ny = 3 }\nsupports = { bottom = \"symmetry\", left = \"roller\", right = \"roller\" }",
        "",
    ));
    let f = sv.pressure_forces(|_| s);
    let u = sv.solve(&f).expect("converges");
    eprintln!("increment cuts: {}", sv.last_report().map_or(0, |r| r.step_cuts));
    for uy in sv.interface_values(&u).chunks(2).map(|c| c[1]) {
        assert!(((uy - expected) / expected).abs() < 1e-8, "uy {uy:e} vs {expected:e}");
    }
}

/// The block in Gmsh's 10-node tetrahedra (core-solver/tests/data/block_tet10_r1.msh).
fn tet10_core(extra: &str, supports: &str) -> String {
    let mesh = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/block_tet10_r1.msh");
    format!(
        "material = {{ kind = \"neo-hookean\", e = {E}, nu = {NU} }}\nmesh = {{ file = \"{}\" }}\nsupports = {supports}\n{extra}",
        mesh.display()
    )
}

/// Tet10 under large strains: the confined compression of the closed form above (exact, the
/// deformation is homogeneous: 1e-8 as for quad8 and hex20), and CalculiX C3D10 with NLGEOM on
/// the same mesh under a non-uniform load (1 % of the maximum, as for quad8 above).
#[test]
fn tet10_large_strain_matches_closed_form_and_calculix() {
    let law = NeoHookean::from_e_nu(E, NU);
    let s = 3.0e6;
    let expected = (confined_stretch(&law, s) - 1.0) * 0.02;
    let rollers =
        "{ bottom = \"symmetry\", left = \"roller\", right = \"roller\", front = \"roller\", back = \"roller\" }";
    let mut sv = solver(&tet10_core("newton = { load_steps = 3 }", rollers));
    let f = sv.pressure_forces(|_| s);
    let u = sv.solve(&f).expect("converges");
    for uy in sv.interface_values(&u).chunks(3).map(|c| c[1]) {
        assert!(((uy - expected) / expected).abs() < 1e-8, "uy {uy:e} vs {expected:e}");
    }
    let mut sv = solver(&tet10_core(
        "newton = { load_steps = 2 }",
        "{ bottom = \"symmetry\", left = \"fixed\", front = \"symmetry\" }",
    ));
    let f =
        sv.pressure_forces(|x| 1.0e6 * (1.0 + 2.0 * x[0] / 0.1) + 5.0e5 * (std::f64::consts::PI * x[0] / 0.1).sin());
    let ours = sv.solve(&f).expect("converges");
    let theirs = run(
        &scratch("ccx-nlgeom-tet10"),
        &deck(&sv.model, &f, DeckMaterial::NeoHookeNlgeom),
        3,
        sv.model.mesh.node_count(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let (a, b) = (sv.interface_values(&ours), sv.interface_values(&theirs));
    let max = b.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let worst = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    eprintln!(
        "tet10 NLGEOM: max |u| {max:.6e} m ({:.1} % of the height), worst difference {:.3e} of max",
        100.0 * max / 0.02,
        worst / max
    );
    assert!(max > 0.05 * 0.02, "a large-strain case");
    assert!(worst <= 1e-2 * max, "worst {worst:e} vs max {max:e}");
}
