//! ParaView output: one `.vtu` (unstructured grid, ASCII) per output time and a `.pvd` collection.
//! Files are written under a temporary name and renamed, so a reader never sees half a file.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::mesh::Mesh;
use crate::post::NodalTensors;
use crate::shape::ElementKind;

/// VTK cell type: quadratic quad (23) or quadratic hexahedron (25); node orders match ours.
fn vtk_cell_type(kind: ElementKind) -> u8 {
    match kind {
        ElementKind::Quad8 => 23,
        ElementKind::Hex20 => 25,
        ElementKind::Tet10 => 24,
    }
}

/// Writes `text` to `path` through a temporary file in the same folder.
pub fn write_atomic(path: &Path, text: &str) -> std::io::Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text)?;
    std::fs::rename(&tmp, path)
}

fn tensor9(t: &[f64; 6]) -> [f64; 9] {
    [t[0], t[3], t[5], t[3], t[1], t[4], t[5], t[4], t[2]]
}

/// The VTU document: mesh, point data "displacement" (3 components), "strain" and "stress"
/// (full 3x3 tensors, Pa).
pub fn vtu_text(mesh: &Mesh, u: &[f64], tensors: &NodalTensors) -> String {
    let dim = mesh.dim();
    let mut s = String::new();
    let (np, ne) = (mesh.node_count(), mesh.element_count());
    let _ = writeln!(s, "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\">");
    let _ = writeln!(s, "<UnstructuredGrid><Piece NumberOfPoints=\"{np}\" NumberOfCells=\"{ne}\">");
    let _ = writeln!(s, "<Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">");
    for c in &mesh.coords {
        let _ = writeln!(s, "{:e} {:e} {:e}", c[0], c[1], c[2]);
    }
    let _ = writeln!(s, "</DataArray></Points>\n<Cells>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">");
    for e in 0..ne {
        let line: Vec<String> = mesh.element(e).iter().map(|n| n.to_string()).collect();
        let _ = writeln!(s, "{}", line.join(" "));
    }
    let _ = writeln!(s, "</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">");
    let npe = mesh.kind.node_count();
    for e in 0..ne {
        let _ = write!(s, "{} ", (e + 1) * npe);
    }
    let _ = writeln!(s, "\n</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">");
    for _ in 0..ne {
        let _ = write!(s, "{} ", vtk_cell_type(mesh.kind));
    }
    let _ = writeln!(s, "\n</DataArray>\n</Cells>\n<PointData Vectors=\"displacement\">");
    let _ = writeln!(s, "<DataArray type=\"Float64\" Name=\"displacement\" NumberOfComponents=\"3\" format=\"ascii\">");
    for n in 0..np {
        let mut v = [0.0; 3];
        v[..dim].copy_from_slice(&u[dim * n..dim * n + dim]);
        let _ = writeln!(s, "{:e} {:e} {:e}", v[0], v[1], v[2]);
    }
    let _ = writeln!(s, "</DataArray>");
    for (name, data) in [("strain", &tensors.strain), ("stress", &tensors.stress)] {
        let _ = writeln!(s, "<DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"9\" format=\"ascii\">");
        for t in data.iter() {
            let line: Vec<String> = tensor9(t).iter().map(|v| format!("{v:e}")).collect();
            let _ = writeln!(s, "{}", line.join(" "));
        }
        let _ = writeln!(s, "</DataArray>");
    }
    let _ = writeln!(s, "</PointData>\n</Piece></UnstructuredGrid>\n</VTKFile>");
    s
}

/// A series of VTU files in `folder` named `<stem>_NNNN.vtu`, listed in `<stem>.pvd`.
#[derive(Debug, Clone)]
pub struct VtkSeries {
    folder: PathBuf,
    stem: String,
    entries: Vec<(f64, String)>,
}

impl VtkSeries {
    pub fn new(folder: &Path, stem: &str) -> Self {
        VtkSeries { folder: folder.to_path_buf(), stem: stem.to_string(), entries: Vec::new() }
    }

    /// (time, file) of every step written so far, for a restart.
    pub fn entries(&self) -> &[(f64, String)] {
        &self.entries
    }

    /// Goes on after the steps `entries` of an earlier part of the run (restart).
    pub fn resume_after(&mut self, entries: Vec<(f64, String)>) {
        self.entries = entries;
    }

    /// Writes one time step and rewrites the collection.
    pub fn write(&mut self, time: f64, mesh: &Mesh, u: &[f64], tensors: &NodalTensors) -> std::io::Result<PathBuf> {
        std::fs::create_dir_all(&self.folder)?;
        let file = format!("{}_{:04}.vtu", self.stem, self.entries.len());
        let path = self.folder.join(&file);
        write_atomic(&path, &vtu_text(mesh, u, tensors))?;
        self.entries.push((time, file));
        let mut pvd = String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n");
        for (t, f) in &self.entries {
            let _ = writeln!(pvd, "<DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{f}\"/>");
        }
        pvd.push_str("</Collection>\n</VTKFile>\n");
        write_atomic(&self.folder.join(format!("{}.pvd", self.stem)), &pvd)?;
        Ok(path)
    }
}
