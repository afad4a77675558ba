//! Element matrices of small-strain linear elasticity.

use nalgebra::DMatrix;

use crate::kinematics::gradients;
use crate::material::LinearElastic;
use crate::mesh::{Mesh, MeshError};

/// Stiffness matrix of element `e`: sum over Gauss points of B^T D B det(J) w, in the
/// isotropic closed form (K_ab)_ij = lambda N_a,i N_b,j + mu (N_a,j N_b,i + delta_ij grad N_a .
/// grad N_b), which skips the products with the zeros of B and D.
pub fn linear_stiffness(mesh: &Mesh, e: usize, material: &LinearElastic) -> Result<DMatrix<f64>, MeshError> {
    let (lambda, mu) = (material.lambda(), material.mu());
    let kind = mesh.kind;
    let dim = kind.dim();
    let nn = kind.node_count();
    let x = mesh.element_coords(e);
    let mut k = DMatrix::zeros(dim * nn, dim * nn);
    let (mut n, mut dn) = (vec![0.0; nn], vec![[0.0; 3]; nn]);
    for q in kind.quadrature() {
        kind.shape(q.xi, &mut n, &mut dn);
        let (grads, det) = gradients(dim, &x, &dn).filter(|(_, det)| *det > 0.0).ok_or(MeshError::NegativeVolume {
            element: mesh.element_id(e) as usize,
            det: 0.0,
            xi: q.xi,
        })?;
        let w = q.weight * det;
        for (a, ga) in grads.iter().enumerate() {
            for (b, gb) in grads.iter().enumerate().skip(a) {
                let dot: f64 = (0..dim).map(|i| ga[i] * gb[i]).sum();
                for i in 0..dim {
                    for j in 0..dim {
                        let mut v = lambda * ga[i] * gb[j] + mu * ga[j] * gb[i];
                        if i == j {
                            v += mu * dot;
                        }
                        k[(dim * a + i, dim * b + j)] += w * v;
                    }
                }
            }
        }
    }
    // Lower node blocks from the upper ones (K is symmetric).
    for a in 0..nn {
        for b in 0..a {
            for i in 0..dim {
                for j in 0..dim {
                    k[(dim * a + i, dim * b + j)] = k[(dim * b + j, dim * a + i)];
                }
            }
        }
    }
    Ok(k)
}

/// Global dof numbers of element `e` (node-major, `dim` per node).
pub fn element_dofs(mesh: &Mesh, e: usize) -> Vec<usize> {
    let dim = mesh.dim();
    mesh.element(e).iter().flat_map(|&n| (0..dim).map(move |c| dim * n + c)).collect()
}
