//! A QR factorization of the preconditioned V that follows V's columns as they come and go
//! (newest first), by Givens rotations as preCICE's QRFactorization does, instead of a new
//! factorization in every iteration.
//!
//! - A new column goes to the front: its part orthogonal to Q (classical Gram-Schmidt,
//!   repeated as in [`super::least_squares`]) becomes a new basis vector, and rotations of
//!   neighbouring rows, bottom to top, make R triangular again: O(rows x columns).
//! - Deleting column j leaves R upper Hessenberg from j on; rotations of rows (i, i + 1),
//!   i >= j, restore it, and the last basis vector goes: O(rows x columns).
//!
//! |R_jj| is then the part of v_j orthogonal to the newer columns kept before it, which is
//! QR2's criterion, tested on the updated factorization (QR3).
//! - A rebuild ([`ColumnQr::push_back`], newest to oldest) is QR2's construction, with the
//!   vector operations of nalgebra in the order of [`super::least_squares`]'s Gram-Schmidt,
//!   so that it gives the same bits: on the elastic tube the counts follow preCICE's only as
//!   far as the rounding does (see tests/tests/system_tube.rs).
//!
//! All buffers are kept and reused: in the steady state nothing is allocated.

use nalgebra::{DVectorView, DVectorViewMut};

/// A Gram-Schmidt pass that leaves less than this fraction of the vector is repeated
/// (preCICE's theta = 1/0.7).
const REORTHOGONALIZE_BELOW: f64 = 0.7;
/// Passes after which a column that still shrinks is given up as dependent (preCICE).
const MAX_PASSES: usize = 4;

#[derive(Debug, Clone, Default)]
pub(crate) struct ColumnQr {
    /// Orthonormal basis vectors; vector i pairs with row i of R.
    q: Vec<Vec<f64>>,
    /// R by columns in V's order (newest first); each column has one entry per basis vector.
    r: Vec<Vec<f64>>,
    /// |v_j| of each column, for QR2's test.
    norms: Vec<f64>,
    /// Vectors of removed basis vectors and columns, for reuse.
    spare: Vec<Vec<f64>>,
    /// The projection of one Gram-Schmidt pass.
    pass: Vec<f64>,
    /// False until built, and after a change it could not follow (then it must be rebuilt).
    valid: bool,
}

/// The factorization as a checkpoint keeps it, so that a resumed run goes on with the same
/// bits: a rebuild from V rounds differently from the Givens updates that made it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub(crate) struct ColumnQrState {
    q: Vec<Vec<f64>>,
    r: Vec<Vec<f64>>,
    norms: Vec<f64>,
    valid: bool,
}

impl ColumnQr {
    pub(crate) fn state(&self) -> ColumnQrState {
        ColumnQrState { q: self.q.clone(), r: self.r.clone(), norms: self.norms.clone(), valid: self.valid }
    }

    /// Takes a saved factorization of `columns` columns with `rows` entries each; the reason
    /// when its shape is another (a saved invalid one is taken as it is: it gets rebuilt).
    pub(crate) fn restore(&mut self, s: ColumnQrState, rows: usize, columns: usize) -> Result<(), String> {
        self.clear(false);
        if !s.valid {
            return Ok(());
        }
        let basis = s.q.len();
        if s.r.len() != columns || s.norms.len() != columns || basis != columns {
            return Err(format!(
                "a QR factorization of {} columns ({basis} basis vectors, {} norms) for {columns} columns",
                s.r.len(),
                s.norms.len()
            ));
        }
        if let Some(q) = s.q.iter().find(|q| q.len() != rows) {
            return Err(format!("a QR basis vector of {} entries, the data have {rows}", q.len()));
        }
        if let Some(r) = s.r.iter().find(|r| r.len() != basis) {
            return Err(format!("a column of R with {} entries for {basis} basis vectors", r.len()));
        }
        self.q = s.q;
        self.r = s.r;
        self.norms = s.norms;
        self.valid = true;
        Ok(())
    }

    /// Empties the factorization; `valid` says whether it now stands for an empty V.
    pub(crate) fn clear(&mut self, valid: bool) {
        self.spare.append(&mut self.q);
        self.spare.append(&mut self.r);
        self.norms.clear();
        self.valid = valid;
    }

