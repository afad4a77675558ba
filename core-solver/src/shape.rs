//! Element types: quadratic shape functions, quadrature rules and face tables.
//!
//! Node orderings follow CalculiX/Abaqus (CPE8, C3D20, C3D10), which are also VTK's quadratic
//! quad (23), quadratic hexahedron (25) and quadratic tetrahedron (24), so meshes go to `.inp`
//! and `.vtu` without renumbering (Gmsh's orders are mapped when a `.msh` file is read).

use serde::{Deserialize, Serialize};

/// The element families the solver knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ElementKind {
    /// 8-node serendipity quadrilateral, plane strain, 3x3 Gauss points.
    Quad8,
    /// 20-node serendipity hexahedron, 3x3x3 Gauss points.
    Hex20,
    /// 10-node quadratic tetrahedron, 4 Gauss points (CalculiX C3D10's rule).
    Tet10,
}

/// Natural coordinates of the quad8 nodes: corners counter-clockwise, then the mid-side nodes
/// of edges 1-2, 2-3, 3-4, 4-1.
const QUAD8_NODES: [[f64; 2]; 8] =
    [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0], [0.0, -1.0], [1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]];

/// Natural coordinates of the hex20 nodes (C3D20 order): corners of zeta = -1, of zeta = +1,
/// mid-edges of zeta = -1, of zeta = +1, then the four edges along zeta.
const HEX20_NODES: [[f64; 3]; 20] = [
    [-1.0, -1.0, -1.0],
    [1.0, -1.0, -1.0],
    [1.0, 1.0, -1.0],
    [-1.0, 1.0, -1.0],
    [-1.0, -1.0, 1.0],
    [1.0, -1.0, 1.0],
    [1.0, 1.0, 1.0],
    [-1.0, 1.0, 1.0],
    [0.0, -1.0, -1.0],
    [1.0, 0.0, -1.0],
    [0.0, 1.0, -1.0],
    [-1.0, 0.0, -1.0],
    [0.0, -1.0, 1.0],
    [1.0, 0.0, 1.0],
    [0.0, 1.0, 1.0],
    [-1.0, 0.0, 1.0],
    [-1.0, -1.0, 0.0],
    [1.0, -1.0, 0.0],
    [1.0, 1.0, 0.0],
    [-1.0, 1.0, 0.0],
];

/// Natural coordinates of the tet10 nodes (C3D10 order): corners at the origin and the unit
/// points, then the mid-edge nodes of edges 0-1, 1-2, 2-0, 0-3, 1-3, 2-3.
const TET10_NODES: [[f64; 3]; 10] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.5, 0.0, 0.0],
    [0.5, 0.5, 0.0],
    [0.0, 0.5, 0.0],
    [0.0, 0.0, 0.5],
    [0.5, 0.0, 0.5],
    [0.0, 0.5, 0.5],
];

/// The corner pair of each tet10 mid-edge node 4..9.
pub const TET10_EDGES: [[usize; 2]; 6] = [[0, 1], [1, 2], [2, 0], [0, 3], [1, 3], [2, 3]];

/// Tet10 faces as 6-node triangles: three corners, then the mid-edge nodes of (c0,c1), (c1,c2),
/// (c2,c0).
const TET10_FACES: [&[usize]; 4] = [&[0, 1, 2, 4, 5, 6], &[0, 1, 3, 4, 8, 7], &[1, 2, 3, 5, 9, 8], &[2, 0, 3, 6, 7, 9]];

/// 4-point rule on the unit tetrahedron (volume 1/6), exact for quadratics: the stiffness of a
/// straight-edged tet10 exactly, as CalculiX's C3D10.
const TET4_POINTS: (f64, f64) = (0.138_196_601_125_010_5, 0.585_410_196_624_968_5);

/// 6-point rule on the unit triangle (area 1/2), exact for quartics (Dunavant 1985, degree 4):
/// (a, a, 1-2a) orbits with weights relative to the area.
const TRI6_RULE: [(f64, f64); 2] =
    [(0.445_948_490_915_964_9, 0.223_381_589_678_011_47), (0.091_576_213_509_770_74, 0.109_951_743_655_321_87)];

/// Quad8 edges as [corner, mid, corner].
const QUAD8_FACES: [&[usize]; 4] = [&[0, 4, 1], &[1, 5, 2], &[2, 6, 3], &[3, 7, 0]];

