//! A layered preform mesh: `layers` cells through the thickness over a [`Surface`], extruded
//! along the averaged node normals (prisms over triangles, hexahedra over quads, quads over the
//! segments of a 2D polyline). Node columns run along the normals, so the fabric's column model
//! applies per surface node unchanged (DESIGN.md 7).
//!
//! Numbering: node (v, j) = v + nv j for surface node v and node level j (0 on the core);
//! cell (e, j) = e + ne j for surface element e and layer j.

use crate::mesh::{cross, dot, norm, scale, sub, Geometry, Vec3};
use crate::surface::{Surface, SurfaceError};

/// What lies on the other side of a face of a layered mesh.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Across {
    Cell(usize),
    /// The base surface (on the core).
    Base,
    /// The top surface (on the mould).
    Top,
    /// A side face on boundary edge `edge` of the surface (index into `LayeredMesh::edges`).
    Side {
        edge: usize,
    },
}

/// A face, oriented out of its owner; `nodes` has 2 (2D), 3 or 4 entries.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LayeredFace {
    pub owner: usize,
    pub across: Across,
    pub nodes: Vec<usize>,
}

/// Why a layered mesh cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LayeredError {
    #[error(transparent)]
    Surface(#[from] SurfaceError),
    #[error("thickness {0} m at surface node {1}: it must be positive and finite")]
    Thickness(f64, usize),
    #[error("layers = 0: at least one layer of cells")]
    Layers,
}

/// Topology of a layered mesh (fixed while the nodes move).
#[derive(Debug, Clone, PartialEq)]
pub struct LayeredMesh {
    pub dim: usize,
    pub layers: usize,
    pub surface_nodes: usize,
    /// Corner nodes of each cell: the element's nodes at level j, then at level j + 1 (in 2D
    /// the quad a_j, b_j, b_{j+1}, a_{j+1}, counter-clockwise).
    pub cells: Vec<Vec<usize>>,
    pub faces: Vec<LayeredFace>,
    pub cell_faces: Vec<Vec<usize>>,
    /// The surface's edges (nodes as run by their first element; in 2D `[node, _]`).
    pub edges: Vec<[usize; 2]>,
    /// Base element of each cell.
    pub element_of_cell: Vec<usize>,
}

impl LayeredMesh {
    /// The layered topology over `surface`.
    pub fn new(surface: &Surface, layers: usize) -> Result<LayeredMesh, LayeredError> {
        if layers == 0 {
            return Err(LayeredError::Layers);
        }
        let (nv, ne) = (surface.nodes.len(), surface.elements.len());
        let node = |v: usize, j: usize| v + nv * j;
        let cells: Vec<Vec<usize>> = (0..layers)
            .flat_map(|j| surface.elements.iter().map(move |el| (j, el)))
            .map(|(j, el)| {
                if surface.dim == 2 {
                    vec![node(el[0], j), node(el[1], j), node(el[1], j + 1), node(el[0], j + 1)]
                } else {
                    el.iter().map(|&v| node(v, j)).chain(el.iter().map(|&v| node(v, j + 1))).collect()
                }
            })
            .collect();
        let mut mesh = LayeredMesh {
            dim: surface.dim,
            layers,
            surface_nodes: nv,
            cells,
            faces: Vec::new(),
            cell_faces: vec![Vec::new(); ne * layers],
            edges: Vec::new(),
            element_of_cell: (0..layers).flat_map(|_| 0..ne).collect(),
        };
        let edges = surface.edges()?;
        mesh.edges = edges.iter().map(|e| e.nodes).collect();
        for j in 0..layers {
            for (k, edge) in edges.iter().enumerate() {
                let owner = edge.elements[0] + ne * j;
                let across = match edge.elements.get(1) {
                    Some(&other) => Across::Cell(other + ne * j),
                    None => Across::Side { edge: k },
                };
                let [a, b] = edge.nodes;
                let nodes = if surface.dim == 2 {
                    // the face at a segment's end faces along the segment (+90 degrees from
                    // its normal), at its start against it
                    if b == usize::MAX {
                        vec![node(a, j), node(a, j + 1)]
                    } else {
                        vec![node(a, j + 1), node(a, j)]
                    }
                } else {
                    vec![node(a, j), node(b, j), node(b, j + 1), node(a, j + 1)]
                };
                mesh.push(owner, across, nodes);
            }
        }
        for j in 0..=layers {
            for (e, el) in surface.elements.iter().enumerate() {
                let level: Vec<usize> = el.iter().map(|&v| node(v, j)).collect();
                // an element's own order faces along its normal (up the layers)
                let up = if surface.dim == 2 { vec![level[1], level[0]] } else { level.clone() };
                let down: Vec<usize> = up.iter().rev().copied().collect();
                match j {
                    0 => mesh.push(e, Across::Base, down),
                    j if j == layers => mesh.push(e + ne * (j - 1), Across::Top, up),
                    j => mesh.push(e + ne * (j - 1), Across::Cell(e + ne * j), up),
                }
            }
        }
        Ok(mesh)
    }