    fn take_spare(&mut self) -> Vec<f64> {
        let mut v = self.spare.pop().unwrap_or_default();
        v.clear();
        v
    }

    /// Appends `v` as the oldest column when its part orthogonal to the others is at least
    /// `limit` |v| (a rebuild, newest to oldest); returns whether it was kept.
    pub(crate) fn push_back(&mut self, v: &[f64], limit: f64) -> bool {
        let mut x = self.take_spare();
        x.extend_from_slice(v);
        let norm = norm(v);
        let mut column = self.take_spare();
        match orthogonalize(&self.q, &mut x, &mut column, &mut self.pass) {
            Some(rho) if rho >= limit * norm => {
                column.push(rho);
                // the new basis vector has no part in the newer columns
                self.r.iter_mut().for_each(|c| c.push(0.0));
                self.r.push(column);
                self.q.push(x);
                self.norms.push(norm);
                true
            }
            _ => {
                self.spare.push(x);
                self.spare.push(column);
                false
            }
        }
    }

    /// Inserts `v` as the newest column. When it cannot be followed (no part of `v` orthogonal
    /// to Q, or as many columns as rows) the factorization becomes invalid.
    pub(crate) fn push_front(&mut self, v: &[f64]) {
        if !self.valid {
            return;
        }
        let mut x = self.take_spare();
        x.extend_from_slice(v);
        let mut column = self.take_spare();
        let Some(rho) = orthogonalize(&self.q, &mut x, &mut column, &mut self.pass) else {
            self.spare.push(x);
            self.spare.push(column);
            self.clear(false);
            return;
        };
        column.push(rho);
        // R gains a row (the new basis vector) that is zero in the older columns
        self.r.iter_mut().for_each(|c| c.push(0.0));
        self.q.push(x);
        self.r.insert(0, column);
        self.norms.insert(0, norm(v));
        // rows (i - 1, i) from the bottom up clear the new first column below its top; of the
        // older columns only those from i on have entries in these rows
        for i in (1..self.q.len()).rev() {
            let (c, s) = givens(self.r[0][i - 1], self.r[0][i]);
            self.rotate(i - 1, c, s, 0, i);
        }
    }

    /// Deletes column `j` (0 = newest).
    pub(crate) fn delete(&mut self, j: usize) {
        if !self.valid {
            return;
        }
        let removed = self.r.remove(j);
        self.spare.push(removed);
        self.norms.remove(j);
        for i in j..self.r.len() {
            let (c, s) = givens(self.r[i][i], self.r[i][i + 1]);
            self.rotate(i, c, s, i, i + 1);
        }
        // the last row is zero now: its basis vector goes
        if let Some(last) = self.q.pop() {
            self.spare.push(last);
        }
        let rows = self.q.len();
        self.r.iter_mut().for_each(|c| c.truncate(rows));
    }

    /// Deletes the oldest column.
    pub(crate) fn delete_oldest(&mut self) {
        if self.valid && !self.r.is_empty() {
            self.delete(self.r.len() - 1);
        }
    }

    /// Rotates rows (i, i + 1) of R in column `target` and columns `rest..` (the others are
    /// zero in both rows) and basis vectors i, i + 1, so that Q R stays the same; zeroes entry
    /// (i + 1) of column `target` by the choice of (c, s).
    fn rotate(&mut self, i: usize, c: f64, s: f64, target: usize, rest: usize) {
        let turn = |column: &mut Vec<f64>| {
            let (a, b) = (column[i], column[i + 1]);
            column[i] = c * a + s * b;
            column[i + 1] = c * b - s * a;
        };
        turn(&mut self.r[target]);
        self.r[rest..].iter_mut().for_each(turn);
        self.r[target][i + 1] = 0.0;
        let (head, tail) = self.q.split_at_mut(i + 1);
        for (a, b) in head[i].iter_mut().zip(tail[0].iter_mut()) {
            let (x, y) = (*a, *b);
            *a = c * x + s * y;
            *b = c * y - s * x;
        }
    }

