//! The finite-element mesh: nodes, one element family, named node sets and surfaces.

use std::collections::{BTreeMap, BTreeSet, HashMap};

use crate::shape::{face_node_count, ElementKind};

/// Why a mesh cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    #[error("element {element} uses node {node}, but the mesh has {nodes} nodes")]
    NodeOutOfRange { element: usize, node: usize, nodes: usize },
    #[error("element {element} has a non-positive Jacobian determinant ({det:.3e}) at natural point {xi:?}: inverted, badly distorted, or a mid-side node out of place")]
    NegativeVolume { element: usize, det: f64, xi: [f64; 3] },
    #[error("the mesh has no elements")]
    Empty,
    #[error("node set '{name}' does not exist; available: {available}")]
    MissingSet { name: String, available: String },
}

/// An element face on the boundary: its nodes (3 on an edge, 8 on a hex face) and its element.
#[derive(Debug, Clone, PartialEq)]
pub struct Face {
    pub element: usize,
    pub nodes: Vec<usize>,
}

/// Nodes, connectivity (one element family) and named sets. Node and element indices are 0-based.
#[derive(Debug, Clone)]
pub struct Mesh {
    pub kind: ElementKind,
    /// Node coordinates; z = 0 in 2D.
    pub coords: Vec<[f64; 3]>,
    /// Flat connectivity, `kind.node_count()` nodes per element.
    pub connectivity: Vec<usize>,
    pub node_sets: BTreeMap<String, Vec<usize>>,
    /// The element numbers of the mesh file (Gmsh or Abaqus tags), for messages; empty for a
    /// generated mesh, whose elements are numbered 1, 2, ...
    pub element_ids: Vec<u64>,
}

impl Mesh {
    pub fn dim(&self) -> usize {
        self.kind.dim()
    }

    pub fn node_count(&self) -> usize {
        self.coords.len()
    }

    pub fn element_count(&self) -> usize {
        self.connectivity.len() / self.kind.node_count()
    }

    pub fn element(&self, e: usize) -> &[usize] {
        let n = self.kind.node_count();
        &self.connectivity[e * n..(e + 1) * n]
    }

    /// The number that names element `e` in messages: its tag in the mesh file, else e + 1.
    pub fn element_id(&self, e: usize) -> u64 {
        self.element_ids.get(e).copied().unwrap_or(e as u64 + 1)
    }

    /// Node coordinates of element `e`.
    pub fn element_coords(&self, e: usize) -> Vec<[f64; 3]> {
        self.element(e).iter().map(|&n| self.coords[n]).collect()
    }

    /// A named node set, or an error listing the names that exist.
    pub fn node_set(&self, name: &str) -> Result<&[usize], MeshError> {
        self.node_sets.get(name).map(|v| v.as_slice()).ok_or_else(|| MeshError::MissingSet {
            name: name.to_string(),
            available: self.node_sets.keys().cloned().collect::<Vec<_>>().join(", "),
        })
    }

    /// Boundary faces (faces of one element only) whose nodes all lie in the node set `name`.
    pub fn surface(&self, name: &str) -> Result<Vec<Face>, MeshError> {
        let set: BTreeSet<usize> = self.node_set(name)?.iter().copied().collect();
        let mut faces = Vec::new();
        for (e, local) in self.boundary_faces() {
            let nodes = self.element(e);
            if local.iter().all(|&a| set.contains(&nodes[a])) {
                faces.push(Face { element: e, nodes: local.iter().map(|&a| nodes[a]).collect() });
            }
        }
        debug_assert!(faces.iter().all(|f| f.nodes.len() == face_node_count(self.kind)));
        Ok(faces)
    }

    /// (element, local face nodes) of every face that no other element shares, found by the
    /// sorted corner nodes of each face.
    fn boundary_faces(&self) -> Vec<(usize, &'static [usize])> {
        let corners = |e: usize, local: &[usize]| {
            let nodes = self.element(e);
            let mut key: Vec<usize> = local.iter().take(self.face_corner_count()).map(|&a| nodes[a]).collect();
            key.sort_unstable();
            key
        };
        let mut count: HashMap<Vec<usize>, usize> = HashMap::new();
        for e in 0..self.element_count() {
            for local in self.kind.faces() {
                *count.entry(corners(e, local)).or_default() += 1;
            }
        }
        let mut faces = Vec::new();
        for e in 0..self.element_count() {
            for &local in self.kind.faces() {
                if count.get(&corners(e, local)) == Some(&1) {
                    faces.push((e, local));
                }
            }
        }
        faces
    }

    /// Corners of one face: 2 on an edge, 4 on a quad face, 3 on a triangle.
    fn face_corner_count(&self) -> usize {
        match self.kind {
            ElementKind::Quad8 => 2,
            ElementKind::Hex20 => 4,
            ElementKind::Tet10 => 3,
        }
    }

    /// Checks connectivity and that every element has a positive Jacobian at its Gauss points
    /// and nodes (an inverted element would make the stiffness indefinite).
    pub fn validate(&self) -> Result<(), MeshError> {
        if self.element_count() == 0 {
            return Err(MeshError::Empty);
        }
        let nodes = self.node_count();
        for e in 0..self.element_count() {
            if let Some(&node) = self.element(e).iter().find(|&&n| n >= nodes) {
                return Err(MeshError::NodeOutOfRange { element: self.element_id(e) as usize, node: node + 1, nodes });
            }
        }
        let nn = self.kind.node_count();
        let points = self.kind.check_points();
        let (mut n, mut dn) = (vec![0.0; nn], vec![[0.0; 3]; nn]);
        for e in 0..self.element_count() {
            let x = self.element_coords(e);
            for &xi in &points {
                self.kind.shape(xi, &mut n, &mut dn);
                let det = crate::kinematics::jacobian(self.dim(), &x, &dn).determinant();
                if det.is_nan() || det <= 0.0 {
                    return Err(MeshError::NegativeVolume { element: self.element_id(e) as usize, det, xi });
                }
            }
        }
        Ok(())
    }
}