    fn push(&mut self, owner: usize, across: Across, nodes: Vec<usize>) {
        let f = self.faces.len();
        self.cell_faces[owner].push(f);
        if let Across::Cell(n) = across {
            self.cell_faces[n].push(f);
        }
        self.faces.push(LayeredFace { owner, across, nodes });
    }

    pub fn node_count(&self) -> usize {
        self.surface_nodes * (self.layers + 1)
    }
    pub fn cell_count(&self) -> usize {
        self.cells.len()
    }

    /// The node column (base to top) over surface node `v`.
    pub fn column_nodes(&self, v: usize) -> impl Iterator<Item = usize> + '_ {
        (0..=self.layers).map(move |j| v + self.surface_nodes * j)
    }

    /// Node positions: surface node v moved by `thickness[v]` along its averaged normal, the
    /// levels evenly through the thickness.
    pub fn extrude(&self, surface: &Surface, thickness: &[f64]) -> Result<Vec<Vec3>, LayeredError> {
        if let Some((v, &h)) = thickness.iter().enumerate().find(|(_, h)| !(h.is_finite() && **h > 0.0)) {
            return Err(LayeredError::Thickness(h, v));
        }
        let normals = surface.node_normals();
        let mut nodes = vec![[0.0; 3]; self.node_count()];
        for j in 0..=self.layers {
            let s = j as f64 / self.layers as f64;
            for v in 0..self.surface_nodes {
                let p = surface.nodes[v];
                let d = scale(normals[v], thickness[v] * s);
                nodes[v + self.surface_nodes * j] = [p[0] + d[0], p[1] + d[1], p[2] + d[2]];
            }
        }
        Ok(nodes)
    }

    /// Cell volumes and centres, face areas, normals and centres at node positions `nodes`
    /// (`width`: the z extent of a 2D mesh).
    pub fn geometry(&self, nodes: Vec<Vec3>, width: f64) -> Geometry {
        let face_geometry: Vec<(f64, Vec3, Vec3)> =
            self.faces.iter().map(|f| self.face_area_normal_centre(&nodes, &f.nodes, width)).collect();
        let mut volume = vec![0.0; self.cell_count()];
        let mut centre = vec![[0.0; 3]; self.cell_count()];
        for c in 0..self.cell_count() {
            let pts: Vec<Vec3> = self.cells[c].iter().map(|&n| nodes[n]).collect();
            let mut m = mean(&pts);
            if self.dim == 2 {
                m[2] = 0.5 * width;
            }
            // divergence theorem over the cell's faces, each planar through its node mean
            volume[c] = self.cell_faces[c].iter().fold(0.0, |sum, &f| {
                let (area, normal, fc) = face_geometry[f];
                let sign = if self.faces[f].owner == c { 1.0 } else { -1.0 };
                sum + sign * area * dot(sub(fc, m), normal) / self.dim as f64
            });
            centre[c] = m;
        }
        Geometry {
            nodes,
            volume,
            centre,
            normal: face_geometry.iter().map(|g| g.1).collect(),
            area: face_geometry.iter().map(|g| g.0).collect(),
            face_centre: face_geometry.iter().map(|g| g.2).collect(),
        }
    }

    fn face_area_normal_centre(&self, nodes: &[Vec3], face: &[usize], width: f64) -> (f64, Vec3, Vec3) {
        let p: Vec<Vec3> = face.iter().map(|&n| nodes[n]).collect();
        let (s, mut c) = match p.len() {
            2 => {
                let t = sub(p[1], p[0]);
                ([t[1] * width, -t[0] * width, 0.0], mean(&p))
            }
            3 => (scale(cross(sub(p[1], p[0]), sub(p[2], p[0])), 0.5), mean(&p)),
            _ => (scale(cross(sub(p[2], p[0]), sub(p[3], p[1])), 0.5), mean(&p)),
        };
        if self.dim == 2 {
            c[2] = 0.5 * width;
        }
        let area = norm(s);
        (area, if area > 0.0 { scale(s, 1.0 / area) } else { [0.0; 3] }, c)
    }
}

