//! Permeability laws K1(FVF) and the permeability tensor of a cell.

/// Principal permeability as a function of the fibre volume fraction (validated values).
#[derive(Debug, Clone, PartialEq)]
pub enum PermeabilityLaw {
    Constant {
        k: f64,
    },
    Exponential {
        c0: f64,
        c1: f64,
    },
    PowerLaw {
        k_ref: f64,
        fvf_ref: f64,
        exponent: f64,
    },
    KozenyCarman {
        fibre_radius: f64,
        kozeny_constant: f64,
    },
    /// Log-linear interpolation; `fvf` strictly increasing, `ln_k` = ln of the table values.
    Table {
        fvf: Vec<f64>,
        ln_k: Vec<f64>,
    },
}

impl PermeabilityLaw {
    /// K1 (m^2) at fibre volume fraction `fvf` in (0, 1).
    pub fn principal(&self, fvf: f64) -> f64 {
        match self {
            PermeabilityLaw::Constant { k } => *k,
            PermeabilityLaw::Exponential { c0, c1 } => c0 * (c1 * fvf).exp(),
            PermeabilityLaw::PowerLaw { k_ref, fvf_ref, exponent } => k_ref * (fvf / fvf_ref).powf(*exponent),
            PermeabilityLaw::KozenyCarman { fibre_radius, kozeny_constant } => {
                let porosity = 1.0 - fvf;
                fibre_radius * fibre_radius * porosity.powi(3) / (4.0 * kozeny_constant * fvf * fvf)
            }
            PermeabilityLaw::Table { fvf: xs, ln_k } => {
                let n = xs.len();
                if fvf <= xs[0] {
                    return ln_k[0].exp();
                }
                if fvf >= xs[n - 1] {
                    return ln_k[n - 1].exp();
                }
                let i = xs.partition_point(|x| *x <= fvf);
                let s = (fvf - xs[i - 1]) / (xs[i] - xs[i - 1]);
                (ln_k[i - 1] + s * (ln_k[i] - ln_k[i - 1])).exp()
            }
        }
    }

    /// dK1/dFVF (m^2) at `fvf`: the permeability's part of the Newton Jacobian.
    pub fn slope(&self, fvf: f64) -> f64 {
        let k = self.principal(fvf);
        match self {
            PermeabilityLaw::Constant { .. } => 0.0,
            PermeabilityLaw::Exponential { c1, .. } => c1 * k,
            PermeabilityLaw::PowerLaw { exponent, .. } => exponent * k / fvf,
            PermeabilityLaw::KozenyCarman { .. } => k * (-3.0 / (1.0 - fvf) - 2.0 / fvf),
            PermeabilityLaw::Table { fvf: xs, ln_k } => {
                let n = xs.len();
                if fvf <= xs[0] || fvf >= xs[n - 1] {
                    return 0.0;
                }
                let i = xs.partition_point(|x| *x <= fvf);
                k * (ln_k[i] - ln_k[i - 1]) / (xs[i] - xs[i - 1])
            }
        }
    }
}

/// Ratios of the principal values and the in-plane angle of axis 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Anisotropy {
    /// K2 / K1 (axis 2 in the x-y plane).
    pub ratio_2: f64,
    /// K3 / K1 (axis 3 = z).
    pub ratio_3: f64,
}

/// The symmetric tensor K = sum_a k_a e_a e_a^T, with e_1 at `angle` (rad) from x towards y.
pub fn tensor(k1: f64, aniso: &Anisotropy, angle: f64) -> [[f64; 3]; 3] {
    let (s, c) = angle.sin_cos();
    let e1 = [c, s, 0.0];
    let e2 = [-s, c, 0.0];
    let k2 = k1 * aniso.ratio_2;
    let k3 = k1 * aniso.ratio_3;
    let mut k = [[0.0; 3]; 3];
    for (i, row) in k.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = k1 * e1[i] * e1[j] + k2 * e2[i] * e2[j];
        }
    }
    k[2][2] += k3;
    k
}

/// n . K . n for a unit vector n.
pub fn normal_component(k: &[[f64; 3]; 3], n: &[f64; 3]) -> f64 {
    let mut v = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            v += n[i] * k[i][j] * n[j];
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_law_gives_1e_10_at_half() {
        // DESIGN.md 3: C0 = 1e-8, C1 = ln(1e-4) gives K = 1e-10 at FVF 0.5 exactly.
        let law = PermeabilityLaw::Exponential { c0: 1e-8, c1: (1e-4f64).ln() };
        assert!((law.principal(0.5) / 1e-10 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn rotated_tensor_keeps_principal_values() {
        let aniso = Anisotropy { ratio_2: 0.25, ratio_3: 1.0 };
        let k = tensor(4.0, &aniso, 0.3);
        let e1 = [0.3f64.cos(), 0.3f64.sin(), 0.0];
        let e2 = [-0.3f64.sin(), 0.3f64.cos(), 0.0];
        assert!((normal_component(&k, &e1) - 4.0).abs() < 1e-12);
        assert!((normal_component(&k, &e2) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn kozeny_carman_and_power_law_formulas() {
        // Kozeny-Carman with r = 5 um, k = 5 at FVF 0.5: 25e-12 * 0.125 / (4 * 5 * 0.25).
        let kc = PermeabilityLaw::KozenyCarman { fibre_radius: 5e-6, kozeny_constant: 5.0 };
        assert!((kc.principal(0.5) / (25e-12 * 0.125 / 5.0) - 1.0).abs() < 1e-12);
        let pl = PermeabilityLaw::PowerLaw { k_ref: 1e-10, fvf_ref: 0.5, exponent: -4.0 };
        assert!((pl.principal(0.25) / 16e-10 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn table_interpolates_log_linearly() {
        let law = PermeabilityLaw::Table { fvf: vec![0.4, 0.6], ln_k: vec![(1e-9f64).ln(), (1e-11f64).ln()] };
        assert!((law.principal(0.5) / 1e-10 - 1.0).abs() < 1e-12);
    }

    /// The slope of every law against a central difference of its values (step 1e-6: the
    /// difference's error is ~1e-12 relative, well inside 1e-7).
    #[test]
    fn slopes_match_central_differences() {
        let laws = [
            PermeabilityLaw::Constant { k: 1e-10 },
            PermeabilityLaw::Exponential { c0: 1e-8, c1: -9.2103 },
            PermeabilityLaw::PowerLaw { k_ref: 1e-10, fvf_ref: 0.5, exponent: -4.0 },
            PermeabilityLaw::KozenyCarman { fibre_radius: 5e-6, kozeny_constant: 5.0 },
            PermeabilityLaw::Table { fvf: vec![0.4, 0.6], ln_k: vec![(1e-9f64).ln(), (1e-11f64).ln()] },
        ];
        for law in &laws {
            let (x, h) = (0.45, 1e-6);
            let fd = (law.principal(x + h) - law.principal(x - h)) / (2.0 * h);
            let scale = law.principal(x) * 10.0;
            assert!((law.slope(x) - fd).abs() <= 1e-7 * scale, "{law:?}: {} vs {fd}", law.slope(x));
        }
    }
}
