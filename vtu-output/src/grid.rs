//! One unstructured grid as a VTU document: vtkio's model, binary and LZ4-compressed.

use std::path::Path;

use vtkio::model::{
    Attribute, Attributes, ByteOrder, CellType, Cells, DataArray, DataSet, ElementType, IOBuffer,
    UnstructuredGridPiece, Version, VertexNumbers, Vtk,
};
use vtkio::xml::Compressor;

use crate::atomic::{write_atomic, OutputError};

/// LZ4 (VTK's vtkLZ4DataCompressor, which ParaView reads) instead of zlib level 1: vtkio sets
/// up a new zlib encoder for every 32 KB block, and that with level-1 deflate was 72 % of the
/// core's instructions in the coupled reference (callgrind, 2026-12-25).
const COMPRESSOR: Compressor = Compressor::LZ4;
/// vtkio's LZ4 writer ignores the level, but level 0 means "write uncompressed".
const LEVEL: u32 = 1;

/// A Float64 array of point data: `Scalars` (one value per point), `Vectors` (3) or `Tensors` (9).
pub fn point_array(name: &str, elem: ElementType, data: Vec<f64>) -> Attribute {
    Attribute::DataArray(DataArray { name: name.to_string(), elem, data: IOBuffer::F64(data) })
}

/// A Float64 array of cell data, as [`point_array`].
pub fn cell_array(name: &str, elem: ElementType, data: Vec<f64>) -> Attribute {
    point_array(name, elem, data)
}

/// The grid of `points` (x, y, z each) and `cells` (each cell's point indices in VTK's order,
/// with its VTK type), with point and cell data, as a vtkio model.
pub fn unstructured_grid(
    points: Vec<f64>,
    cells: impl IntoIterator<Item = (CellType, Vec<u64>)>,
    point: Vec<Attribute>,
    cell: Vec<Attribute>,
) -> Vtk {
    let (mut connectivity, mut offsets, mut types) = (Vec::new(), Vec::new(), Vec::new());
    for (kind, nodes) in cells {
        connectivity.extend(nodes);
        offsets.push(connectivity.len() as u64);
        types.push(kind);
    }
    let piece = UnstructuredGridPiece {
        points: IOBuffer::F64(points),
        cells: Cells { cell_verts: VertexNumbers::XML { connectivity, offsets }, types },
        data: Attributes { point, cell },
    };
    Vtk {
        version: Version::new_xml(1, 0),
        title: String::new(),
        byte_order: ByteOrder::LittleEndian,
        data: DataSet::inline(piece),
        file_path: None,
    }
}

/// Writes `model` to `path` as one VTU file (binary, LZ4-compressed). The document is formed
/// in memory first: vtkio's XML writer turns an I/O error into a formatting error, and a full
/// disk must be reported as what it is.
pub fn write_vtu(path: &Path, model: Vtk) -> Result<(), OutputError> {
    let failed = |reason: String| OutputError { path: path.to_path_buf(), reason };
    let file = model
        .try_into_xml_format(COMPRESSOR, LEVEL)
        .map_err(|e| failed(format!("cannot form the VTU document: {e}")))?;
    let mut bytes = Vec::new();
    file.write(&mut bytes).map_err(|e| failed(format!("cannot form the VTU document: {e}")))?;
    write_atomic(path, |out| out.write_all(&bytes))
}
