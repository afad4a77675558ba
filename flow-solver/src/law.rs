//! Compaction laws of the fabric. Each law gives, for a laterally confined column segment, its
//! compressive effective stress as a function of its stretch (current over initial height), the
//! inverse, and the tangent modulus (what the through-thickness columns and the fixed-stress
//! split need); and the moduli of the plane-strain solid (`plane_strain`).

/// The fabric's law, as the scene selects it.
#[derive(Debug, Clone, PartialEq)]
pub enum FabricLaw {
    /// No effective stress, no solid solve.
    Rigid,
    Elastic(CompactionLaw),
}

/// A poro-elastic fabric's law.
#[derive(Debug, Clone, PartialEq)]
pub enum CompactionLaw {
    /// Hypoelastic in true strain with E = e_ref (FVF / fvf_ref)^exponent.
    PowerLaw(Hypoelastic),
    /// Hypoelastic in true strain with the confined compressive stress tabulated against FVF.
    Tabulated(Tabulated),
    /// St. Venant-Kirchhoff, total Lagrangian, constant E and nu.
    StVenantKirchhoff(StVenantKirchhoff),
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

/// The confined compressive stress as a table against FVF, linear between the rows and
/// extrapolated linearly beyond both ends; the stress of a segment is measured from the
/// table's value at its initial FVF (the preform starts unloaded). Hypoelastic in true
/// strain: the confined tangent is FVF d(sigma)/d(FVF), Young's modulus that over the
/// confinement factor of `nu`.
#[derive(Debug, Clone, PartialEq)]
pub struct Tabulated {
    /// Strictly increasing, in (0, 1), at least 2 rows.
    pub fvf: Vec<f64>,
    /// Pa, strictly increasing.
    pub stress: Vec<f64>,
    /// In [0, 0.5).
    pub nu: f64,
}

/// St. Venant-Kirchhoff: S = lambda tr(E) I + 2 mu E with the total Green-Lagrange strain E.
/// Confined, the compressive Cauchy stress is M l (1 - l^2) / 2 (l the stretch, M the
/// constrained modulus): it peaks at l = 1 / sqrt(3) and falls beyond (DESIGN.md 3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StVenantKirchhoff {
    /// Young's modulus (Pa), > 0.
    pub e: f64,
    /// In [0, 0.5).
    pub nu: f64,
    /// The fabric's initial FVF (the tangent is asked for by FVF).
    pub fvf0: f64,
}

/// The confined compression limit stretch of St. Venant-Kirchhoff, 1 / sqrt(3).
pub const SVK_LIMIT_STRETCH: f64 = 0.577_350_269_189_625_8;

/// Constrained over Young's modulus for Poisson ratio `nu`.
pub fn confinement(nu: f64) -> f64 {
    (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu))
}

impl CompactionLaw {
    pub fn nu(&self) -> f64 {
        match self {
            CompactionLaw::PowerLaw(l) => l.nu,
            CompactionLaw::Tabulated(l) => l.nu,
            CompactionLaw::StVenantKirchhoff(l) => l.nu,
        }
    }

    /// Constrained tangent modulus d(sigma) / d(ln(h0 / h)) at fibre volume fraction `fvf` (Pa).
    pub fn tangent(&self, fvf: f64) -> f64 {
        match self {
            CompactionLaw::PowerLaw(l) => l.tangent(fvf),
            CompactionLaw::Tabulated(l) => l.tangent(fvf),
            CompactionLaw::StVenantKirchhoff(l) => l.tangent(l.fvf0 / fvf),
        }
    }

    /// Compressive stress of a confined segment that started at `fvf0` and now has `stretch`.
    pub fn stress(&self, fvf0: f64, stretch: f64) -> f64 {
        match self {
            CompactionLaw::PowerLaw(l) => l.stress(fvf0, stretch),
            CompactionLaw::Tabulated(l) => l.table_stress(fvf0 / stretch) - l.table_stress(fvf0),
            CompactionLaw::StVenantKirchhoff(l) => l.stress(stretch),
        }
    }

    /// The stretch at compressive stress `sigma`, the inverse of `stress` on its rising branch;
    /// None outside (`lowest_stress`, `highest_stress`).
    pub fn stretch(&self, fvf0: f64, sigma: f64) -> Option<f64> {
        match self {
            CompactionLaw::PowerLaw(l) => l.stretch(fvf0, sigma),
            CompactionLaw::Tabulated(l) => l.fvf_at(sigma + l.table_stress(fvf0)).map(|fvf| fvf0 / fvf),
            CompactionLaw::StVenantKirchhoff(l) => l.stretch(sigma),
        }
    }

