//! Permeability laws K1(FVF) and the permeability tensor of a cell: principal values K1, K2, K3,
//! each a law of FVF (or K2, K3 a fixed ratio to K1), on principal axes from a frame per cell
//! (the box's x, y, z; on an imported surface its tangent plane and normal) turned by the
//! cell's fibre angle.

use crate::dual::Real;
use crate::mesh::{cross, dot, norm, scale, sub, Vec3};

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
        self.principal_and_slope(fvf).1
    }

    /// K1 and dK1/dFVF at `fvf`, the law evaluated once for both (the Newton Jacobian asks
    /// for both at every face).
    pub fn principal_and_slope(&self, fvf: f64) -> (f64, f64) {
        let k = self.principal(fvf);
        let slope = match self {
            PermeabilityLaw::Constant { .. } => 0.0,
            PermeabilityLaw::Exponential { c1, .. } => c1 * k,
            PermeabilityLaw::PowerLaw { exponent, .. } => exponent * k / fvf,
            PermeabilityLaw::KozenyCarman { .. } => k * (-3.0 / (1.0 - fvf) - 2.0 / fvf),
            PermeabilityLaw::Table { fvf: xs, ln_k } => {
                let n = xs.len();
                if fvf <= xs[0] || fvf >= xs[n - 1] {
                    0.0
                } else {
                    let i = xs.partition_point(|x| *x <= fvf);
                    k * (ln_k[i] - ln_k[i - 1]) / (xs[i] - xs[i - 1])
                }
            }
        };
        (k, slope)
    }
}

/// How a principal value other than K1 follows the fibre volume fraction.
#[derive(Debug, Clone, PartialEq)]
pub enum Principal {
    /// A fixed ratio to K1.
    Ratio(f64),
    /// A law of its own.
    Law(PermeabilityLaw),
}

impl Principal {
    /// K_i / K1 at `fvf` (a number over [`Real`], so the Newton sees dK_i/dFVF), given K1 `k1`.
    pub fn ratio<S: Real>(&self, fvf: S, k1: S) -> Ratio<S> {
        match self {
            Principal::Ratio(r) => Ratio::Fixed(*r),
            Principal::Law(law) => {
                Ratio::Varying(fvf.chain_law(|x| law.principal(x), |x| law.principal_and_slope(x)) / k1)
            }
        }
    }
}

/// K_i / K1 of one cell: a fixed number (applied by `scale`, so the box's formulas are the
/// same operations as before the tensor) or a varying one.
#[derive(Clone, Copy)]
pub enum Ratio<S> {
    Fixed(f64),
    Varying(S),
}

impl<S: Real> Ratio<S> {
    pub fn times(self, x: S) -> S {
        match self {
            Ratio::Fixed(r) => x.scale(r),
            Ratio::Varying(r) => x * r,
        }
    }

    pub fn value(self) -> f64 {
        match self {
            Ratio::Fixed(r) => r,
            Ratio::Varying(r) => r.value(),
        }
    }
}

/// K2 and K3 against K1 (the principal law), and where the axes lie.
#[derive(Debug, Clone, PartialEq)]
pub struct Anisotropy {
    /// K2 (axis 2: on the box in the x-y plane, on a surface in its tangent plane).
    pub k2: Principal,
    /// K3 (axis 3: on the box z, on a surface its normal, through the thickness).
    pub k3: Principal,
    /// On an imported surface: the reference vector whose projection onto the tangent plane,
    /// turned by the fibre angle about the normal, is axis 1.
    pub reference: Vec3,
}

/// A cell's principal axes before its fibre angle turns axes 1 and 2 about axis 3.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    pub axes: [Vec3; 3],
}

