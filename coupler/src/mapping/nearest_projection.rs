//! Nearest-projection consistent operator, with preCICE's fallback cascade (see the module doc of
//! `mapping`): nearest faces, then nearest edges, then the nearest vertex.

use protocol::mesh::InterfaceMesh;

use super::geometry::{combine, distance_2, lift, segment_parameter, triangle_barycentric, Point};
use super::index::ProjectionIndex;
use super::sparse::{SparseBuilder, SparseOperator};
use super::{MappingError, MappingStats};

/// How many nearest elements are tried before falling back (preCICE's `nnearest`).
pub const CANDIDATES: usize = 4;

/// A barycentric coordinate down to -tolerance still counts as inside: vertices that lie on a
/// shared edge or on the boundary get coordinates of -1e-17 or so from rounding.
pub const INSIDE_TOLERANCE: f64 = 1e-12;

enum Outcome {
    Projected,
    EdgeFallback,
    VertexFallback,
}

/// Rows for the vertices of `to`, columns for the vertices of `from` (which must not be empty and
/// must have elements).
pub(crate) fn consistent(
    from: &InterfaceMesh,
    to: &InterfaceMesh,
) -> Result<(SparseOperator, MappingStats), MappingError> {
    let index = ProjectionIndex::new(from)?;
    let mut builder = SparseBuilder::new(from.vertex_count(), to.vertex_count());
    let mut stats = MappingStats {
        vertices: to.vertex_count(),
        ..MappingStats::default()
    };
    let mut entries: Vec<(usize, f64)> = Vec::with_capacity(3);
    for i in 0..to.vertex_count() {
        let p = lift(to.vertex(i));
        entries.clear();
        let (outcome, distance) = project(&index, &p, &mut entries);
        match outcome {
            Outcome::Projected => stats.projected += 1,
            Outcome::EdgeFallback => stats.edge_fallbacks += 1,
            Outcome::VertexFallback => stats.vertex_fallbacks += 1,
        }
        stats.max_distance = stats.max_distance.max(distance);
        builder.push_row(&mut entries);
    }
    Ok((builder.finish(), stats))
}

/// Fills `entries` with (source vertex, weight) for point `p`; returns how, and the distance from
/// `p` to the point whose interpolated value it takes.
fn project(index: &ProjectionIndex, p: &Point, entries: &mut Vec<(usize, f64)>) -> (Outcome, f64) {
    for hit in index.nearest_triangles(p).take(CANDIDATES) {
        let t = &index.triangles()[hit.index];
        if let Some(w) = triangle_barycentric(p, &t.corners[0], &t.corners[1], &t.corners[2]) {
            if w.iter().all(|&x| x >= -INSIDE_TOLERANCE) {
                entries.extend(t.nodes.iter().copied().zip(w));
                return (
                    Outcome::Projected,
                    distance_2(p, &combine(&t.corners, &w)).sqrt(),
                );
            }
        }
    }
    let has_faces = !index.triangles().is_empty();
    for hit in index.nearest_segments(p).take(CANDIDATES) {
        let s = &index.segments()[hit.index];
        if let Some(t) = segment_parameter(p, &s.corners[0], &s.corners[1]) {
            if (-INSIDE_TOLERANCE..=1.0 + INSIDE_TOLERANCE).contains(&t) {
                let w = [1.0 - t, t];
                entries.extend(s.nodes.iter().copied().zip(w));
                let outcome = if has_faces {
                    Outcome::EdgeFallback
                } else {
                    Outcome::Projected
                };
                return (outcome, distance_2(p, &combine(&s.corners, &w)).sqrt());
            }
        }
    }
    match index.nearest_vertex(p) {
        Some(hit) => {
            entries.push((hit.index, 1.0));
            (Outcome::VertexFallback, hit.distance)
        }
        // Only for an empty `from`, which build_mapping rejects: an empty row.
        None => (Outcome::VertexFallback, 0.0),
    }
}
