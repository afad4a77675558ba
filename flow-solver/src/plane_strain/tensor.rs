//! 2 x 2 tensor helpers of the plane-strain solid (in-plane components; the out-of-plane
//! stretch is 1). Written over [`Real`], so the hypoelastic update is evaluated with `f64` and
//! differentiated exactly with `Dual` (the Newton stiffness).

use crate::dual::Real;

pub type Mat2 = [[f64; 2]; 2];

pub const IDENTITY: Mat2 = [[1.0, 0.0], [0.0, 1.0]];

fn zero<T: Real>() -> [[T; 2]; 2] {
    [[T::constant(0.0); 2]; 2]
}

pub fn mul<T: Real>(a: &[[T; 2]; 2], b: &[[T; 2]; 2]) -> [[T; 2]; 2] {
    let mut c = zero();
    for i in 0..2 {
        for j in 0..2 {
            c[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j];
        }
    }
    c
}

pub fn transpose<T: Real>(a: &[[T; 2]; 2]) -> [[T; 2]; 2] {
    [[a[0][0], a[1][0]], [a[0][1], a[1][1]]]
}

pub fn det<T: Real>(a: &[[T; 2]; 2]) -> T {
    a[0][0] * a[1][1] - a[0][1] * a[1][0]
}

pub fn inverse(a: &Mat2) -> Mat2 {
    let d = det(a);
    [[a[1][1] / d, -a[0][1] / d], [-a[1][0] / d, a[0][0] / d]]
}

/// The rotation angle of the polar decomposition F = R U (det F > 0), closed form in 2D:
/// atan2(y, x) with y = F10 - F01, x = F00 + F11; its derivative (x dy - y dx) / (x^2 + y^2).
pub fn rotation_angle<T: Real>(f: &[[T; 2]; 2]) -> T {
    let (y, x) = (f[1][0] - f[0][1], f[0][0] + f[1][1]);
    let (y0, x0) = (y.value(), x.value());
    let r2 = x0 * x0 + y0 * y0;
    // (a term of value 0 that carries the derivative)
    T::constant(y0.atan2(x0)) + (y.scale(x0) - x.scale(y0)).scale(1.0 / r2)
}

pub fn rotation<T: Real>(angle: T) -> [[T; 2]; 2] {
    let (s, c) = angle.value().sin_cos();
    let (sin, cos) = (angle.chain(s, c), angle.chain(c, -s));
    [[cos, -sin], [sin, cos]]
}

/// atanh(r) / r of r = sqrt(s), 0 <= s < 1, and its derivative in s: even in r, so smooth in
/// s down to 0 (series 1 + s/3 + s^2/5 + ... below 1e-3, to round-off).
fn atanh_ratio(s: f64) -> (f64, f64) {
    if s < 1e-3 {
        let value = (0..7).rev().fold(0.0, |acc, k| acc * s + 1.0 / (2 * k + 1) as f64);
        let slope = (1..7).rev().fold(0.0, |acc, k| acc * s + k as f64 / (2 * k + 1) as f64);
        (value, slope)
    } else {
        let r = s.sqrt();
        let value = r.atanh() / r;
        (value, (1.0 / (1.0 - s) - value) / (2.0 * s))
    }
}

