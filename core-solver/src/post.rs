//! Nodal strain and stress for output: evaluated at each element's nodes and averaged.

use nalgebra::Matrix3;

use crate::hyperelastic::cauchy_and_green;
use crate::kinematics::gradients;
use crate::model::{Law, Model};

/// Symmetric tensors per node as [xx, yy, zz, xy, yz, zx] (tensor, not engineering, shear).
/// Linear law: small strain and stress. Neo-Hookean: Green-Lagrange strain and Cauchy stress.
#[derive(Debug, Clone, Default)]
pub struct NodalTensors {
    pub strain: Vec<[f64; 6]>,
    pub stress: Vec<[f64; 6]>,
}

/// Strain and stress from the displacement `u` (full, node-major). Plane strain: eps_zz = 0.
pub fn nodal_tensors(model: &Model, u: &[f64]) -> NodalTensors {
    let mesh = &model.mesh;
    let kind = mesh.kind;
    let dim = kind.dim();
    let nn = kind.node_count();
    let mut out = NodalTensors { strain: vec![[0.0; 6]; mesh.node_count()], stress: vec![[0.0; 6]; mesh.node_count()] };
    let mut count = vec![0usize; mesh.node_count()];
    let (lambda, mu) = (model.material.lambda(), model.material.mu());
    let (mut n, mut dn) = (vec![0.0; nn], vec![[0.0; 3]; nn]);
    for e in 0..mesh.element_count() {
        let nodes = mesh.element(e);
        let x = mesh.element_coords(e);
        for (a, &node) in nodes.iter().enumerate() {
            kind.shape(kind.node_xi(a), &mut n, &mut dn);
            let Some((grads, _)) = gradients(dim, &x, &dn) else { continue };
            // Displacement gradient H_ij = du_i/dx_j.
            let mut h = Matrix3::<f64>::zeros();
            for (b, &nb) in nodes.iter().enumerate() {
                for i in 0..dim {
                    for j in 0..dim {
                        h[(i, j)] += u[dim * nb + i] * grads[b][j];
                    }
                }
            }
            let pair = match model.law {
                Law::Linear => {
                    let eps = (h + h.transpose()) * 0.5;
                    let sig = Matrix3::identity() * (lambda * eps.trace()) + eps * (2.0 * mu);
                    let pack = |m: &Matrix3<f64>| [m[(0, 0)], m[(1, 1)], m[(2, 2)], m[(0, 1)], m[(1, 2)], m[(2, 0)]];
                    Some((pack(&sig), pack(&eps)))
                }
                Law::NeoHookean(law, _) => cauchy_and_green(&law, &h),
            };
            let Some((stress, strain)) = pair else { continue };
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
