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
    let mut stats = MappingStats { vertices: to.vertex_count(), ..MappingStats::default() };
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
/// `p` to the point whose interpolated value it takes. preCICE's choice (src/query/Index.cpp):
/// of the nearest elements whose projection falls inside, the closest projection; it is used
/// unless the nearest vertex is closer (ties go to the element); faces first, then edges.
fn project(index: &ProjectionIndex, p: &Point, entries: &mut Vec<(usize, f64)>) -> (Outcome, f64) {
    let vertex = index.nearest_vertex(p);
    let vertex_distance = vertex.map_or(f64::INFINITY, |h| h.distance);
    if let Some((nodes, w, d)) = closest_face_projection(index, p) {
        if d <= vertex_distance {
            entries.extend(nodes.iter().copied().zip(w));
            return (Outcome::Projected, d);
        }
    }
    if let Some((nodes, w, d)) = closest_edge_projection(index, p) {
        if d <= vertex_distance {
            entries.extend(nodes.iter().copied().zip(w));
            let outcome = if index.triangles().is_empty() { Outcome::Projected } else { Outcome::EdgeFallback };
            return (outcome, d);
        }
    }
    match vertex {
        Some(hit) => {
            entries.push((hit.index, 1.0));
            (Outcome::VertexFallback, hit.distance)
        }
        // Only for an empty `from`, which build_mapping rejects: an empty row.
        None => (Outcome::VertexFallback, 0.0),
    }
}

/// Of the `CANDIDATES` nearest triangles whose plane projection of `p` lies inside, the one
/// closest to `p` (the first on ties): nodes, weights and distance.
fn closest_face_projection(index: &ProjectionIndex, p: &Point) -> Option<([usize; 3], [f64; 3], f64)> {
    index
        .nearest_triangles(p)
        .take(CANDIDATES)
        .filter_map(|hit| {
            let t = &index.triangles()[hit.index];
            let w = triangle_barycentric(p, &t.corners[0], &t.corners[1], &t.corners[2])?;
            w.iter()
                .all(|&x| x >= -INSIDE_TOLERANCE)
                .then(|| (t.nodes, w, distance_2(p, &combine(&t.corners, &w)).sqrt()))
        })
        .fold(None, closer)
}

/// Of the `CANDIDATES` nearest segments whose line projection of `p` lies on the segment, the
/// one closest to `p` (the first on ties): nodes, weights and distance.
fn closest_edge_projection(index: &ProjectionIndex, p: &Point) -> Option<([usize; 2], [f64; 2], f64)> {
    index
        .nearest_segments(p)
        .take(CANDIDATES)
        .filter_map(|hit| {
            let s = &index.segments()[hit.index];
            let t = segment_parameter(p, &s.corners[0], &s.corners[1])?;
            let w = [1.0 - t, t];
            (-INSIDE_TOLERANCE..=1.0 + INSIDE_TOLERANCE)
                .contains(&t)
                .then(|| (s.nodes, w, distance_2(p, &combine(&s.corners, &w)).sqrt()))
        })
        .fold(None, closer)
}

/// The candidate with the smaller distance; the earlier one on ties (as std::min_element).
fn closer<N, W>(best: Option<(N, W, f64)>, next: (N, W, f64)) -> Option<(N, W, f64)> {
    match best {
        Some(b) if b.2 <= next.2 => Some(b),
        _ => Some(next),
    }
}
