//! The flow solver's snapshots: its grid and cell fields as a vtkio model, written by the
//! shared `vtu-output` series (binary, LZ4-compressed VTU and a PVD collection).

use vtu_output::vtkio::model::{Attribute, CellType, ElementType, Vtk};
use vtu_output::{cell_array, unstructured_grid};

use crate::solver::FlowSolver;

pub use vtu_output::VtkSeries;

/// The VTK type of a cell of `node_count` nodes, and its nodes in VTK's order: quad (2D box),
/// wedge (layered triangles, whose first triangle faces away from the second) or hexahedron.
fn vtk_cell(mut nodes: Vec<usize>) -> (CellType, Vec<u64>) {
    let kind = match nodes.len() {
        4 => CellType::Quad,
        6 => {
            nodes.swap(1, 2);
            nodes.swap(4, 5);
            CellType::Wedge
        }
        _ => CellType::Hexahedron,
    };
    (kind, nodes.into_iter().map(|n| n as u64).collect())
}

fn vectors(name: &str, values: &[[f64; 3]]) -> Attribute {
    cell_array(name, ElementType::Vectors, values.iter().flatten().copied().collect())
}

fn scalars(name: &str, values: Vec<f64>) -> Attribute {
    cell_array(name, ElementType::Scalars { num_comp: 1, lookup_table: None }, values)
}

/// The solver's current state as a VTU model: the moved nodes, the cells, and per cell the
/// pressure (Pa), saturation, FVF, porosity, permeability K1 (m^2), fill time (s, -1 while
/// not full), trapped flag (1 in a dry spot), Darcy velocity (m/s) and the principal
/// permeability (fibre) direction.
pub fn vtu_model(solver: &FlowSolver) -> Vtk {
    let topo = solver.topology();
    let st = solver.state();
    let fvf = solver.fvf();
    let porosity = fvf.iter().map(|f| 1.0 - f).collect();
    let cell = vec![
        scalars("pressure", st.pressure.clone()),
        scalars("saturation", solver.saturation()),
        scalars("fvf", fvf),
        scalars("porosity", porosity),
        scalars("permeability", st.permeability.clone()),
        scalars("fill_time", st.fill_time.clone()),
        scalars("trapped", solver.trapped()),
        vectors("velocity", &st.velocity),
        vectors("principal_direction", &solver.principal_direction()),
    ];
    let points = st.geometry.nodes.iter().flatten().copied().collect();
    unstructured_grid(points, (0..topo.cell_count()).map(|c| vtk_cell(topo.cell_nodes(c))), Vec::new(), cell)
}

/// Writes the solver's current state as the next snapshot of `series`.
pub fn write_snapshot(
    series: &mut VtkSeries,
    solver: &FlowSolver,
) -> Result<std::path::PathBuf, vtu_output::OutputError> {
    series.write(solver.state().time, vtu_model(solver))
}
