//! Linear isotropic elasticity: the elasticity matrix in Voigt notation.

use nalgebra::DMatrix;

/// Isotropic linear elastic material.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearElastic {
    /// Young's modulus (Pa).
    pub e: f64,
    /// Poisson's ratio (-).
    pub nu: f64,
}

impl LinearElastic {
    /// Lame's first parameter (Pa).
    pub fn lambda(&self) -> f64 {
        self.e * self.nu / ((1.0 + self.nu) * (1.0 - 2.0 * self.nu))
    }

    /// Shear modulus (Pa).
    pub fn mu(&self) -> f64 {
        self.e / (2.0 * (1.0 + self.nu))
    }

    /// Oedometric (confined) modulus E (1-nu) / ((1+nu)(1-2nu)) (Pa).
    pub fn oedometric_modulus(&self) -> f64 {
        self.lambda() + 2.0 * self.mu()
    }

    /// Elasticity matrix: plane strain (xx, yy, xy) in 2D, full (xx, yy, zz, xy, yz, zx) in 3D,
    /// engineering shear strains.
    pub fn d_matrix(&self, dim: usize) -> DMatrix<f64> {
        let (l, m) = (self.lambda(), self.mu());
        let normal = if dim == 2 { 2 } else { 3 };
        let size = crate::kinematics::voigt_size(dim);
        let mut d = DMatrix::zeros(size, size);
        for i in 0..normal {
            for j in 0..normal {
                d[(i, j)] = l;
            }
            d[(i, i)] = l + 2.0 * m;
        }
        for i in normal..size {
            d[(i, i)] = m;
        }
        d
    }

    /// Out-of-plane normal stress in plane strain: lambda (eps_xx + eps_yy).
    pub fn plane_strain_szz(&self, eps_xx: f64, eps_yy: f64) -> f64 {
        self.lambda() * (eps_xx + eps_yy)
    }
}
