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

/// Hypoelastic in true strain: d(sigma) = E(FVF) d(eps), E(FVF) = e_ref (FVF / fvf_ref)^exponent
/// (exponent 1: the linear law of DESIGN.md 3); confined laterally, the through-thickness
/// modulus is the constrained one, E (1 - nu) / ((1 + nu) (1 - 2 nu)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hypoelastic {
    /// Pa, > 0.
    pub e_ref: f64,
    /// In (0, 1).
    pub fvf_ref: f64,
    /// In [0, 0.5).
    pub nu: f64,
    /// >= 0 (0: a constant modulus).
    pub exponent: f64,
}

impl Hypoelastic {
    /// Constrained over Young's modulus.
    pub fn confinement(&self) -> f64 {
        let nu = self.nu;
        (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu))
    }

    /// Constrained tangent modulus d(sigma) / d(ln(h0 / h)) at fibre volume fraction `fvf` (Pa).
    pub fn tangent(&self, fvf: f64) -> f64 {
        self.confinement() * self.e_ref * (fvf / self.fvf_ref).powf(self.exponent)
    }

    /// Compressive stress of a segment that started at `fvf0` and now has `stretch` = h / h0.
    /// With the fibre conserved FVF = fvf0 / stretch and d ln(h0 / h) = d FVF / FVF, the
    /// integral of the tangent is M_ref (FVF^n - fvf0^n) / (n fvf_ref^n), or M_ref ln(FVF / fvf0)
    /// for n = 0 (M_ref the constrained e_ref).
    pub fn stress(&self, fvf0: f64, stretch: f64) -> f64 {
        let fvf = fvf0 / stretch;
        let n = self.exponent;
        let m_ref = self.confinement() * self.e_ref;
        if n == 0.0 {
            m_ref * (fvf / fvf0).ln()
        } else {
            m_ref * ((fvf / self.fvf_ref).powf(n) - (fvf0 / self.fvf_ref).powf(n)) / n
        }
    }

    /// The stretch at compressive stress `sigma`, the inverse of `stress`; None at or below
    /// `lowest_stress`, where the law has no state (infinite stretch).
    pub fn stretch(&self, fvf0: f64, sigma: f64) -> Option<f64> {
        let n = self.exponent;
        let m_ref = self.confinement() * self.e_ref;
        if n == 0.0 {
            return Some((-sigma / m_ref).exp());
        }
        let x = (fvf0 / self.fvf_ref).powf(n) + n * sigma / m_ref;
        (x > 0.0).then(|| fvf0 / (self.fvf_ref * x.powf(1.0 / n)))
    }

    /// The tension at which the stretch becomes infinite: -tangent(fvf0) / n (-infinity for n = 0).
    pub fn lowest_stress(&self, fvf0: f64) -> f64 {
        if self.exponent == 0.0 {
            f64::NEG_INFINITY
        } else {
            -self.tangent(fvf0) / self.exponent
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stress_is_the_integral_of_the_tangent_and_stretch_its_inverse() {
        for exponent in [0.0, 1.0, 2.5] {
            let law = Hypoelastic { e_ref: 1.0e6, fvf_ref: 0.5, nu: 0.3, exponent };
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
            assert!((s / integral - 1.0).abs() < 1e-8, "n = {exponent}: {s} vs {integral}");
            let back = law.stretch(fvf0, s).expect("a state at this stress");
            assert!((back - stretch).abs() < 1e-14, "n = {exponent}: {back}");
            if exponent > 0.0 {
                assert!(law.stretch(fvf0, law.lowest_stress(fvf0)).is_none());
                let near = law.stretch(fvf0, 0.999 * law.lowest_stress(fvf0)).expect("a state");
                assert!(near > 1.0);
            }
        }
    }
}
