//! Mesh of the fabric layer: topology (fixed) and geometry (from node positions).
//!
//! Two layouts share one interface: the structured box (indices i along x, the flow length;
//! j along y, the thickness, j = 0 at the interface side; k along z) and a layered mesh over an
//! imported surface ([`crate::layered`]: surface node v, level j; surface element e, layer j).
//! Both are node columns over a base surface, which is what the solver relies on; the box keeps
//! its own numbering so that its results do not move. A 2D mesh is one layer of cells of
//! thickness `width` with a single layer of nodes (z = 0); its faces are edges times the width.

use crate::dual::Real;
use crate::setup::Side;

pub type Vec3 = [f64; 3];

/// What lies on the other side of a face.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Neighbour {
    Cell(usize),
    Boundary(Side),
}

/// A face, oriented out of its owner. 2D faces use `nodes[0..2]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Face {
    pub owner: usize,
    pub neighbour: Neighbour,
    pub nodes: [usize; 4],
}

/// How nodes and cells are numbered.
#[derive(Debug, Clone)]
pub enum Layout {
    /// The structured box: node (i, j, k), cell (i, j, k).
    Box,
    /// Layers over a surface of `elements` (quads in 3D, segments in 2D): node v + nv j, cell
    /// e + ne j.
    Layered(Box<LayeredLayout>),
}

/// The numbering of a layered mesh.
#[derive(Debug, Clone)]
pub struct LayeredLayout {
    pub surface_nodes: usize,
    pub elements: Vec<Vec<usize>>,
    /// Cell corners (the first `cell_counts[c]` used: 4 quad, 6 prism, 8 hexahedron).
    pub cells: Vec<[usize; 8]>,
    pub cell_counts: Vec<u8>,
    /// Corners of each face (2 edge, 3 triangle, 4 quad).
    pub face_counts: Vec<u8>,
    /// Surface elements around each surface node, ascending.
    pub around: Vec<Vec<usize>>,
}

/// Mesh connectivity; independent of where the nodes are.
#[derive(Debug, Clone)]
pub struct Topology {
    pub dim: usize,
    /// Box only: cells along x (a layered mesh: its surface element count).
    pub nx: usize,
    /// Cells through the thickness (layers).
    pub ny: usize,
    /// Box only: cells along z, 1 in 2D (a layered mesh: 1).
    pub nz: usize,
    pub faces: Vec<Face>,
    /// Faces of each cell (indices into `faces`).
    pub cell_faces: Vec<Vec<usize>>,
    pub layout: Layout,
}

impl Topology {
    pub fn new(dim: usize, nx: usize, ny: usize, nz: usize) -> Topology {
        let mut t = Topology { dim, nx, ny, nz, faces: Vec::new(), cell_faces: Vec::new(), layout: Layout::Box };
        t.build_faces();
        t
    }

    /// The topology of a layered mesh (hexahedra and prisms in 3D, quads in 2D); each side
    /// face gets the boundary side `side_of_edge(edge)` of its surface edge.
    pub fn layered(
        mesh: &crate::layered::LayeredMesh,
        surface: &crate::surface::Surface,
        side_of_edge: &[Side],
    ) -> Topology {
        use crate::layered::Across;
        let mut faces = Vec::with_capacity(mesh.faces.len());
        for f in &mesh.faces {
            let neighbour = match f.across {
                Across::Cell(n) => Neighbour::Cell(n),
                Across::Base => Neighbour::Boundary(Side::Bottom),
                Across::Top => Neighbour::Boundary(Side::Top),
                Across::Side { edge } => Neighbour::Boundary(side_of_edge[edge]),
            };
            let mut nodes = [0; 4];
            nodes[..f.nodes.len()].copy_from_slice(&f.nodes);
            faces.push(Face { owner: f.owner, neighbour, nodes });
        }
        let mut around = vec![Vec::new(); surface.nodes.len()];
        for (e, el) in surface.elements.iter().enumerate() {
            for &v in el {
                around[v].push(e);
            }
        }
        let cells = mesh
            .cells
            .iter()
            .map(|c| {
                let mut a = [0; 8];
                a[..c.len()].copy_from_slice(c);
                a
            })
            .collect();
        let layout = LayeredLayout {
            surface_nodes: surface.nodes.len(),
            elements: surface.elements.clone(),
            cells,
            cell_counts: mesh.cells.iter().map(|c| c.len() as u8).collect(),
            face_counts: mesh.faces.iter().map(|f| f.nodes.len() as u8).collect(),
            around,
        };
        Topology {
            dim: mesh.dim,
            nx: surface.elements.len(),
            ny: mesh.layers,
            nz: 1,
            faces,
            cell_faces: mesh.cell_faces.clone(),
            layout: Layout::Layered(Box::new(layout)),
        }
    }

