//! Geometry at a point of an element: Jacobian, shape-function gradients, strain-displacement matrix.

use nalgebra::{DMatrix, Matrix3};

/// dx/dxi as a 3x3 matrix (the (3,3) entry is 1 in 2D, so the determinant is the area Jacobian).
pub fn jacobian(dim: usize, x: &[[f64; 3]], dn: &[[f64; 3]]) -> Matrix3<f64> {
    let mut j = Matrix3::zeros();
    for (xa, da) in x.iter().zip(dn) {
        for r in 0..dim {
            for c in 0..dim {
                j[(r, c)] += xa[r] * da[c];
            }
        }
    }
    if dim == 2 {
        j[(2, 2)] = 1.0;
    }
    j
}

/// Spatial gradients dN_a/dx of all shape functions and the Jacobian determinant.
/// `None` if the Jacobian is singular.
pub fn gradients(dim: usize, x: &[[f64; 3]], dn: &[[f64; 3]]) -> Option<(Vec<[f64; 3]>, f64)> {
    let j = jacobian(dim, x, dn);
    let det = j.determinant();
    let inv = j.try_inverse()?;
    // dN/dx_c = sum_r dN/dxi_r (J^-1)_{r c}
    let grads = dn
        .iter()
        .map(|d| {
            let mut g = [0.0; 3];
            for (c, gc) in g.iter_mut().enumerate().take(dim) {
                *gc = (0..dim).map(|r| d[r] * inv[(r, c)]).sum();
            }
            g
        })
        .collect();
    Some((grads, det))
}

/// Number of Voigt strain components: 3 in plane strain (xx, yy, xy), 6 in 3D
/// (xx, yy, zz, xy, yz, zx); shear components are engineering strains.
pub fn voigt_size(dim: usize) -> usize {
    if dim == 2 {
        3
    } else {
        6
    }
}

/// Strain-displacement matrix for the given gradients.
pub fn b_matrix(dim: usize, grads: &[[f64; 3]]) -> DMatrix<f64> {
    let mut b = DMatrix::zeros(voigt_size(dim), dim * grads.len());
    for (a, g) in grads.iter().enumerate() {
        let c = dim * a;
        if dim == 2 {
            b[(0, c)] = g[0];
            b[(1, c + 1)] = g[1];
            b[(2, c)] = g[1];
            b[(2, c + 1)] = g[0];
        } else {
            b[(0, c)] = g[0];
            b[(1, c + 1)] = g[1];
            b[(2, c + 2)] = g[2];
            b[(3, c)] = g[1];
            b[(3, c + 1)] = g[0];
            b[(4, c + 1)] = g[2];
            b[(4, c + 2)] = g[1];
            b[(5, c)] = g[2];
            b[(5, c + 2)] = g[0];
        }
    }
    b
}
