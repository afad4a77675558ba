//! The flow solver coupled on a turned surface (issue 14): the reference sandwich (DESIGN.md 3:
//! poro-elastic fabric, 2 mm stroke, injection from 0.5 s) on the spring-bed stub of the 20 mm
//! foam, with the Robin condition from the stub's announced compliance and IQN-ILS, through the
//! coupler and real processes, once on the strip facing +y and once on the same strip turned
//! (2D: tilted 30 degrees about z; 3D: z-up, turned 90 degrees about x), the mould's press
//! direction and the stub's bed turned alike. The force the flow sends, the displacement the bed
//! returns (projected on the columns), the Robin spring and the stroke all turn with the part,
//! so the results must agree to round-off, window by window.

mod common;

use std::path::{Path, PathBuf};
use std::time::Duration;

use common::*;

/// The spring bed of the 20 mm foam, E = 10 MPa, nu = 0.3, laterally confined: h / M_oed (m/Pa).
const COMPLIANCE: f64 = 1.4857142857142858e-9;

/// The coupled scene: the flow on `surface` (`width` in 3D), pressing along `press`, the stub's
/// bed on `bed` (its mesh table), to t = 2 s (the stroke and 1.5 s of injection). The surfaces
/// are the uniform 40-cell strips and the beds match them node for node: a conservative force
/// mapped onto a finer, non-matching bed leaves bed vertices without force (measured on the
/// graded polyline against 101 bed vertices: 2.630 mm after the stroke, the lumped model's
/// 2.463 mm).
fn scene(dir: &Path, label: &str, surface: &Path, width: &str, press: [f64; 3], bed: &str, dim: usize) -> PathBuf {
    let text = format!(
        r#"[run]
name = "{label}"
end_time = 2.0

[coupling]
scheme = "serial-implicit"
first = "core"
window = 0.01
max_iterations = 50
convergence = [{{ data = "force", measure = "relative", limit = 1e-4 }}]
acceleration = {{ kind = "iqn-ils", data = ["force"], initial_relaxation = 1.0, max_used_iterations = 50, time_windows_reused = 10 }}
exchange = [
  {{ data = "force", from = "flow", to = "core", mapping = "nearest-projection", constraint = "conservative" }},
  {{ data = "displacement", from = "core", to = "flow", mapping = "nearest-projection", constraint = "consistent" }},
  {{ data = "interface_traction", from = "flow", to = "flow", mapping = "nearest-neighbor", constraint = "consistent" }},
]

[participants.flow]
program = "flow-solver"
fabric = {{ length = 0.2, height = 0.004, fvf0 = 0.25, {width} law = {{ kind = "hypoelastic", e_ref = 1.0e6, fvf_ref = 0.5, nu = 0.0 }} }}
permeability = {{ kind = "exponential", c0 = 1.0e-8, c1 = -9.2103 }}
resin = {{ viscosity = 0.1 }}
air = {{ kind = "passive" }}
mould = {{ stroke = 0.002, stroke_time = 0.5, press_direction = [{}, {}, {}] }}
inlet = {{ side = "left", superficial_velocity = 0.01, start = 0.5 }}
outlet = {{ side = "right", pressure = 1.0e5 }}
mesh = {{ surface = {:?}, ny = 4 }}
interface_compliance = {{ kind = "partner" }}

[participants.core]
program = "stub"
mesh = {bed}
read = [{{ name = "force", components = {dim} }}]
write = [{{ name = "displacement", components = {dim} }}]
model = {{ kind = "spring-bed", compliance = {COMPLIANCE:e} }}
"#,
        press[0],
        press[1],
        press[2],
        surface.display().to_string()
    );
    let path = dir.join(format!("{label}.toml"));
    std::fs::write(&path, text).expect("write scene");
    path
}

/// Runs `scene` into `dir/label`: the run folder.
fn run(scene: &Path, dir: &Path, label: &str) -> PathBuf {
    let out = dir.join(label);
    let (scene, out_dir) = (scene.to_str().expect("a UTF-8 path"), out.to_str().expect("a UTF-8 path"));
    let o = coupler(&["run", scene, "--out", out_dir], Duration::from_secs(600));
    assert_eq!(o.code, Some(0), "{label}: {}", o.stderr);
    assert!(
        column(&out.join("iterations.csv"), "converged").iter().all(|&c| c == 1.0),
        "{label}: a window did not converge"
    );
    out
}

