//! Interface meshes as participants announce them once at the handshake.

use serde::{Deserialize, Serialize};

/// The connectivity that nearest-projection mapping needs: edges in 2D, triangles or quads in 3D.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub enum Elements {
    /// A point cloud: only nearest-neighbor mapping is possible onto it.
    #[default]
    None,
    Edges(Vec<[u32; 2]>),
    Triangles(Vec<[u32; 3]>),
    Quads(Vec<[u32; 4]>),
}

impl Elements {
    pub fn len(&self) -> usize {
        match self {
            Elements::None => 0,
            Elements::Edges(e) => e.len(),
            Elements::Triangles(t) => t.len(),
            Elements::Quads(q) => q.len(),
        }
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Largest vertex index used, if any element exists.
    pub fn max_vertex(&self) -> Option<u32> {
        match self {
            Elements::None => None,
            Elements::Edges(e) => e.iter().flatten().copied().max(),
            Elements::Triangles(t) => t.iter().flatten().copied().max(),
            Elements::Quads(q) => q.iter().flatten().copied().max(),
        }
    }
}

/// One interface mesh: vertex coordinates (flat, `dim` per vertex) and optional connectivity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InterfaceMesh {
    pub name: String,
    /// Spatial dimension, 2 or 3 (the elastic tube uses 2 with y = 0).
    pub dim: u8,
    pub coords: Vec<f64>,
    pub elements: Elements,
}

impl InterfaceMesh {
    pub fn vertex_count(&self) -> usize {
        self.coords.len() / self.dim.max(1) as usize
    }

    pub fn vertex(&self, i: usize) -> &[f64] {
        let d = self.dim as usize;
        &self.coords[i * d..(i + 1) * d]
    }

    /// Checks the invariants the coupler relies on; the message names what is wrong.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.dim == 2 || self.dim == 3) {
            return Err(format!("mesh '{}': dim is {}, allowed are 2 and 3", self.name, self.dim));
        }
        if !self.coords.len().is_multiple_of(self.dim as usize) {
            return Err(format!(
                "mesh '{}': {} coordinates is not a multiple of dim {}",
                self.name,
                self.coords.len(),
                self.dim
            ));
        }
        if let Some(bad) = self.coords.iter().position(|c| !c.is_finite()) {
            return Err(format!("mesh '{}': coordinate {} is not finite", self.name, bad));
        }
        if let Some(m) = self.elements.max_vertex() {
            if m as usize >= self.vertex_count() {
                return Err(format!(
                    "mesh '{}': an element uses vertex {} but the mesh has {} vertices",
                    self.name,
                    m,
                    self.vertex_count()
                ));
            }
        }
        Ok(())
    }
}
