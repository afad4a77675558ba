//! The flow solver on surfaces of any orientation (issue 14): the reference strip (DESIGN.md 3)
//! imported facing +y, and the same mesh turned as a whole (gmsh's Rotate on the committed
//! .geo files in tests/meshes) with the mould's press direction turned alike, must give the
//! same results to round-off: the columns run along the turned normals, each column's stroke
//! is the stroke's component along it, a uniform interface motion moves along the columns and
//! the Robin spring gives way along them. Rigid fabric, and the poro-elastic fabric with a
//! compliant interface moving under it.

mod common;

use std::path::Path;

use common::{gmsh, metric, rotate, run, solver};

const RIGID: &str = r#"{ kind = "rigid" }"#;
const HYPOELASTIC: &str = r#"{ kind = "hypoelastic", e_ref = 1.0e6, fvf_ref = 0.5, nu = 0.0 }"#;

/// The reference strip's flow section on `surface`, the mould closing along `press`. The
/// poro-elastic fabric also sits on a Robin spring of the foam's compliance (h / M_oed of the
/// reference's 20 mm foam) whose rest position sinks 0.1 mm along the columns during the stroke.
fn section(law: &str, width: &str, surface: &Path, press: [f64; 3]) -> String {
    let compliant = if law == RIGID {
        ""
    } else {
        "interface = { kind = \"uniform\", displacement = [[0.0, 0.0], [0.5, -1.0e-4]] }\n\
         interface_compliance = { kind = \"uniform\", value = 1.4857e-9 }\n"
    };
    format!(
        r#"
fabric = {{ length = 0.2, height = 0.004, fvf0 = 0.25, {width} law = {law} }}
permeability = {{ kind = "exponential", c0 = 1.0e-8, c1 = -9.2103 }}
resin = {{ viscosity = 0.1 }}
air = {{ kind = "passive" }}
mould = {{ stroke = 0.002, stroke_time = 0.5, press_direction = [{}, {}, {}] }}
inlet = {{ side = "left", superficial_velocity = 0.01, start = 0.5 }}
outlet = {{ side = "right", pressure = 1.0e5 }}
mesh = {{ surface = {:?}, ny = 4 }}
{compliant}"#,
        press[0],
        press[1],
        press[2],
        surface.display().to_string()
    )
}

const NAMES: [&str; 5] = [
    "fluid_height_after_compaction_m",
    "max_fluid_height_m",
    "max_pressure_pa",
    "fill_time_s",
    "max_interface_displacement_m",
];

/// The summary's results of a run to 16 s (the rigid strip fills at 10.5 s, on the spring at
/// about 13.5 s), and the largest
/// interface displacement over the windows.
fn results(section: &str) -> Vec<f64> {
    let mut s = solver(section);
    let mut max_u = 0.0f64;
    run(&mut s, 16.0, 0.05, |s| max_u = max_u.max(metric(&s.window_metrics(), NAMES[4])));
    let m = s.summary();
    assert!(metric(&m, "mass_balance_relative_error").abs() < 1e-10, "{m:?}");
    NAMES[..4].iter().map(|n| metric(&m, n)).chain([max_u]).collect()
}

/// Round-off: the turned mesh's coordinates are gmsh's rotation of the original's (a few
/// 1e-16 relative), summed in the same order; measured differences are printed.
const ROUND_OFF: f64 = 1e-9;

fn compare(what: &str, upright: &[f64], turned: &[f64]) {
    for (k, name) in NAMES.iter().enumerate() {
        let (a, b) = (upright[k], turned[k]);
        // the rigid fabric's interface does not move: both are 0
        let rel = if a == 0.0 && b == 0.0 { 0.0 } else { (b / a - 1.0).abs() };
        println!("{what}: {name} upright {a:.9e} turned {b:.9e} relative difference {rel:.2e}");
        assert!(rel <= ROUND_OFF, "{what}: {name} {b} turned vs {a} upright ({rel:.2e} > {ROUND_OFF:e})");
    }
}

#[test]
fn strip_2d_tilted_30_degrees_matches_the_upright_strip() {
    let upright = gmsh("strip-line", 1, &[], "");
    let tilted = gmsh("strip-line", 1, &[("tilt", 30.0)], "");
    let down = [0.0, -1.0, 0.0];
    for (name, law) in [("rigid", RIGID), ("hypoelastic", HYPOELASTIC)] {
        let a = results(&section(law, "", &upright, down));
        let b = results(&section(law, "", &tilted, rotate(down, [0.0, 0.0, 1.0], 30.0)));
        compare(&format!("2D {name}, 30 degrees"), &a, &b);
    }
    std::fs::remove_file(&upright).ok();
    std::fs::remove_file(&tilted).ok();
}

/// z-up (turned 90 degrees about x: +y goes to +z) and tilted 30 degrees about an oblique axis.
#[test]
fn strip_3d_turned_z_up_and_tilted_matches_the_upright_strip() {
    let upright = gmsh("strip-quads", 2, &[], "");
    let down = [0.0, -1.0, 0.0];
    let oblique = [1.0 / 2f64.sqrt(), 0.0, 1.0 / 2f64.sqrt()];
    for (name, law) in [("rigid", RIGID), ("hypoelastic", HYPOELASTIC)] {
        let a = results(&section(law, "width = 0.05,", &upright, down));
        for (label, axis, angle) in [("z-up", [1.0, 0.0, 0.0], 90.0), ("tilted", oblique, 30.0)] {
            let turned =
                gmsh("strip-quads", 2, &[("angle", angle), ("ax", axis[0]), ("ay", axis[1]), ("az", axis[2])], "");
            let b = results(&section(law, "width = 0.05,", &turned, rotate(down, axis, angle)));
            std::fs::remove_file(&turned).ok();
            compare(&format!("3D {name}, {label}"), &a, &b);
        }
    }
    std::fs::remove_file(&upright).ok();
}