/// Hex20 faces as 8-node quads: four corners in cyclic order, then the mid-edge nodes of
/// the edges (c0,c1), (c1,c2), (c2,c3), (c3,c0).
const HEX20_FACES: [&[usize]; 6] = [
    &[0, 1, 2, 3, 8, 9, 10, 11],
    &[4, 5, 6, 7, 12, 13, 14, 15],
    &[0, 1, 5, 4, 8, 17, 12, 16],
    &[1, 2, 6, 5, 9, 18, 13, 17],
    &[2, 3, 7, 6, 10, 19, 14, 18],
    &[3, 0, 4, 7, 11, 16, 15, 19],
];

/// 3-point Gauss-Legendre rule on [-1, 1]: exact for polynomials up to degree 5.
pub const GAUSS3: [(f64, f64); 3] =
    [(-0.774_596_669_241_483_4, 5.0 / 9.0), (0.0, 8.0 / 9.0), (0.774_596_669_241_483_4, 5.0 / 9.0)];

/// A point in natural coordinates with its quadrature weight.
#[derive(Debug, Clone, Copy)]
pub struct QuadPoint {
    pub xi: [f64; 3],
    pub weight: f64,
}

impl ElementKind {
    pub fn dim(self) -> usize {
        match self {
            ElementKind::Quad8 => 2,
            ElementKind::Hex20 | ElementKind::Tet10 => 3,
        }
    }

    pub fn node_count(self) -> usize {
        match self {
            ElementKind::Quad8 => 8,
            ElementKind::Hex20 => 20,
            ElementKind::Tet10 => 10,
        }
    }

    /// Natural coordinates of local node `a` (third entry 0 in 2D).
    pub fn node_xi(self, a: usize) -> [f64; 3] {
        match self {
            ElementKind::Quad8 => [QUAD8_NODES[a][0], QUAD8_NODES[a][1], 0.0],
            ElementKind::Hex20 => HEX20_NODES[a],
            ElementKind::Tet10 => TET10_NODES[a],
        }
    }

    /// Local node lists of the element's faces (edges in 2D).
    pub fn faces(self) -> &'static [&'static [usize]] {
        match self {
            ElementKind::Quad8 => &QUAD8_FACES,
            ElementKind::Hex20 => &HEX20_FACES,
            ElementKind::Tet10 => &TET10_FACES,
        }
    }

    /// Corner nodes of the element (the rest are mid-side nodes).
    pub fn corner_count(self) -> usize {
        match self {
            ElementKind::Quad8 => 4,
            ElementKind::Hex20 => 8,
            ElementKind::Tet10 => 4,
        }
    }

    /// Full Gauss rule (3 points per direction). It integrates the stiffness of undistorted
    /// elements exactly, so no spurious zero-energy modes exist.
    pub fn quadrature(self) -> Vec<QuadPoint> {
        let mut points = Vec::new();
        match self {
            ElementKind::Quad8 => {
                for &(a, wa) in &GAUSS3 {
                    for &(b, wb) in &GAUSS3 {
                        points.push(QuadPoint { xi: [a, b, 0.0], weight: wa * wb });
                    }
                }
            }
            ElementKind::Hex20 => {
                for &(a, wa) in &GAUSS3 {
                    for &(b, wb) in &GAUSS3 {
                        for &(c, wc) in &GAUSS3 {
                            points.push(QuadPoint { xi: [a, b, c], weight: wa * wb * wc });
                        }
                    }
                }
            }
            ElementKind::Tet10 => {
                let (a, b) = TET4_POINTS;
                for xi in [[a, a, a], [b, a, a], [a, b, a], [a, a, b]] {
                    points.push(QuadPoint { xi, weight: 1.0 / 24.0 });
                }
            }
        }
        points
    }

    /// Shape function values `n[a]` and natural derivatives `dn[a][i]` at `xi`.
    pub fn shape(self, xi: [f64; 3], n: &mut [f64], dn: &mut [[f64; 3]]) {
        match self {
            ElementKind::Quad8 => quad8_shape(xi, n, dn),
            ElementKind::Hex20 => hex20_shape(xi, n, dn),
            ElementKind::Tet10 => tet10_shape(xi, n, dn),
        }
    }

    /// Natural points where a valid element has a positive Jacobian: the Gauss points and the
    /// corners, and for tet10 also the mid-edge nodes (a mid-edge node on the wrong edge or
    /// pushed across the element turns the Jacobian negative at a node first).
    pub fn check_points(self) -> Vec<[f64; 3]> {
        let mut points: Vec<[f64; 3]> = self.quadrature().iter().map(|q| q.xi).collect();
        let nodes = match self {
            ElementKind::Tet10 => self.node_count(),
            _ => self.corner_count(),
        };
        points.extend((0..nodes).map(|a| self.node_xi(a)));
        points
    }
}

