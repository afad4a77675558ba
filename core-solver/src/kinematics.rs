//! Geometry at a point of an element: Jacobian and shape-function gradients.

use nalgebra::Matrix3;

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