    /// Whether it stands for `columns` columns (a rebuild is due otherwise).
    pub(crate) fn follows(&self, columns: usize) -> bool {
        self.valid && self.r.len() == columns
    }

    /// The first column from `from` on that fails QR2's test |R_jj| >= limit |v_j| (or has
    /// R_jj = 0).
    pub(crate) fn first_failing(&self, limit: f64, from: usize) -> Option<usize> {
        (from..self.r.len()).find(|&j| {
            let d = self.r[j][j].abs();
            d == 0.0 || d < limit * self.norms[j]
        })
    }

    /// The coefficients c minimizing |V c + rhs| into `c` (V's order); false if R is singular.
    /// Back substitution column by column (as nalgebra's triangular solve).
    pub(crate) fn coefficients(&self, rhs: &[f64], c: &mut Vec<f64>) -> bool {
        c.clear();
        c.extend(self.q.iter().map(|qi| -dot(qi, rhs)));
        for i in (0..c.len()).rev() {
            let d = self.r[i][i];
            if d == 0.0 {
                return false;
            }
            let ci = c[i] / d;
            c[i] = ci;
            for (ck, rki) in c[..i].iter_mut().zip(&self.r[i]) {
                *ck += -ci * rki;
            }
        }
        true
    }

    /// (V^T V)^-1 V^T = R^-1 Q^T (columns x rows); `None` if R is singular.
    pub(crate) fn pseudo_inverse(&self, rows: usize) -> Option<nalgebra::DMatrix<f64>> {
        let m = self.r.len();
        let r = nalgebra::DMatrix::from_fn(m, m, |i, j| self.r[j][i]);
        let qt = nalgebra::DMatrix::from_fn(m, rows, |i, k| self.q[i][k]);
        r.solve_upper_triangular(&qt)
    }
}

/// (c, s) with c a + s b = h, c b - s a = 0.
fn givens(a: f64, b: f64) -> (f64, f64) {
    if b == 0.0 {
        return (1.0, 0.0);
    }
    let h = a.hypot(b);
    (a / h, b / h)
}

fn view(a: &[f64]) -> DVectorView<'_, f64> {
    DVectorView::from_slice(a, a.len())
}

/// nalgebra's dot product (its summation order).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    view(a).dot(&view(b))
}

fn norm(a: &[f64]) -> f64 {
    view(a).norm()
}

