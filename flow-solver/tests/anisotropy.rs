//! Anisotropic permeability on an imported triangulated plate (issue 13, DESIGN.md 7): K1/K2 = 4
//! with axis 1 turned by 30 degrees off the mesh lines, resin injected at constant pressure
//! from a hole in the centre. In coordinates scaled by 1/sqrt(K1), 1/sqrt(K2) along the axes
//! the flow is isotropic, so the front is an ellipse of axis ratio sqrt(K1/K2) = 2 along axis 1.
//! The ellipse is fitted from the fill-time field by its second moments; the turned angle at 0
//! and 90 degrees swaps the axes.

mod common;

use std::path::Path;

use common::solver;

/// The plate of tests/data/plate-triangles.geo (committed .msh), 1 layer 2 mm thick, hole of
/// radius 4 mm at the centre at 1e5 Pa over the air, K1 = 4e-10 m^2, K2 = K1 / 4, axis 1 the
/// projection of x turned by `angle` degrees (towards axis 2 = normal x axis 1 = -z).
fn plate(angle: f64) -> String {
    let msh = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/plate-triangles.msh");
    format!(
        r#"
fabric = {{ length = 0.2, height = 0.002, fvf0 = 0.5, width = 0.2 }}
permeability = {{ kind = "constant", k = 4.0e-10 }}
anisotropy = {{ ratio_2 = 0.25, angle = {angle}, reference = [1.0, 0.0, 0.0] }}
resin = {{ viscosity = 0.1 }}
inlet = {{ hole = {{ centre = [0.1, 0.001, 0.1], radius = 0.004 }}, pressure = 2.0e5 }}
mesh = {{ surface = {:?}, ny = 1 }}
"#,
        msh.display().to_string()
    )
}

/// (axis ratio, angle of the major axis in degrees from x towards -z, in (-90, 90]) of the
/// region filled (fill time set, or a hole cell), by its area's second moments about its
/// centroid.
fn fitted_ellipse(s: &flow_solver::FlowSolver) -> (f64, f64) {
    let st = s.state();
    let g = &st.geometry;
    let wet: Vec<usize> = (0..g.volume.len()).filter(|&c| s.is_hole(c) || st.fill_time[c] >= 0.0).collect();
    // plane coordinates u = x, v = -z (axis 2 of angle 0)
    let uv = |c: usize| [g.centre[c][0], -g.centre[c][2]];
    let total: f64 = wet.iter().map(|&c| g.volume[c]).sum();
    let mean = [0, 1].map(|i| wet.iter().map(|&c| g.volume[c] * uv(c)[i]).sum::<f64>() / total);
    let (mut suu, mut svv, mut suv) = (0.0, 0.0, 0.0);
    for &c in &wet {
        let [u, v] = uv(c);
        let (du, dv, w) = (u - mean[0], v - mean[1], g.volume[c] / total);
        suu += w * du * du;
        svv += w * dv * dv;
        suv += w * du * dv;
    }
    // eigenvalues of [[suu, suv], [suv, svv]]: an ellipse's are a^2 / 4 and b^2 / 4
    let (half_sum, half_diff) = (0.5 * (suu + svv), (0.25 * (suu - svv).powi(2) + suv * suv).sqrt());
    let ratio = ((half_sum + half_diff) / (half_sum - half_diff)).sqrt();
    let mut angle = 0.5 * (2.0 * suv).atan2(suu - svv);
    if angle <= -std::f64::consts::FRAC_PI_2 {
        angle += std::f64::consts::PI;
    }
    (ratio, angle.to_degrees())
}

/// Runs until the filled region reaches 80 % of the half-width along its longest extent (the
/// edges are walls, 0.1 m from the centre) and fits its ellipse.
fn front(angle: f64) -> (f64, f64) {
    let mut s = solver(&plate(angle));
    let reach = |s: &flow_solver::FlowSolver| {
        let st = s.state();
        let g = &st.geometry;
        (0..g.volume.len())
            .filter(|&c| st.fill_time[c] >= 0.0)
            .map(|c| ((g.centre[c][0] - 0.1).powi(2) + (g.centre[c][2] - 0.1).powi(2)).sqrt())
            .fold(0.0, f64::max)
    };
    let mut t = 0.0;
    while reach(&s) < 0.08 {
        t += 0.25;
        assert!(t < 60.0, "the front did not reach 0.08 m in 60 s");
        let u = s.prescribed_interface(t);
        s.advance_to(t, &u).unwrap_or_else(|e| panic!("advance to {t}: {e}"));
    }
    let (ratio, fitted) = fitted_ellipse(&s);
    println!("angle {angle}: at t = {t} s fitted axis ratio {ratio:.4}, major axis at {fitted:.2} degrees");
    (ratio, fitted)
}