fn mean(p: &[Vec3]) -> Vec3 {
    let w = 1.0 / p.len() as f64;
    p.iter().fold([0.0; 3], |m, q| [m[0] + w * q[0], m[1] + w * q[1], m[2] + w * q[2]])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{Neighbour, Topology};
    use crate::setup::Side;
    use std::collections::BTreeMap;

    fn closed(mesh: &LayeredMesh, g: &Geometry) {
        for c in 0..mesh.cell_count() {
            let mut s = [0.0; 3];
            for &f in &mesh.cell_faces[c] {
                let sign = if mesh.faces[f].owner == c { 1.0 } else { -1.0 };
                for d in 0..3 {
                    s[d] += sign * g.normal[f][d] * g.area[f];
                }
            }
            let size = g.volume[c].powf(2.0 / 3.0);
            assert!(norm(s) < 1e-12 * size, "cell {c} not closed: {s:?}");
            assert!(g.volume[c] > 0.0, "cell {c} volume {}", g.volume[c]);
        }
    }

    /// The box made as a structured surface extruded along +y has today's cells and faces: the
    /// same volumes, centres and face area vectors per (i, j, k) to round-off.
    #[test]
    fn box_surface_reproduces_the_structured_box() {
        for (dim, nz) in [(2, 1), (3, 3)] {
            let (nx, ny, l, h, w, bottom) = (5, 3, 0.3, 0.004, 0.05, 0.001);
            let surface = Surface::structured(dim, nx, nz, l, w, bottom);
            let mesh = LayeredMesh::new(&surface, ny).expect("valid test input");
            let nodes = mesh.extrude(&surface, &vec![h; surface.nodes.len()]).expect("valid test input");
            let g = mesh.geometry(nodes, w);
            closed(&mesh, &g);
            let topo = Topology::new(dim, nx, ny, nz);
            let mut box_nodes = vec![[0.0; 3]; topo.node_count()];
            for k in 0..topo.node_layers() {
                for j in 0..=ny {
                    for i in 0..=nx {
                        let z = if dim == 2 { 0.0 } else { w * k as f64 / nz as f64 };
                        box_nodes[topo.node(i, j, k)] =
                            [l * i as f64 / nx as f64, bottom + h * j as f64 / ny as f64, z];
                    }
                }
            }
            let b = Geometry::new(&topo, box_nodes, w);
            for c in 0..topo.cell_count() {
                let [i, j, k] = topo.cell_ijk(c);
                let ours = (i + nx * k) + nx * nz * j;
                assert!((g.volume[ours] - b.volume[c]).abs() < 1e-12 * b.volume[c], "dim {dim} cell {c}");
                assert!(norm(sub(g.centre[ours], b.centre[c])) < 1e-14, "dim {dim} cell {c}");
            }
            // the same faces: keyed by the cells on both sides (in box numbering) and the side
            let box_cell = |ours: usize| {
                let (e, j) = (ours % (nx * nz), ours / (nx * nz));
                topo.cell(e % nx, j, e / nx)
            };
            let key_of = |owner: usize, other: Option<usize>, side: Option<Side>| {
                let o = other.unwrap_or(usize::MAX);
                (owner.min(o), owner.max(o), side.map(|s| s as usize))
            };
            let mut theirs = BTreeMap::new();
            for (f, face) in topo.faces.iter().enumerate() {
                let (other, side) = match face.neighbour {
                    Neighbour::Cell(n) => (Some(n), None),
                    Neighbour::Boundary(s) => (None, Some(s)),
                };
                let sign = if other.is_some_and(|n| n < face.owner) { -1.0 } else { 1.0 };
                let prev = theirs.insert(key_of(face.owner, other, side), scale(b.normal[f], sign * b.area[f]));
                assert!(prev.is_none());
            }
            assert_eq!(theirs.len(), mesh.faces.len(), "dim {dim}");
            for (f, face) in mesh.faces.iter().enumerate() {
                let owner = box_cell(face.owner);
                let [i, _, k] = topo.cell_ijk(owner);
                let (other, side) = match face.across {
                    Across::Cell(n) => (Some(box_cell(n)), None),
                    Across::Base => (None, Some(Side::Bottom)),
                    Across::Top => (None, Some(Side::Top)),
                    Across::Side { .. } => {
                        let n = g.normal[f];
                        let side = if n[0] < -0.5 {
                            Side::Left
                        } else if n[0] > 0.5 {
                            Side::Right
                        } else if n[2] < -0.5 {
                            Side::Front
                        } else {
                            Side::Back
                        };
                        assert!(matches!(
                            (side, i, k),
                            (Side::Left, 0, _) | (Side::Right, 4, _) | (Side::Front, _, 0) | (Side::Back, _, 2)
                        ));
                        (None, Some(side))
                    }
                };
                let sign = if other.is_some_and(|n| n < owner) { -1.0 } else { 1.0 };
                let expect = theirs[&key_of(owner, other, side)];
                let ours = scale(g.normal[f], sign * g.area[f]);
                assert!(norm(sub(ours, expect)) < 1e-12 * g.area[f], "dim {dim} face {f}: {ours:?} vs {expect:?}");
            }
        }
    }

    /// A closed ring of quads (radius r, width w) extruded by h: every averaged normal is
    /// radial, so each cell is the exact prism between the chords at r and r + h, volume
    /// sin(2 pi / n) ((r + h)^2 - r^2) w / 2.
    #[test]
    fn ring_extruded_along_node_normals_has_the_polygonal_annulus_volume() {
        let (n, nz, r, h, w) = (24, 2, 0.1, 0.005, 0.05);
        let node = |i: usize, k: usize| i % n + n * k;
        let nodes = (0..=nz)
            .flat_map(|k| (0..n).map(move |i| (i, k)))
            .map(|(i, k)| {
                let a = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
                [r * a.cos(), r * a.sin(), w * k as f64 / nz as f64]
            })
            .collect();
        // outward normal: (angular step) x (z step) = radial
        let elements = (0..nz)
            .flat_map(|k| (0..n).map(move |i| vec![node(i, k), node(i + 1, k), node(i + 1, k + 1), node(i, k + 1)]))
            .collect();
        let surface = Surface { dim: 3, nodes, elements, groups: BTreeMap::new() };
        let mesh = LayeredMesh::new(&surface, 3).expect("valid test input");
        let normals = surface.node_normals();
        for (p, m) in surface.nodes.iter().zip(&normals) {
            assert!(norm(sub(scale([p[0], p[1], 0.0], 1.0 / r), *m)) < 1e-12);
        }
        let g = mesh.geometry(mesh.extrude(&surface, &vec![h; surface.nodes.len()]).expect("valid test input"), w);
        closed(&mesh, &g);
        let exact = n as f64 * 0.5 * (2.0 * std::f64::consts::PI / n as f64).sin() * ((r + h).powi(2) - r * r) * w;
        let total: f64 = g.volume.iter().sum();
        assert!((total - exact).abs() < 1e-12 * exact, "{total} vs {exact}");
        // a closed ring has no side faces except at z = 0 and z = w
        assert!(mesh.faces.iter().filter(|f| matches!(f.across, Across::Side { .. })).all(|f| {
            let z: Vec<f64> = f.nodes.iter().map(|&k| g.nodes[k][2]).collect();
            z.iter().all(|&z| z.abs() < 1e-15) || z.iter().all(|&z| (z - w).abs() < 1e-15)
        }));
    }

    /// Triangles make prisms: a triangulated square plate extruded by h has volume a^2 h.
    #[test]
    fn prisms_over_triangles_fill_the_plate() {
        let surface = {
            let mut s = Surface::structured(3, 3, 2, 0.3, 0.2, 0.0);
            s.elements = s.elements.iter().flat_map(|q| [vec![q[0], q[1], q[2]], vec![q[0], q[2], q[3]]]).collect();
            s
        };
        let mesh = LayeredMesh::new(&surface, 2).expect("valid test input");
        assert!(mesh.cells.iter().all(|c| c.len() == 6));
        let g = mesh.geometry(mesh.extrude(&surface, &vec![0.01; surface.nodes.len()]).expect("valid test input"), 1.0);
        closed(&mesh, &g);
        let total: f64 = g.volume.iter().sum();
        assert!((total - 0.3 * 0.2 * 0.01).abs() < 1e-15, "{total}");
    }

    /// The solver's geometry (mesh.rs, also the one the columns' Newton differentiates) on the
    /// layered topology agrees with this module's on prisms and hexahedra alike.
    #[test]
    fn solver_geometry_on_prisms_and_hexahedra_agrees() {
        let mut s = Surface::structured(3, 3, 2, 0.3, 0.2, 0.0);
        // half the quads split into triangles, skewed nodes
        let split: Vec<Vec<usize>> =
            s.elements
                .iter()
                .enumerate()
                .flat_map(|(e, q)| {
                    if e % 2 == 0 {
                        vec![vec![q[0], q[1], q[2]], vec![q[0], q[2], q[3]]]
                    } else {
                        vec![q.clone()]
                    }
                })
                .collect();
        s.elements = split;
        s.nodes[5][0] += 0.02;
        s.nodes[6][2] -= 0.01;
        let mesh = LayeredMesh::new(&s, 3).expect("valid test input");
        let nodes = mesh.extrude(&s, &vec![0.01; s.nodes.len()]).expect("valid test input");
        let ours = mesh.geometry(nodes.clone(), 1.0);
        closed(&mesh, &ours);
        let sides = vec![Side::Left; mesh.edges.len()];
        let topo = Topology::layered(&mesh, &s, &sides);
        let theirs = Geometry::new(&topo, nodes, 1.0);
        for c in 0..mesh.cell_count() {
            assert!((ours.volume[c] - theirs.volume[c]).abs() < 1e-14 * ours.volume[c], "cell {c}");
            assert!(norm(sub(ours.centre[c], theirs.centre[c])) < 1e-15);
        }
        for f in 0..mesh.faces.len() {
            assert!(
                (ours.area[f] - theirs.area[f]).abs() < 1e-15 && norm(sub(ours.normal[f], theirs.normal[f])) < 1e-12,
                "face {f}"
            );
        }
        let total: f64 = theirs.volume.iter().sum();
        assert!((total - 0.3 * 0.2 * 0.01).abs() < 1e-15, "{total}");
    }

    #[test]
    fn zero_thickness_and_zero_layers_are_refused() {
        let s = Surface::structured(2, 3, 1, 1.0, 1.0, 0.0);
        assert_eq!(LayeredMesh::new(&s, 0).expect_err("must be refused"), LayeredError::Layers);
        let m = LayeredMesh::new(&s, 1).expect("valid test input");
        assert_eq!(m.extrude(&s, &[1.0, 0.0, 1.0, 1.0]).expect_err("must be refused"), LayeredError::Thickness(0.0, 1));
    }
}