/// ln of a symmetric positive definite matrix A, eigenvalues m (1 +- g) (m the mean, g the
/// half gap over it): ln A = (ln m + ln(1 - g^2) / 2) I + (atanh(g) / (m g)) (A - m I). Both
/// coefficients are smooth functions of g^2, so the value and its derivative stay accurate
/// when the eigenvalues nearly coincide (an increment's dF^T dF is I plus a strain of
/// 1e-6 or less; eigenprojectors divide by the gap there, and their round-off, ~1e-16 / gap
/// relative, made the Newton tangent wrong by ~1e-7: the steps then contracted linearly).
pub fn log_spd<T: Real>(a: &[[T; 2]; 2]) -> [[T; 2]; 2] {
    let mean = (a[0][0] + a[1][1]).scale(0.5);
    let diff = (a[0][0] - a[1][1]).scale(0.5);
    let m = mean.value();
    let s = (diff * diff + a[0][1] * a[0][1]) / (mean * mean);
    let (ratio, ratio_slope) = atanh_ratio(s.value());
    let isotropic = mean.chain(m.ln(), 1.0 / m) + s.chain(0.5 * (-s.value()).ln_1p(), -0.5 / (1.0 - s.value()));
    let deviatoric = s.chain(ratio, ratio_slope) / mean;
    [[isotropic + deviatoric * diff, deviatoric * a[0][1]], [deviatoric * a[1][0], isotropic - deviatoric * diff]]
}

/// Symmetric 2 x 2 as (xx, yy, xy).
pub fn from_voigt(s: &[f64; 3]) -> Mat2 {
    [[s[0], s[2]], [s[2], s[1]]]
}

pub fn to_voigt(s: &Mat2) -> [f64; 3] {
    [s[0][0], s[1][1], 0.5 * (s[0][1] + s[1][0])]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_of_a_rotated_diagonal_and_polar_angle() {
        let r = rotation(0.3);
        let d = [[2.0, 0.0], [0.0, 0.5]];
        let a = mul(&mul(&r, &d), &transpose(&r));
        let l = log_spd(&a);
        let back = mul(&mul(&transpose(&r), &l), &r);
        assert!(
            (back[0][0] - 2f64.ln()).abs() < 1e-14
                && (back[1][1] - 0.5f64.ln()).abs() < 1e-14
                && back[0][1].abs() < 1e-14
        );
        let f = mul(&r, &[[1.2, 0.1], [0.1, 0.8]]);
        assert!((rotation_angle(&f) - 0.3).abs() < 1e-14);
        let near = log_spd(&[[1.0 + 1e-12, 1e-13], [1e-13, 1.0]]);
        // Round-off of 1 + 1e-12 is 1e-16.
        assert!((near[0][0] - 1e-12).abs() < 1e-15 && (near[0][1] - 1e-13).abs() < 1e-15);
    }

    /// The derivative of ln A at nearly equal eigenvalues (an increment's dF^T dF, gaps of
    /// 1e-9 to 1e-3) against the exact one: for A = exp(L) with L = diag(x, y) rotated by
    /// theta, d ln(A) / dx is the rotated diag(1, 0), whatever the gap x - y.
    #[test]
    fn the_log_derivative_is_exact_at_nearly_equal_eigenvalues() {
        use crate::dual::Dual;
        for gap in [1e-9, 1e-7, 1e-5, 1e-3, 0.3] {
            let (x, y, theta): (f64, f64, f64) = (2e-6 + gap, 2e-6, 0.4);
            let r = rotation(theta);
            let d = [
                [Dual::<1>::variable(x, 0, 1.0).chain(x.exp(), x.exp()), Dual::constant(0.0)],
                [Dual::constant(0.0), Dual::constant(y.exp())],
            ];
            let rd = r.map(|row| row.map(Dual::<1>::constant));
            let a = mul(&mul(&rd, &d), &transpose(&rd));
            let l = log_spd(&a);
            let (c, s) = (theta.cos(), theta.sin());
            let exact = [[c * c, c * s], [c * s, s * s]];
            let value = [[c * c * x + s * s * y, c * s * (x - y)], [c * s * (x - y), s * s * x + c * c * y]];
            for i in 0..2 {
                for j in 0..2 {
                    // Round-off: entries of A near 1 carry 1e-16 each.
                    assert!((l[i][j].d[0] - exact[i][j]).abs() < 1e-12, "gap {gap}: {:?}", l[i][j].d);
                    assert!((l[i][j].v - value[i][j]).abs() < 1e-15, "gap {gap}: {}", l[i][j].v);
                }
            }
        }
    }
}
