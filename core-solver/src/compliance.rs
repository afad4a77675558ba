//! The core's interface compliance per vertex, as it announces it to its partner for the Robin
//! condition (DESIGN.md 3.3): how far each interface vertex moves into the core per pascal of
//! a uniform pressure on the whole interface (m/Pa), along its outward normal. For the strip
//! with rollers at its ends (confined compression) it is h / M_oed at every vertex.

use std::cell::RefCell;

use crate::loads::{add_traction, SurfacePoint};
use crate::newton::NewtonError;
use crate::solver::CoreSolver;

/// Name of the announced property.
pub const INTERFACE_COMPLIANCE: &str = "interface_compliance";

/// Interface displacements (`dim` per vertex) under a unit uniform pressure on the whole
/// interface and under no load (the prescribed displacements alone), by two solves. Linear
/// models: exact. Neo-Hookean: the tangent at rest (a 1 Pa load, far inside the linear range
/// of a foam of megapascals).
#[derive(Debug, Clone)]
pub struct UnitPressureResponse {
    pub loaded: Vec<f64>,
    pub rest: Vec<f64>,
}

pub fn unit_pressure_response(solver: &mut CoreSolver) -> Result<UnitPressureResponse, NewtonError> {
    let unit = solver.pressure_forces(|_| 1.0);
    let zero = vec![0.0; unit.len()];
    let loaded = solver.solve(&unit)?;
    let rest = solver.solve(&zero)?;
    Ok(UnitPressureResponse { loaded: solver.interface_values(&loaded), rest: solver.interface_values(&rest) })
}

/// Per interface vertex, -u . n under a unit uniform pressure, less the response to no load.
pub fn per_vertex(solver: &CoreSolver, response: &UnitPressureResponse) -> Vec<f64> {
    let (loaded, rest) = (&response.loaded, &response.rest);
    let dim = solver.dim();
    let normals = outward_normals(solver);
    normals
        .iter()
        .enumerate()
        .map(|(v, n)| -(0..dim).map(|d| (loaded[v * dim + d] - rest[v * dim + d]) * n[d]).sum::<f64>())
        .collect()
}

/// Unit outward normal per interface vertex: the faces' normals at their quadrature points,
/// weighted by the magnitude of the vertex's shape function there (a quad8 corner's shape
/// function is negative over much of its face, so its signed weight would turn the normal).
fn outward_normals(solver: &CoreSolver) -> Vec<[f64; 3]> {
    let interface = &solver.model.interface;
    let sums = RefCell::new(vec![[0.0; 3]; interface.nodes.len()]);
    let vertex = |node: usize| interface.nodes.binary_search(&node).ok();
    let mut unused = vec![0.0; solver.dim() * solver.model.mesh.node_count()];
    add_traction(
        &solver.model.mesh,
        &interface.faces,
        |pt: SurfacePoint| {
            let mut sums = sums.borrow_mut();
            for (&node, w) in interface.faces[pt.face].nodes.iter().zip(pt.shape) {
                if let Some(v) = vertex(node) {
                    (0..3).for_each(|d| sums[v][d] += w.abs() * pt.normal[d]);
                }
            }
            [0.0; 3]
        },
        &mut unused,
    );
    sums.into_inner()
        .into_iter()
        .map(|n| {
            let length = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            if length > 0.0 {
                n.map(|x| x / length)
            } else {
                n
            }
        })
        .collect()
}
