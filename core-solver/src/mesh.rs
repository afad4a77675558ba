//! The finite-element mesh: nodes, one element family, named node sets and surfaces.

use std::collections::{BTreeMap, BTreeSet};

use crate::shape::{face_node_count, ElementKind};

/// Why a mesh cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    #[error("element {element} uses node {node}, but the mesh has {nodes} nodes")]
    NodeOutOfRange { element: usize, node: usize, nodes: usize },
    #[error("element {element} has a non-positive Jacobian determinant ({det:.3e}) at natural point {xi:?}: inverted or badly distorted")]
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

    /// Boundary faces whose nodes all lie in the node set `name`.
    pub fn surface(&self, name: &str) -> Result<Vec<Face>, MeshError> {
        let set: BTreeSet<usize> = self.node_set(name)?.iter().copied().collect();
        let mut faces = Vec::new();
        for e in 0..self.element_count() {
            let nodes = self.element(e);
            for local in self.kind.faces() {
                if local.iter().all(|&a| set.contains(&nodes[a])) {
                    faces.push(Face { element: e, nodes: local.iter().map(|&a| nodes[a]).collect() });
                }
            }
        }
        debug_assert!(faces.iter().all(|f| f.nodes.len() == face_node_count(self.kind)));
        Ok(faces)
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
                return Err(MeshError::NodeOutOfRange { element: e + 1, node: node + 1, nodes });
            }
        }
        let nn = self.kind.node_count();
        let mut points: Vec<[f64; 3]> = self.kind.quadrature().iter().map(|q| q.xi).collect();
        points.extend((0..self.kind.corner_count()).map(|a| self.kind.node_xi(a)));
        let (mut n, mut dn) = (vec![0.0; nn], vec![[0.0; 3]; nn]);
        for e in 0..self.element_count() {
            let x = self.element_coords(e);
            for &xi in &points {
                self.kind.shape(xi, &mut n, &mut dn);
                let det = crate::kinematics::jacobian(self.dim(), &x, &dn).determinant();
                if det.is_nan() || det <= 0.0 {
                    return Err(MeshError::NegativeVolume { element: e + 1, det, xi });
                }
            }
        }
        Ok(())
    }
}
