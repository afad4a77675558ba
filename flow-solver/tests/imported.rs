//! The reference strip (DESIGN.md 3, rigid core, flow solver alone) on imported surfaces made
//! by gmsh from the committed .geo files in tests/meshes: the box's own uniform cells imported
//! must give the box's results to round-off (the same cells and faces in another order), and a
//! graded mesh the box cannot make must agree within 0.5 % (issue 13) in height after
//! compaction, max pressure and fill time.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{metric, run, solver};
use vtu_output::vtkio::model::{CellType, DataSet, Piece, VertexNumbers};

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
    results_until(section, 16.0)
}

fn results_until(section: &str, t_end: f64) -> [f64; 3] {
    let mut s = solver(section);
    run(&mut s, t_end, 0.05, |_| {});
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
        assert!(
            rel <= tolerance,
            "{what}: {name} {} vs the box's {} ({rel:.2e} > {tolerance:e})",
            imported[k],
            box_run[k]
        );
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
            let imported =
                results(&section(law, "", &format!("{{ surface = {:?}, ny = 4 }}", msh.display().to_string())));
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
            let imported = results(&section(
                law,
                "width = 0.05,",
                &format!("{{ surface = {:?}, ny = 4 }}", msh.display().to_string()),
            ));
            std::fs::remove_file(&msh).ok();
            compare(&format!("3D {name}, grading {grading}"), box_run, imported, tolerance);
        }
    }
}

/// Prisms over triangles (the box's quads split in alternating right triangles, uniform and
/// graded): within 0.5 % of the box (issue 13) in all three. The cells' volumes and the fill's
/// volume balance are exact, so the height after compaction and the fill time match; the max
/// pressure needs the consistent flux (`cross_flux.rs`): the two-point flux alone was +29 %
/// (measured before it).
#[test]
fn strip_3d_on_imported_triangles_matches_the_box() {
    for (name, law) in [("rigid", RIGID), ("hypoelastic", HYPOELASTIC)] {
        let box_run = results(&section(law, "width = 0.05,", "{ nx = 40, ny = 4, nz = 2 }"));
        for grading in [1.0, 0.98] {
            let msh = gmsh("strip-triangles", 2, grading);
            let imported = results(&section(
                law,
                "width = 0.05,",
                &format!("{{ surface = {:?}, ny = 4 }}", msh.display().to_string()),
            ));
            std::fs::remove_file(&msh).ok();
            compare(&format!("3D prisms {name}, grading {grading}"), box_run, imported, IMPORTED);
        }
    }
}

/// The strip rolled to a half cylinder (DESIGN.md 7: a developable surface has the flat
/// strip's answer). Base radius R = 0.1 m, the preform 4 mm thick outside it, rigid, no stroke
/// (a radial stroke would compact a curved preform more than a flat one: its fibre volume
/// fraction would differ by h/(2R) ~ 1 %), the gate along the straight edge x = -R. The flat
/// strip has the mid-surface's length pi (R + h/2): the same pore volume, so the same fill time;
/// the gate pressure of a shell, ln(1 + h/R) against h/(R + h/2), differs by 5e-5 relative.
/// Tolerance 1 % (issue 13); the polygon of 60 segments adds 1e-4.
#[test]
fn half_cylinder_fills_like_the_flat_strip() {
    let (r, h): (f64, f64) = (0.1, 0.004);
    let flow = |mesh: &str, width: &str, length: f64| {
        format!(
            r#"
fabric = {{ length = {length}, height = {h}, fvf0 = 0.5, {width} law = {{ kind = "rigid" }} }}
permeability = {{ kind = "constant", k = 1.0e-10 }}
resin = {{ viscosity = 0.1 }}
air = {{ kind = "passive" }}
inlet = {{ side = "left", superficial_velocity = 0.01 }}
outlet = {{ side = "right", pressure = 1.0e5 }}
mesh = {mesh}
"#
        )
    };
    let length = std::f64::consts::PI * (r + h / 2.0);
    // fill time porosity pi (R + h/2) / u = 16.0 s
    let flat = results_until(&flow("{ nx = 60, ny = 4, nz = 2 }", "width = 0.05,", length), 18.0);
    let msh = gmsh("half-cylinder", 2, 1.0);
    let curved_setup =
        flow(&format!("{{ surface = {:?}, ny = 4 }}", msh.display().to_string()), "width = 0.05,", length);
    let s = solver(&curved_setup);
    // the layers grow outwards: the pore volume of the polygonal shell between R and R + h, but
    // for the end columns, which lean by half a segment's angle (their averaged normal is their
    // one segment's): measured 3.2e-4 less; inwards it would be 4 % less
    let n = 60.0;
    let shell = 0.5 * n * (std::f64::consts::PI / n).sin() * ((r + h).powi(2) - r * r) * 0.05;
    assert!((s.pore_volume() / (0.5 * shell) - 1.0).abs() < 1e-3, "pore volume {} vs {}", s.pore_volume(), 0.5 * shell);
    let curved = results_until(&curved_setup, 18.0);
    std::fs::remove_file(&msh).ok();
    compare("half cylinder", flat, curved, 1e-2);
}

fn error_of(section: &str) -> String {
    match flow_solver::Setup::from_section_str(section) {
        Ok(_) => panic!("accepted:\n{section}"),
        Err(e) => e.to_string(),
    }
}