    /// The tension at which the stretch becomes infinite (-infinity if none).
    pub fn lowest_stress(&self, fvf0: f64) -> f64 {
        match self {
            CompactionLaw::PowerLaw(l) => l.lowest_stress(fvf0),
            CompactionLaw::Tabulated(l) => l.table_stress(0.0) - l.table_stress(fvf0),
            CompactionLaw::StVenantKirchhoff(_) => f64::NEG_INFINITY,
        }
    }

    /// The largest compressive stress the law can carry (infinity if it has no peak).
    pub fn highest_stress(&self) -> f64 {
        match self {
            CompactionLaw::StVenantKirchhoff(l) => l.stress(SVK_LIMIT_STRETCH),
            _ => f64::INFINITY,
        }
    }

    /// The confined modulus over a true-strain increment from `from` to `to` (FVF): the stress
    /// change over ln(to / from), so that a confined increment of any size follows the law
    /// exactly; the tangent at the geometric mean when the change is tiny (second order).
    pub fn secant(&self, fvf0: f64, from: f64, to: f64) -> f64 {
        let log = (to / from).ln();
        if log.abs() < 1e-6 {
            return self.tangent((from * to).sqrt());
        }
        (self.stress(fvf0, fvf0 / to) - self.stress(fvf0, fvf0 / from)) / log
    }
}

/// x^n, without the libm call for the default linear law (n = 1), which the column solve
/// evaluates millions of times per run (pow was a quarter of the reference run's time).
fn power(x: f64, n: f64) -> f64 {
    if n == 1.0 {
        x
    } else {
        x.powf(n)
    }
}

impl Hypoelastic {
    /// Constrained over Young's modulus.
    pub fn confinement(&self) -> f64 {
        confinement(self.nu)
    }

