//! What a mapping's construction found, for the run log.

use std::fmt;

/// Counts over the output vertices of the operator's construction direction (for a conservative
/// mapping: the vertices of `from`, projected onto `to`, see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MappingStats {
    /// Vertices whose row was computed.
    pub vertices: usize,
    /// Vertices interpolated on an element whose projection contains them (the normal case).
    pub projected: usize,
    /// 3D faces only: no nearby face contained the projection, an edge did.
    pub edge_fallbacks: usize,
    /// No nearby element contained the projection: the nearest vertex's value is used.
    pub vertex_fallbacks: usize,
    /// Largest distance between a vertex and the point it takes its value from (metres).
    pub max_distance: f64,
    /// Nearest-projection was asked for but the mesh had no elements: nearest-neighbor was used.
    pub degraded_to_nearest_neighbor: bool,
}

impl MappingStats {
    /// Vertices that did not get a regular projection (edge or vertex fallback).
    pub fn fallback_vertices(&self) -> usize {
        self.edge_fallbacks + self.vertex_fallbacks
    }
}

impl fmt::Display for MappingStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} vertices: {} projected, {} edge fallbacks, {} vertex fallbacks, max distance {:.3e} m",
            self.vertices, self.projected, self.edge_fallbacks, self.vertex_fallbacks, self.max_distance
        )?;
        if self.degraded_to_nearest_neighbor {
            write!(f, " (no elements: nearest-neighbor)")?;
        }
        Ok(())
    }
}
