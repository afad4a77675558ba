//! A preform imported from a surface mesh: the surface, its layered mesh, the boundary side of
//! each surface edge (from physical groups named after the box's sides) and the undeformed
//! node positions.

use std::collections::BTreeSet;
use std::path::Path;

use crate::layered::LayeredMesh;
use crate::mesh::Vec3;
use crate::setup::Side;
use crate::surface::{read_surface, Surface};

/// The side names a surface's boundary groups may carry, and their sides.
const SIDES: [(&str, Side); 4] =
    [("left", Side::Left), ("right", Side::Right), ("front", Side::Front), ("back", Side::Back)];

#[derive(Debug, Clone, PartialEq)]
pub struct Preform {
    pub surface: Surface,
    pub mesh: LayeredMesh,
    /// Boundary side of each surface edge (inner edges: unused, `Side::Left`; a boundary edge in
    /// no side group: `Side::Edge`).
    pub sides: Vec<Side>,
    pub initial_nodes: Vec<Vec3>,
}

impl Preform {
    /// Reads `path` and extrudes it by `thickness` in `layers` layers; the error says why the
    /// surface cannot be used.
    pub fn load(path: &Path, layers: usize, thickness: f64) -> Result<Preform, String> {
        let surface = read_surface(path).map_err(|e| e.to_string())?;
        Preform::new(surface, layers, thickness)
    }

    pub fn new(surface: Surface, layers: usize, thickness: f64) -> Result<Preform, String> {
        let mesh = LayeredMesh::new(&surface, layers).map_err(|e| e.to_string())?;
        let sides = side_of_each_edge(&surface, &mesh)?;
        let initial_nodes = mesh.extrude(&surface, &vec![thickness; surface.nodes.len()]).map_err(|e| e.to_string())?;
        Ok(Preform { surface, mesh, sides, initial_nodes })
    }
}

/// Each boundary edge's side: the side group holding its segment (3D) or node (2D).
fn side_of_each_edge(surface: &Surface, mesh: &LayeredMesh) -> Result<Vec<Side>, String> {
    let boundary: BTreeSet<usize> = mesh
        .faces
        .iter()
        .filter_map(|f| if let crate::layered::Across::Side { edge } = f.across { Some(edge) } else { None })
        .collect();
    let mut sides = vec![Side::Left; mesh.edges.len()];
    for &k in &boundary {
        let [a, b] = mesh.edges[k];
        let holds = |name: &str| {
            surface.groups.get(name).is_some_and(|g| {
                if surface.dim == 2 {
                    g.dim == 0 && g.nodes.contains(&a)
                } else {
                    g.segments.iter().any(|s| *s == [a, b] || *s == [b, a])
                }
            })
        };
        let found: Vec<Side> = SIDES.iter().filter(|(name, _)| holds(name)).map(|&(_, s)| s).collect();
        match found[..] {
            [] => sides[k] = Side::Edge,
            [side] => sides[k] = side,
            _ => {
                let what = if surface.dim == 2 {
                    format!("end node at {:?}", surface.nodes[a])
                } else {
                    format!("boundary edge from {:?} to {:?}", surface.nodes[a], surface.nodes[b])
                };
                return Err(format!(
                    "the {what} is in {} of the physical groups left, right, front, back (each boundary edge may be in at most one; the mesh has {:?})",
                    found.len(),
                    surface.groups.keys().collect::<Vec<_>>()
                ));
            }
        }
    }
    Ok(sides)
}
