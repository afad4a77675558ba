//! The same 1D constant-rate oracle (DESIGN.md 5) through other code paths: a 3D mesh, a flow
//! rate inlet, a rotated anisotropic tensor; and the interface moved by a received displacement.

mod common;

use common::{metric, run, solver};
use flow_solver::participant::FlowParticipant;
use flow_solver::Setup;
use protocol::{Elements, FieldSet, Participant, TimeWindow};

const MU: f64 = 0.1;
const K: f64 = 1e-10;
const PHI: f64 = 0.5;
const U: f64 = 0.01;

fn section(inlet: &str, mesh: &str, extra: &str) -> String {
    format!(
        r#"
fabric = {{ length = 0.1, height = 0.004, width = 0.02, fvf0 = 0.5 }}
permeability = {{ kind = "constant", k = {K} }}
resin = {{ viscosity = {MU} }}
inlet = {{ side = "left", {inlet} }}
outlet = {{ side = "right", pressure = 1.0e5 }}
mesh = {mesh}
{extra}
"#
    )
}

/// Largest relative error of the inlet pressure rise mu u^2 t / (K_xx porosity) while filling.
fn rate_oracle_error(section: &str, kxx: f64) -> f64 {
    let mut s = solver(section);
    let mut worst: f64 = 0.0;
    run(&mut s, 4.5, 0.05, |s| {
        let t = s.state().time;
        if t > 0.5 {
            let exact = MU * U * U * t / (kxx * PHI);
            worst = worst.max(((s.state().inlet_pressure - 1.0e5) / exact - 1.0).abs());
        }
    });
    let fill = metric(&s.summary(), "fill_time_s");
    // Fill time porosity L / u = 5 s: not reached at 4.5 s.
    assert!(fill.is_nan(), "filled early: {fill}");
    worst
}

#[test]
fn three_dimensional_mesh() {
    let e = rate_oracle_error(&section(&format!("superficial_velocity = {U}"), "{ nx = 50, ny = 2, nz = 3 }", ""), K);
    // 1 % (issue 4).
    assert!(e < 0.01, "3D inlet pressure error {e}");
}

#[test]
fn flow_rate_inlet() {
    // u times the inlet area (height x width).
    let q = U * 0.004 * 0.02;
    let e = rate_oracle_error(&section(&format!("flow_rate = {q}"), "{ nx = 50, ny = 2 }", ""), K);
    assert!(e < 0.01, "flow-rate inlet pressure error {e}");
}

#[test]
fn rotated_anisotropic_permeability() {
    // Axis 1 along y (90 degrees), K2 = 0.25 K1 along -x: K_xx = 0.25 K1.
    let text = section(
        &format!("superficial_velocity = {U}"),
        "{ nx = 50, ny = 2 }",
        "anisotropy = { ratio_2 = 0.25, angle = 90.0 }",
    )
    .replace(&format!("k = {K}"), &format!("k = {}", 4.0 * K));
    let e = rate_oracle_error(&text, K);
    assert!(e < 0.01, "anisotropic inlet pressure error {e}");
}

