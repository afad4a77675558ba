//! DESIGN.md 5: rigid 1D injection at constant rate and at constant pressure.

mod common;

use common::{metric, run, solver};

const MU: f64 = 0.1;
const K: f64 = 1e-10;
const PHI: f64 = 0.5;
const L: f64 = 0.2;
const H: f64 = 0.004;

fn section(nx: usize, inlet: &str) -> String {
    format!(
        r#"
fabric = {{ length = {L}, height = {H}, fvf0 = {fvf0} }}
permeability = {{ kind = "constant", k = {K} }}
resin = {{ viscosity = {MU} }}
inlet = {{ side = "left", {inlet} }}
outlet = {{ side = "right", pressure = 1.0e5 }}
mesh = {{ nx = {nx}, ny = 1 }}
"#,
        fvf0 = 1.0 - PHI
    )
}

#[test]
fn constant_rate_pressure_front_and_fill_time() {
    let u = 0.01;
    let mut s = solver(&section(200, &format!("superficial_velocity = {u}")));
    let mut worst_p: f64 = 0.0;
    let mut worst_x: f64 = 0.0;
    run(&mut s, 10.5, 0.05, |s| {
        let t = s.state().time;
        if t > 0.5 && t < 9.9 {
            // Darcy: dp = mu u x_f / K with x_f = u t / porosity.
            let dp_exact = MU * u * u * t / (K * PHI);
            let dp = s.state().inlet_pressure - 1.0e5;
            worst_p = worst_p.max((dp / dp_exact - 1.0).abs());
            let xf = common::front_1d(s, PHI, H);
            worst_x = worst_x.max((xf / (u * t / PHI) - 1.0).abs());
        }
    });
    let fill_time = metric(&s.summary(), "fill_time_s");
    println!("worst pressure error {worst_p:e}, front {worst_x:e}, fill time {fill_time}");
    // Tolerance 1 % (issue 4, DESIGN.md 5) at 200 cells.
    assert!(worst_p < 0.01, "inlet pressure error {worst_p}");
    assert!(worst_x < 0.01, "front error {worst_x}");
    assert!((fill_time / (PHI * L / u) - 1.0).abs() < 0.01, "fill time {fill_time}");
}

/// Front error at t = 25 s (x_f = L/2) for a constant-pressure injection on `nx` cells.
fn constant_pressure_front_error(nx: usize, dp: f64) -> f64 {
    let mut s = solver(&section(nx, &format!("pressure = {}", 1.0e5 + dp)));
    let t = 25.0;
    run(&mut s, t, 0.5, |_| {});
    let exact = (2.0 * K * dp * t / (MU * PHI)).sqrt();
    (common::front_1d(&s, PHI, H) - exact).abs() / exact
}

#[test]
fn constant_pressure_front_converges() {
    let dp = 1.0e5;
    let errors: Vec<f64> = [25, 50, 100, 200].iter().map(|&nx| constant_pressure_front_error(nx, dp)).collect();
    let orders: Vec<f64> = errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    println!("errors {errors:?} orders {orders:?}");
    // Tolerance 1 % at 200 cells (issue 4).
    assert!(errors[3] < 0.01, "front error {}", errors[3]);
    // Expected order 1: the pressure is exact for a straight front (sub-cell front position),
    // so the error is that of the explicit (forward Euler) fill update, whose step is a fixed
    // fraction of a cell (numerics.max_fill_step), i.e. proportional to dx.
    for (i, p) in orders.iter().enumerate().skip(1) {
        assert!((0.8..1.3).contains(p), "observed order {p} between refinements {i} and {}", i + 1);
    }
}
