//! Nodal strain and stress for output: evaluated at each element's nodes and averaged.

use crate::kinematics::{b_matrix, gradients};
use crate::material::LinearElastic;
use crate::mesh::Mesh;

/// Symmetric tensors per node as [xx, yy, zz, xy, yz, zx] (tensor, not engineering, shear).
#[derive(Debug, Clone, Default)]
pub struct NodalTensors {
    pub strain: Vec<[f64; 6]>,
    pub stress: Vec<[f64; 6]>,
}

/// Small-strain strain and stress from the displacement `u` (full, node-major).
/// Plane strain: eps_zz = 0 and sigma_zz = lambda (eps_xx + eps_yy).
pub fn nodal_tensors(mesh: &Mesh, material: &LinearElastic, u: &[f64]) -> NodalTensors {
    let kind = mesh.kind;
    let dim = kind.dim();
    let nn = kind.node_count();
    let mut out = NodalTensors { strain: vec![[0.0; 6]; mesh.node_count()], stress: vec![[0.0; 6]; mesh.node_count()] };
    let mut count = vec![0usize; mesh.node_count()];
    let d = material.d_matrix(dim);
    let (mut n, mut dn) = (vec![0.0; nn], vec![[0.0; 3]; nn]);
    for e in 0..mesh.element_count() {
        let nodes = mesh.element(e);
        let x = mesh.element_coords(e);
        let ue = nalgebra::DVector::from_iterator(
            dim * nn,
            nodes.iter().flat_map(|&a| (0..dim).map(move |c| u[dim * a + c])),
        );
        for (a, &node) in nodes.iter().enumerate() {
            kind.shape(kind.node_xi(a), &mut n, &mut dn);
            let Some((grads, _)) = gradients(dim, &x, &dn) else { continue };
            let b = b_matrix(dim, &grads);
            let eps = &b * &ue;
            let sig = &d * &eps;
            let (strain, stress) = if dim == 2 {
                let szz = material.plane_strain_szz(eps[0], eps[1]);
                ([eps[0], eps[1], 0.0, 0.5 * eps[2], 0.0, 0.0], [sig[0], sig[1], szz, sig[2], 0.0, 0.0])
            } else {
                (
                    [eps[0], eps[1], eps[2], 0.5 * eps[3], 0.5 * eps[4], 0.5 * eps[5]],
                    [sig[0], sig[1], sig[2], sig[3], sig[4], sig[5]],
                )
            };
            for i in 0..6 {
                out.strain[node][i] += strain[i];
                out.stress[node][i] += stress[i];
            }
            count[node] += 1;
        }
    }
    for (node, &c) in count.iter().enumerate() {
        if c > 0 {
            for i in 0..6 {
                out.strain[node][i] /= c as f64;
                out.stress[node][i] /= c as f64;
            }
        }
    }
    out
}