#[test]
fn received_displacement_moves_the_interface() {
    // Saturated layer, no inlet flow yet; the partner pushes the interface up by 1 mm against the
    // fixed mould: FVF = FVF0 h0 / h, the resin squeezed out leaves through the outlet, and the
    // force on the core is (p - p_ref) n A with n = -y.
    let text = section("superficial_velocity = 0.0, start = 10.0", "{ nx = 20, ny = 2, nz = 2 }", "")
        .replace("fvf0 = 0.5 }", "fvf0 = 0.5, initial_saturation = 1.0 }");
    let setup = Setup::from_section_str(&text).expect("scene");
    let dir = std::env::temp_dir().join(format!("flow-solver-variants-{}", std::process::id()));
    let mut p = FlowParticipant::new(setup, &dir, "flow", None).expect("participant");
    let spec = p.interface();
    let mesh = &spec.meshes[0];
    assert_eq!((mesh.dim, mesh.vertex_count()), (3, 21 * 3));
    assert!(matches!(&mesh.elements, Elements::Quads(q) if q.len() == 20 * 2));
    let lift: Vec<f64> = (0..mesh.vertex_count()).flat_map(|_| [0.0, 0.001, 0.0]).collect();
    let read = FieldSet::new().with("displacement", lift);
    let mut force = FieldSet::new();
    for index in 0..10 {
        let w = TimeWindow { index, start: index as f64 * 0.01, size: 0.01, iteration: 1 };
        force = p.advance(&w, &read).expect("advance");
        p.accept_window(&w).expect("accept");
    }
    let s = p.solver();
    for f in s.fvf() {
        assert!((f / (0.5 * 0.004 / 0.003) - 1.0).abs() < 1e-12, "fvf {f}");
    }
    // Incompressible resin: the pore volume lost left through the outlet.
    let lost = 0.1 * 0.02 * 0.001;
    assert!((s.state().outflow / lost - 1.0).abs() < 1e-9, "squeezed out {}", s.state().outflow);
    // The force on the core sums to the integral of (p - p_ref) n over the bottom (n = -y).
    let total: Vec<f64> = (0..3).map(|d| force.get("force").expect("force").chunks(3).map(|v| v[d]).sum()).collect();
    let expected: f64 = (0..20)
        .flat_map(|i| (0..2).map(move |k| (i, k)))
        .map(|(i, k)| {
            let c = s.topology().cell(i, 0, k);
            -(s.state().pressure[c] - 1.0e5) * (0.1 / 20.0) * (0.02 / 2.0)
        })
        .sum();
    assert!((total[1] / expected - 1.0).abs() < 1e-9, "force {} vs {expected}", total[1]);
    assert!(total[0].abs() < 1e-9 * expected.abs() && total[2].abs() < 1e-9 * expected.abs());
    // Squeeze flow: the pressure is above the outlet's, so the core is pushed down.
    assert!(total[1] < 0.0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn force_written_while_the_interface_moves_carries_the_squeeze_pressure() {
    // Saturated 2D layer (closed left end, outlet right), the partner pushes the interface up at
    // a constant rate v: compaction rate e = v / h, and at the closed end
    // p(0) - p_ref = mu e L^2 / (2 K) (lubrication, as in stroke.rs). The pressure written with
    // the force must include it, or an implicit coupling would converge to the wrong state.
    let text = section("superficial_velocity = 0.0, start = 10.0", "{ nx = 100, ny = 2 }", "")
        .replace("fvf0 = 0.5 }", "fvf0 = 0.5, initial_saturation = 1.0 }");
    let setup = Setup::from_section_str(&text).expect("scene");
    let dir = std::env::temp_dir().join(format!("flow-solver-squeeze-{}", std::process::id()));
    let mut p = FlowParticipant::new(setup, &dir, "flow", None).expect("participant");
    let nv = 101;
    let v = 1.0e-4;
    let mut force = FieldSet::new();
    for index in 0..20u64 {
        let w = TimeWindow { index, start: index as f64 * 0.01, size: 0.01, iteration: 1 };
        let uy = v * w.end();
        let read = FieldSet::new().with("displacement", (0..nv).flat_map(|_| [0.0, uy]).collect());
        force = p.advance(&w, &read).expect("advance");
        p.accept_window(&w).expect("accept");
    }
    let h = 0.004 - v * 0.2;
    let exact = MU * (v / h) * 0.1 * 0.1 / (2.0 * K);
    // Vertex 0 (left end) carries half of the first bottom face: -(p - p_ref) dx width / 2.
    let f = force.get("force").expect("force");
    let dx = 0.1 / 100.0;
    let p0_from_force = -f[1] / (0.5 * dx * 0.02);
    // Parabola at the first cell centre: p(dx/2) = p(0) - mu e (dx/2)^2 / (2 K).
    let p0 = p0_from_force + MU * (v / h) * (dx / 2.0) * (dx / 2.0) / (2.0 * K);
    println!("closed-end squeeze pressure from the force {p0} Pa, lubrication {exact} Pa");
    // 1 %: discretisation of the parabola on 100 cells.
    assert!((p0 / exact - 1.0).abs() < 0.01, "{p0} vs {exact}");
    let _ = std::fs::remove_dir_all(&dir);
}