/// Orthogonalizes `x` against the orthonormal `q` by repeated classical Gram-Schmidt passes,
/// leaving the unit direction in `x` and the coefficients on `q` in `coefficients`. Returns
/// the norm of the orthogonal part, or `None` when nothing independent is left (zero part, as
/// many vectors as rows, or still shrinking after `MAX_PASSES` passes).
fn orthogonalize(q: &[Vec<f64>], x: &mut [f64], coefficients: &mut Vec<f64>, projection: &mut Vec<f64>) -> Option<f64> {
    if q.len() >= x.len() {
        return None;
    }
    coefficients.clear();
    coefficients.resize(q.len(), 0.0);
    let mut previous = norm(x);
    for round in 1..=MAX_PASSES {
        // classical Gram-Schmidt: all projections of the same x, summed, then one subtraction
        projection.clear();
        projection.resize(x.len(), 0.0);
        let mut sum = DVectorViewMut::from_slice(projection, x.len());
        for (qj, c) in q.iter().zip(coefficients.iter_mut()) {
            let s = dot(qj, x);
            sum.axpy(s, &view(qj), 1.0);
            *c += s;
        }
        x.iter_mut().zip(projection.iter()).for_each(|(xi, p)| *xi -= p);
        let n = norm(x);
        if n <= f64::MIN_POSITIVE {
            return None;
        }
        if n > REORTHOGONALIZE_BELOW * previous {
            x.iter_mut().for_each(|xi| *xi /= n);
            return Some(n);
        }
        if round == MAX_PASSES {
            return None;
        }
        previous = n;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Columns of a fixed, well conditioned 6 x 4 matrix with a dependent fifth.
    fn columns() -> Vec<Vec<f64>> {
        let mut cols: Vec<Vec<f64>> =
            (0..4).map(|j| (0..6).map(|i| ((i * 7 + j * 3) % 5) as f64 + (i == j) as u8 as f64).collect()).collect();
        let dependent: Vec<f64> = (0..6).map(|i| cols[0][i] + 2.0 * cols[2][i]).collect();
        cols.push(dependent);
        cols
    }

    /// Q R rebuilt into V column j, entry by entry.
    fn product(qr: &ColumnQr, j: usize, rows: usize) -> Vec<f64> {
        (0..rows).map(|k| qr.q.iter().zip(&qr.r[j]).map(|(qi, rij)| qi[k] * rij).sum()).collect()
    }

    fn assert_factorizes(qr: &ColumnQr, v: &[&Vec<f64>]) {
        assert_eq!(qr.r.len(), v.len());
        for (j, col) in v.iter().enumerate() {
            let p = product(qr, j, col.len());
            // 1e-12 relative: a few rotations of O(1) entries in double precision
            assert!(p.iter().zip(col.iter()).all(|(a, b)| (a - b).abs() < 1e-12 * norm(col)), "column {j}");
            assert!(qr.r[j][j + 1..].iter().all(|x| *x == 0.0), "R is upper triangular");
        }
        for (a, qa) in qr.q.iter().enumerate() {
            for (b, qb) in qr.q.iter().enumerate() {
                let expected = if a == b { 1.0 } else { 0.0 };
                assert!((dot(qa, qb) - expected).abs() < 1e-12, "Q^T Q at ({a}, {b})");
            }
        }
    }

    #[test]
    fn front_insertions_and_deletions_keep_v_equal_to_qr() {
        let c = columns();
        let mut qr = ColumnQr::default();
        qr.clear(true);
        for col in c[..4].iter().rev() {
            qr.push_front(col);
        }
        assert_factorizes(&qr, &[&c[0], &c[1], &c[2], &c[3]]);
        qr.delete(1);
        assert_factorizes(&qr, &[&c[0], &c[2], &c[3]]);
        qr.delete(2);
        assert_factorizes(&qr, &[&c[0], &c[2]]);
        qr.push_front(&c[3]);
        assert_factorizes(&qr, &[&c[3], &c[0], &c[2]]);
    }

    /// The dependent column in front makes its older generator fail QR2's test, as a
    /// Gram-Schmidt rebuild newest first would: v4 = v0 + 2 v2 leaves v2 nothing orthogonal
    /// to (v4, v0).
    #[test]
    fn a_dependent_newest_column_makes_the_older_one_fail() {
        let c = columns();
        let mut qr = ColumnQr::default();
        qr.clear(true);
        for col in [&c[2], &c[0]] {
            qr.push_front(col);
        }
        qr.push_front(&c[4]);
        assert_eq!(qr.first_failing(1e-3, 0), Some(2));
        let mut rebuilt = ColumnQr::default();
        rebuilt.clear(true);
        assert!(rebuilt.push_back(&c[4], 1e-3) && rebuilt.push_back(&c[0], 1e-3));
        assert!(!rebuilt.push_back(&c[2], 1e-3), "the rebuild drops it too");
        qr.delete(2);
        assert_factorizes(&qr, &[&c[4], &c[0]]);
    }

    /// A least-squares solve against the normal equations of the same columns.
    #[test]
    fn coefficients_solve_the_least_squares_problem() {
        let c = columns();
        let mut qr = ColumnQr::default();
        qr.clear(true);
        for col in c[..3].iter().rev() {
            qr.push_front(col);
        }
        let rhs: Vec<f64> = (0..6).map(|i| (i as f64).sin()).collect();
        let mut x = Vec::new();
        assert!(qr.coefficients(&rhs, &mut x));
        let v = nalgebra::DMatrix::from_fn(6, 3, |i, j| c[j][i]);
        let b = -nalgebra::DVector::from_column_slice(&rhs);
        let normal = (v.transpose() * &v).lu().solve(&(v.transpose() * b)).unwrap();
        // 1e-10: normal equations of a matrix with condition number below 1e2
        assert!(x.iter().zip(normal.iter()).all(|(a, b)| (a - b).abs() < 1e-10));
    }
}
