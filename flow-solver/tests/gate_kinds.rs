//! Gates and vents of every kind (issue 13), each against an analytic answer or a conservation
//! law, rigid fabric: an area gate through the mould face (the steady pressure profile of a
//! uniform source), a node-column point gate in a plate (the logarithmic radial profile), a
//! gate closing at t_c (the injected volume stops at Q t_c), a vent closing at a set time (the
//! air cut off keeps p V) and a vent closing on the resin's arrival (nothing leaves through it).
//! Meshes by gmsh from tests/meshes/strip-patch.geo, strip-vent.geo and plate-point.geo.

mod common;

use std::path::Path;

use common::{gmsh, metric, run, solver};
use flow_solver::FlowSolver;

/// The strips: 0.2 m long, 4 mm thick (2D, per metre of width), porosity 0.5, K, mu.
const LENGTH: f64 = 0.2;
const HEIGHT: f64 = 0.004;
const POROSITY: f64 = 0.5;
const K: f64 = 1.0e-10;
const MU: f64 = 0.1;

/// A rigid strip on `msh` with `ny` layers, air as given, and its gates and vents.
fn strip(msh: &Path, ny: usize, air: &str, gates_and_vents: &str) -> String {
    format!(
        r#"
fabric = {{ length = {LENGTH}, height = {HEIGHT}, fvf0 = {fvf0} }}
permeability = {{ kind = "constant", k = {K} }}
resin = {{ viscosity = {MU} }}
air = {air}
mesh = {{ surface = "{msh}", ny = {ny} }}
{gates_and_vents}
"#,
        fvf0 = 1.0 - POROSITY,
        msh = msh.display()
    )
}

/// Cells of the first layer, ordered along x by their centres: (x, cell).
fn along_x(s: &FlowSolver) -> Vec<(f64, usize)> {
    let g = &s.state().geometry;
    let mut cells: Vec<(f64, usize)> = (0..s.topology().nx).map(|c| (g.centre[c][0], c)).collect();
    cells.sort_by(|a, b| a.0.total_cmp(&b.0));
    cells
}

#[test]
fn an_area_gate_spreads_its_rate_over_the_mould_face() {
    // Q through the mould face over x in [0, a], a wall at x = 0, the vent at x = L. Filled,
    // the flux along x is Q x / a over the patch and Q beyond it, so (Darcy, T = K h / mu)
    // p(x) = p0 + Q (L - x) / T beyond the patch and p(a) + Q (a^2 - x^2) / (2 a T) on it.
    // The cell-centred scheme is exact for these quadratics on one layer (uniform cells).
    let (q, a, p0) = (1.0e-6, 0.05, 1.0e5);
    let msh = gmsh("strip-patch", 1, &[], "area");
    let mut s = solver(&strip(
        &msh,
        1,
        r#"{ kind = "passive" }"#,
        &format!(
            r#"gates = [{{ group = "patch", flow_rate = {q} }}]
vents = [{{ group = "right", pressure = {p0} }}]"#
        ),
    ));
    std::fs::remove_file(&msh).ok();
    let t_fill = LENGTH * HEIGHT * POROSITY / q;
    run(&mut s, 1.1 * t_fill, 0.05 * t_fill, |_| {});
    let m = s.summary();
    let fill = metric(&m, "fill_time_s");
    println!("fill time {fill:.3} s against {t_fill:.3} s (pores / Q)");
    // The substeps end on a cell's fill to within max_fill_step (0.25) of one cell's fill
    // time: 0.25 / 80 cells = 0.3 % of the fill time.
    assert!((fill / t_fill - 1.0).abs() < 0.01, "fill time {fill} against {t_fill}");
    let injected = metric(&m, "injected_volume_m3");
    assert!((injected / (q * 1.1 * t_fill) - 1.0).abs() < 1e-12, "injected {injected}");
    let t = K * HEIGHT / MU;
    let exact = |x: f64| {
        if x >= a {
            p0 + q * (LENGTH - x) / t
        } else {
            p0 + q * (LENGTH - a) / t + q * (a * a - x * x) / (2.0 * a * t)
        }
    };
    // The scheme's own answer: with the kink of the profile at x = a between the two centres
    // beside it, the two-point flux across that face is exact only if the patch's pressures
    // sit q dx^2 / (8 a T) higher (its quadratics and the linear part stay exact).
    let dx = LENGTH / s.topology().nx as f64;
    let shift = q * dx * dx / (8.0 * a * t);
    let p = &s.state().pressure;
    let (mut worst_exact, mut worst_scheme): (f64, f64) = (0.0, 0.0);
    for &(x, c) in &along_x(&s) {
        let scheme = if x < a { exact(x) + shift } else { exact(x) };
        worst_exact = worst_exact.max(((p[c] - exact(x)) / (exact(0.0) - p0)).abs());
        worst_scheme = worst_scheme.max(((p[c] - scheme) / (exact(0.0) - p0)).abs());
    }
    println!(
        "pressure off the continuous profile by at most {worst_exact:.2e} of the drop {:.4e} Pa, off the scheme's \
         (shift {shift:.4} Pa) by {worst_scheme:.2e}",
        exact(0.0) - p0
    );
    // Second order: the shift is dx / (8 a) of the patch's drop (6e-3 here) over the whole drop.
    assert!(worst_exact < 1e-4, "pressure off the uniform-source profile by {worst_exact}");
    // Round-off of the pressure solve.
    assert!(worst_scheme < 1e-9, "pressure off the scheme's profile by {worst_scheme}");
}

