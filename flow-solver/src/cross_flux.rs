//! The cross-diffusion correction that makes the face flux consistent for a full permeability
//! tensor on skewed and unstructured cells (prisms, hexahedra, 2D quads and triangles).
//!
//! The scheme: two-point flux plus a correction from least-squares cell gradients. With n the
//! face's unit normal (out of the owner a), d = x_b - x_a, e = d - (d.n) n the offset of the
//! centres' line within the face, and w = K n - (n.K.n) n the part of the conormal across n, the
//! exact flux -A/mu n.K.grad p splits into
//!   q = T (p_a - p_b) + c . G,   c = T e - (A/mu) w,
//! where T is today's two-point conductance (harmonic n.K.n halves, sub-cell front) and G the
//! face gradient: the mean of the two cells' least-squares gradients, or the full cell's alone
//! next to a front, a hole or a pressure boundary. Least squares reproduces a linear field
//! exactly, so the flux is exact for linear pressure (tested on skewed and triangulated cells
//! with a rotated anisotropic tensor). On a K-orthogonal face (an orthogonal box with K diagonal
//! in its axes) e and w vanish: the faces that are K-orthogonal on the initial mesh (|c| below
//! 1e-8 of A n.K.n / mu) are never corrected, so the box's results do not move by a bit, also
//! where the columns' compaction later makes its cells trapezoids (as before, the two-point
//! flux's error there is of the order of the thickness's slope). The share is not round-off's
//! 1e-16: a mesh file's nodes carry the mesher's error (Gmsh's transfinite nodes of the flat 3D
//! strip, cases/sandwich-3d/strip-preform.msh, are off the grid by up to 2.7e-13 m, which tilts
//! the faces of its 2 mm x 1 mm x 25 mm cells by up to about 1e-10: 1e-12 flagged 1748 of its
//! 3008 faces); a face flux off by 1e-8 of itself is below the columns' Newton tolerance
//! (1e-8), and flagging such a mesh would widen every pressure pattern and rebuild the
//! correction in every substep.
//!
//! Within a substep the correction is taken on the geometry and permeability at its start (a
//! lag of one substep): it is then affine in the pressures with fixed coefficients, so the
//! columns' Newton has its exact derivative (the pressure part, in the widened pattern) and
//! stays quadratic, and the mass balance (pressure equations and face fluxes) uses the same
//! correction.
//!
//! How it is solved: the correction is affine in the full cells' pressures, so the rigid fill
//! assembles it with the two-point flux into one unsymmetric system on the cells two faces
//! apart (`step.rs`, LU, pattern fixed per mesh and built only for meshes that have skewed
//! faces); the columns' Newton adds it to its residual and Jacobian on the same widened
//! pattern. Deferred correction (the last iterate's correction on the right-hand side of the
//! symmetric two-point factor) is kept for the plane-strain split, which needs the symmetric
//! system; on the triangulated strip it stalled (a relative change of 5e-10 after 200
//! iterations), which is why the rigid fill does not use it.
//!
//! Why this and not MPFA-O: both are exact for linear fields and both widen the stencil (here
//! to the cells two faces apart, at most 26 per row on prisms, against MPFA-O's node
//! neighbourhoods). MPFA-O needs a local solve per node's interaction region and its own
//! treatment of a front that cuts an interaction region; this scheme keeps the two-point
//! conductance and its sub-cell front unchanged and adds one gradient per cell, and the
//! Newton's exact Jacobian is a sum of the same few coefficients. Neither is monotone for
//! strong anisotropy on distorted cells (a maximum principle needs the two-point flux on
//! K-orthogonal cells or nonlinear schemes); this one reduces to the monotone two-point flux
//! where the mesh is K-orthogonal.
//!
//! At the front: the gradient of a full cell takes a front neighbour's pressure at the point
//! where the two-point flux holds it (the sub-cell front along the centres' line), so the
//! flux into a front cell also carries its cross-diffusion; a face between two cells that are
//! not full has none. The front stays sharp: it still moves by the explicit fill of the front
//! cells, one cell wide. The correction can make the flux into a front cell negative where the
//! conormal points along the front; the overflow (`overflow.rs`) handles a cell that empties.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

use crate::faces::{Boundary, CellShape, FaceLaws, FaceShape};
use crate::mesh::{dot, norm, scale, sub, Geometry, Neighbour, Topology, Vec3};
use crate::step::Role;

