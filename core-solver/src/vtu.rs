//! ParaView output: one `.vtu` (unstructured grid, XML, binary and zlib-compressed, written by
//! vtkio) per output time and a `.pvd` collection. Files are written under a temporary name and
//! renamed, so a reader never sees half a file; a failed write (a full disk) removes the
//! temporary file and names the file it was for.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use vtkio::model::{
    Attribute, Attributes, ByteOrder, CellType, Cells, DataArray, DataSet, ElementType, IOBuffer,
    UnstructuredGridPiece, Version, VertexNumbers, Vtk,
};
use vtkio::xml::Compressor;

use crate::mesh::Mesh;
use crate::post::NodalTensors;
use crate::shape::ElementKind;

/// zlib level 1 (zlib-rs' quick deflate): level 6 took about a third of the core's CPU time
/// in the coupled reference (32 snapshots; perf, 2026-12-17), for files about a tenth smaller (measured: 359 against 393 KB per snapshot).
const ZLIB_LEVEL: u32 = 1;

/// Why an output file was not written.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {reason} (its temporary file was removed)")]
pub struct OutputError {
    pub path: PathBuf,
    pub reason: String,
}

/// VTK cell type: quadratic quad (23), hexahedron (25) or tetrahedron (24); node orders match ours.
fn vtk_cell_type(kind: ElementKind) -> CellType {
    match kind {
        ElementKind::Quad8 => CellType::QuadraticQuad,
        ElementKind::Hex20 => CellType::QuadraticHexahedron,
        ElementKind::Tet10 => CellType::QuadraticTetra,
    }
}

/// Writes what `write` produces to `path` through `path.tmp` in the same folder; on any error
/// the temporary file is removed and the error names `path`.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut dyn std::io::Write) -> Result<(), String>,
) -> Result<(), OutputError> {
    let mut tmp_name = path.as_os_str().to_owned();
    tmp_name.push(".tmp");
    let tmp = PathBuf::from(tmp_name);
    let result = (|| {
        let file = std::fs::File::create(&tmp).map_err(|e| e.to_string())?;
        let mut out = std::io::BufWriter::new(file);
        write(&mut out)?;
        let file = out.into_inner().map_err(|e| e.error().to_string())?;
        file.sync_all().map_err(|e| e.to_string())?;
        std::fs::rename(&tmp, path).map_err(|e| e.to_string())
    })();
    result.map_err(|reason| {
        let _ = std::fs::remove_file(&tmp);
        OutputError { path: path.to_path_buf(), reason }
    })
}

fn tensor9(t: &[f64; 6]) -> [f64; 9] {
    [t[0], t[3], t[5], t[3], t[1], t[4], t[5], t[4], t[2]]
}

fn point_array(name: &str, elem: ElementType, data: Vec<f64>) -> Attribute {
    Attribute::DataArray(DataArray { name: name.to_string(), elem, data: IOBuffer::F64(data) })
}

/// The grid as a vtkio model: mesh, point data "displacement" (3 components), "strain" and
/// "stress" (full 3x3 tensors, Pa).
pub fn vtu_model(mesh: &Mesh, u: &[f64], tensors: &NodalTensors) -> Vtk {
    let dim = mesh.dim();
    let npe = mesh.kind.node_count() as u64;
    let displacement =
        (0..mesh.node_count()).flat_map(|n| (0..3).map(move |c| if c < dim { u[dim * n + c] } else { 0.0 })).collect();
    let tensor_field = |t: &[[f64; 6]]| t.iter().flat_map(tensor9).collect::<Vec<f64>>();
    let piece = UnstructuredGridPiece {
        points: IOBuffer::F64(mesh.coords.iter().flatten().copied().collect()),
        cells: Cells {
            cell_verts: VertexNumbers::XML {
                connectivity: mesh.connectivity.iter().map(|&n| n as u64).collect(),
                offsets: (1..=mesh.element_count() as u64).map(|e| e * npe).collect(),
            },
            types: vec![vtk_cell_type(mesh.kind); mesh.element_count()],
        },
        data: Attributes {
            point: vec![
                point_array("displacement", ElementType::Vectors, displacement),
                point_array("strain", ElementType::Tensors, tensor_field(&tensors.strain)),
                point_array("stress", ElementType::Tensors, tensor_field(&tensors.stress)),
            ],
            cell: Vec::new(),
        },
    };
    Vtk {
        version: Version::new_xml(1, 0),
        title: String::new(),
        byte_order: ByteOrder::LittleEndian,
        data: DataSet::inline(piece),
        file_path: None,
    }
}

/// Writes one VTU file (binary, zlib-compressed). The document is formed in memory first:
/// vtkio's XML writer turns an I/O error into a formatting error, and a full disk must be
/// reported as what it is.
pub fn write_vtu(path: &Path, mesh: &Mesh, u: &[f64], tensors: &NodalTensors) -> Result<(), OutputError> {
    let failed = |reason: String| OutputError { path: path.to_path_buf(), reason };
    let file = vtu_model(mesh, u, tensors)
        .try_into_xml_format(Compressor::ZLib, ZLIB_LEVEL)
        .map_err(|e| failed(format!("cannot form the VTU document: {e}")))?;
    let mut bytes = Vec::new();
    file.write(&mut bytes).map_err(|e| failed(format!("cannot form the VTU document: {e}")))?;
    write_atomic(path, |out| out.write_all(&bytes).map_err(|e| e.to_string()))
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

    /// The collection file, `<folder>/<stem>.pvd`.
    pub fn collection_path(&self) -> PathBuf {
        self.folder.join(format!("{}.pvd", self.stem))
    }

    /// (time, file) of every step written so far, for a restart.
    pub fn entries(&self) -> &[(f64, String)] {
        &self.entries
    }

    /// Goes on after the steps `entries` of an earlier part of the run (restart).
    pub fn resume_after(&mut self, entries: Vec<(f64, String)>) {
        self.entries = entries;
    }

    /// Writes one time step and rewrites the collection. On an error the series is as before
    /// (the step is not listed) and no temporary file is left.
    pub fn write(&mut self, time: f64, mesh: &Mesh, u: &[f64], tensors: &NodalTensors) -> Result<PathBuf, OutputError> {
        std::fs::create_dir_all(&self.folder)
            .map_err(|e| OutputError { path: self.folder.clone(), reason: e.to_string() })?;
        let file = format!("{}_{:04}.vtu", self.stem, self.entries.len());
        let path = self.folder.join(&file);
        write_vtu(&path, mesh, u, tensors)?;
        let mut pvd =
            String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n");
        for (t, f) in self.entries.iter().map(|(t, f)| (*t, f.as_str())).chain([(time, file.as_str())]) {
            let _ = writeln!(pvd, "<DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{f}\"/>");
        }
        pvd.push_str("</Collection>\n</VTKFile>\n");
        if let Err(e) =
            write_atomic(&self.collection_path(), |out| out.write_all(pvd.as_bytes()).map_err(|e| e.to_string()))
        {
            // a step no collection lists is not part of the series
            let _ = std::fs::remove_file(&path);
            return Err(e);
        }
        self.entries.push((time, file));
        Ok(path)
    }
}
