//! Compaction laws of the fabric, for a laterally confined column segment: its compressive
//! effective stress as a function of its stretch (current over initial height), the inverse,
//! and the tangent modulus that the fixed-stress split needs.

/// The fabric's law, as the scene selects it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FabricLaw {
    /// No effective stress, no solid solve.
    Rigid,
    Hypoelastic(Hypoelastic),
}

/// Hypoelastic in true strain: d(sigma) = E(FVF) d(eps), E(FVF) = e_ref FVF / fvf_ref; confined
/// laterally, the through-thickness modulus is the constrained one, E (1 - nu) / ((1 + nu) (1 - 2 nu)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hypoelastic {
    /// Pa, > 0.
    pub e_ref: f64,
    /// In (0, 1).
    pub fvf_ref: f64,
    /// In [0, 0.5).
    pub nu: f64,
}

impl Hypoelastic {
    /// Constrained over Young's modulus.
    pub fn confinement(&self) -> f64 {
        let nu = self.nu;
        (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu))
    }

    /// Constrained tangent modulus d(sigma) / d(ln(h0 / h)) at fibre volume fraction `fvf` (Pa).
    pub fn tangent(&self, fvf: f64) -> f64 {
        self.confinement() * self.e_ref * fvf / self.fvf_ref
    }

    /// Compressive stress of a segment that started at `fvf0` and now has `stretch` = h / h0:
    /// with the fibre conserved FVF = fvf0 / stretch, and the integral of the tangent over
    /// d ln(h0 / h) is tangent(fvf0) (1 / stretch - 1).
    pub fn stress(&self, fvf0: f64, stretch: f64) -> f64 {
        self.tangent(fvf0) * (1.0 / stretch - 1.0)
    }

    /// The stretch at compressive stress `sigma`; None below -tangent(fvf0), where the law has
    /// no state (infinite stretch).
    pub fn stretch(&self, fvf0: f64, sigma: f64) -> Option<f64> {
        let a = self.tangent(fvf0);
        (sigma + a > 0.0).then(|| a / (sigma + a))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stress_is_the_integral_of_the_tangent_and_stretch_its_inverse() {
        let law = Hypoelastic { e_ref: 1.0e6, fvf_ref: 0.5, nu: 0.3 };
        let (fvf0, stretch): (f64, f64) = (0.25, 0.5);
        // Midpoint rule in ln(h0/h) with 20000 intervals: relative error ~ 1e-9.
        let n = 20000;
        let total = (1.0 / stretch).ln();
        let integral: f64 = (0..n)
            .map(|k| {
                let e = (k as f64 + 0.5) * total / n as f64;
                law.tangent(fvf0 * e.exp()) * total / n as f64
            })
            .sum();
        let s = law.stress(fvf0, stretch);
        assert!((s / integral - 1.0).abs() < 1e-8, "{s} vs {integral}");
        let back = law.stretch(fvf0, s).expect("a state at this stress");
        assert!((back - stretch).abs() < 1e-14);
        assert!(law.stretch(fvf0, -law.tangent(fvf0)).is_none());
    }
}
