//! Compressible neo-Hookean solid in the total-Lagrangian form, the law of CalculiX/Abaqus
//! `*HYPERELASTIC, NEO HOOKE`: W = mu/2 (J^(-2/3) I1 - 3) + K/2 (J - 1)^2, with mu = 2 C10 and
//! K = 2 / D1. For small strains it is linear elasticity with E = 9 K mu / (3 K + mu).

use nalgebra::{DMatrix, DVector, Matrix3};

use crate::kinematics::{gradients, voigt_size};
use crate::mesh::Mesh;

/// Material constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NeoHookean {
    /// Shear modulus (Pa).
    pub mu: f64,
    /// Bulk modulus (Pa).
    pub bulk: f64,
}

impl NeoHookean {
    /// The law whose small-strain limit has Young's modulus `e` and Poisson ratio `nu`.
    pub fn from_e_nu(e: f64, nu: f64) -> Self {
        NeoHookean { mu: e / (2.0 * (1.0 + nu)), bulk: e / (3.0 * (1.0 - 2.0 * nu)) }
    }

    /// Second Piola-Kirchhoff stress S and the material tangent dS/dE as a function of
    /// C_ijkl, for the displacement gradient `h` (3x3; zero third row and column in plane
    /// strain). S is formed from E = (H + H^T + H^T H)/2 and J - 1 = tr H + i2(H) + det H, so
    /// small strains lose no digits to cancellation (I - I1/3 C^-1 = 2 C^-1 dev E).
    fn stress_and_tangent(&self, h: &Matrix3<f64>) -> Option<(Matrix3<f64>, Tangent)> {
        let id = Matrix3::<f64>::identity();
        let green = (h + h.transpose() + h.transpose() * h) * 0.5;
        let c = id + green * 2.0;
        let tr = h.trace();
        let j_minus_1 = tr + 0.5 * (tr * tr - (h * h).trace()) + h.determinant();
        let j = 1.0 + j_minus_1;
        if j.is_nan() || j <= 0.0 {
            return None;
        }
        let ci = c.try_inverse()?;
        let i1 = c.trace();
        let (mu, k) = (self.mu, self.bulk);
        let jm23 = j.powf(-2.0 / 3.0);
        let dev = green - id * (green.trace() / 3.0);
        let iso = ci * dev * (2.0 * mu * jm23);
        let s = (iso + iso.transpose()) * 0.5 + ci * (k * j_minus_1 * j);
        Some((s, Tangent { ci, i1, j, j_minus_1, jm23, mu, k }))
    }
}

/// The material tangent C_abpq = 2 dS_ab / dC_pq at one state.
struct Tangent {
    ci: Matrix3<f64>,
    i1: f64,
    j: f64,
    j_minus_1: f64,
    jm23: f64,
    mu: f64,
    k: f64,
}

impl Tangent {
    fn get(&self, a: usize, b: usize, p: usize, q: usize) -> f64 {
        let Tangent { ci, i1, j, j_minus_1, jm23, mu, k } = *self;
        let delta = |x: usize, y: usize| if x == y { 1.0 } else { 0.0 };
        let sym = 0.5 * (ci[(a, p)] * ci[(b, q)] + ci[(a, q)] * ci[(b, p)]);
        let iso = 2.0
            * mu
            * jm23
            * (i1 / 3.0 * sym - (delta(a, b) * ci[(p, q)] + ci[(a, b)] * delta(p, q)) / 3.0
                + i1 / 9.0 * ci[(a, b)] * ci[(p, q)]);
        let vol = k * (2.0 * j - 1.0) * j * ci[(a, b)] * ci[(p, q)] - 2.0 * k * j_minus_1 * j * sym;
        iso + vol
    }
}

/// Voigt index pairs: (xx, yy, xy) in 2D, (xx, yy, zz, xy, yz, zx) in 3D.
fn voigt_pairs(dim: usize) -> &'static [(usize, usize)] {
    if dim == 2 {
        &[(0, 0), (1, 1), (0, 1)]
    } else {
        &[(0, 0), (1, 1), (2, 2), (0, 1), (1, 2), (2, 0)]
    }
}

/// An element whose deformation gradient has J <= 0 somewhere: the step went too far.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inverted {
    pub element: usize,
}

/// Reference-configuration data of every Gauss point, computed once (total Lagrangian: it never
/// changes): shape-function gradients and weight x det(J0), element after element.
#[derive(Debug, Clone)]
pub struct ReferenceGeometry {
    points_per_element: usize,
    points: Vec<(Vec<[f64; 3]>, f64)>,
}