    /// Number of node columns (interface vertices).
    pub fn column_count(&self) -> usize {
        match &self.layout {
            Layout::Box => (self.nx + 1) * self.node_layers(),
            Layout::Layered(l) => l.surface_nodes,
        }
    }

    /// Node at level j of column v.
    #[inline]
    pub fn column_node(&self, v: usize, j: usize) -> usize {
        match &self.layout {
            Layout::Box => self.node(v % (self.nx + 1), j, v / (self.nx + 1)),
            Layout::Layered(l) => v + l.surface_nodes * j,
        }
    }

    /// (column, level) of a node.
    #[inline]
    pub fn node_column(&self, n: usize) -> (usize, usize) {
        match &self.layout {
            Layout::Box => {
                let layer = self.nx + 1;
                let (i, j, k) = (n % layer, (n / layer) % (self.ny + 1), n / (layer * (self.ny + 1)));
                (i + layer * k, j)
            }
            Layout::Layered(l) => (n % l.surface_nodes, n / l.surface_nodes),
        }
    }

    /// Cells of layer j beside column v, ascending.
    pub fn cells_beside(&self, v: usize, j: usize) -> impl Iterator<Item = usize> + '_ {
        let (box_cells, layered) = match &self.layout {
            Layout::Box => {
                let (i, k) = (v % (self.nx + 1), v / (self.nx + 1));
                let ks = if self.dim == 2 { 0..1 } else { k.saturating_sub(1)..(k + 1).min(self.nz) };
                let is = i.saturating_sub(1)..(i + 1).min(self.nx);
                (Some(ks.flat_map(move |kk| is.clone().map(move |ii| self.cell(ii, j, kk)))), None)
            }
            Layout::Layered(l) => (None, Some(l.around[v].iter().map(move |&e| e + l.elements.len() * j))),
        };
        box_cells.into_iter().flatten().chain(layered.into_iter().flatten())
    }

    /// Interface elements over the columns: segments (2D) or quads (3D) of column indices.
    pub fn interface_elements(&self) -> Vec<Vec<usize>> {
        match &self.layout {
            Layout::Box => {
                let nx = self.nx;
                if self.dim == 2 {
                    (0..nx).map(|i| vec![i, i + 1]).collect()
                } else {
                    let v = |i: usize, k: usize| i + (nx + 1) * k;
                    (0..self.nz)
                        .flat_map(|k| (0..nx).map(move |i| vec![v(i, k), v(i + 1, k), v(i + 1, k + 1), v(i, k + 1)]))
                        .collect()
                }
            }
            Layout::Layered(l) => l.elements.clone(),
        }
    }

    /// Node layers along z: 1 in 2D, nz + 1 in 3D.
    pub fn node_layers(&self) -> usize {
        if self.dim == 2 {
            1
        } else {
            self.nz + 1
        }
    }
    pub fn node_count(&self) -> usize {
        self.column_count() * (self.ny + 1)
    }
    pub fn cell_count(&self) -> usize {
        self.nx * self.ny * self.nz
    }
    pub fn node(&self, i: usize, j: usize, k: usize) -> usize {
        i + (self.nx + 1) * (j + (self.ny + 1) * k)
    }
    pub fn cell(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.nx * (j + self.ny * k)
    }
    /// (i, j, k) of a box cell; (surface element, layer, 0) of a layered one.
    pub fn cell_ijk(&self, c: usize) -> [usize; 3] {
        match &self.layout {
            Layout::Box => [c % self.nx, (c / self.nx) % self.ny, c / (self.nx * self.ny)],
            Layout::Layered(_) => [c % self.nx, c / self.nx, 0],
        }
    }

    /// The cell of layer j over the same base element as cell `c` (its column of cells).
    pub fn cell_in_layer(&self, c: usize, j: usize) -> usize {
        match &self.layout {
            Layout::Box => {
                let [i, _, k] = self.cell_ijk(c);
                self.cell(i, j, k)
            }
            Layout::Layered(_) => c % self.nx + self.nx * j,
        }
    }

    /// The column of the cell's first corner and the cell's layer.
    pub fn cell_column_layer(&self, c: usize) -> (usize, usize) {
        let (v, _) = self.node_column(self.cell_node_array(c)[0]);
        (v, self.cell_ijk(c)[1])
    }

    /// Nodes of a cell: 2D quad counter-clockwise (4), 3D hexahedron in VTK order (8).
    pub fn cell_nodes(&self, c: usize) -> Vec<usize> {
        self.cell_node_array(c)[..self.cell_node_count(c)].to_vec()
    }

    /// The nodes of a cell without allocating: the first `cell_node_count(c)` are used.
    pub fn cell_node_array(&self, c: usize) -> [usize; 8] {
        if let Layout::Layered(l) = &self.layout {
            return l.cells[c];
        }
        let [i, j, k] = self.cell_ijk(c);
        let layer =
            |k| [self.node(i, j, k), self.node(i + 1, j, k), self.node(i + 1, j + 1, k), self.node(i, j + 1, k)];
        let bottom = layer(if self.dim == 2 { 0 } else { k });
        let top = if self.dim == 2 { [0; 4] } else { layer(k + 1) };
        [bottom[0], bottom[1], bottom[2], bottom[3], top[0], top[1], top[2], top[3]]
    }

    /// Corners of cell `c`: 4 in 2D, 8 for a hexahedron, 6 for a prism.
    pub fn cell_node_count(&self, c: usize) -> usize {
        match &self.layout {
            Layout::Layered(l) => l.cell_counts[c] as usize,
            Layout::Box if self.dim == 2 => 4,
            Layout::Box => 8,
        }
    }

    /// Corners of face `f`: 2 in 2D (an edge), 4 for a quad, 3 for a triangle.
    pub fn face_node_count(&self, f: usize) -> usize {
        match &self.layout {
            Layout::Layered(l) => l.face_counts[f] as usize,
            Layout::Box if self.dim == 2 => 2,
            Layout::Box => 4,
        }
    }

    /// Interface vertices (the bottom nodes), in interface order: i + (nx + 1) k.
    pub fn interface_nodes(&self) -> Vec<usize> {
        (0..self.column_count()).map(|v| self.column_node(v, 0)).collect()
    }

    /// The node column (bottom to top) above interface vertex `v`.
    pub fn column_nodes(&self, v: usize) -> impl Iterator<Item = usize> + '_ {
        (0..=self.ny).map(move |j| self.column_node(v, j))
    }

    fn push_face(&mut self, owner: usize, neighbour: Neighbour, nodes: [usize; 4]) {
        let f = self.faces.len();
        self.faces.push(Face { owner, neighbour, nodes });
        self.cell_faces[owner].push(f);
        if let Neighbour::Cell(n) = neighbour {
            self.cell_faces[n].push(f);
        }
    }

    fn build_faces(&mut self) {
        self.cell_faces = vec![Vec::new(); self.cell_count()];
        let (nx, ny, nz) = (self.nx, self.ny, self.nz);
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..=nx {
                    // x-face at node index i; +x orientation is nodes (j, j+1) in 2D.
                    let plus = if self.dim == 2 {
                        [self.node(i, j, 0), self.node(i, j + 1, 0), 0, 0]
                    } else {
                        [self.node(i, j, k), self.node(i, j + 1, k), self.node(i, j + 1, k + 1), self.node(i, j, k + 1)]
                    };
                    if i == 0 {
                        self.push_face(self.cell(0, j, k), Neighbour::Boundary(Side::Left), self.reversed(plus));
                    } else if i == nx {
                        self.push_face(self.cell(nx - 1, j, k), Neighbour::Boundary(Side::Right), plus);
                    } else {
                        self.push_face(self.cell(i - 1, j, k), Neighbour::Cell(self.cell(i, j, k)), plus);
                    }
                }
            }
        }
        for k in 0..nz {
            for j in 0..=ny {
                for i in 0..nx {
                    // y-face at node index j; +y orientation.
                    let plus = if self.dim == 2 {
                        [self.node(i + 1, j, 0), self.node(i, j, 0), 0, 0]
                    } else {
                        [self.node(i, j, k), self.node(i, j, k + 1), self.node(i + 1, j, k + 1), self.node(i + 1, j, k)]
                    };
                    if j == 0 {
                        self.push_face(self.cell(i, 0, k), Neighbour::Boundary(Side::Bottom), self.reversed(plus));
                    } else if j == ny {
                        self.push_face(self.cell(i, ny - 1, k), Neighbour::Boundary(Side::Top), plus);
                    } else {
                        self.push_face(self.cell(i, j - 1, k), Neighbour::Cell(self.cell(i, j, k)), plus);
                    }
                }
            }
        }
        if self.dim == 3 {
            for k in 0..=nz {
                for j in 0..ny {
                    for i in 0..nx {
                        let plus = [
                            self.node(i, j, k),
                            self.node(i + 1, j, k),
                            self.node(i + 1, j + 1, k),
                            self.node(i, j + 1, k),
                        ];
                        if k == 0 {
                            self.push_face(self.cell(i, j, 0), Neighbour::Boundary(Side::Front), self.reversed(plus));
                        } else if k == nz {
                            self.push_face(self.cell(i, j, nz - 1), Neighbour::Boundary(Side::Back), plus);
                        } else {
                            self.push_face(self.cell(i, j, k - 1), Neighbour::Cell(self.cell(i, j, k)), plus);
                        }
                    }
                }
            }
        }
    }

    fn reversed(&self, n: [usize; 4]) -> [usize; 4] {
        if self.dim == 2 {
            [n[1], n[0], 0, 0]
        } else {
            [n[0], n[3], n[2], n[1]]
        }
    }
}