fn assert_mentions(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "'{msg}' does not mention '{p}'");
    }
}

/// Two quads on the plane y = 0 (Gmsh tags 7 and 8); `second` gives the second one's nodes.
fn two_quads(second: &str) -> String {
    format!(
        "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Entities\n0 0 1 0\n1 0 0 0 0.2 0 0.1 0 0\n$EndEntities\n\
         $Nodes\n1 6 1 6\n2 1 0 6\n1\n2\n3\n4\n5\n6\n0 0 0\n0 0 0.1\n0.1 0 0.1\n0.1 0 0\n0.2 0 0.1\n0.2 0 0\n$EndNodes\n\
         $Elements\n1 2 7 8\n2 1 3 2\n7 1 2 3 4\n8 {second}\n$EndElements\n"
    )
}

#[test]
fn bad_surfaces_are_named_with_the_file_and_the_key() {
    let dir = std::env::temp_dir().join(format!("flow-imported-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("valid test input");
    let scene = |file: &Path, height: &str| {
        section(RIGID, "width = 0.05,", &format!("{{ surface = {:?}, ny = 2 }}", file.display().to_string()))
            .replace("height = 0.004", height)
    };
    // the inlet's side group is missing: the message lists the groups the mesh has
    let good = gmsh("strip-quads", 2, 1.0);
    let renamed = dir.join("renamed.msh");
    std::fs::write(&renamed, std::fs::read_to_string(&good).expect("valid test input").replace("\"left\"", "\"gate\""))
        .expect("valid test input");
    let msg = error_of(&scene(&renamed, "height = 0.004"));
    assert_mentions(&msg, &["participants.flow.inlet.side", "left", "physical group", "\"gate\""]);
    // zero thickness
    let msg = error_of(&scene(&good, "height = 0.0"));
    assert_mentions(&msg, &["participants.flow.fabric.height"]);
    std::fs::remove_file(&good).ok();
    // the second quad runs the shared edge the same way as the first: inverted, by its tag
    let inverted = dir.join("inverted.msh");
    std::fs::write(&inverted, two_quads("3 4 6 5")).expect("valid test input");
    let msg = error_of(&scene(&inverted, "height = 0.004"));
    assert_mentions(
        &msg,
        &["participants.flow.mesh.surface", "inverted.msh", "elements 7 and 8", "not consistently oriented"],
    );
    // a quad collapsed onto a line
    let degenerate = dir.join("degenerate.msh");
    std::fs::write(&degenerate, two_quads("4 6 6 4")).expect("valid test input");
    let msg = error_of(&scene(&degenerate, "height = 0.004"));
    assert_mentions(&msg, &["participants.flow.mesh.surface", "degenerate.msh", "Gmsh tag 8"]);
    // no such file
    let msg = error_of(&scene(&dir.join("missing.msh"), "height = 0.004"));
    assert_mentions(&msg, &["participants.flow.mesh.surface", "missing.msh", "cannot read"]);
    std::fs::remove_dir_all(&dir).ok();
}

/// The VTU of a prism mesh: every cell a VTK wedge (type 13) in VTK's node order, whose first
/// triangle (0, 1, 2) by the right-hand rule faces away from the second (vtkWedge's
/// documentation), with positive volume when read that way.
#[test]
fn prisms_are_written_as_vtk_wedges() {
    let msh = gmsh("strip-triangles", 2, 1.0);
    let s =
        solver(&section(RIGID, "width = 0.05,", &format!("{{ surface = {:?}, ny = 2 }}", msh.display().to_string())));
    std::fs::remove_file(&msh).ok();
    let dir = std::env::temp_dir().join(format!("flow-imported-vtu-{}", std::process::id()));
    let mut series = flow_solver::vtk::VtkSeries::new(&dir, "flow");
    let path = flow_solver::vtk::write_snapshot(&mut series, &s).expect("VTU written");
    let back = vtu_output::vtkio::Vtk::import(&path).expect("vtkio reads the VTU");
    std::fs::remove_dir_all(&dir).ok();
    let DataSet::UnstructuredGrid { pieces, .. } = back.data else { panic!("not an unstructured grid") };
    let Some(Piece::Inline(piece)) = pieces.into_iter().next() else { panic!("no inline piece") };
    let points: Vec<f64> = piece.points.cast_into().expect("f64 points");
    let VertexNumbers::XML { connectivity, .. } = &piece.cells.cell_verts else { panic!("not XML cells") };
    let cells = s.topology().cell_count();
    assert_eq!(piece.cells.types.len(), cells);
    assert!(piece.cells.types.iter().all(|&t| t == CellType::Wedge), "every cell a wedge");
    let p = |k: u64| {
        let k = k as usize;
        [points[3 * k], points[3 * k + 1], points[3 * k + 2]]
    };
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    for w in connectivity.chunks(6) {
        let (a, b, c) = (p(w[0]), p(w[1]), p(w[2]));
        let (u, v) = (sub(b, a), sub(c, a));
        let n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
        let up = sub(p(w[3]), a);
        assert!(n[0] * up[0] + n[1] * up[1] + n[2] * up[2] < 0.0, "wedge {w:?}: its first triangle faces its second");
    }
}