    /// Constrained tangent modulus d(sigma) / d(ln(h0 / h)) at fibre volume fraction `fvf` (Pa).
    pub fn tangent(&self, fvf: f64) -> f64 {
        self.confinement() * self.e_ref * power(fvf / self.fvf_ref, self.exponent)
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
            m_ref * (power(fvf / self.fvf_ref, n) - power(fvf0 / self.fvf_ref, n)) / n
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
        let x = power(fvf0 / self.fvf_ref, n) + n * sigma / m_ref;
        (x > 0.0).then(|| fvf0 / (self.fvf_ref * power(x, 1.0 / n)))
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

impl Tabulated {
    /// The row segment used at `fvf` (the first or last one outside the table).
    fn segment(&self, fvf: f64) -> usize {
        let last = self.fvf.len() - 2;
        self.fvf[1..=last].iter().take_while(|&&f| f <= fvf).count()
    }

    fn slope(&self, k: usize) -> f64 {
        (self.stress[k + 1] - self.stress[k]) / (self.fvf[k + 1] - self.fvf[k])
    }

    /// The table's stress at `fvf` (linear, extrapolated).
    pub fn table_stress(&self, fvf: f64) -> f64 {
        let k = self.segment(fvf);
        self.stress[k] + self.slope(k) * (fvf - self.fvf[k])
    }

    /// FVF d(sigma)/d(FVF): the confined tangent in true strain.
    pub fn tangent(&self, fvf: f64) -> f64 {
        fvf * self.slope(self.segment(fvf))
    }

    /// The FVF at which the table's stress is `sigma`; None at or below FVF 0.
    fn fvf_at(&self, sigma: f64) -> Option<f64> {
        let last = self.stress.len() - 2;
        let k = self.stress[1..=last].iter().take_while(|&&s| s <= sigma).count();
        let fvf = self.fvf[k] + (sigma - self.stress[k]) / self.slope(k);
        (fvf > 0.0).then_some(fvf)
    }
}

impl StVenantKirchhoff {
    pub fn constrained(&self) -> f64 {
        confinement(self.nu) * self.e
    }

    /// Confined compressive Cauchy stress at stretch l: M l (1 - l^2) / 2.
    pub fn stress(&self, l: f64) -> f64 {
        0.5 * self.constrained() * l * (1.0 - l * l)
    }

    /// d(stress) / d(ln(1 / l)) = M l (3 l^2 - 1) / 2 (zero at the limit stretch).
    pub fn tangent(&self, l: f64) -> f64 {
        0.5 * self.constrained() * l * (3.0 * l * l - 1.0)
    }

    /// The stretch l >= 1 / sqrt(3) with stress(l) = sigma: the largest root of
    /// l^3 - l + 2 sigma / M = 0 (trigonometric form while three roots are real, Cardano's
    /// formula in tension beyond); None above the peak stress.
    pub fn stretch(&self, sigma: f64) -> Option<f64> {
        let q = 2.0 * sigma / self.constrained();
        let peak = 2.0 / (3.0 * 3f64.sqrt());
        if q > peak {
            return None;
        }
        if q >= -peak {
            let angle = (-1.5 * 3f64.sqrt() * q).clamp(-1.0, 1.0).acos() / 3.0;
            Some(2.0 / 3f64.sqrt() * angle.cos())
        } else {
            let root = (0.25 * q * q - 1.0 / 27.0).sqrt();
            Some((-0.5 * q + root).cbrt() + (-0.5 * q - root).cbrt())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Midpoint rule in ln(h0/h) with 20000 intervals: relative error ~ 1e-9.
    fn integrated_tangent(law: &CompactionLaw, fvf0: f64, stretch: f64) -> f64 {
        let n = 20000;
        let total = (1.0 / stretch).ln();
        (0..n)
            .map(|k| {
                let e = (k as f64 + 0.5) * total / n as f64;
                law.tangent(fvf0 * e.exp()) * total / n as f64
            })
            .sum()
    }

    #[test]
    fn stress_is_the_integral_of_the_tangent_and_stretch_its_inverse() {
        let table = Tabulated { fvf: vec![0.2, 0.3, 0.45, 0.6], stress: vec![-1.0e4, 2.0e4, 1.5e5, 9.0e5], nu: 0.2 };
        let laws: Vec<CompactionLaw> = [0.0, 1.0, 2.5]
            .into_iter()
            .map(|exponent| CompactionLaw::PowerLaw(Hypoelastic { e_ref: 1.0e6, fvf_ref: 0.5, nu: 0.3, exponent }))
            .chain([
                CompactionLaw::Tabulated(table),
                CompactionLaw::StVenantKirchhoff(StVenantKirchhoff { e: 1.0e6, nu: 0.3, fvf0: 0.25 }),
            ])
            .collect();
        for law in &laws {
            let (fvf0, stretch): (f64, f64) = (0.25, 0.62);
            let integral = integrated_tangent(law, fvf0, stretch);
            let s = law.stress(fvf0, stretch);
            // The tabulated tangent jumps at the rows: the midpoint rule is first order there.
            let tol = if matches!(law, CompactionLaw::Tabulated(_)) { 1e-3 } else { 1e-8 };
            assert!((s / integral - 1.0).abs() < tol, "{law:?}: {s} vs {integral}");
            let back = law.stretch(fvf0, s).expect("a state at this stress");
            assert!((back - stretch).abs() < 1e-13, "{law:?}: {back}");
            let lowest = law.lowest_stress(fvf0);
            if lowest.is_finite() {
                assert!(law.stretch(fvf0, lowest).is_none(), "{law:?}");
                assert!(law.stretch(fvf0, 0.999 * lowest).expect("a state") > 1.0, "{law:?}");
            }
            // Unloaded at the start.
            assert!(law.stress(fvf0, 1.0).abs() < 1e-9, "{law:?}");
        }
    }

    #[test]
    fn st_venant_kirchhoff_peaks_at_the_limit_stretch_and_inverts_in_tension() {
        let law = StVenantKirchhoff { e: 2.0e6, nu: 0.0, fvf0: 0.25 };
        let peak = law.stress(SVK_LIMIT_STRETCH);
        assert!(law.stress(SVK_LIMIT_STRETCH - 1e-4) < peak && law.stress(SVK_LIMIT_STRETCH + 1e-4) < peak);
        assert!(law.tangent(SVK_LIMIT_STRETCH).abs() < 1e-9 * law.e);
        assert!(law.stretch(peak * (1.0 + 1e-9)).is_none());
        for l in [0.58, 0.9, 1.0, 1.3, 3.0] {
            let back = law.stretch(law.stress(l)).expect("on the rising branch");
            assert!((back - l).abs() < 1e-9, "{l}: {back}");
        }
    }

    #[test]
    fn secant_modulus_reproduces_the_stress_change() {
        let law = CompactionLaw::PowerLaw(Hypoelastic { e_ref: 1.0e6, fvf_ref: 0.5, nu: 0.0, exponent: 1.0 });
        let (fvf0, a, b) = (0.25, 0.3, 0.33);
        let m = law.secant(fvf0, a, b);
        let change = law.stress(fvf0, fvf0 / b) - law.stress(fvf0, fvf0 / a);
        assert!((m * (b / a).ln() / change - 1.0).abs() < 1e-12);
        // Tiny change: the tangent at the geometric mean.
        let tiny = law.secant(fvf0, a, a * (1.0 + 1e-9));
        assert!((tiny / law.tangent(a) - 1.0).abs() < 1e-8);
    }
}
