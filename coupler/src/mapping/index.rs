//! R-tree indices (rstar) of a mesh's vertices, edges and triangles for nearest-element queries.
//!
//! Elements are stored with their exact bounding box as the envelope and their exact point
//! distance, so `nearest_*` iterate elements in increasing true distance (rstar orders leaves by
//! `PointDistance::distance_2` and prunes with envelope distances, which are lower bounds).

use protocol::mesh::{Elements, InterfaceMesh};
use rstar::primitives::GeomWithData;
use rstar::{PointDistance, RTree, RTreeObject, AABB};

use super::geometry::{lift, point_segment_distance_2, point_triangle_distance_2, Point};
use super::MappingError;

/// A straight segment between two mesh vertices.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub nodes: [usize; 2],
    pub corners: [Point; 2],
}

/// A triangle of three mesh vertices (a given triangle, or half of a quad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Triangle {
    pub nodes: [usize; 3],
    pub corners: [Point; 3],
}

/// Shapes the index can hold.
pub trait Shape: Copy {
    fn corners(&self) -> &[Point];
    fn distance_2(&self, p: &Point) -> f64;
}

impl Shape for Segment {
    fn corners(&self) -> &[Point] {
        &self.corners
    }
    fn distance_2(&self, p: &Point) -> f64 {
        point_segment_distance_2(p, &self.corners[0], &self.corners[1])
    }
}

impl Shape for Triangle {
    fn corners(&self) -> &[Point] {
        &self.corners
    }
    fn distance_2(&self, p: &Point) -> f64 {
        point_triangle_distance_2(p, &self.corners[0], &self.corners[1], &self.corners[2])
    }
}

/// One result of a nearest query: the element's (or vertex's) index and its distance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    pub index: usize,
    pub distance: f64,
}

#[derive(Debug, Clone, Copy)]
struct Entry<S> {
    index: usize,
    shape: S,
    envelope: AABB<Point>,
}

impl<S: Shape> RTreeObject for Entry<S> {
    type Envelope = AABB<Point>;
    fn envelope(&self) -> AABB<Point> {
        self.envelope
    }
}

impl<S: Shape> PointDistance for Entry<S> {
    fn distance_2(&self, point: &Point) -> f64 {
        self.shape.distance_2(point)
    }
}

fn build_tree<S: Shape>(shapes: &[S]) -> RTree<Entry<S>> {
    let entries = shapes
        .iter()
        .enumerate()
        .map(|(index, shape)| Entry { index, shape: *shape, envelope: AABB::from_points(shape.corners()) })
        .collect();
    RTree::bulk_load(entries)
}

fn nearest<'a, S: Shape>(tree: &'a RTree<Entry<S>>, p: &Point) -> impl Iterator<Item = Hit> + 'a {
    tree.nearest_neighbor_iter_with_distance_2(p).map(|(entry, d2)| Hit { index: entry.index, distance: d2.sqrt() })
}

/// Nearest-vertex search over a mesh's vertices.
pub struct VertexIndex {
    tree: RTree<GeomWithData<Point, usize>>,
}

impl VertexIndex {
    pub fn new(mesh: &InterfaceMesh) -> Self {
        let points = (0..mesh.vertex_count()).map(|i| GeomWithData::new(lift(mesh.vertex(i)), i)).collect();
        Self { tree: RTree::bulk_load(points) }
    }

    /// The nearest vertex, `None` for an empty mesh.
    pub fn nearest(&self, p: &Point) -> Option<Hit> {
        self.tree
            .nearest_neighbor_iter_with_distance_2(p)
            .next()
            .map(|(v, d2)| Hit { index: v.data, distance: d2.sqrt() })
    }
}

/// Everything nearest-projection searches on one mesh: triangles (3D), segments, vertices.
pub struct ProjectionIndex {
    triangles: Vec<Triangle>,
    segments: Vec<Segment>,
    triangle_tree: RTree<Entry<Triangle>>,
    segment_tree: RTree<Entry<Segment>>,
    vertices: VertexIndex,
}

