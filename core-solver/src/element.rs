//! Element matrices of small-strain linear elasticity.

use nalgebra::DMatrix;

use crate::kinematics::{b_matrix, gradients};
use crate::mesh::{Mesh, MeshError};

/// Stiffness matrix of element `e`: sum over Gauss points of B^T D B det(J) w.
pub fn linear_stiffness(mesh: &Mesh, e: usize, d: &DMatrix<f64>) -> Result<DMatrix<f64>, MeshError> {
    let kind = mesh.kind;
    let dim = kind.dim();
    let nn = kind.node_count();
    let x = mesh.element_coords(e);
    let mut k = DMatrix::zeros(dim * nn, dim * nn);
    let (mut n, mut dn) = (vec![0.0; nn], vec![[0.0; 3]; nn]);
    for q in kind.quadrature() {
        kind.shape(q.xi, &mut n, &mut dn);
        let (grads, det) = gradients(dim, &x, &dn)
            .filter(|(_, det)| *det > 0.0)
            .ok_or(MeshError::NegativeVolume { element: e + 1, det: 0.0, xi: q.xi })?;
        let b = b_matrix(dim, &grads);
        let db = d * &b;
        k.gemm_tr(q.weight * det, &b, &db, 1.0);
    }
    Ok(k)
}

/// Global dof numbers of element `e` (node-major, `dim` per node).
pub fn element_dofs(mesh: &Mesh, e: usize) -> Vec<usize> {
    let dim = mesh.dim();
    mesh.element(e).iter().flat_map(|&n| (0..dim).map(move |c| dim * n + c)).collect()
}
