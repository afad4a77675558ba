//! DESIGN.md 5 / issue 4: a uniform mould stroke on a dry and on a saturated layer. The fibre
//! volume is conserved, so FVF = FVF0 h0 / h; a saturated layer squeezes out exactly the volume
//! it loses.

mod common;

use common::{run, solver};

fn section(saturation: f64, nz: Option<usize>) -> String {
    let nz = nz.map(|n| format!(", nz = {n}")).unwrap_or_default();
    format!(
        r#"
fabric = {{ length = 0.2, height = 0.004, width = 0.05, bottom = 0.02, fvf0 = 0.25, initial_saturation = {saturation} }}
permeability = {{ kind = "exponential", c0 = 1.0e-8, c1 = -9.2103 }}
resin = {{ viscosity = 0.1 }}
mould = {{ stroke = 0.002, stroke_time = 0.5 }}
inlet = {{ side = "left", superficial_velocity = 0.01, start = 100.0 }}
outlet = {{ side = "right", pressure = 1.0e5 }}
mesh = {{ nx = 40, ny = 4{nz} }}
"#
    )
}

fn check_stroke(saturation: f64, nz: Option<usize>) {
    let mut s = solver(&section(saturation, nz));
    let (h0, fvf0, length, width) = (0.004, 0.25, 0.2, 0.05);
    let pore0 = s.pore_volume();
    let mut worst_fvf: f64 = 0.0;
    run(&mut s, 0.6, 0.01, |s| {
        let h = h0 - 0.002 * (s.state().time / 0.5).min(1.0);
        for f in s.fvf() {
            worst_fvf = worst_fvf.max((f / (fvf0 * h0 / h) - 1.0).abs());
        }
    });
    // Exact up to round-off: the rigid fabric's cells shrink uniformly.
    assert!(worst_fvf < 1e-12, "FVF off by {worst_fvf}");
    let lost = pore0 - s.pore_volume();
    // Volume lost by the stroke: length x width x stroke.
    assert!((lost / (length * width * 0.002) - 1.0).abs() < 1e-12, "pore volume lost {lost}");
    let out = s.state().outflow;
    if saturation == 1.0 {
        // Incompressible resin: squeezed out = volume lost, to round-off.
        assert!((out / lost - 1.0).abs() < 1e-9, "squeezed out {out}, lost {lost}");
        // Stays full up to the round-off of the pressure solves (cells count as full from
        // 1 - numerics.fill_tolerance = 1 - 1e-9).
        assert!((s.fill_fraction() - 1.0).abs() < 1e-9, "fill fraction {}", s.fill_fraction());
        // The squeeze flow needs a pressure: at the closed left end, mu (dh/dt / h) L^2 / (2 K).
        let p_left = s.state().pressure[0];
        assert!(p_left > 1.0e5, "no squeeze pressure: {p_left}");
    } else {
        assert_eq!(out, 0.0);
        assert_eq!(s.resin_volume(), 0.0);
    }
    assert!(s.mass_balance_error().abs() < 1e-12 * pore0);
}

#[test]
fn dry_layer_2d() {
    check_stroke(0.0, None);
}

#[test]
fn saturated_layer_2d() {
    check_stroke(1.0, None);
}

#[test]
fn saturated_layer_3d() {
    check_stroke(1.0, Some(3));
}

#[test]
fn squeeze_pressure_matches_lubrication_solution() {
    // Saturated layer, closed left end, outlet right, uniform compaction rate e = -(dh/dt)/h:
    // every cell loses pore volume at the rate e V, so the flux at x is e h x (per width) and
    // Darcy gives p(0) - p(L) = mu e L^2 / (2 K) at the current K (DESIGN.md 3.1 storage term).
    let mut s = solver(&section(1.0, None).replace("nx = 40", "nx = 200"));
    run(&mut s, 0.25, 0.01, |_| {});
    let h = 0.004 - 0.002 * 0.5;
    let e = (0.002 / 0.5) / h;
    let k = 1.0e-8 * (-9.2103f64 * 0.25 * 0.004 / h).exp();
    let exact = 0.1 * e * 0.2 * 0.2 / (2.0 * k);
    // Cell-centre pressure at x = dx/2: the parabola p(x) = p(0) - mu e x^2 / (2 K).
    let dx: f64 = 0.2 / 200.0;
    let p0 = s.state().pressure[0] - 1.0e5 + 0.1 * e * (dx / 2.0).powi(2) / (2.0 * k);
    println!("squeeze pressure {p0} Pa, lubrication {exact} Pa");
    // 1 %: the discretisation error of the parabola on 200 cells and of the mid-window rate.
    assert!((p0 / exact - 1.0).abs() < 0.01, "squeeze pressure {p0} vs {exact}");
}

#[test]
fn prescribed_interface_table_moves_the_bottom() {
    // interface = uniform table: the bottom rises 1 mm over 0.5 s against the fixed mould.
    let text = section(1.0, None).replace(
        "mould = { stroke = 0.002, stroke_time = 0.5 }",
        "interface = { kind = \"uniform\", displacement = [[0.0, 0.0], [0.5, 0.001]] }",
    );
    let mut s = solver(&text);
    run(&mut s, 0.6, 0.01, |_| {});
    for f in s.fvf() {
        assert!((f / (0.25 * 0.004 / 0.003) - 1.0).abs() < 1e-12, "fvf {f}");
    }
    let (hmin, hmax, _) = s.heights();
    assert!((hmin - 0.003).abs() < 1e-15 && (hmax - 0.003).abs() < 1e-15);
    let lost = 0.2 * 0.05 * 0.001;
    assert!((s.state().outflow / lost - 1.0).abs() < 1e-9, "squeezed out {}", s.state().outflow);
}