#[test]
fn a_gate_closing_at_t_c_stops_the_injected_volume_at_q_t_c() {
    let (q, t_c) = (1.0e-6, 150.0);
    let msh = gmsh("strip-vent", 1, &[], "close");
    let mut s = solver(&strip(
        &msh,
        2,
        r#"{ kind = "passive" }"#,
        &format!(
            r#"gates = [{{ group = "left", flow_rate = {q}, open = 10.0, close = {t_c} }}]
vents = [{{ group = "right", pressure = 1.0e5 }}]"#
        ),
    ));
    std::fs::remove_file(&msh).ok();
    let mut at_close = 0.0;
    run(&mut s, 300.0, 10.0, |s| {
        if (s.state().time - t_c).abs() < 1e-9 {
            at_close = s.resin_volume();
        }
    });
    let m = s.summary();
    let (injected, resin) = (metric(&m, "injected_volume_m3"), s.resin_volume());
    let expect = q * (t_c - 10.0);
    println!(
        "injected {injected:.6e} m^3, resin {resin:.6e} m^3 (at the close {at_close:.6e}), Q (t_c - t_o) {expect:.6e}"
    );
    // Substeps land on the opening and closing times (events): the volume to round-off.
    assert!((injected / expect - 1.0).abs() < 1e-12, "injected {injected} against {expect}");
    // The resin stays in: a wall at the gate and no pressure to push it to the vent.
    assert!((resin / expect - 1.0).abs() < 1e-12 && s.state().outflow == 0.0, "resin {resin}");
    assert!((at_close / expect - 1.0).abs() < 1e-12, "resin at the close {at_close}");
    assert!(metric(&m, "mass_balance_relative_error").abs() < 1e-10);
}

