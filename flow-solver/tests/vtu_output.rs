//! The flow solver's VTU snapshots (issue 14): binary, LZ4-compressed VTU written through the
//! shared vtkio series, read back by vtkio's own XML reader and compared with the solver's
//! state for the 2D box (quads, columns and the plane-strain solid), the 3D box (hexahedra)
//! and a layered imported surface (hexahedra over the 3D demonstrator's quads).

mod common;

use std::path::{Path, PathBuf};

use common::{run, solver};
use flow_solver::vtk::{write_snapshot, VtkSeries};
use flow_solver::FlowSolver;
use vtu_output::vtkio::model::{Attribute, CellType, DataSet, IOBuffer, Piece, UnstructuredGridPiece, VertexNumbers};

/// The reference strip (DESIGN.md 3) with a 30-degree fibre angle, `law` and `mesh`.
fn strip(law: &str, mesh: &str) -> String {
    format!(
        r#"
fabric = {{ length = 0.2, height = 0.004, bottom = 0.02, fvf0 = 0.25, width = 0.05, law = {law} }}
permeability = {{ kind = "exponential", c0 = 1.0e-8, c1 = -9.2103 }}
anisotropy = {{ ratio_2 = 0.5, angle = 30.0 }}
resin = {{ viscosity = 0.1 }}
air = {{ kind = "passive" }}
mould = {{ stroke = 0.002, stroke_time = 0.5 }}
inlet = {{ side = "left", superficial_velocity = 0.01, start = 0.5 }}
outlet = {{ side = "right", pressure = 1.0e5 }}
mesh = {mesh}
"#
    )
}

const HYPOELASTIC: &str = r#"{ kind = "hypoelastic", e_ref = 1.0e6, fvf_ref = 0.5, nu = 0.0 }"#;
const PLANE_STRAIN: &str =
    r#"{ kind = "hypoelastic", e_ref = 1.0e6, fvf_ref = 0.5, nu = 0.0 }, solid = { kind = "plane-strain" }"#;

fn scratch(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("flow-vtu-{name}-{}", std::process::id()))
}

/// Runs `s` through the stroke and 1 s of filling, so that pressure, saturation, FVF, fill
/// time and velocity vary over the cells.
fn filling(mut s: FlowSolver) -> FlowSolver {
    run(&mut s, 1.5, 0.05, |_| {});
    s
}

fn piece_of(path: &Path) -> UnstructuredGridPiece {
    let back = vtu_output::vtkio::Vtk::import(path).unwrap_or_else(|e| panic!("vtkio reads {}: {e}", path.display()));
    let DataSet::UnstructuredGrid { pieces, .. } = back.data else { panic!("not an unstructured grid") };
    let Some(Piece::Inline(piece)) = pieces.into_iter().next() else { panic!("no inline piece") };
    *piece
}

fn cell_field(piece: &UnstructuredGridPiece, name: &str) -> Vec<f64> {
    let data = piece
        .data
        .cell
        .iter()
        .find_map(|a| match a {
            Attribute::DataArray(d) if d.name == name => Some(d.data.clone()),
            _ => None,
        })
        .unwrap_or_else(|| panic!("no cell array {name}"));
    let IOBuffer::F64(values) = data else { panic!("{name} is not Float64") };
    values
}

/// Writes a snapshot of `s`, reads it back and compares every array with the solver's state.
/// Binary Float64 carries the bits, so the values must be equal, not close. Returns the VTK
/// cell types and the file's size.
fn round_trip(name: &str, s: &FlowSolver) -> (Vec<CellType>, u64) {
    let dir = scratch(name);
    let mut series = VtkSeries::new(&dir, "flow");
    let path = write_snapshot(&mut series, s).expect("written");
    let bytes = std::fs::read(&path).expect("read");
    let head = String::from_utf8_lossy(&bytes[..bytes.len().min(400)]).into_owned();
    assert!(head.contains("vtkLZ4DataCompressor") && head.contains("UnstructuredGrid"), "{head}");
    let piece = piece_of(&path);
    let st = s.state();
    let points: Vec<f64> = piece.points.cast_into().expect("f64 points");
    assert_eq!(points, st.geometry.nodes.iter().flatten().copied().collect::<Vec<f64>>(), "{name}: points");
    let topo = s.topology();
    let cells = topo.cell_count();
    assert_eq!(piece.cells.types.len(), cells, "{name}: cells");
    let VertexNumbers::XML { connectivity, offsets } = &piece.cells.cell_verts else { panic!("not XML cells") };
    // every cell's nodes, as a set (wedges are reordered for VTK)
    for c in 0..cells {
        let start = if c == 0 { 0 } else { offsets[c - 1] as usize };
        let mut written: Vec<usize> = connectivity[start..offsets[c] as usize].iter().map(|&n| n as usize).collect();
        let mut ours = topo.cell_nodes(c);
        written.sort_unstable();
        ours.sort_unstable();
        assert_eq!(written, ours, "{name}: cell {c}");
    }
    let fvf = s.fvf();
    let porosity: Vec<f64> = fvf.iter().map(|f| 1.0 - f).collect();
    let flat = |v: &[[f64; 3]]| v.iter().flatten().copied().collect::<Vec<f64>>();
    for (field, expected) in [
        ("pressure", st.pressure.clone()),
        ("saturation", s.saturation()),
        ("fvf", fvf),
        ("porosity", porosity),
        ("permeability", st.permeability.clone()),
        ("fill_time", st.fill_time.clone()),
        ("trapped", s.trapped()),
        ("velocity", flat(&st.velocity)),
        ("principal_direction", flat(&s.principal_direction())),
    ] {
        assert_eq!(cell_field(&piece, field), expected, "{name}: {field}");
    }
    let pvd = std::fs::read_to_string(series.collection_path()).expect("pvd");
    assert!(pvd.contains("file=\"flow_0000.vtu\""), "{pvd}");
    let size = bytes.len() as u64;
    std::fs::remove_dir_all(&dir).ok();
    (piece.cells.types, size)
}