impl ProjectionIndex {
    /// Indexes `mesh`. 2D meshes need Edges; 3D meshes take Triangles, Quads (split along the
    /// shorter diagonal, as preCICE's setMeshQuad) or Edges. In 3D the segments are the unique
    /// sides of the faces (not the quad diagonals).
    pub fn new(mesh: &InterfaceMesh) -> Result<Self, MappingError> {
        let point = |i: u32| lift(mesh.vertex(i as usize));
        let (triangles, segments) = match (&mesh.elements, mesh.dim) {
            (Elements::None, _) => (Vec::new(), Vec::new()),
            (Elements::Edges(edges), _) => (Vec::new(), edges.iter().map(|e| segment(*e, &point)).collect()),
            (Elements::Triangles(tris), 3) => {
                let triangles: Vec<Triangle> = tris.iter().map(|t| triangle(*t, &point)).collect();
                let sides = unique_sides(tris.iter().map(|t| &t[..]));
                (triangles, sides.into_iter().map(|e| segment(e, &point)).collect())
            }
            (Elements::Quads(quads), 3) => {
                let triangles = quads.iter().flat_map(|q| split_quad(*q, &point)).collect();
                let sides = unique_sides(quads.iter().map(|q| &q[..]));
                (triangles, sides.into_iter().map(|e| segment(e, &point)).collect())
            }
            (Elements::Triangles(_), dim) | (Elements::Quads(_), dim) => {
                return Err(MappingError::UnsupportedElements {
                    mesh: mesh.name.clone(),
                    dim,
                    kind: if matches!(mesh.elements, Elements::Triangles(_)) { "Triangles" } else { "Quads" },
                    allowed: "Edges in 2D; Triangles, Quads or Edges in 3D",
                });
            }
        };
        Ok(Self {
            triangle_tree: build_tree(&triangles),
            segment_tree: build_tree(&segments),
            triangles,
            segments,
            vertices: VertexIndex::new(mesh),
        })
    }

    pub fn triangles(&self) -> &[Triangle] {
        &self.triangles
    }

    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// Triangles in increasing exact distance from `p`.
    pub fn nearest_triangles<'a>(&'a self, p: &Point) -> impl Iterator<Item = Hit> + 'a {
        nearest(&self.triangle_tree, p)
    }

    /// Segments in increasing exact distance from `p`.
    pub fn nearest_segments<'a>(&'a self, p: &Point) -> impl Iterator<Item = Hit> + 'a {
        nearest(&self.segment_tree, p)
    }

    pub fn nearest_vertex(&self, p: &Point) -> Option<Hit> {
        self.vertices.nearest(p)
    }
}

fn segment(nodes: [u32; 2], point: &impl Fn(u32) -> Point) -> Segment {
    Segment { nodes: nodes.map(|n| n as usize), corners: nodes.map(point) }
}

fn triangle(nodes: [u32; 3], point: &impl Fn(u32) -> Point) -> Triangle {
    Triangle { nodes: nodes.map(|n| n as usize), corners: nodes.map(point) }
}

/// Two triangles sharing the shorter diagonal of the quad (nodes in cyclic order).
fn split_quad(q: [u32; 4], point: &impl Fn(u32) -> Point) -> [Triangle; 2] {
    let d02 = super::geometry::distance_2(&point(q[0]), &point(q[2]));
    let d13 = super::geometry::distance_2(&point(q[1]), &point(q[3]));
    if d02 <= d13 {
        [triangle([q[0], q[1], q[2]], point), triangle([q[0], q[2], q[3]], point)]
    } else {
        [triangle([q[0], q[1], q[3]], point), triangle([q[1], q[2], q[3]], point)]
    }
}

/// The sides of closed polygons (each listed once, whatever the orientation).
fn unique_sides<'a>(polygons: impl Iterator<Item = &'a [u32]>) -> Vec<[u32; 2]> {
    let mut sides: Vec<[u32; 2]> = polygons
        .flat_map(|p| {
            (0..p.len()).map(move |k| {
                let (a, b) = (p[k], p[(k + 1) % p.len()]);
                [a.min(b), a.max(b)]
            })
        })
        .collect();
    sides.sort_unstable();
    sides.dedup();
    sides
}
