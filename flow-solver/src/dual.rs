//! Forward-mode derivatives for the Newton Jacobian: the geometry and conductance formulas are
//! written once over [`Real`] and evaluated with `f64` (values) or [`Dual`] (values and the
//! derivatives with respect to N node positions at once), so the Jacobian is the exact
//! derivative of what the residual computes.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// What the mesh and conductance formulas need of a number.
pub trait Real:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self>
{
    fn constant(v: f64) -> Self;
    fn value(self) -> f64;
    fn sqrt(self) -> Self;
    fn abs(self) -> Self;
    /// f(self) for a scalar function with value `f` and slope `slope` at `self.value()`.
    fn chain(self, f: f64, slope: f64) -> Self;
    /// f(self) for a scalar function `law` giving its value and slope at a point (the slope is
    /// not asked of it by `f64`, which has no derivatives).
    fn chain_law(self, law: impl FnOnce(f64) -> f64, with_slope: impl FnOnce(f64) -> (f64, f64)) -> Self;
    fn scale(self, s: f64) -> Self;
}

impl Real for f64 {
    fn constant(v: f64) -> f64 {
        v
    }
    fn value(self) -> f64 {
        self
    }
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    fn abs(self) -> f64 {
        f64::abs(self)
    }
    fn chain(self, f: f64, _slope: f64) -> f64 {
        f
    }
    fn chain_law(self, law: impl FnOnce(f64) -> f64, _with_slope: impl FnOnce(f64) -> (f64, f64)) -> f64 {
        law(self)
    }
    fn scale(self, s: f64) -> f64 {
        self * s
    }
}

/// A value and its derivatives with respect to N parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dual<const N: usize> {
    pub v: f64,
    pub d: [f64; N],
}

impl<const N: usize> Dual<N> {
    /// The parameter `k` itself, at value `v`, moving along `direction` per unit of the parameter.
    #[inline]
    pub fn variable(v: f64, k: usize, direction: f64) -> Dual<N> {
        let mut d = [0.0; N];
        d[k] = direction;
        Dual { v, d }
    }

    /// The same value with derivative k taken as the one with respect to parameter
    /// `slots[k]` of M parameters (the others 0): a cell's shape, differentiated along its own
    /// corners, in the numbering of a face's nodes.
    #[inline]
    pub fn scattered<const M: usize>(self, slots: &[usize]) -> Dual<M> {
        let mut d = [0.0; M];
        for (k, &slot) in slots.iter().enumerate() {
            d[slot] = self.d[k];
        }
        Dual { v: self.v, d }
    }

    #[inline]
    fn map(self, v: f64, slope: f64) -> Dual<N> {
        let mut d = self.d;
        for x in &mut d {
            *x *= slope;
        }
        Dual { v, d }
    }
}

impl<const N: usize> Add for Dual<N> {
    type Output = Dual<N>;
    #[inline]
    fn add(self, o: Dual<N>) -> Dual<N> {
        let mut d = self.d;
        for k in 0..N {
            d[k] += o.d[k];
        }
        Dual { v: self.v + o.v, d }
    }
}

impl<const N: usize> Sub for Dual<N> {
    type Output = Dual<N>;
    #[inline]
    fn sub(self, o: Dual<N>) -> Dual<N> {
        let mut d = self.d;
        for k in 0..N {
            d[k] -= o.d[k];
        }
        Dual { v: self.v - o.v, d }
    }
}

impl<const N: usize> Mul for Dual<N> {
    type Output = Dual<N>;
    #[inline]
    fn mul(self, o: Dual<N>) -> Dual<N> {
        let mut d = [0.0; N];
        for k in 0..N {
            d[k] = self.d[k] * o.v + self.v * o.d[k];
        }
        Dual { v: self.v * o.v, d }
    }
}

impl<const N: usize> Div for Dual<N> {
    type Output = Dual<N>;
    #[inline]
    fn div(self, o: Dual<N>) -> Dual<N> {
        let q = self.v / o.v;
        let mut d = [0.0; N];
        for k in 0..N {
            d[k] = (self.d[k] - q * o.d[k]) / o.v;
        }
        Dual { v: q, d }
    }
}

impl<const N: usize> Neg for Dual<N> {
    type Output = Dual<N>;
    #[inline]
    fn neg(self) -> Dual<N> {
        self.map(-self.v, -1.0)
    }
}

impl<const N: usize> Real for Dual<N> {
    #[inline]
    fn constant(v: f64) -> Dual<N> {
        Dual { v, d: [0.0; N] }
    }
    #[inline]
    fn value(self) -> f64 {
        self.v
    }
    #[inline]
    fn sqrt(self) -> Dual<N> {
        let r = self.v.sqrt();
        self.map(r, 0.5 / r)
    }
    #[inline]
    fn abs(self) -> Dual<N> {
        if self.v < 0.0 {
            -self
        } else {
            self
        }
    }
    #[inline]
    fn chain(self, f: f64, slope: f64) -> Dual<N> {
        self.map(f, slope)
    }
    #[inline]
    fn chain_law(self, _law: impl FnOnce(f64) -> f64, with_slope: impl FnOnce(f64) -> (f64, f64)) -> Dual<N> {
        let (f, slope) = with_slope(self.v);
        self.map(f, slope)
    }
    #[inline]
    fn scale(self, s: f64) -> Dual<N> {
        self.map(self.v * s, s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// d/dx of x y / sqrt(x^2 + y^2) at (3, 4), against the analytic derivative.
    #[test]
    fn derivatives_match_the_analytic_ones() {
        let x = Dual::<2>::variable(3.0, 0, 1.0);
        let y = Dual::<2>::variable(4.0, 1, 1.0);
        let f = x * y / (x * x + y * y).sqrt();
        let r: f64 = 5.0;
        // df/dx = y / r - x^2 y / r^3
        let dfdx = 4.0 / r - 9.0 * 4.0 / r.powi(3);
        let dfdy = 3.0 / r - 16.0 * 3.0 / r.powi(3);
        assert!((f.v - 12.0 / 5.0).abs() < 1e-15);
        assert!((f.d[0] - dfdx).abs() < 1e-15 && (f.d[1] - dfdy).abs() < 1e-15, "{:?}", f.d);
    }
}