/// Below this share of A n.K.n / mu a face's correction coefficient is the mesh file's noise
/// (a K-orthogonal face; module docs).
const NEGLIGIBLE: f64 = 1e-8;
/// Directions of a cell's point cloud whose second moment is below this share of the largest
/// carry no gradient (a 2D mesh's z, a single layer's thickness): pseudo-inverse.
const RANK_TOLERANCE: f64 = 1e-9;
/// The deferred correction's convergence: the largest pressure change against the pressure
/// level (Pa above the smallest pressure), and the most iterations.
const DEFERRED_TOLERANCE: f64 = 1e-11;
const MAX_DEFERRED_ITERATIONS: usize = 200;

/// Where a point of a gradient stencil takes its pressure.
#[derive(Debug, Clone, Copy)]
enum Value {
    Cell(usize),
    Fixed(f64),
}

/// A full cell's least-squares gradient: G = sum_j w_j (p_j - p_c) + constant.
#[derive(Debug, Clone, Default)]
struct Stencil {
    terms: Vec<(Value, Vec3)>,
    constant: Vec3,
}

/// One face's correction: q = coefficient . (sum_k share_k G_k).
#[derive(Debug, Clone)]
struct Correction {
    face: usize,
    owner: usize,
    neighbour: Option<usize>,
    coefficient: Vec3,
    from: Vec<(usize, f64)>,
}

/// The corrections of one substep (roles and geometry fixed).
pub struct CrossFlux {
    stencils: Vec<Option<Stencil>>,
    corrections: Vec<Correction>,
    full: Vec<bool>,
}

impl CrossFlux {
    /// The corrections of the faces `skewed` (from [`skewed_faces`]) whose flux enters a full
    /// cell's balance, on geometry `g` (the substep's start: see the module docs).
    pub fn new(topo: &Topology, laws: &FaceLaws, g: &Geometry, skewed: &[bool]) -> CrossFlux {
        let roles = laws.roles();
        let full: Vec<bool> = roles.iter().map(|r| *r == Role::Full).collect();
        let mu = laws.viscosity();
        let mut corrections = Vec::new();
        for (f, face) in topo.faces.iter().enumerate() {
            if !skewed[f] {
                continue;
            }
            let a = face.owner;
            let shape = FaceShape::of(g, f);
            let ca = CellShape::of(g, a);
            let n = shape.normal;
            let (d, t, w, from, neighbour) = match face.neighbour {
                Neighbour::Cell(b) => {
                    let cb = CellShape::of(g, b);
                    let wa = laws.skew_permeability(a, &ca, n);
                    let wb = laws.skew_permeability(b, &cb, n);
                    let mean = [0, 1, 2].map(|i| 0.5 * (wa[i] + wb[i]));
                    let t = laws.full_conductance(&shape, (a, &ca), Some((b, &cb)));
                    let d = sub(cb.centre, ca.centre);
                    match (roles[a], roles[b]) {
                        (Role::Full, Role::Full) => (d, t, mean, vec![(a, 0.5), (b, 0.5)], Some(b)),
                        (Role::Full, Role::Front { .. }) => (d, t, mean, vec![(a, 1.0)], Some(b)),
                        (Role::Front { .. }, Role::Full) => (d, t, mean, vec![(b, 1.0)], Some(b)),
                        // The hole's circle is not on the centres' line: the conormal part only.
                        (Role::Full, Role::Source { .. }) => (d, 0.0, wa, vec![(a, 1.0)], Some(b)),
                        (Role::Source { .. }, Role::Full) => (d, 0.0, wb, vec![(b, 1.0)], Some(b)),
                        _ => continue,
                    }
                }
                Neighbour::Boundary(_) => {
                    if !(full[a] && matches!(laws.boundary(f), Some(Boundary::Pressure(_)))) {
                        continue;
                    }
                    let t = laws.full_conductance(&shape, (a, &ca), None);
                    (sub(shape.centre, ca.centre), t, laws.skew_permeability(a, &ca, n), vec![(a, 1.0)], None)
                }
            };
            let e = sub(d, scale(n, dot(d, n)));
            let area = shape.area / mu;
            let coefficient = [0, 1, 2].map(|i| t * e[i] - area * w[i]);
            corrections.push(Correction { face: f, owner: a, neighbour, coefficient, from });
        }
        let mut stencils = vec![None; topo.cell_count()];
        for c in corrections.iter().flat_map(|k| k.from.iter().map(|&(c, _)| c)) {
            if stencils[c].is_none() {
                stencils[c] = Some(stencil(topo, laws, g, c));
            }
        }
        CrossFlux { stencils, corrections, full }
    }

