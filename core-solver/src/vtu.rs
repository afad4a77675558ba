//! ParaView output: the core's mesh, displacement, strain and stress as a vtkio model, written
//! by the shared `vtu-output` series (binary, LZ4-compressed VTU, one per output time, and a
//! `.pvd` collection; atomic writes that name the file and leave no temporary file on a full
//! disk).

use vtu_output::vtkio::model::{CellType, ElementType, Vtk};
use vtu_output::{point_array, unstructured_grid};

use crate::mesh::Mesh;
use crate::post::NodalTensors;
use crate::shape::ElementKind;

pub use vtu_output::{OutputError, VtkSeries};

/// VTK cell type: quadratic quad (23), hexahedron (25) or tetrahedron (24); node orders match ours.
fn vtk_cell_type(kind: ElementKind) -> CellType {
    match kind {
        ElementKind::Quad8 => CellType::QuadraticQuad,
        ElementKind::Hex20 => CellType::QuadraticHexahedron,
        ElementKind::Tet10 => CellType::QuadraticTetra,
    }
}

fn tensor9(t: &[f64; 6]) -> [f64; 9] {
    [t[0], t[3], t[5], t[3], t[1], t[4], t[5], t[4], t[2]]
}

/// The grid as a vtkio model: mesh, point data "displacement" (3 components), "strain" and
/// "stress" (full 3x3 tensors, Pa).
pub fn vtu_model(mesh: &Mesh, u: &[f64], tensors: &NodalTensors) -> Vtk {
    let dim = mesh.dim();
    let npe = mesh.kind.node_count();
    let displacement =
        (0..mesh.node_count()).flat_map(|n| (0..3).map(move |c| if c < dim { u[dim * n + c] } else { 0.0 })).collect();
    let tensor_field = |t: &[[f64; 6]]| t.iter().flat_map(tensor9).collect::<Vec<f64>>();
    let kind = vtk_cell_type(mesh.kind);
    let cells = mesh.connectivity.chunks(npe).map(|e| (kind, e.iter().map(|&n| n as u64).collect()));
    let point = vec![
        point_array("displacement", ElementType::Vectors, displacement),
        point_array("strain", ElementType::Tensors, tensor_field(&tensors.strain)),
        point_array("stress", ElementType::Tensors, tensor_field(&tensors.stress)),
    ];
    unstructured_grid(mesh.coords.iter().flatten().copied().collect(), cells, point, Vec::new())
}
