//! Nearest-neighbor consistent operator: every target vertex takes the value of the nearest
//! source vertex (weight 1).

use protocol::mesh::InterfaceMesh;

use super::geometry::lift;
use super::index::VertexIndex;
use super::sparse::{SparseBuilder, SparseOperator};
use super::MappingStats;

/// Rows for the vertices of `to`, columns for the vertices of `from` (which must not be empty).
pub(crate) fn consistent(from: &InterfaceMesh, to: &InterfaceMesh) -> (SparseOperator, MappingStats) {
    let index = VertexIndex::new(from);
    let mut builder = SparseBuilder::new(from.vertex_count(), to.vertex_count());
    let mut stats = MappingStats { vertices: to.vertex_count(), ..MappingStats::default() };
    for i in 0..to.vertex_count() {
        if let Some(hit) = index.nearest(&lift(to.vertex(i))) {
            builder.push_row(&mut [(hit.index, 1.0)]);
            stats.max_distance = stats.max_distance.max(hit.distance);
        } else {
            // Only for an empty `from`, which build_mapping rejects; keeps one row per vertex.
            builder.push_row(&mut []);
        }
    }
    (builder.finish(), stats)
}