    /// No face needs a correction (a K-orthogonal mesh).
    pub fn is_empty(&self) -> bool {
        self.corrections.is_empty()
    }

    fn gradient(&self, c: usize, pressure: &[f64]) -> Vec3 {
        let stencil = self.stencils[c].as_ref().expect("a stencil for every cell a correction uses");
        let mut grad = stencil.constant;
        for (value, w) in &stencil.terms {
            let p = match *value {
                Value::Cell(j) => pressure[j],
                Value::Fixed(p) => p,
            };
            for i in 0..3 {
                grad[i] += w[i] * (p - pressure[c]);
            }
        }
        grad
    }

    /// Each corrected face and its correction flux (m^3/s, out of its owner) at `pressure`.
    pub fn fluxes(&self, pressure: &[f64]) -> Vec<(usize, f64)> {
        self.corrections
            .iter()
            .map(|k| {
                let mut grad = [0.0; 3];
                for &(c, share) in &k.from {
                    let g = self.gradient(c, pressure);
                    (0..3).for_each(|i| grad[i] += share * g[i]);
                }
                (k.face, dot(k.coefficient, grad))
            })
            .collect()
    }

    /// Subtracts each full cell's net correction outflow at `pressure` from `rhs` (the pressure
    /// equations read: two-point outflow = rhs).
    pub fn subtract_from(&self, rhs: &mut [f64], pressure: &[f64]) {
        for (k, (_, q)) in self.corrections.iter().zip(self.fluxes(pressure)) {
            if self.full[k.owner] {
                rhs[k.owner] -= q;
            }
            if let Some(b) = k.neighbour.filter(|&b| self.full[b]) {
                rhs[b] += q;
            }
        }
    }

    /// The pressures with the correction: deferred correction from the two-point solution
    /// `pressure`, `solve` turning a right-hand side into pressures with the two-point factor.
    pub fn iterate(
        &self,
        rhs: &[f64],
        mut pressure: Vec<f64>,
        mut solve: impl FnMut(&mut Vec<f64>),
    ) -> Result<Vec<f64>, String> {
        if self.is_empty() {
            return Ok(pressure);
        }
        let mut change = f64::INFINITY;
        for _ in 0..MAX_DEFERRED_ITERATIONS {
            let mut next = rhs.to_vec();
            self.subtract_from(&mut next, &pressure);
            solve(&mut next);
            let low = next.iter().copied().fold(f64::INFINITY, f64::min);
            let level = next.iter().fold(0.0, |m: f64, p| m.max(p - low)).max(f64::MIN_POSITIVE);
            change = next.iter().zip(&pressure).fold(0.0, |m: f64, (a, b)| m.max((a - b).abs())) / level;
            pressure = next;
            if change <= DEFERRED_TOLERANCE {
                return Ok(pressure);
            }
        }
        Err(format!(
            "the cross-diffusion correction did not converge in {MAX_DEFERRED_ITERATIONS} deferred iterations (last relative change {change:.2e}): the mesh is too distorted for this anisotropy"
        ))
    }

    /// d(correction outflow)/dp: per (row cell, column cell), both full, the derivative of the
    /// row's net correction outflow with respect to the column's pressure.
    pub fn jacobian(&self) -> Vec<(usize, usize, f64)> {
        let mut entries = Vec::new();
        for k in &self.corrections {
            // dq/dp_j of this face
            let mut slopes: Vec<(usize, f64)> = Vec::new();
            for &(c, share) in &k.from {
                let terms = &self.stencils[c].as_ref().expect("a stencil for every cell a correction uses").terms;
                let mut own = 0.0;
                for (value, w) in terms {
                    let s = share * dot(k.coefficient, *w);
                    own -= s;
                    if let Value::Cell(j) = *value {
                        slopes.push((j, s));
                    }
                }
                slopes.push((c, own));
            }
            for (j, s) in slopes.into_iter().filter(|(j, _)| self.full[*j]) {
                if self.full[k.owner] {
                    entries.push((k.owner, j, s));
                }
                if let Some(b) = k.neighbour.filter(|&b| self.full[b]) {
                    entries.push((b, j, -s));
                }
            }
        }
        entries
    }
}

