//! The rigid fabric's face resistances, kept while its nodes stay where they are: the
//! half-resistance d / (n.K.n) from each cell centre to each of its faces depends only on the
//! geometry and the cells' permeability, which do not change on a rigid fabric that does not
//! move. Recomputing them (cell and face shapes, the permeability law, the principal frame) in
//! every assembly and flux sum was a sixth of an advance on the 1e5-cell plate.

use crate::faces::FaceLaws;
use crate::mesh::{Geometry, Neighbour, Topology, Vec3};

/// The half-resistances of every face, built for one set of node positions.
#[derive(Default)]
pub struct StaticFaces {
    nodes: Vec<Vec3>,
    /// Per face: from the owner's centre, from the neighbour's (0 on the boundary).
    halves: Vec<[f64; 2]>,
}

impl StaticFaces {
    /// The half-resistances on geometry `g`, rebuilt when its nodes are not those of the last
    /// call (the first call, or a rigid fabric that the stroke or the interface moved).
    pub fn on(&mut self, topo: &Topology, g: &Geometry, laws: &FaceLaws) -> &[[f64; 2]] {
        if self.halves.len() != topo.faces.len() || self.nodes != g.nodes {
            self.nodes.clone_from(&g.nodes);
            self.halves = topo
                .faces
                .iter()
                .enumerate()
                .map(|(f, face)| {
                    let neighbour = match face.neighbour {
                        Neighbour::Cell(b) => laws.full_half(g, f, b),
                        Neighbour::Boundary(_) => 0.0,
                    };
                    [laws.full_half(g, f, face.owner), neighbour]
                })
                .collect();
        }
        &self.halves
    }
}