/// Ratio within 2 % of sqrt(K1/K2) = 2 and the major axis within 2 degrees of axis 1 (issue
/// 13). A circular hole is not the ellipse the scaled coordinates would need: its front's ratio
/// is 2 (1 - O((r_w / r_f)^2)), 0.3 % here (r_w = 4 mm, r_f ~ 80 mm).
#[test]
fn front_from_a_hole_is_an_ellipse_along_the_fibres() {
    for (angle, major) in [(30.0, 30.0), (0.0, 0.0), (90.0, 90.0)] {
        let (ratio, fitted) = front(angle);
        assert!((ratio / 2.0 - 1.0).abs() <= 0.02, "angle {angle}: axis ratio {ratio}");
        let off = ((fitted - major + 90.0).rem_euclid(180.0) - 90.0).abs();
        assert!(off <= 2.0, "angle {angle}: major axis at {fitted} degrees, expected {major}");
    }
}

fn error_of(section: &str) -> String {
    match flow_solver::Setup::from_section_str(section) {
        Ok(_) => panic!("accepted:\n{section}"),
        Err(e) => e.to_string(),
    }
}

/// The tensor's keys: each error names the key, the value and what is allowed.
#[test]
fn bad_anisotropy_keys_are_named() {
    let with = |keys: &str| plate(30.0).replace("ratio_2 = 0.25, angle = 30, reference = [1.0, 0.0, 0.0]", keys);
    // K2 as a law of its own parses; a ratio and a law for the same axis do not
    flow_solver::Setup::from_section_str(&with(r#"k2 = { kind = "constant", k = 1.0e-10 }, angle = 30"#))
        .expect("K2 as its own law");
    let msg = error_of(&with(r#"ratio_2 = 0.25, k2 = { kind = "constant", k = 1.0e-10 }"#));
    assert!(msg.contains("anisotropy.k2") && msg.contains("not both"), "{msg}");
    let msg = error_of(&with(r#"k3 = { kind = "constant", k = -1.0 }"#));
    assert!(msg.contains("anisotropy.k3.k") && msg.contains("> 0"), "{msg}");
    // the plate's normal is y: a reference along it has no direction in the tangent plane
    let msg = error_of(&with("reference = [0.0, 2.0, 0.0]"));
    assert!(msg.contains("anisotropy.reference") && msg.contains("element"), "{msg}");
    // the box has its own frame
    let msg =
        error_of(&with("reference = [0.0, 0.0, 1.0]").replace(&plate_mesh_line(), "mesh = { nx = 4, ny = 1, nz = 4 }"));
    assert!(msg.contains("anisotropy.reference") && msg.contains("imported surfaces"), "{msg}");
}

fn plate_mesh_line() -> String {
    let text = plate(30.0);
    text.lines().find(|l| l.starts_with("mesh =")).expect("a mesh line").to_string()
}

/// The box's fibre angle turns axis 1 in the length-thickness plane. A saturated layer between
/// impermeable walls carries the inflow u along x only, so n.K.grad p = 0 on the walls and the
/// pressure gradient is -u mu K^-1 e_x: the drop over the length is u mu L (K^-1)_xx, with
/// (K^-1)_xx = cos^2 / K1 + sin^2 / K2. The two-point flux with n.K.n alone gives u mu L / K_xx
/// (30 % lower at K2 = K1 / 4 and 30 degrees); the corrected flux must give the former. 1 %:
/// at the outlet one pressure on the whole face meets the tilted isobars (a boundary layer of
/// about a thickness, 4 mm of 200).
#[test]
fn rotated_tensor_in_a_walled_layer_has_the_conormal_pressure_drop() {
    let (k1, ratio, angle, u, mu, length) = (1.0e-10, 0.25, 30f64.to_radians(), 0.01, 0.1, 0.2);
    let mut s = solver(&format!(
        r#"
fabric = {{ length = {length}, height = 0.004, fvf0 = 0.5, initial_saturation = 1.0 }}
permeability = {{ kind = "constant", k = {k1} }}
anisotropy = {{ ratio_2 = {ratio}, angle = 30.0 }}
resin = {{ viscosity = {mu} }}
inlet = {{ side = "left", superficial_velocity = {u} }}
outlet = {{ side = "right", pressure = 1.0e5 }}
mesh = {{ nx = 100, ny = 8 }}
"#
    ));
    let u_at = s.prescribed_interface(0.1);
    s.advance_to(0.1, &u_at).expect("advance");
    let drop = s.state().inlet_pressure - 1.0e5;
    let inverse_xx = angle.cos().powi(2) / k1 + angle.sin().powi(2) / (ratio * k1);
    let exact = u * mu * length * inverse_xx;
    let two_point = u * mu * length / (k1 * (angle.cos().powi(2) + ratio * angle.sin().powi(2)));
    println!("pressure drop {drop:.6e} Pa, conormal analytic {exact:.6e}, two-point n.K.n {two_point:.6e}");
    assert!((drop / exact - 1.0).abs() < 0.01, "drop {drop} vs {exact}");
}
