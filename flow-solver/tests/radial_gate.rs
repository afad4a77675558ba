//! Radial injection from a round gate into a flat isotropic plate (issue 13; DESIGN.md 7):
//! rigid fabric, constant rate, a quarter plate with symmetry walls on three unstructured
//! meshes made by gmsh from tests/meshes/radial-quarter.geo.
//!
//! The gate is the arc r = r_w of the plate's inner edge (a line group on the boundary), so
//! r_w, the gate's effective radius in p(r_w) - p(r_f) = Q mu ln(r_f / r_w) / (2 pi K h), is
//! the radius of the hole the mesh resolves: a rate shared by face area over that arc is the
//! analytic well condition itself (uniform flux into the plate at r = r_w). A gate on one
//! node column has no radius of its own: the cells around it set an effective radius of a
//! fraction of their size (Peaceman's 0.2 dx on squares), which shrinks with the mesh, so its
//! pressure cannot converge to a given r_w; this is why the reference uses the resolved gate.

mod common;

use common::{gmsh, solver};
use std::f64::consts::PI;

const MU: f64 = 0.1;
const K: f64 = 1.0e-10;
const H: f64 = 0.004;
const POROSITY: f64 = 0.5;
const R_W: f64 = 0.005;
/// The whole plate's rate (m^3/s); the quarter takes a quarter.
const Q: f64 = 4.0e-7;

/// Relative errors of (front radius, gate pressure rise) at the front radii `radii`.
fn errors(size: f64, radii: &[f64]) -> (usize, f64, f64) {
    let msh = gmsh("radial-quarter", 2, &[("size", size)], "");
    let mut s = solver(&format!(
        r#"
fabric = {{ length = 0.1, height = {H}, fvf0 = {fvf0} }}
permeability = {{ kind = "constant", k = {K} }}
resin = {{ viscosity = {MU} }}
air = {{ kind = "passive", pressure = 1.0e5 }}
gates = [{{ group = "gate", flow_rate = {q} }}]
mesh = {{ surface = "{msh}", ny = 1 }}
"#,
        fvf0 = 1.0 - POROSITY,
        q = Q / 4.0,
        msh = msh.display()
    ));
    std::fs::remove_file(&msh).ok();
    let cells = s.topology().cell_count();
    let (mut front_error, mut pressure_error): (f64, f64) = (0.0, 0.0);
    for &r in radii {
        // the time the volume balance puts the front at r
        let t = PI * H * POROSITY * (r * r - R_W * R_W) / Q;
        let u = s.prescribed_interface(t);
        s.advance_to(t, &u).unwrap_or_else(|e| panic!("advance to {t}: {e}"));
        let g = &s.state().geometry;
        let sat = s.saturation();
        // the front: the mean distance of the part-filled cells from the gate's centre
        let front: Vec<f64> = (0..cells)
            .filter(|&c| sat[c] > 1e-6 && sat[c] < 1.0 - 1e-6)
            .map(|c| (g.centre[c][0].powi(2) + g.centre[c][2].powi(2)).sqrt())
            .collect();
        let r_front = front.iter().sum::<f64>() / front.len() as f64;
        let rise = s.state().inlet_pressure - 1.0e5;
        let exact = Q * MU * (r / R_W).ln() / (2.0 * PI * K * H);
        println!(
            "  size {size}: r_f {r}: front {r_front:.5} ({:+.3} %), gate pressure rise {rise:.1} Pa against {exact:.1} ({:+.3} %)",
            100.0 * (r_front / r - 1.0),
            100.0 * (rise / exact - 1.0)
        );
        front_error = front_error.max((r_front / r - 1.0).abs());
        pressure_error = pressure_error.max((rise / exact - 1.0).abs());
    }
    (cells, front_error, pressure_error)
}

#[test]
fn radial_injection_from_a_round_gate_matches_the_volume_balance_and_the_log_profile() {
    let radii = [0.04, 0.06, 0.08];
    let sizes = [0.008, 0.004, 0.002];
    let runs: Vec<(usize, f64, f64)> = sizes.iter().map(|&size| errors(size, &radii)).collect();
    for (size, (cells, front, pressure)) in sizes.iter().zip(&runs) {
        println!("size {size} m: {cells} cells, front radius error {front:.3e}, gate pressure error {pressure:.3e}");
    }
    // observed order between successive meshes (the cell size halves)
    for k in 1..runs.len() {
        let order = |a: f64, b: f64| (a / b).ln() / 2f64.ln();
        println!(
            "observed order {} -> {} m: front {:.2}, gate pressure {:.2}",
            sizes[k - 1],
            sizes[k],
            order(runs[k - 1].1, runs[k].1),
            order(runs[k - 1].2, runs[k].2)
        );
    }
    // 1 % on the finest mesh (issue 13); measured 0.08 % and 0.36 %.
    let (_, front, pressure) = runs[runs.len() - 1];
    assert!(front < 0.01, "front radius off the volume balance by {front}");
    assert!(pressure < 0.01, "gate pressure off the logarithmic profile by {pressure}");
}
