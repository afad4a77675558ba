//! The least-squares system of the quasi-Newton methods: filtering of V and the coefficients.
//!
//! preCICE updates its QR factorization column by column (Givens rotations, Gram-Schmidt); the
//! factorization of a given matrix is unique up to signs, so recomputing a Householder QR of
//! the current (preconditioned) V gives the same |R_ii| and the same filter decisions.

use nalgebra::{DMatrix, DVector};

use super::config::FilterConfig;

/// Filter of (nearly) linearly dependent columns; columns are ordered newest first.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Filter {
    None,
    /// Delete column i while |R_ii| < limit |R|_F; never the last column.
    Qr1 { limit: f64 },
    /// Drop column k when its part orthogonal to the kept newer columns is below limit |v_k|.
    Qr2 { limit: f64 },
}

impl From<&FilterConfig> for Filter {
    fn from(c: &FilterConfig) -> Self {
        match c {
            FilterConfig::None => Filter::None,
            FilterConfig::Qr1 { limit } => Filter::Qr1 { limit: *limit },
            FilterConfig::Qr2 { limit } => Filter::Qr2 { limit: *limit },
        }
    }
}

/// Removes the columns the filter rejects from `v` (calling `on_delete` with the index of each
/// removed column at the time of its removal) and returns the coefficients c that minimize
/// |V c + rhs|. `None` if the remaining V is singular (possible only without a filter).
pub(crate) fn filter_and_solve(
    mut v: DMatrix<f64>,
    rhs: &[f64],
    filter: Filter,
    mut on_delete: impl FnMut(usize),
) -> Option<DVector<f64>> {
    loop {
        if v.ncols() == 0 {
            return Some(DVector::zeros(0));
        }
        let qr = v.clone().qr();
        let r = qr.r();
        match rejected_column(&v, &r, filter) {
            Some(i) => {
                v = v.remove_column(i);
                on_delete(i);
            }
            None => {
                let b = -(qr.q().transpose() * DVector::from_column_slice(rhs));
                return r.solve_upper_triangular(&b);
            }
        }
    }
}

/// The first column (newest first) that the filter rejects, given R of the QR of `v`.
fn rejected_column(v: &DMatrix<f64>, r: &DMatrix<f64>, filter: Filter) -> Option<usize> {
    match filter {
        Filter::None => None,
        Filter::Qr1 { limit } => {
            if v.ncols() < 2 {
                return None;
            }
            let threshold = limit * r.norm();
            (0..v.ncols()).find(|&i| r[(i, i)].abs() < threshold)
        }
        Filter::Qr2 { limit } => (0..v.ncols()).find(|&k| {
            let orthogonal = r[(k, k)].abs();
            orthogonal <= f64::MIN_POSITIVE || orthogonal < limit * v.column(k).norm()
        }),
    }
}
