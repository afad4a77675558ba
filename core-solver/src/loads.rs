//! Consistent nodal forces of surface tractions.

use crate::mesh::{Face, Mesh};
use crate::shape::{face_node_count, face_quadrature, face_shape};

/// Most nodes a face has (the 8-node quad of a hex20).
pub const MAX_FACE_NODES: usize = 8;

/// A quadrature point on a loaded face: its position, outward unit normal, the face (index in
/// the slice given to [`add_traction`]) and the face's shape-function values there (the first
/// `face_node_count` entries), to interpolate nodal data such as a pressure per vertex.
#[derive(Debug, Clone, Copy)]
pub struct SurfacePoint {
    pub x: [f64; 3],
    pub normal: [f64; 3],
    pub face: usize,
    pub shape: [f64; MAX_FACE_NODES],
}

/// Adds the consistent nodal forces of the traction `t(point)` (Pa, global frame) over `faces`
/// to `forces` (full dof vector). In 2D forces are per metre of out-of-plane width.
pub fn add_traction(mesh: &Mesh, faces: &[Face], t: impl Fn(SurfacePoint) -> [f64; 3], forces: &mut [f64]) {
    let dim = mesh.kind.dim();
    for_each_point(mesh, faces, |pt, da, w| {
        let traction = t(pt);
        for (a, &node) in faces[pt.face].nodes.iter().enumerate() {
            for i in 0..dim {
                forces[dim * node + i] += pt.shape[a] * traction[i] * da * w;
            }
        }
    });
}

/// Calls `visit(point, area element, quadrature weight)` at every quadrature point of `faces`
/// whose area element is not zero, face after face.
fn for_each_point(mesh: &Mesh, faces: &[Face], mut visit: impl FnMut(SurfacePoint, f64, f64)) {
    let kind = mesh.kind;
    let dim = kind.dim();
    let nf = face_node_count(kind);
    let (mut n, mut dn) = (vec![0.0; nf], vec![[0.0; 3]; nf]);
    for (index, face) in faces.iter().enumerate() {
        let inward = element_centroid(mesh, face.element);
        for (s, w) in face_quadrature(kind) {
            face_shape(kind, s, &mut n, &mut dn);
            let mut x = [0.0; 3];
            let (mut ts, mut tt) = ([0.0; 3], [0.0; 3]);
            for (a, &node) in face.nodes.iter().enumerate() {
                let c = mesh.coords[node];
                for i in 0..3 {
                    x[i] += n[a] * c[i];
                    ts[i] += dn[a][0] * c[i];
                    tt[i] += dn[a][1] * c[i];
                }
            }
            // Area element and normal: tangent x e_z in 2D, ts x tt in 3D.
            let mut normal = if dim == 2 { [ts[1], -ts[0], 0.0] } else { cross(ts, tt) };
            let da = norm(normal);
            if da == 0.0 {
                continue;
            }
            normal.iter_mut().for_each(|v| *v /= da);
            let to_centre = [inward[0] - x[0], inward[1] - x[1], inward[2] - x[2]];
            if dot(normal, to_centre) > 0.0 {
                normal.iter_mut().for_each(|v| *v = -*v);
            }
            let mut shape = [0.0; MAX_FACE_NODES];
            shape[..nf].copy_from_slice(&n);
            visit(SurfacePoint { x, normal, face: index, shape }, da, w);
        }
    }
}

/// One quadrature point of [`VertexPressureLoad`]: the face's nodes as interface vertices and
/// the geometry [`add_traction`] computes there.
#[derive(Debug, Clone)]
struct PressurePoint {
    vertices: [Option<usize>; MAX_FACE_NODES],
    nodes: usize,
    shape: [f64; MAX_FACE_NODES],
    normal: [f64; 3],
    da: f64,
    w: f64,
}

/// The consistent nodal forces on the interface vertices of a pressure given per vertex, with
/// the faces' geometry evaluated once: a coupling iteration only weighs the stored quadrature
/// points. It adds the same products in the same order as [`add_traction`] with the pressure
/// interpolated by the face's shape functions, so the forces are the same to the bit.
#[derive(Debug, Clone)]
pub struct VertexPressureLoad {
    dim: usize,
    vertices: usize,
    points: Vec<PressurePoint>,
}

impl VertexPressureLoad {
    /// `vertex(node)`: the interface vertex of a mesh node, if it is one.
    pub fn new(mesh: &Mesh, faces: &[Face], vertices: usize, vertex: impl Fn(usize) -> Option<usize>) -> Self {
        let mut points = Vec::new();
        for_each_point(mesh, faces, |pt, da, w| {
            let face = &faces[pt.face].nodes;
            let mut ids = [None; MAX_FACE_NODES];
            for (id, &node) in ids.iter_mut().zip(face) {
                *id = vertex(node);
            }
            points.push(PressurePoint { vertices: ids, nodes: face.len(), shape: pt.shape, normal: pt.normal, da, w });
        });
        VertexPressureLoad { dim: mesh.kind.dim(), vertices, points }
    }

    /// Forces (`dim` per interface vertex, N; N/m in 2D) of `pressure` (Pa per vertex, positive
    /// pushes into the core).
    pub fn forces(&self, pressure: &[f64]) -> Vec<f64> {
        let mut forces = Vec::with_capacity(self.dim * self.vertices);
        self.forces_into(pressure, &mut forces);
        forces
    }

    /// As [`VertexPressureLoad::forces`], into `forces` (resized; no allocation once it has the
    /// capacity).
    pub fn forces_into(&self, pressure: &[f64], forces: &mut Vec<f64>) {
        let dim = self.dim;
        forces.clear();
        forces.resize(dim * self.vertices, 0.0);
        for p in &self.points {
            let (ids, shape) = (&p.vertices[..p.nodes], &p.shape[..p.nodes]);
            let v: f64 =
                ids.iter().zip(shape).map(|(i, n)| i.and_then(|i| pressure.get(i)).map_or(0.0, |p| n * p)).sum();
            let traction = [-v * p.normal[0], -v * p.normal[1], -v * p.normal[2]];
            for (id, n) in ids.iter().zip(shape) {
                if let Some(i) = id {
                    for c in 0..dim {
                        forces[dim * i + c] += n * traction[c] * p.da * p.w;
                    }
                }
            }
        }
    }
}

fn element_centroid(mesh: &Mesh, e: usize) -> [f64; 3] {
    let nodes = mesh.element(e);
    let mut c = [0.0; 3];
    for &n in nodes {
        for (ci, xi) in c.iter_mut().zip(mesh.coords[n]) {
            *ci += xi / nodes.len() as f64;
        }
    }
    c
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}
