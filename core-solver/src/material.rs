//! Linear isotropic elasticity: the constants.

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
}
