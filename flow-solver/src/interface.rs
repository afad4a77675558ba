//! The coupling interface: the bottom (core-side) nodes of the fabric, the displacement read on
//! them and the force written on them.
//!
//! Force convention: the force the fabric and its resin exert ON the core, per interface vertex,
//! global frame (N; N/m in 2D per metre of width). On a bottom face with area A and outward
//! normal n of the fabric (about -y), the traction on the fabric is sigma . n with the total
//! stress sigma = sigma_eff - (p - p_ref) I; the core receives the opposite,
//! F = -(sigma_eff . n) A + (p - p_ref) n A, so under resin pressure it points down (-y). p_ref
//! is the outlet pressure (the initial air pressure in a closed mould). The rigid fabric of part
//! 1 carries no effective stress; a poro-elastic fabric adds its stress in `effective_traction`.
//! Each face's force is split equally between its nodes.

use protocol::mesh::{Elements, InterfaceMesh};

use crate::error::FlowError;
use crate::mesh::{Neighbour, Vec3};
use crate::setup::Side;
use crate::solver::FlowSolver;

pub const MESH_NAME: &str = "flow-interface";

/// Vertex coordinates (reference configuration) and edges (2D) or quads (3D).
pub fn mesh(solver: &FlowSolver) -> InterfaceMesh {
    let topo = solver.topology();
    let dim = topo.dim;
    let nodes = solver.initial_nodes();
    let mut coords = Vec::new();
    for n in topo.interface_nodes() {
        coords.extend_from_slice(&nodes[n][..dim]);
    }
    let elements = topo.interface_elements();
    let elements = if dim == 2 {
        Elements::Edges(elements.iter().map(|e| [e[0] as u32, e[1] as u32]).collect())
    } else if elements.iter().all(|e| e.len() == 3) {
        Elements::Triangles(elements.iter().map(|e| [e[0] as u32, e[1] as u32, e[2] as u32]).collect())
    } else if elements.iter().all(|e| e.len() == 4) {
        Elements::Quads(elements.iter().map(|e| [e[0] as u32, e[1] as u32, e[2] as u32, e[3] as u32]).collect())
    } else {
        // a mixed surface: each quad as two triangles, for the mapping's projections
        Elements::Triangles(
            elements
                .iter()
                .flat_map(|e| {
                    if e.len() == 3 {
                        vec![[e[0], e[1], e[2]]]
                    } else {
                        vec![[e[0], e[1], e[2]], [e[0], e[2], e[3]]]
                    }
                })
                .map(|t| t.map(|n| n as u32))
                .collect(),
        )
    };
    InterfaceMesh { name: MESH_NAME.to_string(), dim: dim as u8, coords, elements }
}

/// Interface vertex of a bottom node.
fn vertex_of_node(solver: &FlowSolver, node: usize) -> usize {
    solver.topology().node_column(node).0
}

/// Effective-stress traction sigma_eff . n on a bottom face (Pa): zero for the rigid fabric;
/// the through-thickness fabric carries sigma_eff = -sigma_c a a along its column axis a (e_y
/// for the box), sigma_c its compressive stress, so the traction is -sigma_c (a . n) a.
fn effective_traction(solver: &FlowSolver, face: usize) -> Vec3 {
    let sigma = solver.face_effective_stress(face);
    let topo = solver.topology();
    let (v, _) = topo.node_column(topo.faces[face].nodes[0]);
    let axis = crate::motion::column_axis(topo, solver.initial_nodes(), v);
    let n = solver.state().geometry.normal[face];
    let a_n = axis[0] * n[0] + axis[1] * n[1] + axis[2] * n[2];
    axis.map(|a| -sigma * a_n * a)
}

