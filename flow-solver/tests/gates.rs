//! Gates and vents by physical group (issue 13): two line gates at the ends of a strip fill
//! towards a vent in its middle, and bad gate / vent input is refused naming the file and key.
//! Meshes are made by gmsh from the committed .geo files in tests/meshes.

mod common;

use std::path::Path;

use common::{assert_mentions, error_of, gmsh, metric, run, solver};
/// Strip 0.2 m long, 4 mm thick (2D, per metre of width), porosity 0.5, rigid.
const LENGTH: f64 = 0.2;
const HEIGHT: f64 = 0.004;
const POROSITY: f64 = 0.5;

fn strip(msh: &Path, gates_and_vents: &str) -> String {
    format!(
        r#"
fabric = {{ length = {LENGTH}, height = {HEIGHT}, fvf0 = {fvf0} }}
permeability = {{ kind = "constant", k = 1.0e-10 }}
resin = {{ viscosity = 0.1 }}
air = {{ kind = "ideal-gas", initial_pressure = 1.0e5 }}
mesh = {{ surface = "{msh}", ny = 2 }}
{gates_and_vents}
"#,
        fvf0 = 1.0 - POROSITY,
        msh = msh.display()
    )
}

/// Two rate gates, q1 from t = 0 at x = 0 and q2 = 2 q1 from t2 at x = L, and a vent on the
/// middle node (through the mould face) that lets the air out. The rates are imposed, so each
/// front moves by its own volume balance: x1 = q1 t / (e h), L - x2 = q2 (t - t2) / (e h);
/// with t2 = t_m / 2 both reach L / 2 at t_m = (L / 2) e h / q1, where they meet.
#[test]
fn two_line_gates_meet_at_the_middle_vent_at_the_analytic_time() {
    let msh = gmsh("strip-vent", 1, &[], "meet");
    let q1 = 1.0e-6;
    let half_pores = 0.5 * LENGTH * HEIGHT * POROSITY;
    let t_meet = half_pores / q1;
    let t2 = 0.5 * t_meet;
    let mut s = solver(&strip(
        &msh,
        &format!(
            r#"
gates = [{{ group = "left", flow_rate = {q1} }}, {{ group = "right", flow_rate = {q2}, open = {t2} }}]
vents = [{{ group = "vent", pressure = 1.0e5 }}]
"#,
            q2 = 2.0 * q1
        ),
    ));
    std::fs::remove_file(&msh).ok();
    let n = s.topology().nx;
    let dx = LENGTH / n as f64;
    // The front from the left and from the right: where the top layer's saturation profile
    // crosses one half (cells ordered along x by their centres).
    let fronts = |s: &flow_solver::FlowSolver| {
        let g = &s.state().geometry;
        let sat = s.saturation();
        let mut top: Vec<(f64, f64)> = (n..2 * n).map(|c| (g.centre[c][0], sat[c])).collect();
        top.sort_by(|a, b| a.0.total_cmp(&b.0));
        let left = top.iter().map(|(_, s)| s).take_while(|&&s| s > 0.0).sum::<f64>() * dx;
        let right = LENGTH - top.iter().rev().map(|(_, s)| s).take_while(|&&s| s > 0.0).sum::<f64>() * dx;
        (left, right)
    };
    let mut worst: f64 = 0.0;
    run(&mut s, 0.95 * t_meet, 0.05 * t_meet, |s| {
        let t = s.state().time;
        let (left, right) = fronts(s);
        let exact_left = q1 * t / (POROSITY * HEIGHT);
        let exact_right = LENGTH - (2.0 * q1 * (t - t2)).max(0.0) / (POROSITY * HEIGHT);
        worst = worst.max((left - exact_left).abs()).max((right - exact_right).abs());
    });
    println!("fronts: largest distance from the volume balance {worst:.3e} m (cell {dx:.3e} m)");
    // Each front is a filled run of cells and one part-filled cell: exact up to that cell's
    // share of the other layer (half a cell).
    assert!(worst < 0.5 * dx, "front off by {worst} m");
    run(&mut s, 1.1 * t_meet, 0.05 * t_meet, |_| {});
    let m = s.summary();
    let (fill, vent) = (metric(&m, "fill_time_s"), metric(&m, "vents_0_fill_time_s"));
    println!("fill time {fill:.4} s, resin at the vent {vent:.4} s, analytic meeting {t_meet:.4} s");
    // The fronts meet when the last cell fills: the substeps end on a cell's fill to within
    // max_fill_step (0.25) of one cell's fill time, 0.25 dx e h / q1 = 0.6 % of t_m here.
    assert!((fill / t_meet - 1.0).abs() < 0.01, "fill time {fill} against {t_meet}");
    assert!((vent / t_meet - 1.0).abs() < 0.01, "vent reached at {vent} against {t_meet}");
    // ... and where: the last cells to fill are those beside the vent.
    let g = &s.state().geometry;
    let last = (0..2 * n).max_by(|&a, &b| s.state().fill_time[a].total_cmp(&s.state().fill_time[b])).expect("cells");
    let x_last = g.centre[last][0];
    println!("last cell to fill at x = {x_last:.4} m");
    assert!((x_last - 0.5 * LENGTH).abs() < dx, "the fronts met at x = {x_last}");
    // Conservation: initial + injected - vented = in the fabric, to round-off.
    let balance = metric(&m, "mass_balance_relative_error");
    println!("mass balance {balance:e}");
    assert!(balance.abs() < 1e-10, "mass balance {balance}");
    let injected = metric(&m, "injected_volume_m3");
    let expect = q1 * 1.1 * t_meet + 2.0 * q1 * (1.1 * t_meet - t2);
    assert!((injected / expect - 1.0).abs() < 1e-12, "injected {injected} against {expect}");
}

#[test]
fn bad_gates_and_vents_name_the_file_the_key_and_what_the_mesh_has() {
    let msh = gmsh("strip-vent", 1, &[], "bad");
    let missing = error_of(&strip(&msh, r#"gates = [{ group = "sprue", pressure = 2.0e5 }]"#));
    assert_mentions(&missing, &["<inline>", "participants.flow.gates[0].group", "sprue", "\"left\"", "\"vent\""]);
    let stray = error_of(&strip(&msh, r#"gates = [{ group = "stray", pressure = 2.0e5 }]"#));
    assert_mentions(&stray, &["participants.flow.gates[0].group", "stray", "touches none"]);
    let shared = error_of(&strip(
        &msh,
        r#"gates = [{ group = "left", pressure = 2.0e5 }]
vents = [{ group = "left", pressure = 1.0e5 }]"#,
    ));
    assert_mentions(&shared, &["participants.flow.vents[0].group", "must not share faces", "gates[0]"]);
    let none = error_of(&strip(&msh, ""));
    assert_mentions(&none, &["participants.flow.inlet", "at least one entry in gates"]);
    let close = error_of(&strip(&msh, r#"gates = [{ group = "left", pressure = 2.0e5, open = 3.0, close = 1.0 }]"#));
    assert_mentions(&close, &["participants.flow.gates[0].close", "after open"]);
    // The box names its sides only.
    let on_box = error_of(
        r#"
fabric = { length = 0.2, height = 0.004, fvf0 = 0.5 }
permeability = { kind = "constant", k = 1.0e-10 }
resin = { viscosity = 0.1 }
gates = [{ group = "front", pressure = 2.0e5 }]
mesh = { nx = 10, ny = 2 }
"#,
    );
    std::fs::remove_file(&msh).ok();
    assert_mentions(&on_box, &["participants.flow.gates[0].group", "front", "left, right, bottom, top"]);
}