#[test]
fn a_vent_closing_at_a_set_time_cuts_off_air_that_keeps_p_v() {
    // Ideal-gas air, a pressure gate of 3 bar, the vent (1 bar) closes at t_v with the front
    // part way: the air left is cut off, and the resin squeezes it (isothermal) until its
    // pressure is the gate's: p V = p0 V(t_v), so it ends at V(t_v) p0 / p_g.
    let (p_g, p0, t_v) = (3.0e5, 1.0e5, 15.0);
    let msh = gmsh("strip-vent", 1, &[], "vent-time");
    let mut s = solver(&strip(
        &msh,
        2,
        &format!(r#"{{ kind = "ideal-gas", initial_pressure = {p0} }}"#),
        &format!(
            r#"gates = [{{ group = "left", pressure = {p_g} }}]
vents = [{{ group = "right", pressure = {p0}, close = {t_v} }}]"#
        ),
    ));
    std::fs::remove_file(&msh).ok();
    let mut air_at_close = f64::NAN;
    run(&mut s, 200.0, 5.0, |s| {
        if (s.state().time - t_v).abs() < 1e-9 {
            air_at_close = s.pore_volume() - s.resin_volume();
        }
    });
    let air = s.pore_volume() - s.resin_volume();
    let expect = air_at_close * p0 / p_g;
    let spot = s.state().dry_spots.first().expect("the cut-off air is a dry spot");
    println!(
        "air at the close {air_at_close:.6e} m^3, now {air:.6e} m^3 against {expect:.6e}; pocket at {:.1} Pa, trapped at {:.3} s",
        spot.pressure, spot.trapped_at
    );
    assert!(air_at_close > 0.3 * s.pore_volume(), "the front was not part way at the close");
    assert!((spot.trapped_at - t_v).abs() < 1e-9, "cut off at {} s", spot.trapped_at);
    // p V kept by the pocket (dry_spots.rs: 1.6e-13) and squeezed to the gate pressure: the
    // approach is exponential with tau = mu x_f V / (K h p_g) ~ 0.01 s here, so after 180 s the
    // pressure is p_g to round-off; 1e-6 leaves room for the front cell's part-fill.
    assert!((air / expect - 1.0).abs() < 1e-6, "air {air} against p V = const {expect}");
    assert!((spot.pressure / p_g - 1.0).abs() < 1e-6, "pocket at {} Pa", spot.pressure);
    assert!((spot.pressure * spot.volume / (spot.trapped_pressure * spot.trapped_volume) - 1.0).abs() < 1e-9);
}

#[test]
fn a_vent_closing_on_arrival_lets_no_resin_out() {
    // A pressure gate fills the strip by Darcy: x_f^2 = 2 K dp t / (mu e), so the resin
    // reaches the vent at t = mu e L^2 / (2 K dp); the vent then closes: nothing leaves.
    let (p_g, p0) = (3.0e5, 1.0e5);
    let msh = gmsh("strip-vent", 1, &[], "arrival");
    let mut s = solver(&strip(
        &msh,
        2,
        r#"{ kind = "passive" }"#,
        &format!(
            r#"gates = [{{ group = "left", pressure = {p_g} }}]
vents = [{{ group = "right", pressure = {p0}, close_on_arrival = true }}]"#
        ),
    ));
    std::fs::remove_file(&msh).ok();
    let t_arrival = MU * POROSITY * LENGTH * LENGTH / (2.0 * K * (p_g - p0));
    // Outflow at each window end after the resin's arrival at the vent.
    let mut after: Vec<f64> = Vec::new();
    run(&mut s, 1.5 * t_arrival, 0.05 * t_arrival, |s| {
        if s.summary().iter().any(|(k, v)| k == "vents_0_fill_time_s" && v.is_finite()) {
            after.push(s.state().outflow);
        }
    });
    let m = s.summary();
    let arrival = metric(&m, "vents_0_fill_time_s");
    let last_cells = LENGTH / s.topology().nx as f64 * HEIGHT * POROSITY;
    println!(
        "resin at the vent at {arrival:.3} s against {t_arrival:.3} s; out {:.4e} m^3 by then ({:.3} of the last \
         column of cells' pores), the same at {} window ends after",
        after[0],
        after[0] / last_cells,
        after.len()
    );
    // The last cell fills when the front reaches its far face, to within max_fill_step (0.25)
    // of one cell's fill time (2 / 80 of the fill at the end, where the front is slowest).
    assert!((arrival / t_arrival - 1.0).abs() < 0.02, "arrival {arrival} against {t_arrival}");
    // Once closed, nothing leaves (the part-filled cells beside an open vent do let some out
    // while they fill: less than their pores).
    assert!(after.len() >= 8 && after.iter().all(|&v| v == after[0]), "outflow after the arrival: {after:?}");
    assert!(after[0] < last_cells, "out before the arrival {}", after[0]);
    assert!(metric(&m, "mass_balance_relative_error").abs() < 1e-10);
}

#[test]
fn a_node_column_point_gate_gives_the_logarithmic_radial_profile() {
    // A rate Q into the node column at the centre of a plate (through the mould faces of the
    // four quads around it), corner vents. Rigid and incompressible, the flux through every
    // circle inside the front is Q, so p(r1) - p(r2) = Q mu ln(r2 / r1) / (2 pi K h) between
    // any two radii away from the gate, whatever the gate's own radius.
    let (q, h) = (1.0e-6, HEIGHT);
    let msh = gmsh("plate-point", 2, &[], "point");
    let mut s = solver(&format!(
        r#"
fabric = {{ length = 0.2, height = {h}, width = 0.2, fvf0 = {fvf0} }}
permeability = {{ kind = "constant", k = {K} }}
resin = {{ viscosity = {MU} }}
air = {{ kind = "passive" }}
gates = [{{ group = "gate", flow_rate = {q} }}]
vents = [{{ group = "corners", pressure = 1.0e5 }}]
mesh = {{ surface = "{msh}", ny = 1 }}
"#,
        fvf0 = 1.0 - POROSITY,
        msh = msh.display()
    ));
    std::fs::remove_file(&msh).ok();
    // Until the front is at r_f = 0.08 m (volume balance pi r_f^2 h e = Q t).
    let r_f = 0.08;
    let t_end = std::f64::consts::PI * r_f * r_f * h * POROSITY / q;
    run(&mut s, t_end, t_end / 10.0, |_| {});
    let m = s.summary();
    let injected = metric(&m, "injected_volume_m3");
    assert!((injected / (q * t_end) - 1.0).abs() < 1e-12, "injected {injected}");
    assert!(metric(&m, "mass_balance_relative_error").abs() < 1e-10);
    // Least squares of p = a - b ln r over the full cells with 0.02 < r < 0.06 m.
    let g = &s.state().geometry;
    let sat = s.saturation();
    let p = &s.state().pressure;
    let points: Vec<(f64, f64)> = (0..s.topology().cell_count())
        .filter_map(|c| {
            let r = ((g.centre[c][0] - 0.1).powi(2) + (g.centre[c][2] - 0.1).powi(2)).sqrt();
            (sat[c] > 1.0 - 1e-9 && r > 0.02 && r < 0.06).then_some((r.ln(), p[c]))
        })
        .collect();
    let n = points.len() as f64;
    let (mx, my) = (points.iter().map(|p| p.0).sum::<f64>() / n, points.iter().map(|p| p.1).sum::<f64>() / n);
    let slope = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>()
        / points.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
    let exact = -q * MU / (2.0 * std::f64::consts::PI * K * h);
    // The front's shape: the full cells' largest and smallest radius beyond which none is full.
    let radii: Vec<(f64, f64)> = (0..s.topology().cell_count())
        .map(|c| (((g.centre[c][0] - 0.1).powi(2) + (g.centre[c][2] - 0.1).powi(2)).sqrt(), sat[c]))
        .collect();
    let outer_full = radii.iter().filter(|r| r.1 > 1.0 - 1e-9).map(|r| r.0).fold(0.0, f64::max);
    let inner_empty = radii.iter().filter(|r| r.1 < 1e-9).map(|r| r.0).fold(f64::INFINITY, f64::min);
    println!(
        "{} cells: dp / d ln r {slope:.5e} Pa against {exact:.5e} ({:+.2e}); full to r = {outer_full:.4}, empty from \
         {inner_empty:.4} (volume balance {r_f})",
        points.len(),
        slope / exact - 1.0
    );
    assert!(points.len() > 50);
    // 1 %: the five-point scheme on 1 cm squares for a radial field (its error in the
    // gradient at r >= 2 cells is of order (dx / r)^2 / 12 < 2 %; measured 2.2e-3).
    assert!((slope / exact - 1.0).abs() < 0.01, "radial profile slope {slope} against {exact}");
    // A round front: within 1.5 cells (1 cm) of the volume balance's radius on every side.
    assert!(outer_full < r_f + 0.015 && inner_empty > r_f - 0.015, "front from {inner_empty} to {outer_full}");
}