/// The force on the core per interface vertex, `dim` values each.
pub fn force(solver: &FlowSolver) -> Vec<f64> {
    let topo = solver.topology();
    // Plane-strain fabric: the opposite of the supports' forces on the bottom nodes.
    if let Some(f) = solver.support_forces() {
        return (0..=topo.nx).flat_map(|i| f[topo.node(i, 0, 0)].map(|v| -v)).collect();
    }
    let g = &solver.state().geometry;
    let p_ref = solver.setup().reference_pressure();
    let dim = topo.dim;
    let mut out = vec![0.0; topo.interface_nodes().len() * dim];
    for (f, face) in topo.faces.iter().enumerate() {
        if face.neighbour != Neighbour::Boundary(Side::Bottom) {
            continue;
        }
        let dp = solver.state().pressure[face.owner] - p_ref;
        let te = effective_traction(solver, f);
        let per_face = topo.face_node_count(f);
        let fo: Vec3 = [0, 1, 2].map(|d| (dp * g.normal[f][d] - te[d]) * g.area[f] / per_face as f64);
        for &node in &face.nodes[..per_face] {
            let v = vertex_of_node(solver, node);
            for d in 0..dim {
                out[v * dim + d] += fo[d];
            }
        }
    }
    out
}

/// The normal traction on the core per interface vertex (Pa, positive into the core): the
/// vertex's force along its normal over the area it stands for, p_v = F_v . n_v / sum_f (A_f / k_f)
/// (n_f . n_v), n_v the unit area-weighted normal of the bottom faces at v (each face's area
/// split equally between its k_f nodes, as the force is). Exact for any uniform normal traction
/// on any surface (then F_v = q sum_f (A_f / k_f) n_f), so the core, which integrates it over
/// its quadratic faces, gets the exact consistent nodal forces where the conservative mapping of
/// lumped forces does not (issue 14).
pub fn pressure(solver: &FlowSolver) -> Vec<f64> {
    let topo = solver.topology();
    let g = &solver.state().geometry;
    let dim = topo.dim;
    let force = force(solver);
    let bottom: Vec<usize> =
        (0..topo.faces.len()).filter(|&f| topo.faces[f].neighbour == Neighbour::Boundary(Side::Bottom)).collect();
    let nv = force.len() / dim;
    let mut normal = vec![[0.0; 3]; nv];
    for &f in &bottom {
        for &node in &topo.faces[f].nodes[..topo.face_node_count(f)] {
            let v = vertex_of_node(solver, node);
            (0..3).for_each(|d| normal[v][d] += g.area[f] * g.normal[f][d]);
        }
    }
    for n in &mut normal {
        let length = crate::mesh::dot(*n, *n).sqrt();
        if length > 0.0 {
            n.iter_mut().for_each(|x| *x /= length);
        }
    }
    let mut area = vec![0.0; nv];
    for &f in &bottom {
        let k = topo.face_node_count(f);
        for &node in &topo.faces[f].nodes[..k] {
            let v = vertex_of_node(solver, node);
            area[v] += g.area[f] / k as f64 * crate::mesh::dot(g.normal[f], normal[v]);
        }
    }
    (0..nv)
        .map(|v| {
            let along: f64 = (0..dim).map(|d| force[v * dim + d] * normal[v][d]).sum();
            if area[v] > 0.0 {
                along / area[v]
            } else {
                0.0
            }
        })
        .collect()
}

/// The received displacement (flat, `dim` per vertex) as vectors.
pub fn displacement(solver: &FlowSolver, values: &[f64]) -> Result<Vec<Vec3>, FlowError> {
    let dim = solver.topology().dim;
    let nv = solver.topology().interface_nodes().len();
    if values.len() != nv * dim {
        return Err(FlowError::Interface(format!(
            "'displacement' has {} values, expected {nv} vertices x {dim} components",
            values.len()
        )));
    }
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(FlowError::Interface(format!("'displacement' value {i} is not finite")));
    }
    Ok(values
        .chunks(dim)
        .map(|c| {
            let mut u = [0.0; 3];
            u[..dim].copy_from_slice(c);
            u
        })
        .collect())
}

/// A received per-vertex scalar field (the Robin condition's reference traction, Pa).
pub fn traction(solver: &FlowSolver, values: &[f64]) -> Result<Vec<f64>, FlowError> {
    let nv = solver.topology().interface_nodes().len();
    if values.len() != nv {
        return Err(FlowError::Interface(format!(
            "'interface_traction' has {} values, expected {nv} (one per vertex)",
            values.len()
        )));
    }
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(FlowError::Interface(format!("'interface_traction' value {i} is not finite")));
    }
    Ok(values.to_vec())
}