/// Round-off: the turned mesh is gmsh's rotation of the upright one (coordinates a few 1e-16
/// relative off), the coupler's mappings and IQN-ILS see the same numbers in a turned frame.
const ROUND_OFF: f64 = 1e-9;

fn compare(what: &str, upright: &Path, turned: &Path) {
    assert_eq!(
        iterations(upright),
        iterations(turned),
        "{what}: the iterations per window differ (upright {}, turned {})",
        upright.display(),
        turned.display()
    );
    let (a, b) = (summary(upright), summary(turned));
    for key in ["fluid_height_after_compaction_m", "max_fluid_height_m", "max_pressure_pa"] {
        let (x, y) = (a[key].as_f64().expect(key), b[key].as_f64().expect(key));
        let rel = (y / x - 1.0).abs();
        println!("{what}: {key} upright {x:.12e} turned {y:.12e} relative difference {rel:.2e}");
        assert!(rel <= ROUND_OFF, "{what}: {key} {y} turned vs {x} upright ({rel:.2e} > {ROUND_OFF:e})");
    }
    // window by window: the largest interface displacement (a length, frame-independent)
    let (ua, ub) = (
        column(&upright.join("series.csv"), "max_interface_displacement_m"),
        column(&turned.join("series.csv"), "max_interface_displacement_m"),
    );
    let scale = ua.iter().fold(0.0f64, |m, u| m.max(u.abs()));
    assert!(scale > 1e-5, "{what}: the bed barely moved ({scale} m)");
    let worst = ua.iter().zip(&ub).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    println!("{what}: max interface displacement {scale:.6e} m, largest difference per window {worst:.2e} m");
    assert!(worst <= ROUND_OFF * scale, "{what}: interface displacement differs by {worst} m");
}

#[test]
fn strip_on_a_spring_bed_turned_with_its_press_direction_matches_the_upright_strip() {
    let _guard = lock();
    let before = ipc_files();
    let dir = scratch("orientation");
    let down = [0.0, -1.0, 0.0];

    // 2D: the polyline tilted 30 degrees about z, the bed's line with it
    let z = [0.0, 0.0, 1.0];
    let line = |p: [f64; 3]| format!("[{}, {}]", p[0], p[1]);
    let bed = |a: [f64; 3], b: [f64; 3]| {
        format!("{{ kind = \"line\", start = {}, end = {}, vertices = 41 }}", line(a), line(b))
    };
    let (a, b) = ([0.0, 0.02, 0.0], [0.2, 0.02, 0.0]);
    let upright =
        scene(&dir, "2d-upright", &gmsh_flow_mesh(&dir, "strip-line", 1, &[("grading", 1.0)]), "", down, &bed(a, b), 2);
    let tilted = scene(
        &dir,
        "2d-tilted",
        &gmsh_flow_mesh(&dir, "strip-line", 1, &[("grading", 1.0), ("tilt", 30.0)]),
        "",
        rotate(down, z, 30.0),
        &bed(rotate(a, z, 30.0), rotate(b, z, 30.0)),
        2,
    );
    compare("2D tilted 30 degrees", &run(&upright, &dir, "2d-upright"), &run(&tilted, &dir, "2d-tilted"));

    // 3D: the quads turned 90 degrees about x (y -> z, z -> -y), the bed a box face with them
    let x = [1.0, 0.0, 0.0];
    let upright_bed =
        "{ kind = \"box-face\", min = [0.0, 0.0, 0.0], max = [0.2, 0.02, 0.05], face = \"+y\", cells = [40, 2] }";
    let z_up_bed =
        "{ kind = \"box-face\", min = [0.0, -0.05, 0.0], max = [0.2, 0.0, 0.02], face = \"+z\", cells = [40, 2] }";
    let width = "width = 0.05,";
    let upright = scene(
        &dir,
        "3d-upright",
        &gmsh_flow_mesh(&dir, "strip-quads", 2, &[("grading", 1.0)]),
        width,
        down,
        upright_bed,
        3,
    );
    let z_up = scene(
        &dir,
        "3d-z-up",
        &gmsh_flow_mesh(
            &dir,
            "strip-quads",
            2,
            &[("grading", 1.0), ("angle", 90.0), ("ax", 1.0), ("ay", 0.0), ("az", 0.0)],
        ),
        width,
        rotate(down, x, 90.0),
        z_up_bed,
        3,
    );
    compare("3D z-up", &run(&upright, &dir, "3d-upright"), &run(&z_up, &dir, "3d-z-up"));

    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(ipc_files(), before, "iceoryx2 files left behind");
}