/// The faces that are not K-orthogonal on geometry `g` (the initial mesh), the cells' tensors
/// from `laws`: those whose correction coefficient, boundary faces taken from the cell's centre
/// to the face's, exceeds the mesh's noise (`NEGLIGIBLE`). Only these are ever corrected.
pub fn skewed_faces(topo: &Topology, laws: &FaceLaws, g: &Geometry) -> Vec<bool> {
    let mu = laws.viscosity();
    topo.faces
        .iter()
        .enumerate()
        .map(|(f, face)| {
            let a = face.owner;
            let (shape, ca) = (FaceShape::of(g, f), CellShape::of(g, a));
            let n = shape.normal;
            let wa = laws.skew_permeability(a, &ca, n);
            let (d, t, w) = match face.neighbour {
                Neighbour::Cell(b) => {
                    let cb = CellShape::of(g, b);
                    let wb = laws.skew_permeability(b, &cb, n);
                    let t = laws.full_conductance(&shape, (a, &ca), Some((b, &cb)));
                    (sub(cb.centre, ca.centre), t, [0, 1, 2].map(|i| 0.5 * (wa[i] + wb[i])))
                }
                Neighbour::Boundary(_) => {
                    (sub(shape.centre, ca.centre), laws.full_conductance(&shape, (a, &ca), None), wa)
                }
            };
            let e = sub(d, scale(n, dot(d, n)));
            let area = shape.area / mu;
            let coefficient = [0, 1, 2].map(|i| t * e[i] - area * w[i]);
            norm(coefficient) > NEGLIGIBLE * area * laws.normal_permeability_of(a, &ca, n)
        })
        .collect()
}

/// The pairs of cells at most two faces apart: where the correction's Jacobian can have entries.
pub fn wide_pairs(topo: &Topology) -> Vec<(usize, usize)> {
    let neighbours = |c: usize| {
        topo.cell_faces[c].iter().filter_map(move |&f| {
            let face = &topo.faces[f];
            match face.neighbour {
                Neighbour::Cell(b) => Some(if face.owner == c { b } else { face.owner }),
                Neighbour::Boundary(_) => None,
            }
        })
    };
    let mut pairs = Vec::new();
    for c in 0..topo.cell_count() {
        for b in neighbours(c) {
            pairs.push((c, b));
            pairs.extend(neighbours(b).map(|j| (c, j)));
        }
    }
    pairs
}

/// The least-squares gradient stencil of full cell `c`: its neighbours' centres (full), the
/// sub-cell front of a front neighbour, an open hole's circle, a pressure boundary's face.
/// Where these do not span the mesh's dimensions (a cell in a corner of walls and inlet with
/// a single neighbour in the plane), the walls' and flow-rate inlets' conditions on the
/// conormal derivative, K n . G = (inflow velocity) mu, supply the missing components: rows
/// (K n / |K n|) . G = u mu / |K n| of unit weight, like the neighbours' (d / |d|) . G rows.
fn stencil(topo: &Topology, laws: &FaceLaws, g: &Geometry, c: usize) -> Stencil {
    let roles = laws.roles();
    let xc = g.centre[c];
    let mut points: Vec<(Value, Vec3)> = Vec::new();
    let mut conditions: Vec<(Vec3, f64)> = Vec::new();
    for &f in &topo.cell_faces[c] {
        let face = &topo.faces[f];
        let shape = FaceShape::of(g, f);
        // the unit normal out of c
        let out = if face.owner == c { shape.normal } else { scale(shape.normal, -1.0) };
        match face.neighbour {
            Neighbour::Cell(b) => {
                let o = if face.owner == c { b } else { face.owner };
                let xo = g.centre[o];
                match roles[o] {
                    Role::Full => points.push((Value::Cell(o), sub(xo, xc))),
                    Role::Front { pressure, fill } => {
                        let (dc, d_o) = (dot(sub(shape.centre, xc), out).abs(), dot(sub(xo, shape.centre), out).abs());
                        let s = (dc + 2.0 * laws.front_depth(fill) * d_o) / (dc + d_o);
                        points.push((Value::Fixed(pressure), scale(sub(xo, xc), s)));
                    }
                    Role::Source { pressure } => {
                        if let Some(r) = laws.hole_distance(o, &shape) {
                            let at = [0, 1, 2].map(|i| shape.centre[i] + r * out[i]);
                            points.push((Value::Fixed(pressure), sub(at, xc)));
                        }
                    }
                    Role::Closed => {}
                }
            }
            Neighbour::Boundary(_) => {
                let velocity = match laws.boundary(f) {
                    Some(Boundary::Pressure(p)) => {
                        points.push((Value::Fixed(p), sub(shape.centre, xc)));
                        continue;
                    }
                    Some(Boundary::Inflow(u)) => u,
                    None => 0.0,
                };
                let cell = CellShape::of(g, c);
                let knn = laws.normal_permeability_of(c, &cell, out);
                let kn = [0, 1, 2].map(|i| laws.skew_permeability(c, &cell, out)[i] + knn * out[i]);
                let size = norm(kn);
                conditions.push((scale(kn, 1.0 / size), velocity * laws.viscosity() / size));
            }
        }
    }
    let mut moment = Matrix3::zeros();
    for (_, d) in &points {
        let v = Vector3::from(*d);
        moment += v * v.transpose() / v.norm_squared();
    }
    let mut constant = Vector3::zeros();
    if rank(&moment) < topo.dim {
        for (r, b) in &conditions {
            let v = Vector3::from(*r);
            moment += v * v.transpose();
            constant += v * *b;
        }
    }
    let eigen = SymmetricEigen::new(moment);
    let largest = eigen.eigenvalues.iter().copied().fold(0.0, f64::max);
    let mut inverse = Matrix3::zeros();
    for (k, &lambda) in eigen.eigenvalues.iter().enumerate() {
        if lambda > RANK_TOLERANCE * largest {
            let q = eigen.eigenvectors.column(k);
            inverse += q * q.transpose() / lambda;
        }
    }
    let terms = points
        .into_iter()
        .map(|(value, d)| {
            let v = Vector3::from(d);
            let w = inverse * v / v.norm_squared();
            (value, [w[0], w[1], w[2]])
        })
        .collect();
    let constant = inverse * constant;
    Stencil { terms, constant: [constant[0], constant[1], constant[2]] }
}