/// Cell volumes and centres, face area vectors and centres at one instant.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Geometry {
    pub nodes: Vec<Vec3>,
    pub volume: Vec<f64>,
    pub centre: Vec<Vec3>,
    /// Unit normal out of the owner.
    pub normal: Vec<Vec3>,
    pub area: Vec<f64>,
    pub face_centre: Vec<Vec3>,
}

impl Geometry {
    /// Geometry of `topo` with node positions `nodes`; `width` is the z extent of a 2D mesh.
    pub fn new(topo: &Topology, nodes: Vec<Vec3>, width: f64) -> Geometry {
        let nc = topo.cell_count();
        let mut g = Geometry {
            nodes,
            volume: vec![0.0; nc],
            centre: vec![[0.0; 3]; nc],
            normal: vec![[0.0; 3]; topo.faces.len()],
            area: vec![0.0; topo.faces.len()],
            face_centre: vec![[0.0; 3]; topo.faces.len()],
        };
        g.update(topo, width);
        g
    }

    /// Recomputes the volumes, centres, areas and normals from `nodes` in place (no allocation
    /// once the buffers have their sizes: the columns' Newton moves the nodes every iteration).
    pub fn update(&mut self, topo: &Topology, width: f64) {
        let nc = topo.cell_count();
        let g = self;
        g.volume.resize(nc, 0.0);
        g.centre.resize(nc, [0.0; 3]);
        g.normal.resize(topo.faces.len(), [0.0; 3]);
        g.area.resize(topo.faces.len(), 0.0);
        g.face_centre.resize(topo.faces.len(), [0.0; 3]);
        let mut pts = [[0.0; 3]; 8];
        for c in 0..nc {
            let corners = topo.cell_node_array(c);
            let count = topo.cell_node_count(c);
            for (p, &n) in pts.iter_mut().zip(&corners[..count]) {
                *p = g.nodes[n];
            }
            let (volume, centre) = cell_volume_centre(topo.dim, &pts[..count], width);
            g.volume[c] = volume;
            g.centre[c] = centre;
        }
        for (f, face) in topo.faces.iter().enumerate() {
            let count = topo.face_node_count(f);
            for (p, &n) in pts.iter_mut().zip(&face.nodes[..count]) {
                *p = g.nodes[n];
            }
            let (area, normal, centre) = face_area_normal_centre(topo.dim, &pts[..count], width);
            g.area[f] = area;
            g.normal[f] = normal;
            g.face_centre[f] = centre;
        }
    }

