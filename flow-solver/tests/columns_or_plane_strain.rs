//! The docs' rule (flow-solver/README.md, "Columns or plane strain"): on the reference family
//! the columns are within 1 % of the plane-strain solid for L/h >= 5. Checked at its shortest
//! strip, L/h = 5 (20 mm of the reference's 4 mm fabric, 2 mm cells), on a rigid core, where
//! the difference is largest of the measured cases and grows as the strip gets shorter (the
//! resin's drag moves the plane-strain fabric towards the outlet wall; a column cannot move
//! sideways): stroke to 0.5 s, injection to 2.5 s, windows of 0.01 s as the sweeps.

mod common;

use common::{metric, run, solver};

/// The reference's fabric section cut to L = 20 mm, with fabric solid `solid`.
fn strip(solid: &str) -> flow_solver::FlowSolver {
    solver(&format!(
        r#"
fabric = {{ length = 0.02, height = 0.004, bottom = 0.02, fvf0 = 0.25,
           law = {{ kind = "hypoelastic", e_ref = 1.0e6, fvf_ref = 0.5, nu = 0.0 }},
           solid = {solid} }}
permeability = {{ kind = "exponential", c0 = 1.0e-8, c1 = -9.2103 }}
resin = {{ viscosity = 0.1 }}
air = {{ kind = "passive" }}
mould = {{ stroke = 0.002, stroke_time = 0.5 }}
inlet = {{ side = "left", superficial_velocity = 0.01, start = 0.5 }}
outlet = {{ side = "right", pressure = 1.0e5 }}
mesh = {{ nx = 10, ny = 4 }}
numerics = {{ solid_tolerance = 1.0e-8 }}
"#
    ))
}

/// Max pressure (Pa) and fill time (s after the injection start) of the strip.
fn results(solid: &str) -> (f64, f64) {
    let mut s = strip(solid);
    run(&mut s, 2.5, 0.01, |_| {});
    let summary = s.summary();
    (metric(&summary, "max_pressure_pa"), metric(&summary, "fill_time_s"))
}

#[test]
fn the_columns_are_within_one_percent_of_plane_strain_at_l_over_h_5() {
    let (p_columns, fill_columns) = results(r#"{ kind = "columns" }"#);
    let (p_plane, fill_plane) =
        results(r#"{ kind = "plane-strain", left = "sliding", right = "sliding", interface = "bonded" }"#);
    let dp = (p_columns - p_plane) / p_plane;
    let dfill = (fill_columns - fill_plane) / fill_plane;
    println!(
        "L/h = 5, rigid core: max pressure {p_columns:.1} / {p_plane:.1} Pa ({dp:+.2e}), fill {fill_columns} / {fill_plane} s ({dfill:+.2e})"
    );
    // The fill is 1 s of 0.01 s windows; both should fill.
    assert!(fill_columns.is_finite() && fill_plane.is_finite(), "both strips fill");
    // The rule's 1 % (measured with the sweeps: -6.4e-3 and 0).
    assert!(dp.abs() < 1e-2, "max pressure: columns {p_columns} Pa, plane strain {p_plane} Pa");
    assert!(dfill.abs() < 1e-2, "fill time: columns {fill_columns} s, plane strain {fill_plane} s");
}
