//! Mappings between non-matching interface meshes, built once as sparse operators.
//!
//! # Directions and constraints
//! A mapping `from -> to` turns a vertex-major field on `from` (`components` values per vertex)
//! into one on `to`. Its operator has a row per `to` vertex and a column per `from` vertex.
//! - consistent (values such as displacement): each row's weights sum to 1, so constants are kept;
//!   nearest-projection also reproduces linear fields on piecewise-linear interfaces.
//! - conservative (sums such as nodal forces): the transpose of the consistent operator built the
//!   other way (`to -> from`). Every column then sums to 1, so the total is kept exactly; it is
//!   also what makes the work of the forces on the displacements equal on both sides.
//!
//! # Methods
//! - nearest-neighbor: weight 1 on the nearest vertex (rstar R-tree over the vertices).
//! - nearest-projection: as preCICE's `NearestProjectionMapping` (src/query/Index.cpp,
//!   `findTriangleProjection` -> `findEdgeProjection` -> `findVertexProjection`), with the element
//!   candidates found by an R-tree over the elements ordered by exact point-element distance:
//!   1. faces (3D): of the 4 nearest triangles, those whose plane projection has all barycentric
//!      coordinates >= -1e-12 are candidates; the candidate whose projection is closest wins,
//!      unless the nearest vertex is closer still (ties go to the face);
//!   2. otherwise edges: of the 4 nearest edges (2D: the mesh's Edges; 3D: the unique sides of its
//!      faces), those whose line projection lies on the segment; the closest wins with weights
//!      (1 - t, t) unless the nearest vertex is closer; in 3D this counts as an edge fallback;
//!   3. otherwise the nearest vertex, weight 1 (a vertex fallback).
//!
//!   Consequences: a vertex beyond a boundary edge of a 3D surface takes the value interpolated at
//!   the foot of its perpendicular on that edge (the clamped closest point); beyond a corner, or
//!   beyond the end of a 2D polyline, or outside a convex kink, it takes the nearest vertex's
//!   value. Nothing is ever extrapolated. A farther element whose projection contains the vertex
//!   is used only when it is closer than the nearest vertex. One difference from preCICE is
//!   left: preCICE ranks triangle candidates by the distance to their bounding boxes, this index
//!   by the exact distance (edges are ranked by exact distance in both), so in rare layouts the
//!   4 candidate faces differ.
//!
//!   Quads are split into two triangles along the shorter diagonal (preCICE's `setMeshQuad` does
//!   the same), so interpolation on quads is piecewise linear, not bilinear. A `from` mesh with no
//!   elements (`Elements::None` or an empty list) falls back to nearest-neighbor with a logged
//!   warning and `MappingStats::degraded_to_nearest_neighbor` set.
//!
//! The statistics (fallback counts, largest projection distance) describe the construction
//! direction: for a conservative `from -> to` mapping that is `from`'s vertices projected onto `to`.

mod error;
pub mod geometry;
pub mod index;
mod nearest_neighbor;
mod nearest_projection;
mod sparse;
mod stats;

use std::fmt;

use protocol::mesh::InterfaceMesh;
use serde::{Deserialize, Serialize};

pub use error::MappingError;
pub use nearest_projection::{CANDIDATES, INSIDE_TOLERANCE};
pub use sparse::SparseOperator;
pub use stats::MappingStats;

/// How a target vertex finds its source values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MappingMethod {
    NearestNeighbor,
    NearestProjection,
}

/// What the mapping preserves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Constraint {
    /// Values (e.g. displacement): rows sum to 1.
    Consistent,
    /// Sums (e.g. forces): columns sum to 1, totals are kept.
    Conservative,
}

impl fmt::Display for MappingMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            MappingMethod::NearestNeighbor => "nearest-neighbor",
            MappingMethod::NearestProjection => "nearest-projection",
        })
    }
}

impl fmt::Display for Constraint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Constraint::Consistent => "consistent",
            Constraint::Conservative => "conservative",
        })
    }
}

/// A mapping `from -> to`, ready to apply to any number of fields.
#[derive(Debug, Clone)]
pub struct Mapping {
    method: MappingMethod,
    constraint: Constraint,
    from: String,
    to: String,
    operator: SparseOperator,
    stats: MappingStats,
}

impl Mapping {
    pub fn method(&self) -> MappingMethod {
        self.method
    }

    pub fn constraint(&self) -> Constraint {
        self.constraint
    }

    /// Name of the mesh the input fields live on.
    pub fn from_mesh(&self) -> &str {
        &self.from
    }

    /// Name of the mesh the output fields live on.
    pub fn to_mesh(&self) -> &str {
        &self.to
    }

    /// Rows: `to` vertices, columns: `from` vertices.
    pub fn operator(&self) -> &SparseOperator {
        &self.operator
    }

    pub fn stats(&self) -> &MappingStats {
        &self.stats
    }

    /// Maps a vertex-major field on `from` (`components` per vertex) to `to`, overwriting `output`.
    pub fn apply(&self, input: &[f64], components: usize, output: &mut [f64]) -> Result<(), MappingError> {
        self.operator.apply(input, components, output)
    }
}

/// Builds the mapping `from -> to` (see the module doc for the semantics).
pub fn build_mapping(
    method: MappingMethod,
    constraint: Constraint,
    from: &InterfaceMesh,
    to: &InterfaceMesh,
) -> Result<Mapping, MappingError> {
    check_meshes(from, to)?;
    let (operator, stats) = match constraint {
        Constraint::Consistent => consistent_operator(method, from, to)?,
        Constraint::Conservative => {
            let (reverse, stats) = consistent_operator(method, to, from)?;
            (reverse.transpose(), stats)
        }
    };
    Ok(Mapping { method, constraint, from: from.name.clone(), to: to.name.clone(), operator, stats })
}

fn check_meshes(from: &InterfaceMesh, to: &InterfaceMesh) -> Result<(), MappingError> {
    for mesh in [from, to] {
        mesh.validate().map_err(|reason| MappingError::InvalidMesh { mesh: mesh.name.clone(), reason })?;
    }
    if from.dim != to.dim {
        return Err(MappingError::DimensionMismatch {
            from: from.name.clone(),
            from_dim: from.dim,
            to: to.name.clone(),
            to_dim: to.dim,
        });
    }
    for (empty, other) in [(from, to), (to, from)] {
        if empty.vertex_count() == 0 && other.vertex_count() > 0 {
            return Err(MappingError::EmptyMesh {
                empty: empty.name.clone(),
                other: other.name.clone(),
                other_vertices: other.vertex_count(),
            });
        }
    }
    Ok(())
}

/// Rows for `to`'s vertices, values taken from `source`.
fn consistent_operator(
    method: MappingMethod,
    source: &InterfaceMesh,
    to: &InterfaceMesh,
) -> Result<(SparseOperator, MappingStats), MappingError> {
    match method {
        MappingMethod::NearestNeighbor => Ok(nearest_neighbor::consistent(source, to)),
        MappingMethod::NearestProjection if source.elements.is_empty() => {
            tracing::warn!(
                mesh = %source.name,
                "mesh has no elements to project onto: nearest-projection falls back to nearest-neighbor"
            );
            let (operator, stats) = nearest_neighbor::consistent(source, to);
            let stats = MappingStats { vertex_fallbacks: stats.vertices, degraded_to_nearest_neighbor: true, ..stats };
            Ok((operator, stats))
        }
        MappingMethod::NearestProjection => nearest_projection::consistent(source, to),
    }
}
