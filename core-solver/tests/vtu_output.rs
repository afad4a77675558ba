//! The VTU output: binary, LZ4-compressed XML that reads back to the same numbers, and a write
//! that fails (a full disk) names the file and leaves no temporary file.

mod common;

use std::path::Path;

use common::{scratch, solver};
use core_solver::post::nodal_tensors;
use core_solver::vtu::{vtu_model, VtkSeries};
use vtu_output::vtkio::model::{Attribute, DataSet, IOBuffer, Piece};

fn demonstrator() -> core_solver::CoreSolver {
    let mesh = Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/sandwich-3d/core.msh");
    solver(&format!(
        "material = {{ kind = \"linear\", e = 1.0e7, nu = 0.3 }}\nmesh = {{ file = \"{}\" }}\n\
         supports = {{ bottom = {{ normal = [0, 0, 1] }}, symmetry-x = \"symmetry\", symmetry-y = \"symmetry\" }}\n\
         interface = \"interface\"",
        mesh.display()
    ))
}

/// Written through vtkio and read back by vtkio's own XML reader: the points and the
/// displacement are the same bits (binary, no decimal rounding), the arrays are declared
/// LZ4-compressed, and the file is smaller than the same arrays base64-encoded uncompressed
/// (raw bytes x 4/3) and than the ASCII the hand-written writer made before (`{:e}` numbers).
#[test]
fn vtu_is_compressed_binary_and_reads_back_exactly() {
    let mut s = demonstrator();
    let forces = s.pressure_forces(|x| 1.0e5 * (1.0 + 10.0 * x[0]));
    let u = s.solve(&forces).expect("solves");
    let tensors = nodal_tensors(&s.model, &u);
    let dir = scratch("vtu");
    let mut series = VtkSeries::new(&dir, "core");
    let path = series.write(0.5, vtu_model(&s.model.mesh, &u, &tensors)).expect("written");
    let text = std::fs::read(&path).expect("read");
    let head = String::from_utf8_lossy(&text[..text.len().min(400)]).into_owned();
    assert!(head.contains("vtkLZ4DataCompressor") && head.contains("UnstructuredGrid"), "{head}");
    let nodes = s.model.mesh.node_count();
    let elements = s.model.mesh.element_count();
    // 3 coordinates, 3 displacements, 18 tensor entries per node; connectivity, offsets (8 bytes
    // each) and types (1 byte) per element.
    let raw = nodes * 24 * 8 + elements * (s.model.mesh.kind.node_count() * 8 + 8 + 1);
    let base64 = raw * 4 / 3;
    let numbers: Vec<f64> = s
        .model
        .mesh
        .coords
        .iter()
        .flatten()
        .copied()
        .chain(u.iter().copied())
        .chain(tensors.strain.iter().chain(&tensors.stress).flatten().copied())
        .collect();
    let ascii: usize = numbers.iter().map(|v| format!("{v:e} ").len()).sum::<usize>()
        + 3 * numbers.len() / 2 // the 6 -> 9 tensor entries
        + s.model.mesh.connectivity.iter().map(|n| n.to_string().len() + 1).sum::<usize>();
    eprintln!(
        "{nodes} nodes: {} bytes on disk; uncompressed base64 {base64} bytes ({:.0} %); ASCII about {ascii} bytes ({:.0} %)",
        text.len(),
        100.0 * text.len() as f64 / base64 as f64,
        100.0 * text.len() as f64 / ascii as f64
    );
    assert!(text.len() < base64 && text.len() < ascii, "compressed file {} bytes", text.len());
    let back = vtu_output::vtkio::Vtk::import(&path).expect("vtkio reads its file");
    let DataSet::UnstructuredGrid { pieces, .. } = back.data else { panic!("not an unstructured grid") };
    let Some(Piece::Inline(piece)) = pieces.into_iter().next() else { panic!("no inline piece") };
    let points: Vec<f64> = piece.points.cast_into().expect("f64 points");
    assert_eq!(points, s.model.mesh.coords.iter().flatten().copied().collect::<Vec<f64>>());
    assert_eq!(piece.cells.types.len(), s.model.mesh.element_count());
    let displacement = piece
        .data
        .point
        .iter()
        .find_map(|a| match a {
            Attribute::DataArray(d) if d.name == "displacement" => Some(d.data.clone()),
            _ => None,
        })
        .expect("displacement array");
    let IOBuffer::F64(read) = displacement else { panic!("displacement is not Float64") };
    assert_eq!(read, u);
    let pvd = std::fs::read_to_string(dir.join("core.pvd")).expect("pvd");
    assert!(pvd.contains("file=\"core_0000.vtu\"") && pvd.contains("timestep=\"5e-1\""), "{pvd}");
}

/// A full disk, made certain: the temporary file is a link to /dev/full, where every write
/// fails with "No space left on device". The error names the .vtu, the temporary file is gone,
/// and the series lists nothing that was not written.
#[test]
fn full_disk_names_the_file_and_removes_the_temporary() {
    let s = demonstrator();
    let u = vec![0.0; 3 * s.model.mesh.node_count()];
    let tensors = nodal_tensors(&s.model, &u);
    let dir = scratch("vtu-full");
    let tmp = dir.join("core_0000.vtu.tmp");
    std::os::unix::fs::symlink("/dev/full", &tmp).expect("link");
    let mut series = VtkSeries::new(&dir, "core");
    let err = series.write(0.0, vtu_model(&s.model.mesh, &u, &tensors)).expect_err("no space").to_string();
    eprintln!("{err}");
    assert!(err.contains("core_0000.vtu") && err.contains("No space left on device"), "{err}");
    assert!(std::fs::symlink_metadata(&tmp).is_err(), "temporary file left behind");
    assert!(!dir.join("core_0000.vtu").exists() && !dir.join("core.pvd").exists());
    assert!(series.entries().is_empty());
    let _ = std::fs::remove_dir_all(&dir);
}