impl Frame {
    /// The box's frame: x, y, z (the fibre angle turns axis 1 from x towards y).
    pub const BOX: Frame = Frame { axes: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]] };

    /// On a surface element of unit normal `normal`: axis 1 is `reference` projected onto the
    /// tangent plane, axis 2 = normal x axis 1, axis 3 the normal; None if `reference` is
    /// (within 1e-6 rad) along the normal, where the projection has no direction.
    pub fn on_surface(normal: Vec3, reference: Vec3) -> Option<Frame> {
        let r = scale(reference, 1.0 / norm(reference));
        let t = sub(r, scale(normal, dot(r, normal)));
        let length = norm(t);
        if length.is_nan() || length <= 1e-6 {
            return None;
        }
        let t1 = scale(t, 1.0 / length);
        Some(Frame { axes: [t1, cross(normal, t1), normal] })
    }

    /// The principal axes with axes 1 and 2 turned by `angle` (rad) about axis 3. With the box's
    /// frame these are exactly (cos, sin, 0), (-sin, cos, 0), z.
    pub fn turned(&self, angle: f64) -> [Vec3; 3] {
        let (sin, cos) = if angle == 0.0 { (0.0, 1.0) } else { angle.sin_cos() };
        let [a, b, n] = self.axes;
        let e1 = [0, 1, 2].map(|i| cos * a[i] + sin * b[i]);
        let e2 = [0, 1, 2].map(|i| cos * b[i] - sin * a[i]);
        [e1, e2, n]
    }
}

/// The frame of each element of `surface` (`Frame::on_surface` on its unit normal), or the
/// index of the first element whose normal `reference` lies along.
pub fn surface_frames(surface: &crate::surface::Surface, reference: Vec3) -> Result<Vec<Frame>, usize> {
    (0..surface.elements.len())
        .map(|e| {
            let a = surface.element_area_vector(e);
            Frame::on_surface(scale(a, 1.0 / norm(a)), reference).ok_or(e)
        })
        .collect()
}

/// The symmetric tensor K = sum_a k_a e_a e_a^T of principal values `k` on `axes`.
pub fn tensor(k: [f64; 3], axes: &[Vec3; 3]) -> [[f64; 3]; 3] {
    let mut t = [[0.0; 3]; 3];
    for (i, row) in t.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|a| k[a] * axes[a][i] * axes[a][j]).sum();
        }
    }
    t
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
        let axes = Frame::BOX.turned(0.3);
        let k = tensor([4.0, 1.0, 2.0], &axes);
        let e1 = [0.3f64.cos(), 0.3f64.sin(), 0.0];
        let e2 = [-0.3f64.sin(), 0.3f64.cos(), 0.0];
        assert!((normal_component(&k, &e1) - 4.0).abs() < 1e-12);
        assert!((normal_component(&k, &e2) - 1.0).abs() < 1e-12);
        assert!((normal_component(&k, &[0.0, 0.0, 1.0]) - 2.0).abs() < 1e-12);
    }

    /// A tilted surface's frame: axis 1 is the reference's projection (the part along the
    /// normal removed), axes orthonormal and right-handed, axis 3 the normal; a reference
    /// along the normal has no projection.
    #[test]
    fn surface_frame_projects_the_reference() {
        let s = 0.5f64.sqrt();
        let normal = [0.0, s, s];
        let f = Frame::on_surface(normal, [1.0, 1.0, 0.0]).expect("a projection");
        let expected = [1.0, 0.5, -0.5].map(|v| v / 1.5f64.sqrt());
        for i in 0..3 {
            assert!((f.axes[0][i] - expected[i]).abs() < 1e-15, "{:?}", f.axes[0]);
        }
        for (a, b) in [(0, 1), (1, 2), (0, 2)] {
            assert!(dot(f.axes[a], f.axes[b]).abs() < 1e-15);
        }
        let c = cross(f.axes[0], f.axes[1]);
        assert!((0..3).all(|i| (c[i] - normal[i]).abs() < 1e-15));
        assert!(Frame::on_surface(normal, [0.0, 2.0, 2.0]).is_none());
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