/// Quadratic Lagrange functions of the barycentric coordinates `l` (with dl/dxi in `dl`) on a
/// simplex: corners L(2L - 1), mid-edge nodes 4 Li Lj over `edges`.
fn simplex_quadratic(l: &[f64], dl: &[[f64; 3]], edges: &[[usize; 2]], n: &mut [f64], dn: &mut [[f64; 3]]) {
    let corners = l.len();
    for a in 0..corners {
        n[a] = l[a] * (2.0 * l[a] - 1.0);
        dn[a] = dl[a].map(|d| (4.0 * l[a] - 1.0) * d);
    }
    for (k, &[i, j]) in edges.iter().enumerate() {
        n[corners + k] = 4.0 * l[i] * l[j];
        dn[corners + k] = [0, 1, 2].map(|c| 4.0 * (dl[i][c] * l[j] + l[i] * dl[j][c]));
    }
}

fn tet10_shape(xi: [f64; 3], n: &mut [f64], dn: &mut [[f64; 3]]) {
    let l = [1.0 - xi[0] - xi[1] - xi[2], xi[0], xi[1], xi[2]];
    let dl = [[-1.0, -1.0, -1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    simplex_quadratic(&l, &dl, &TET10_EDGES, n, dn);
}

/// 6-node triangle: corners (0,0), (1,0), (0,1), then mid-edges of 0-1, 1-2, 2-0.
fn tri6_shape(s: [f64; 2], n: &mut [f64], dn: &mut [[f64; 3]]) {
    let l = [1.0 - s[0] - s[1], s[0], s[1]];
    let dl = [[-1.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    simplex_quadratic(&l, &dl, &[[0, 1], [1, 2], [2, 0]], n, dn);
}

fn quad8_shape(xi: [f64; 3], n: &mut [f64], dn: &mut [[f64; 3]]) {
    let (x, y) = (xi[0], xi[1]);
    for (k, &[a, b]) in QUAD8_NODES.iter().enumerate() {
        if a != 0.0 && b != 0.0 {
            let (pa, pb) = (1.0 + a * x, 1.0 + b * y);
            n[k] = 0.25 * pa * pb * (a * x + b * y - 1.0);
            dn[k] = [0.25 * a * pb * (2.0 * a * x + b * y), 0.25 * b * pa * (a * x + 2.0 * b * y), 0.0];
        } else if a == 0.0 {
            let pb = 1.0 + b * y;
            n[k] = 0.5 * (1.0 - x * x) * pb;
            dn[k] = [-x * pb, 0.5 * b * (1.0 - x * x), 0.0];
        } else {
            let pa = 1.0 + a * x;
            n[k] = 0.5 * pa * (1.0 - y * y);
            dn[k] = [0.5 * a * (1.0 - y * y), -y * pa, 0.0];
        }
    }
}

fn hex20_shape(xi: [f64; 3], n: &mut [f64], dn: &mut [[f64; 3]]) {
    for (k, c) in HEX20_NODES.iter().enumerate() {
        match c.iter().position(|&v| v == 0.0) {
            None => {
                // Corner: 1/8 (1+a x)(1+b y)(1+c z)(a x + b y + c z - 2).
                let p = [1.0 + c[0] * xi[0], 1.0 + c[1] * xi[1], 1.0 + c[2] * xi[2]];
                let s = c[0] * xi[0] + c[1] * xi[1] + c[2] * xi[2] - 2.0;
                n[k] = 0.125 * p[0] * p[1] * p[2] * s;
                for i in 0..3 {
                    let (j, l) = ((i + 1) % 3, (i + 2) % 3);
                    dn[k][i] = 0.125 * c[i] * p[j] * p[l] * (s + p[i]);
                }
            }
            Some(m) => {
                // Mid-edge on the edge along direction m: 1/4 (1 - x_m^2) prod (1 + c_j x_j).
                let (j, l) = ((m + 1) % 3, (m + 2) % 3);
                let q = 1.0 - xi[m] * xi[m];
                let (pj, pl) = (1.0 + c[j] * xi[j], 1.0 + c[l] * xi[l]);
                n[k] = 0.25 * q * pj * pl;
                dn[k][m] = -0.5 * xi[m] * pj * pl;
                dn[k][j] = 0.25 * q * c[j] * pl;
                dn[k][l] = 0.25 * q * pj * c[l];
            }
        }
    }
}

/// Shape functions of a face (3-node line in 2D, 8-node quad of a hex20, 6-node triangle of a
/// tet10) in its natural coordinates.
pub fn face_shape(kind: ElementKind, s: [f64; 2], n: &mut [f64], dn: &mut [[f64; 3]]) {
    match kind {
        ElementKind::Quad8 => {
            let t = s[0];
            n[0] = 0.5 * t * (t - 1.0);
            n[1] = 1.0 - t * t;
            n[2] = 0.5 * t * (t + 1.0);
            dn[0] = [t - 0.5, 0.0, 0.0];
            dn[1] = [-2.0 * t, 0.0, 0.0];
            dn[2] = [t + 0.5, 0.0, 0.0];
        }
        ElementKind::Hex20 => quad8_shape([s[0], s[1], 0.0], n, dn),
        ElementKind::Tet10 => tri6_shape(s, n, dn),
    }
}

/// Gauss rule on a face: 3 points on an edge, 3x3 on a quad face, 6 on a triangle. Each is
/// exact for a uniform traction on the face's quadratic shape functions, also on curved faces
/// of degree 2 (the integrand N det is then of degree 4 on a triangle, 5 per direction on a quad).
pub fn face_quadrature(kind: ElementKind) -> Vec<([f64; 2], f64)> {
    match kind {
        ElementKind::Quad8 => GAUSS3.iter().map(|&(a, w)| ([a, 0.0], w)).collect(),
        ElementKind::Hex20 => {
            GAUSS3.iter().flat_map(|&(a, wa)| GAUSS3.iter().map(move |&(b, wb)| ([a, b], wa * wb))).collect()
        }
        ElementKind::Tet10 => TRI6_RULE
            .iter()
            .flat_map(|&(a, w)| {
                let b = 1.0 - 2.0 * a;
                [[a, a], [b, a], [a, b]].map(|s| (s, 0.5 * w))
            })
            .collect(),
    }
}

/// Nodes per face.
pub fn face_node_count(kind: ElementKind) -> usize {
    match kind {
        ElementKind::Quad8 => 3,
        ElementKind::Hex20 => 8,
        ElementKind::Tet10 => 6,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Partition of unity, Kronecker property, and derivatives against central differences.
    #[test]
    fn shape_functions_are_consistent() {
        for kind in [ElementKind::Quad8, ElementKind::Hex20, ElementKind::Tet10] {
            let nn = kind.node_count();
            let (mut n, mut dn) = (vec![0.0; nn], vec![[0.0; 3]; nn]);
            for a in 0..nn {
                kind.shape(kind.node_xi(a), &mut n, &mut dn);
                for (b, nb) in n.iter().enumerate() {
                    let expected = if a == b { 1.0 } else { 0.0 };
                    assert!((nb - expected).abs() < 1e-14, "{kind:?} N{b} at node {a}");
                }
            }
            let xi = [0.31, -0.47, if kind.dim() == 3 { 0.23 } else { 0.0 }];
            kind.shape(xi, &mut n, &mut dn);
            assert!((n.iter().sum::<f64>() - 1.0).abs() < 1e-14);
            let h = 1e-6;
            for i in 0..kind.dim() {
                let (mut np, mut nm) = (vec![0.0; nn], vec![0.0; nn]);
                let mut scratch = vec![[0.0; 3]; nn];
                let (mut xp, mut xm) = (xi, xi);
                xp[i] += h;
                xm[i] -= h;
                kind.shape(xp, &mut np, &mut scratch);
                kind.shape(xm, &mut nm, &mut scratch);
                for a in 0..nn {
                    let fd = (np[a] - nm[a]) / (2.0 * h);
                    // Central differences of a cubic: error O(h^2) ~ 1e-12, round-off ~ 1e-10.
                    assert!((fd - dn[a][i]).abs() < 1e-8, "{kind:?} dN{a}/dxi{i}");
                }
            }
        }
    }
}