impl ReferenceGeometry {
    pub fn new(mesh: &Mesh) -> Result<Self, Inverted> {
        let kind = mesh.kind;
        let nn = kind.node_count();
        let rule = kind.quadrature();
        let mut points = Vec::with_capacity(rule.len() * mesh.element_count());
        let (mut n, mut dn) = (vec![0.0; nn], vec![[0.0; 3]; nn]);
        for e in 0..mesh.element_count() {
            let x = mesh.element_coords(e);
            for q in &rule {
                kind.shape(q.xi, &mut n, &mut dn);
                let (g, det0) = gradients(kind.dim(), &x, &dn).ok_or(Inverted { element: e })?;
                points.push((g, q.weight * det0));
            }
        }
        Ok(ReferenceGeometry { points_per_element: rule.len(), points })
    }

    fn element(&self, e: usize) -> &[(Vec<[f64; 3]>, f64)] {
        &self.points[e * self.points_per_element..(e + 1) * self.points_per_element]
    }
}

/// Internal force vector and (if `with_tangent`) the tangent stiffness of element `e` at the
/// displacement `ue` (element dofs, node-major).
pub fn element_response(
    mesh: &Mesh,
    geometry: &ReferenceGeometry,
    e: usize,
    law: &NeoHookean,
    ue: &[f64],
    with_tangent: bool,
) -> Result<(DVector<f64>, Option<DMatrix<f64>>), Inverted> {
    let kind = mesh.kind;
    let dim = kind.dim();
    let nn = kind.node_count();
    let nv = voigt_size(dim);
    let pairs = voigt_pairs(dim);
    let mut f = DVector::zeros(dim * nn);
    let mut k = with_tangent.then(|| DMatrix::zeros(dim * nn, dim * nn));
    let mut b = DMatrix::zeros(nv, dim * nn);
    for (g, w) in geometry.element(e) {
        let w = *w;
        let mut h = Matrix3::<f64>::zeros();
        for a in 0..nn {
            for i in 0..dim {
                for jj in 0..dim {
                    h[(i, jj)] += ue[dim * a + i] * g[a][jj];
                }
            }
        }
        let fgrad = Matrix3::identity() + h;
        let (s, tangent) = law.stress_and_tangent(&h).ok_or(Inverted { element: e })?;
        // B: variation of the Green-Lagrange strain (engineering shear) per element dof.
        for a in 0..nn {
            for kk in 0..dim {
                for (v, &(i, jj)) in pairs.iter().enumerate() {
                    b[(v, dim * a + kk)] = if i == jj {
                        fgrad[(kk, i)] * g[a][i]
                    } else {
                        fgrad[(kk, i)] * g[a][jj] + fgrad[(kk, jj)] * g[a][i]
                    };
                }
            }
        }
        let sv = DVector::from_iterator(nv, pairs.iter().map(|&(i, jj)| s[(i, jj)]));
        f.gemv_tr(w, &b, &sv, 1.0);
        if let Some(k) = k.as_mut() {
            let d = DMatrix::from_fn(nv, nv, |r, cc| {
                let (a1, b1) = pairs[r];
                let (p1, q1) = pairs[cc];
                tangent.get(a1, b1, p1, q1)
            });
            let db = &d * &b;
            k.gemm_tr(w, &b, &db, 1.0);
            // Geometric stiffness: delta_kl g_a . S g_b.
            for a in 0..nn {
                for bb in 0..nn {
                    let mut gsg = 0.0;
                    for i in 0..dim {
                        for jj in 0..dim {
                            gsg += g[a][i] * s[(i, jj)] * g[bb][jj];
                        }
                    }
                    for kk in 0..dim {
                        k[(dim * a + kk, dim * bb + kk)] += w * gsg;
                    }
                }
            }
        }
    }
    Ok((f, k))
}

/// Cauchy stress sigma = F S F^T / J and Green-Lagrange strain E = (C - I)/2 at a point, as
/// [xx, yy, zz, xy, yz, zx], for output; `h` is the displacement gradient.
pub fn cauchy_and_green(law: &NeoHookean, h: &Matrix3<f64>) -> Option<([f64; 6], [f64; 6])> {
    let (s, _) = law.stress_and_tangent(h)?;
    let fgrad = Matrix3::identity() + h;
    let sigma = fgrad * s * fgrad.transpose() / fgrad.determinant();
    let e = (h + h.transpose() + h.transpose() * h) * 0.5;
    let pack = |m: &Matrix3<f64>| [m[(0, 0)], m[(1, 1)], m[(2, 2)], m[(0, 1)], m[(1, 2)], m[(2, 0)]];
    Some((pack(&sigma), pack(&e)))
}
