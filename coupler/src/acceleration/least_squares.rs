//! The least-squares system of the quasi-Newton methods: filtering of V, the coefficients and
//! the pseudo-inverse (V^T V)^-1 V^T of what is kept.
//!
//! Columns are ordered newest first. preCICE keeps a QR factorization of V that it updates
//! column by column: every new column is orthogonalized against the older ones and pushed to
//! the front. IQN-ILS with QR2 or QR3 does so in [`super::column_qr`]; here V is factorized
//! afresh (no filter, QR1, and IQN-IMVJ's RS-LS restart). Where the result depends on the
//! order of insertion it is done in preCICE's order:
//! - an insertion that fails (nothing of the new column is orthogonal to the older ones, or
//!   the system is already square) leaves the new column out. Without a filter and with QR1,
//!   such a column is dropped here (insertion oldest first), not turned into an error.
//! - QR1 deletes column i while |R_ii| < limit |R|_F, never the last column; the factorization
//!   of a matrix is unique up to signs, so a Householder QR gives preCICE's |R_ii|.
//! - QR2 is defined by its construction: the QR is rebuilt newest to oldest by Gram-Schmidt
//!   and a column is left out when its part orthogonal to the kept newer ones is below limit
//!   times its norm. It is done the way preCICE does it (classical Gram-Schmidt, repeated
//!   while a pass removes more than 30 % of the vector, at most 4 passes), which on the
//!   elastic tube kept the iteration counts equal to preCICE's for more windows than a
//!   Householder QR did (rounding decides the rest).
//! - QR3 (Davis, Schulte, Uekermann 2022; preCICE's default since 3.2) tests QR2's criterion,
//!   |R_ii| >= limit |v_i|, on the factorization that exists already (here: a Householder QR
//!   of V, newest first, whose |R_ii| is the part of v_i orthogonal to the newer columns) and
//!   falls back to the QR2 rebuild only when a column fails it. Its decisions are QR2's; only
//!   the rounding of the solve differs when nothing is dropped.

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
    /// QR2's decisions, rebuilt only when the existing factorization fails QR2's test.
    Qr3 {
        limit: f64,
    },
}

impl From<&FilterConfig> for Filter {
    fn from(c: &FilterConfig) -> Self {
        match c {
            FilterConfig::None => Filter::None,
            FilterConfig::Qr1 { limit } => Filter::Qr1 { limit: *limit },
            FilterConfig::Qr2 { limit } => Filter::Qr2 { limit: *limit },
            FilterConfig::Qr3 { limit } => Filter::Qr3 { limit: *limit },
        }
    }
}

/// The outcome of filtering V: which columns go and a factorization of those that stay.
#[derive(Debug, Clone)]
pub(crate) struct Filtered {
    /// Indices of the removed columns in the V that was filtered, ascending.
    pub removed: Vec<usize>,
    /// Kept columns (indices into the V that was filtered) in the order of `q`'s columns.
    kept: Vec<usize>,
    /// Orthonormal columns spanning the kept columns (rows x kept).
    q: DMatrix<f64>,
    /// Upper triangular, kept x kept: V[:, kept] = Q R.
    r: DMatrix<f64>,
}

impl Filtered {
    /// The coefficients c minimizing |V' c + rhs| (V' = V without the removed columns, in
    /// its order). `None` if R is singular (a zero on its diagonal).
    pub fn coefficients(&self, rhs: &[f64]) -> Option<Vec<f64>> {
        // Column by column, as the factorization was built (Q^T rhs without a matrix product).
        let rhs = DVector::from_column_slice(rhs);
        let b = DVector::from_iterator(self.q.ncols(), self.q.column_iter().map(|qj| -qj.dot(&rhs)));
        let c = self.r.solve_upper_triangular(&b)?;
        Some(self.in_column_order(c.as_slice().iter().copied()))
    }

    /// (V'^T V')^-1 V'^T = R^-1 Q^T (kept x rows), rows in the order of V''s columns.
    pub fn pseudo_inverse(&self) -> Option<DMatrix<f64>> {
        let z = self.r.solve_upper_triangular(&self.q.transpose())?;
        let mut ordered = DMatrix::zeros(z.nrows(), z.ncols());
        for (row, target) in self.in_column_order(0..z.nrows()).into_iter().enumerate() {
            ordered.set_row(row, &z.row(target));
        }
        Some(ordered)
    }

    /// Rearranges per-factorization-column values into the order of V''s columns.
    fn in_column_order<T: Copy + Default>(&self, values: impl Iterator<Item = T>) -> Vec<T> {
        let mut out = vec![T::default(); self.kept.len()];
        for (&original, value) in self.kept.iter().zip(values) {
            let before = self.removed.partition_point(|&r| r < original);
            out[original - before] = value;
        }
        out
    }
}

