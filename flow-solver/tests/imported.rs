//! The reference strip (DESIGN.md 3, rigid core, flow solver alone) on imported surfaces made
//! by gmsh from the committed .geo files in tests/meshes: the box's own uniform cells imported
//! must give the box's results to round-off (the same cells and faces in another order), and a
//! graded mesh the box cannot make must agree within 0.5 % (issue 13) in height after
//! compaction, max pressure and fill time.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{metric, run, solver};

/// Meshes `tests/meshes/NAME.geo` (gmsh -DIM) into a file of its own, with `grading` set.
fn gmsh(name: &str, dim: usize, grading: f64) -> PathBuf {
    let geo = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/meshes").join(format!("{name}.geo"));
    let out = std::env::temp_dir().join(format!("flow-imported-{}-{name}-{grading}.msh", std::process::id()));
    let status = Command::new("gmsh")
        .arg(format!("-{dim}"))
        .arg(&geo)
        .args(["-setnumber", "grading", &grading.to_string(), "-v", "1", "-o"])
        .arg(&out)
        .status()
        .unwrap_or_else(|e| panic!("gmsh is needed (apt-get install gmsh; .ci/run installs it): {e}"));
    assert!(status.success(), "gmsh failed on {}", geo.display());
    out
}

/// The reference strip's flow section with fabric `law`, in 2D (`width` absent) or 3D.
fn section(law: &str, width: &str, mesh: &str) -> String {
    format!(
        r#"
fabric = {{ length = 0.2, height = 0.004, bottom = 0.02, fvf0 = 0.25, {width} law = {law} }}
permeability = {{ kind = "exponential", c0 = 1.0e-8, c1 = -9.2103 }}
resin = {{ viscosity = 0.1 }}
air = {{ kind = "passive" }}
mould = {{ stroke = 0.002, stroke_time = 0.5 }}
inlet = {{ side = "left", superficial_velocity = 0.01, start = 0.5 }}
outlet = {{ side = "right", pressure = 1.0e5 }}
mesh = {mesh}
"#
    )
}

/// (height after compaction, max pressure, fill time) of a run to the end of the fill.
fn results(section: &str) -> [f64; 3] {
    let mut s = solver(section);
    run(&mut s, 16.0, 0.05, |_| {});
    let m = s.summary();
    assert!(metric(&m, "mass_balance_relative_error").abs() < 1e-10, "{m:?}");
    [metric(&m, "fluid_height_after_compaction_m"), metric(&m, "max_pressure_pa"), metric(&m, "fill_time_s")]
}

fn compare(what: &str, box_run: [f64; 3], imported: [f64; 3], tolerance: f64) {
    compare_some(what, &[0, 1, 2], box_run, imported, tolerance);
}

/// Compares the results `which` (indices into [height after compaction, max pressure, fill time]).
fn compare_some(what: &str, which: &[usize], box_run: [f64; 3], imported: [f64; 3], tolerance: f64) {
    let names = ["height after compaction", "max pressure", "fill time"];
    for &k in which {
        let (name, rel) = (names[k], (imported[k] / box_run[k] - 1.0).abs());
        println!("{what}: {name} box {:.6e} imported {:.6e} relative difference {rel:.2e}", box_run[k], imported[k]);
        assert!(rel <= tolerance, "{what}: {name} {} vs the box's {} ({rel:.2e} > {tolerance:e})", imported[k], box_run[k]);
    }
}

const RIGID: &str = r#"{ kind = "rigid" }"#;
const HYPOELASTIC: &str = r#"{ kind = "hypoelastic", e_ref = 1.0e6, fvf_ref = 0.5, nu = 0.0 }"#;
/// Round-off: the same cells and faces, summed in another order, and gmsh's node coordinates
/// (a few 1e-14 relative off the box's).
const ROUND_OFF: f64 = 1e-9;
/// Issue 13: the reference strip on an imported mesh within 0.5 % of the box.
const IMPORTED: f64 = 5e-3;

#[test]
fn strip_2d_on_an_imported_polyline_matches_the_box() {
    for (name, law) in [("rigid", RIGID), ("hypoelastic", HYPOELASTIC)] {
        let box_run = results(&section(law, "", "{ nx = 40, ny = 4 }"));
        for (grading, tolerance) in [(1.0, ROUND_OFF), (1.02, IMPORTED)] {
            let msh = gmsh("strip-line", 1, grading);
            let imported = results(&section(law, "", &format!("{{ surface = {:?}, ny = 4 }}", msh.display().to_string())));
            std::fs::remove_file(&msh).ok();
            compare(&format!("2D {name}, grading {grading}"), box_run, imported, tolerance);
        }
    }
}

#[test]
fn strip_3d_on_imported_quads_matches_the_box() {
    for (name, law) in [("rigid", RIGID), ("hypoelastic", HYPOELASTIC)] {
        let box_run = results(&section(law, "width = 0.05,", "{ nx = 40, ny = 4, nz = 2 }"));
        for (grading, tolerance) in [(1.0, ROUND_OFF), (0.98, IMPORTED)] {
            let msh = gmsh("strip-quads", 2, grading);
            let imported = results(&section(law, "width = 0.05,", &format!("{{ surface = {:?}, ny = 4 }}", msh.display().to_string())));
            std::fs::remove_file(&msh).ok();
            compare(&format!("3D {name}, grading {grading}"), box_run, imported, tolerance);
        }
    }
}

/// Prisms over triangles: the cells' volumes and the fill's volume balance are exact, so the
/// height after compaction and the fill time must match; the max pressure does not yet. The
/// two-point flux is inconsistent on these non-orthogonal cells (measured: +29 % max pressure
/// on the box's quads split in alternating right triangles), which is what the consistent
/// flux of issue 13's part 2 is for; the test prints it.
#[test]
fn strip_3d_on_imported_triangles_fills_like_the_box() {
    for (name, law) in [("rigid", RIGID), ("hypoelastic", HYPOELASTIC)] {
        let box_run = results(&section(law, "width = 0.05,", "{ nx = 40, ny = 4, nz = 2 }"));
        for grading in [1.0, 0.98] {
            let msh = gmsh("strip-triangles", 2, grading);
            let imported = results(&section(law, "width = 0.05,", &format!("{{ surface = {:?}, ny = 4 }}", msh.display().to_string())));
            std::fs::remove_file(&msh).ok();
            let what = format!("3D prisms {name}, grading {grading}");
            println!("{what}: max pressure box {:.6e} imported {:.6e} (two-point flux on triangles)", box_run[1], imported[1]);
            compare_some(&what, &[0, 2], box_run, imported, IMPORTED);
        }
    }
}