    /// Distance from the centre of `cell` to face `f`, along the face normal.
    pub fn normal_distance(&self, cell: usize, f: usize) -> f64 {
        dot(sub(self.face_centre[f], self.centre[cell]), self.normal[f]).abs()
    }
}

#[inline]
pub fn sub<S: Real>(a: [S; 3], b: [S; 3]) -> [S; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
#[inline]
pub fn dot<S: Real>(a: [S; 3], b: [S; 3]) -> S {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
#[inline]
pub fn cross<S: Real>(a: [S; 3], b: [S; 3]) -> [S; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
#[inline]
pub fn norm<S: Real>(a: [S; 3]) -> S {
    dot(a, a).sqrt()
}
#[inline]
pub fn scale<S: Real>(a: [S; 3], s: S) -> [S; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}
#[inline]
fn mean<S: Real>(p: &[[S; 3]]) -> [S; 3] {
    let mut m = [S::constant(0.0); 3];
    for q in p {
        for d in 0..3 {
            m[d] = m[d] + q[d];
        }
    }
    let w = 1.0 / p.len() as f64;
    [m[0].scale(w), m[1].scale(w), m[2].scale(w)]
}

/// Volume and centre of a cell with corners `pts` (2D quad counter-clockwise times `width`;
/// 3D hexahedron in VTK order, or prism: base triangle counter-clockwise about the direction
/// to its top triangle, then the top).
pub fn cell_volume_centre<S: Real>(dim: usize, pts: &[[S; 3]], width: f64) -> (S, [S; 3]) {
    let mut centre = mean(pts);
    if dim == 2 {
        centre[2] = S::constant(0.5 * width);
        (quad_area(pts).scale(width), centre)
    } else {
        (solid_volume(pts, centre), centre)
    }
}

/// Area, unit normal and centre of a face with nodes `pts` (2D: an edge times `width`).
pub fn face_area_normal_centre<S: Real>(dim: usize, pts: &[[S; 3]], width: f64) -> (S, [S; 3], [S; 3]) {
    let (s, centre) = if dim == 2 {
        let (a, b) = (pts[0], pts[1]);
        let half = S::constant(0.5);
        (
            [(b[1] - a[1]).scale(width), -(b[0] - a[0]).scale(width), S::constant(0.0)],
            [half * (a[0] + b[0]), half * (a[1] + b[1]), S::constant(0.5 * width)],
        )
    } else if pts.len() == 3 {
        let c = cross(sub(pts[1], pts[0]), sub(pts[2], pts[0]));
        ([c[0].scale(0.5), c[1].scale(0.5), c[2].scale(0.5)], mean(pts))
    } else {
        let p = [pts[0], pts[1], pts[2], pts[3]];
        (quad_area_vector(&p), mean(&p))
    };
    let area = norm(s);
    let normal = if area.value() > 0.0 { scale(s, S::constant(1.0) / area) } else { [S::constant(0.0); 3] };
    (area, normal, centre)
}

/// Signed area of a quad in the x-y plane (positive when counter-clockwise).
#[inline]
fn quad_area<S: Real>(p: &[[S; 3]]) -> S {
    let mut a = S::constant(0.0);
    for i in 0..4 {
        let (u, v) = (p[i], p[(i + 1) % 4]);
        a = a + u[0] * v[1] - v[0] * u[1];
    }
    a.scale(0.5)
}

/// Area vector of a (possibly warped) quad: half the cross product of its diagonals.
#[inline]
fn quad_area_vector<S: Real>(p: &[[S; 3]; 4]) -> [S; 3] {
    let c = cross(sub(p[2], p[0]), sub(p[3], p[1]));
    [c[0].scale(0.5), c[1].scale(0.5), c[2].scale(0.5)]
}

/// Signed volume of a hexahedron (VTK node order, 8 corners) or a prism (6) by the divergence
/// theorem over its faces, each quad taken as planar through its node mean.
fn solid_volume<S: Real>(p: &[[S; 3]], centre: [S; 3]) -> S {
    const HEX: [[usize; 4]; 6] = [[0, 3, 2, 1], [4, 5, 6, 7], [0, 4, 7, 3], [1, 2, 6, 5], [0, 1, 5, 4], [3, 7, 6, 2]];
    const PRISM_SIDES: [[usize; 4]; 3] = [[0, 1, 4, 3], [1, 2, 5, 4], [2, 0, 3, 5]];
    let quad = |f: &[usize; 4]| {
        let q = f.map(|n| p[n]);
        dot(sub(mean(&q), centre), quad_area_vector(&q)).scale(1.0 / 3.0)
    };
    let triangle = |f: [usize; 3]| {
        let q = f.map(|n| p[n]);
        let c = cross(sub(q[1], q[0]), sub(q[2], q[0]));
        dot(sub(mean(&q), centre), c).scale(1.0 / 6.0)
    };
    if p.len() == 6 {
        PRISM_SIDES.iter().fold(triangle([0, 2, 1]) + triangle([3, 4, 5]), |sum, f| sum + quad(f))
    } else {
        HEX.iter().fold(S::constant(0.0), |sum, f| sum + quad(f))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn box_nodes(t: &Topology, l: [f64; 3]) -> Vec<Vec3> {
        let mut nodes = vec![[0.0; 3]; t.node_count()];
        for k in 0..t.node_layers() {
            for j in 0..=t.ny {
                for i in 0..=t.nx {
                    nodes[t.node(i, j, k)] =
                        [l[0] * i as f64 / t.nx as f64, l[1] * j as f64 / t.ny as f64, l[2] * k as f64 / t.nz as f64];
                }
            }
        }
        nodes
    }

    #[test]
    fn box_volumes_and_closed_cells_2d_and_3d() {
        for (dim, nz) in [(2, 1), (3, 3)] {
            let t = Topology::new(dim, 4, 2, nz);
            let g = Geometry::new(&t, box_nodes(&t, [2.0, 1.0, 3.0]), 3.0);
            let total: f64 = g.volume.iter().sum();
            assert!((total - 6.0).abs() < 1e-12, "dim {dim}: {total}");
            // Each cell is closed: the outward area vectors sum to zero.
            for c in 0..t.cell_count() {
                let mut s = [0.0; 3];
                for &f in &t.cell_faces[c] {
                    let sign = if t.faces[f].owner == c { 1.0 } else { -1.0 };
                    for d in 0..3 {
                        s[d] += sign * g.normal[f][d] * g.area[f];
                    }
                }
                assert!(norm(s) < 1e-12, "dim {dim} cell {c}: {s:?}");
            }
            // Boundary faces point outwards.
            for (f, face) in t.faces.iter().enumerate() {
                if let Neighbour::Boundary(side) = face.neighbour {
                    let expect = match side {
                        Side::Left => [-1.0, 0.0, 0.0],
                        Side::Right => [1.0, 0.0, 0.0],
                        Side::Bottom => [0.0, -1.0, 0.0],
                        Side::Top => [0.0, 1.0, 0.0],
                        Side::Front => [0.0, 0.0, -1.0],
                        Side::Back => [0.0, 0.0, 1.0],
                        Side::Edge => unreachable!("the box has no unnamed edges"),
                    };
                    assert!(norm(sub(g.normal[f], expect)) < 1e-12, "dim {dim} face {f} {side:?}");
                }
            }
        }
    }
}