/// Filters `v` (columns newest first) and factorizes what stays.
pub(crate) fn filter(v: &DMatrix<f64>, filter: Filter) -> Filtered {
    match filter {
        Filter::None => gram_schmidt(v, (0..v.ncols()).rev(), 0.0),
        Filter::Qr1 { limit } => {
            let inserted = gram_schmidt(v, (0..v.ncols()).rev(), 0.0);
            let mut alive: Vec<usize> = (0..v.ncols()).filter(|i| !inserted.removed.contains(i)).collect();
            qr1(v, &mut alive, limit)
        }
        Filter::Qr2 { limit } => gram_schmidt(v, 0..v.ncols(), limit),
        Filter::Qr3 { limit } => match householder_passing_qr2(v, limit) {
            Some(kept) => kept,
            None => gram_schmidt(v, 0..v.ncols(), limit),
        },
    }
}

/// Householder QR of the columns `alive` of `v`; deletes the first with |R_ii| < limit |R|_F
/// and refactorizes until none is left (preCICE's sweeps with Givens updates decide alike).
fn qr1(v: &DMatrix<f64>, alive: &mut Vec<usize>, limit: f64) -> Filtered {
    loop {
        let sub = v.select_columns(alive.iter());
        let (q, r) = householder(sub);
        let threshold = limit * r.norm();
        let rejected = (alive.len() > 1).then(|| (0..alive.len()).find(|&i| r[(i, i)].abs() < threshold)).flatten();
        match rejected {
            Some(i) => {
                alive.remove(i);
            }
            None => {
                let removed = (0..v.ncols()).filter(|i| !alive.contains(i)).collect();
                return Filtered { removed, kept: alive.clone(), q, r };
            }
        }
    }
}

/// QR3's test on a Householder QR of all of `v`: `Some` (nothing removed) when every column
/// passes |R_ii| >= limit |v_i|, `None` when one fails (or V has more columns than rows).
fn householder_passing_qr2(v: &DMatrix<f64>, limit: f64) -> Option<Filtered> {
    if v.ncols() > v.nrows() {
        return None;
    }
    let (q, r) = householder(v.clone());
    let passes = (0..v.ncols()).all(|i| r[(i, i)].abs() >= limit * v.column(i).norm() && r[(i, i)] != 0.0);
    passes.then(|| Filtered { removed: Vec::new(), kept: (0..v.ncols()).collect(), q, r })
}

/// Thin Q (rows x cols) and square R of a matrix with no more columns than rows.
fn householder(m: DMatrix<f64>) -> (DMatrix<f64>, DMatrix<f64>) {
    if m.ncols() == 0 {
        return (DMatrix::zeros(m.nrows(), 0), DMatrix::zeros(0, 0));
    }
    let qr = m.qr();
    (qr.q(), qr.r())
}

/// Builds Q and R column by column in `order`, leaving out a column whose orthogonal part is
/// below `limit` times its norm or cannot be computed (see [`orthogonalize`]).
fn gram_schmidt(v: &DMatrix<f64>, order: impl Iterator<Item = usize>, limit: f64) -> Filtered {
    let mut q: Vec<DVector<f64>> = Vec::new();
    let mut r_columns: Vec<Vec<f64>> = Vec::new();
    let (mut kept, mut removed) = (Vec::new(), Vec::new());
    for k in order {
        let column = v.column(k).into_owned();
        match orthogonalize(&q, column, v.nrows()) {
            Some((direction, mut coefficients, norm)) if norm >= limit * v.column(k).norm() => {
                coefficients.push(norm);
                r_columns.push(coefficients);
                q.push(direction);
                kept.push(k);
            }
            _ => removed.push(k),
        }
    }
    removed.sort_unstable();
    let m = q.len();
    let mut r = DMatrix::<f64>::zeros(m, m);
    for (j, column) in r_columns.iter().enumerate() {
        for (i, value) in column.iter().enumerate() {
            r[(i, j)] = *value;
        }
    }
    let q = if m == 0 { DMatrix::zeros(v.nrows(), 0) } else { DMatrix::from_columns(&q) };
    Filtered { removed, kept, q, r }
}

/// Orthogonalizes `x` against the orthonormal `q` by repeated classical Gram-Schmidt passes.
/// Returns the unit direction, the coefficients on `q` and the norm of the orthogonal part, or
/// `None` when nothing independent is left (zero part, square system, or still shrinking after
/// `MAX_PASSES` passes).
fn orthogonalize(q: &[DVector<f64>], mut x: DVector<f64>, rows: usize) -> Option<(DVector<f64>, Vec<f64>, f64)> {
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
