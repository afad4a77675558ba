//! The least-squares system of the quasi-Newton methods: filtering of V and the coefficients.
//!
//! No filter and QR1: preCICE updates its QR factorization column by column (Givens
//! rotations); the factorization of a matrix is unique up to signs, so a Householder QR of the
//! current (preconditioned) V gives the same |R_ii| and the same decisions.
//! QR2 is defined by its construction: the QR is rebuilt newest to oldest by Gram-Schmidt and a
//! column is left out when little of it is orthogonal to the kept ones. It is done here the way
//! preCICE does it (classical Gram-Schmidt, repeated while a pass removes more than 30 % of
//! the vector, at most 4 passes), which on the elastic tube kept the iteration counts equal to
//! preCICE's for more windows than a Householder QR did (rounding decides the rest).

use nalgebra::{DMatrix, DVector};

use super::config::FilterConfig;

/// A Gram-Schmidt pass that leaves less than this fraction of the vector is repeated
/// (preCICE's theta = 1/0.7).
const REORTHOGONALIZE_BELOW: f64 = 0.7;
/// Passes after which a column that still shrinks is given up as dependent (preCICE).
const MAX_PASSES: usize = 4;

/// Filter of (nearly) linearly dependent columns; columns are ordered newest first.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Filter {
    None,
    /// Delete column i while |R_ii| < limit |R|_F; never the last column.
    Qr1 {
        limit: f64,
    },
    /// Drop column k when its part orthogonal to the kept newer columns is below limit |v_k|.
    Qr2 {
        limit: f64,
    },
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
    v: DMatrix<f64>,
    rhs: &[f64],
    filter: Filter,
    on_delete: impl FnMut(usize),
) -> Option<DVector<f64>> {
    match filter {
        Filter::None => householder_solve(v, rhs, None, on_delete),
        Filter::Qr1 { limit } => householder_solve(v, rhs, Some(limit), on_delete),
        Filter::Qr2 { limit } => gram_schmidt_solve(&v, rhs, limit, on_delete),
    }
}

/// Householder QR; with `qr1_limit`, deletes the first column with |R_ii| < limit |R|_F and
/// refactorizes until none is left (equivalent to preCICE's sweeps with Givens updates).
fn householder_solve(
    mut v: DMatrix<f64>,
    rhs: &[f64],
    qr1_limit: Option<f64>,
    mut on_delete: impl FnMut(usize),
) -> Option<DVector<f64>> {
    loop {
        if v.ncols() == 0 {
            return Some(DVector::zeros(0));
        }
        let qr = v.clone().qr();
        let r = qr.r();
        let rejected = qr1_limit.filter(|_| v.ncols() > 1).and_then(|limit| {
            let threshold = limit * r.norm();
            (0..v.ncols()).find(|&i| r[(i, i)].abs() < threshold)
        });
        match rejected {
            Some(i) => {
                v = v.remove_column(i);
                on_delete(i);
            }
            None => {
                // Q^T rhs without forming Q.
                let mut b = DVector::from_column_slice(rhs);
                qr.q_tr_mul(&mut b);
                let b = -b.rows(0, v.ncols());
                return r.solve_upper_triangular(&b);
            }
        }
    }
}

/// QR2: builds Q and R column by column, newest first, leaving out rejected columns.
fn gram_schmidt_solve(
    v: &DMatrix<f64>,
    rhs: &[f64],
    limit: f64,
    mut on_delete: impl FnMut(usize),
) -> Option<DVector<f64>> {
    let mut q: Vec<DVector<f64>> = Vec::new();
    let mut r_columns: Vec<Vec<f64>> = Vec::new();
    let mut removed = 0;
    for k in 0..v.ncols() {
        let column = v.column(k).into_owned();
        match orthogonalize(&q, column, v.nrows()) {
            Some((direction, mut coefficients, norm)) if norm >= limit * v.column(k).norm() => {
                coefficients.push(norm);
                r_columns.push(coefficients);
                q.push(direction);
            }
            _ => {
                on_delete(k - removed);
                removed += 1;
            }
        }
    }
    let m = q.len();
    let mut r = DMatrix::<f64>::zeros(m, m);
    for (j, column) in r_columns.iter().enumerate() {
        for (i, value) in column.iter().enumerate() {
            r[(i, j)] = *value;
        }
    }
    let rhs = DVector::from_column_slice(rhs);
    let b = DVector::from_iterator(m, q.iter().map(|qj| -qj.dot(&rhs)));
    r.solve_upper_triangular(&b)
}

/// Orthogonalizes `x` against the orthonormal `q` by repeated classical Gram-Schmidt passes.
/// Returns the unit direction, the coefficients on `q` and the norm of the orthogonal part, or
/// `None` when nothing independent is left (zero part, square system, or still shrinking after
/// `MAX_PASSES` passes).
fn orthogonalize(
    q: &[DVector<f64>],
    mut x: DVector<f64>,
    rows: usize,
) -> Option<(DVector<f64>, Vec<f64>, f64)> {
    if q.len() >= rows {
        return None;
    }
    let mut coefficients = vec![0.0; q.len()];
    let mut previous = x.norm();
    for pass in 1..=MAX_PASSES {
        // Classical Gram-Schmidt: all projections of the same x, then one subtraction.
        let mut projection = DVector::zeros(x.len());
        for (qj, c) in q.iter().zip(coefficients.iter_mut()) {
            let s = qj.dot(&x);
            projection.axpy(s, qj, 1.0);
            *c += s;
        }
        x -= projection;
        let norm = x.norm();
        if norm <= f64::MIN_POSITIVE {
            return None;
        }
        if norm > REORTHOGONALIZE_BELOW * previous {
            return Some((x / norm, coefficients, norm));
        }
        if pass == MAX_PASSES {
            return None;
        }
        previous = norm;
    }
    None
}