/// The fields vary (a test of equal constants would not see a field written for another).
fn assert_filling(name: &str, s: &FlowSolver) {
    let sat = s.saturation();
    assert!(sat.contains(&1.0) && sat.iter().any(|&v| v < 1.0), "{name}: a front in the part");
    assert!(s.state().fill_time.iter().any(|&t| t > 0.5), "{name}: cells filled");
}

#[test]
fn the_2d_box_reads_back_exactly_with_columns_and_with_the_plane_strain_solid() {
    for (name, law) in [("box-columns", HYPOELASTIC), ("box-plane-strain", PLANE_STRAIN)] {
        let s = filling(solver(&strip(law, "{ nx = 40, ny = 4 }").replace("width = 0.05, ", "")));
        assert_filling(name, &s);
        let (types, size) = round_trip(name, &s);
        assert!(types.iter().all(|t| *t == CellType::Quad), "{name}: quads");
        // on the box axis 1 is (cos a, sin a, 0) with a the cell's fibre angle
        // (docs/scene-reference.md): the scene's 30 degrees for the columns; the plane-strain
        // solid turns its fibres with the fabric's rotation
        for (d, a) in s.principal_direction().iter().zip(&s.state().orientation) {
            let (sin, cos) = a.sin_cos();
            assert!((d[0] - cos).abs() < 1e-15 && (d[1] - sin).abs() < 1e-15 && d[2] == 0.0, "{name}: {d:?} at {a}");
        }
        let turned = s.state().orientation.iter().map(|a| (a - 30f64.to_radians()).abs()).fold(0.0, f64::max);
        eprintln!("{name}: fibre angle off 30 degrees by up to {turned:.3e} rad");
        if law == HYPOELASTIC {
            assert_eq!(turned, 0.0, "{name}: the columns do not turn the fibres");
        }
        eprintln!("{name}: {} cells, {size} bytes", s.topology().cell_count());
    }
}

#[test]
fn the_3d_box_and_a_layered_surface_read_back_exactly_as_hexahedra() {
    let s = filling(solver(&strip(HYPOELASTIC, "{ nx = 20, ny = 2, nz = 3 }")));
    assert_filling("box-3d", &s);
    let (types, _) = round_trip("box-3d", &s);
    assert!(types.iter().all(|t| *t == CellType::Hexahedron));
    let surface = Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/sandwich-3d/demonstrator-preform.msh");
    let section = format!(
        r#"
fabric = {{ length = 0.15, height = 0.004, fvf0 = 0.25, law = {HYPOELASTIC} }}
permeability = {{ kind = "exponential", c0 = 1.0e-8, c1 = -9.2103 }}
resin = {{ viscosity = 0.1 }}
air = {{ kind = "passive" }}
mould = {{ stroke = 0.002, stroke_time = 0.5, press_direction = [0.0, 0.0, -1.0] }}
gates = [{{ group = "gate", flow_rate = 2.0e-6, open = 0.5 }}]
vents = [{{ group = "vent", pressure = 1.0e5 }}]
mesh = {{ surface = {:?}, ny = 2 }}
"#,
        surface.display().to_string()
    );
    let s = filling(solver(&section));
    let (types, _) = round_trip("demonstrator", &s);
    assert!(types.iter().all(|t| *t == CellType::Hexahedron));
    // axis 1 lies in each cell's surface tangent plane: a unit vector
    for d in s.principal_direction() {
        assert!(((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() - 1.0).abs() < 1e-12, "{d:?}");
    }
}

/// A full disk: the temporary file is a link to /dev/full. The error names the .vtu, the
/// temporary file is gone, and the series lists nothing that was not written.
#[test]
fn a_full_disk_names_the_file_and_leaves_no_temporary() {
    let s = solver(&strip(HYPOELASTIC, "{ nx = 10, ny = 2 }").replace("width = 0.05, ", ""));
    let dir = scratch("full");
    std::fs::create_dir_all(&dir).expect("dir");
    let tmp = vtu_output::temporary_path(&dir.join("flow_0000.vtu"));
    std::os::unix::fs::symlink("/dev/full", &tmp).expect("link");
    let mut series = VtkSeries::new(&dir, "flow");
    let err = write_snapshot(&mut series, &s).expect_err("no space").to_string();
    assert!(err.contains("flow_0000.vtu") && err.contains("No space left on device"), "{err}");
    assert!(std::fs::symlink_metadata(&tmp).is_err(), "temporary file left behind");
    assert!(!dir.join("flow_0000.vtu").exists() && !dir.join("flow.pvd").exists());
    assert!(series.is_empty());
    std::fs::remove_dir_all(&dir).ok();
}
