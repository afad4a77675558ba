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

fn ln<T: Real>(x: T) -> T {
    x.chain(x.value().ln(), 1.0 / x.value())
}

/// ln of a symmetric positive definite matrix by its eigen decomposition (first order in the
/// eigenvalue gap when the two are nearly equal, where the projectors are ill-conditioned).
pub fn log_spd<T: Real>(a: &[[T; 2]; 2]) -> [[T; 2]; 2] {
    let mean = (a[0][0] + a[1][1]).scale(0.5);
    let diff = (a[0][0] - a[1][1]).scale(0.5);
    let gap_squared = diff * diff + a[0][1] * a[0][1];
    // (compared squared: the root's derivative is infinite at a zero gap)
    if gap_squared.value() <= 1e-18 * mean.value() * mean.value() {
        let l = ln(mean);
        return [[l + (a[0][0] - mean) / mean, a[0][1] / mean], [a[1][0] / mean, l + (a[1][1] - mean) / mean]];
    }
    let half_gap = gap_squared.sqrt();
    let (l1, l2) = (mean + half_gap, mean - half_gap);
    let (f1, f2) = (ln(l1), ln(l2));
    // a = l1 P1 + l2 P2 with P1 = (a - l2 I) / (l1 - l2), P2 = I - P1.
    let mut out = zero();
    for i in 0..2 {
        for j in 0..2 {
            let p1 = (a[i][j] - if i == j { l2 } else { T::constant(0.0) }) / (l1 - l2);
            let p2 = T::constant(IDENTITY[i][j]) - p1;
            out[i][j] = f1 * p1 + f2 * p2;
        }
    }
    out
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
}