/// The number of directions a second-moment matrix resolves.
fn rank(moment: &Matrix3<f64>) -> usize {
    let eigenvalues = SymmetricEigen::new(*moment).eigenvalues;
    let largest = eigenvalues.iter().copied().fold(0.0, f64::max);
    eigenvalues.iter().filter(|&&l| l > RANK_TOLERANCE * largest).count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::faces::Media;
    use crate::gates::{Openings, Patch};
    use crate::layered::LayeredMesh;
    use crate::permeability::Frame;
    use crate::setup::{Setup, Side};
    use crate::surface::Surface;
    use std::collections::BTreeMap;

    /// A 6 x 6 grid over the curved surface y = 0.15 x z, interior nodes moved by up to 0.2 of
    /// a cell: quads, or each quad split in two triangles.
    fn skewed_surface(triangles: bool) -> Surface {
        let m = 6;
        let h = 1.0 / m as f64;
        let mut nodes = Vec::new();
        for i in 0..=m {
            for k in 0..=m {
                let inner = i > 0 && i < m && k > 0 && k < m;
                let (sx, sz) = if inner { ((i * 7 + k * 3) % 5, (i * 2 + k * 5) % 5) } else { (2, 2) };
                let x = (i as f64 + 0.1 * (sx as f64 - 2.0)) * h;
                let z = (k as f64 + 0.1 * (sz as f64 - 2.0)) * h;
                nodes.push([x, 0.15 * x * z, z]);
            }
        }
        let n = |i: usize, k: usize| i * (m + 1) + k;
        let mut elements = Vec::new();
        for i in 0..m {
            for k in 0..m {
                let (a, b, c, d) = (n(i, k), n(i, k + 1), n(i + 1, k + 1), n(i + 1, k));
                if triangles {
                    elements.push(vec![a, b, c]);
                    elements.push(vec![a, c, d]);
                } else {
                    elements.push(vec![a, b, c, d]);
                }
            }
        }
        Surface { dim: 3, nodes, elements, groups: BTreeMap::new() }
    }

    /// The scheme's consistency: with K = 1e-10 (1, 0.25, 0.1) on axes tilted off the mesh
    /// (axis 3 along (0.2, 1, 0.1), axis 1 the projection of x turned by 30 degrees) and the
    /// linear field p = 1e5 + g . x, the two-point flux plus the correction is the exact
    /// -A/mu n.K.g on every interior face whose cells' gradients are exact (least squares is
    /// exact for linear fields where the neighbours span 3D; at the surface's corners a cell
    /// has too few). Tolerance 1e-10 of the flux scale: round-off of sums of ~20 terms. The
    /// two-point flux alone is off by tens of percent on the same faces (asserted too).
    #[test]
    fn linear_pressure_is_exact_on_skewed_prisms_and_hexahedra() {
        let setup = Setup::from_section_str(
            r#"
fabric = { length = 1.0, height = 0.3, fvf0 = 0.5, width = 1.0 }
permeability = { kind = "constant", k = 1.0e-10 }
anisotropy = { ratio_2 = 0.25, ratio_3 = 0.1 }
resin = { viscosity = 0.1 }
inlet = { side = "left", superficial_velocity = 0.01 }
mesh = { nx = 2, ny = 2, nz = 2 }
"#,
        )
        .expect("scene");
        let normal = {
            let v = [0.2, 1.0, 0.1];
            scale(v, 1.0 / norm(v))
        };
        let frame = Frame::on_surface(normal, [1.0, 0.0, 0.0]).expect("a frame");
        let angle = 30f64.to_radians();
        let axes = frame.turned(angle);
        let k = crate::permeability::tensor([1e-10, 0.25e-10, 0.1e-10], &axes);
        let grad = [3.0e5, -1.0e5, 2.0e5];
        for triangles in [true, false] {
            let surface = skewed_surface(triangles);
            let mesh = LayeredMesh::new(&surface, 3).expect("layers");
            let sides = vec![Side::Left; mesh.edges.len()];
            let topo = Topology::layered(&mesh, &surface, &sides);
            let nodes = mesh.extrude(&surface, &vec![0.3; surface.nodes.len()]).expect("extruded");
            let g = Geometry::new(&topo, nodes, 1.0);
            let cells = topo.cell_count();
            let fibre_volume: Vec<f64> = g.volume.iter().map(|v| 0.5 * v).collect();
            let (orientation, frames) = (vec![angle; cells], vec![frame; cells]);
            let roles = vec![Role::Full; cells];
            let media = Media { fibre_volume: &fibre_volume, orientation: &orientation, frames: &frames };
            // walls all round: the linear field is checked on the interior faces
            let patches = vec![Patch::Wall; topo.faces.len()];
            let openings = Openings { gate: Vec::new(), vent: Vec::new(), gate_area: Vec::new() };
            let laws = FaceLaws::new(&setup, &roles, media, 0.0, 1.0, &patches, &openings);
            let pressure: Vec<f64> = g.centre.iter().map(|x| 1e5 + dot(grad, *x)).collect();
            let skewed = skewed_faces(&topo, &laws, &g);
            let cross = CrossFlux::new(&topo, &laws, &g, &skewed);
            let corrections: BTreeMap<usize, f64> = cross.fluxes(&pressure).into_iter().collect();
            let exact_gradient = |c: usize| {
                cross.stencils[c].is_some() && {
                    let e = cross.gradient(c, &pressure);
                    (0..3).all(|i| (e[i] - grad[i]).abs() <= 1e-9 * norm(grad))
                }
            };
            let (mut checked, mut interior, mut worst, mut worst_two_point) = (0, 0, 0.0f64, 0.0f64);
            for (f, face) in topo.faces.iter().enumerate() {
                let Neighbour::Cell(b) = face.neighbour else { continue };
                interior += 1;
                let a = face.owner;
                if !(exact_gradient(a) && exact_gradient(b)) {
                    continue;
                }
                checked += 1;
                let shape = FaceShape::of(&g, f);
                let kg = [0, 1, 2].map(|i| dot(k[i], grad));
                let exact = -shape.area / 0.1 * dot(shape.normal, kg);
                let scale = shape.area / 0.1 * norm(kg);
                let (ca, cb) = (CellShape::of(&g, a), CellShape::of(&g, b));
                let two_point = laws.conductance(&shape, (a, &ca), Some((b, &cb))) * (pressure[a] - pressure[b]);
                let corrected = two_point + corrections.get(&f).copied().unwrap_or(0.0);
                worst = worst.max((corrected - exact).abs() / scale);
                worst_two_point = worst_two_point.max((two_point - exact).abs() / scale);
            }
            let kind = if triangles { "prisms" } else { "hexahedra" };
            println!(
                "{kind}: {checked} of {interior} interior faces with exact cell gradients; flux error / scale: corrected {worst:.2e}, two-point {worst_two_point:.2e}"
            );
            assert!(checked * 10 >= interior * 8, "{kind}: only {checked} of {interior} faces checked");
            assert!(worst <= 1e-10, "{kind}: corrected flux off by {worst:e} of its scale");
            assert!(worst_two_point > 0.1, "{kind}: the two-point flux alone is already consistent here");
        }
    }
}
