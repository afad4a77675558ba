//! IQN-IMVJ's memory across windows: the inverse Jacobian of the previous windows (Lindner,
//! Mehl, Uekermann 2015; restart modes from Scheufele and Mehl 2017; preCICE's IQN-IMVJ).
//!
//! Within a window IQN-IMVJ is IQN-ILS on top of the previous windows' inverse Jacobian J:
//! the step x~ + W c becomes x~ + W c - J (r + V c), the least-squares residual that the
//! window's columns do not explain being mapped by J. At the end of a window J takes the
//! window's secant information, J <- J + (W - J V) Z with Z = (V^T V)^-1 V^T (preconditioned),
//! so that J V = W holds for the window's columns.
//!
//! J maps the primary residual (p values) to all accelerated values (n). Without a restart it
//! is kept as a dense n x p matrix. With a restart it is kept as a sum of low-rank products,
//! one (W - J V, Z) pair per window; after `chunk_size` windows the sum is replaced:
//! - RS-0: by nothing (J = 0);
//! - RS-LS: by the least-squares inverse Jacobian of the first 5 columns of each of the last
//!   `reused_time_windows` windows (what IQN-ILS with those columns would use);
//! - RS-SVD: by its truncated SVD, updated window by window and cut where a singular value
//!   falls below `truncation` times the largest (preCICE's updated SVD).

use std::collections::VecDeque;

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::least_squares::{filter, Filter};
use super::AccelerationError;

/// Columns per window that RS-LS keeps for its restart (preCICE's `_usedColumnsPerTstep`).
const RS_LS_COLUMNS_PER_WINDOW: usize = 5;

/// How the Jacobian memory is bounded (validated scene values).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Restart {
    None,
    Zero { chunk_size: usize },
    LeastSquares { chunk_size: usize, reused_time_windows: usize },
    Svd { chunk_size: usize, truncation: f64 },
}

/// A dense matrix in a form the checkpoint codec can write (column-major values).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Stored {
    rows: usize,
    cols: usize,
    values: Vec<f64>,
}

impl From<&DMatrix<f64>> for Stored {
    fn from(m: &DMatrix<f64>) -> Self {
        Self { rows: m.nrows(), cols: m.ncols(), values: m.as_slice().to_vec() }
    }
}

impl Stored {
    fn matrix(&self, rows: usize, what: &str) -> Result<DMatrix<f64>, AccelerationError> {
        if self.rows != rows || self.values.len() != self.rows * self.cols {
            return Err(AccelerationError::State {
                reason: format!(
                    "{what} has {}x{} entries ({} stored), this layout needs {rows} rows",
                    self.rows,
                    self.cols,
                    self.values.len()
                ),
            });
        }
        Ok(DMatrix::from_column_slice(self.rows, self.cols, &self.values))
    }
}

/// J as one matrix or as a sum of products A_q B_q (A: n x m_q, B: m_q x p).
#[derive(Debug, Clone, PartialEq)]
enum Jacobian {
    Dense(DMatrix<f64>),
    Chunks(Vec<(DMatrix<f64>, DMatrix<f64>)>),
}

/// The columns RS-LS keeps for its restart, newest first, counted per window.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
struct RestartColumns {
    v: VecDeque<Vec<f64>>,
    w: VecDeque<Vec<f64>>,
    /// Columns per window, newest window first; the front is the current window.
    per_window: VecDeque<usize>,
}

/// What [`JacobianMemory`] saves in a checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JacobianState {
    dense: Option<Stored>,
    chunks: Vec<(Stored, Stored)>,
    restart_columns: RestartColumns,
    restarts: usize,
}

#[derive(Debug, Clone)]
pub(crate) struct JacobianMemory {
    restart: Restart,
    filter: Filter,
    /// All accelerated values (n) and primary values (p).
    rows: usize,
    primary: usize,
    jacobian: Jacobian,
    restart_columns: RestartColumns,
    restarts: usize,
}

impl JacobianMemory {
    pub(crate) fn new(restart: Restart, filter: Filter, rows: usize, primary: usize) -> Self {
        let jacobian = match restart {
            Restart::None => Jacobian::Dense(DMatrix::zeros(rows, primary)),
            _ => Jacobian::Chunks(Vec::new()),
        };
        let mut restart_columns = RestartColumns::default();
        restart_columns.per_window.push_front(0);
        Self { restart, filter, rows, primary, jacobian, restart_columns, restarts: 0 }
    }

    /// out += J x (x: primary, out: all values).
    pub(crate) fn add_product(&self, x: &[f64], out: &mut [f64]) {
        let x = DVector::from_column_slice(x);
        let product = match &self.jacobian {
            Jacobian::Dense(j) => j * &x,
            Jacobian::Chunks(chunks) => {
                let mut sum = DVector::zeros(self.rows);
                for (a, b) in chunks {
                    sum += a * (b * &x);
                }
                sum
            }
        };
        out.iter_mut().zip(product.iter()).for_each(|(o, p)| *o += p);
    }

    /// A column pair was added in this window (RS-LS keeps the first few of each window).
    pub(crate) fn column_added(&mut self, dv: &[f64], dw: &[f64]) {
        if !matches!(self.restart, Restart::LeastSquares { .. }) {
            return;
        }
        let kept = &mut self.restart_columns;
        if kept.per_window.front().copied().unwrap_or(0) < RS_LS_COLUMNS_PER_WINDOW {
            kept.v.push_front(dv.to_vec());
            kept.w.push_front(dw.to_vec());
            match kept.per_window.front_mut() {
                Some(n) => *n += 1,
                None => kept.per_window.push_front(1),
            }
        }
    }

    /// The window converged: J <- J + (W - J V) Z, where `v` (p x m, unscaled) and `w`
    /// (n x m) are the kept columns and `z` (m x p) is their preconditioned pseudo-inverse.
    /// Then the restart, when due. `weigh` applies the preconditioner's weights to a primary
    /// vector (for the RS-LS restart's least squares).
    pub(crate) fn window_converged(
        &mut self,
        v: &DMatrix<f64>,
        w: &DMatrix<f64>,
        z: &DMatrix<f64>,
        weigh: &dyn Fn(&mut [f64]),
    ) {
        let mut w_tilde = w.clone();
        for (k, column) in v.column_iter().enumerate() {
            let mut jv = vec![0.0; self.rows];
            self.add_product(column.as_slice(), &mut jv);
            w_tilde.column_mut(k).iter_mut().zip(&jv).for_each(|(x, y)| *x -= y);
        }
        match &mut self.jacobian {
            Jacobian::Dense(j) => *j += &w_tilde * z,
            Jacobian::Chunks(chunks) => chunks.push((w_tilde, z.clone())),
        }
        self.close_restart_window();
        let chunk_size = match self.restart {
            Restart::None => return,
            Restart::Zero { chunk_size }
            | Restart::LeastSquares { chunk_size, .. }
            | Restart::Svd { chunk_size, .. } => chunk_size,
        };
        let Jacobian::Chunks(chunks) = &mut self.jacobian else { return };
        if chunks.len() > chunk_size {
            self.restarts += 1;
            self.restart(weigh);
        }
    }

    /// Ends the window for RS-LS's columns: keeps those of the last `reused_time_windows`.
    fn close_restart_window(&mut self) {
        let Restart::LeastSquares { reused_time_windows, .. } = self.restart else { return };
        let kept = &mut self.restart_columns;
        if kept.per_window.front() == Some(&0) {
            kept.per_window.pop_front();
        }
        while kept.per_window.len() > reused_time_windows {
            let n = kept.per_window.pop_back().unwrap_or(0);
            for _ in 0..n {
                kept.v.pop_back();
                kept.w.pop_back();
            }
        }
        kept.per_window.push_front(0);
    }

    fn restart(&mut self, weigh: &dyn Fn(&mut [f64])) {
        let Jacobian::Chunks(chunks) = &mut self.jacobian else { return };
        match self.restart {
            Restart::None => {}
            Restart::Zero { .. } => chunks.clear(),
            Restart::LeastSquares { .. } => {
                chunks.clear();
                if let Some(initial) = least_squares_jacobian(&mut self.restart_columns, self.rows, self.filter, weigh)
                {
                    chunks.push(initial);
                }
            }
            Restart::Svd { truncation, .. } => {
                // the chunks one by one into the SVD, each update truncated (preCICE's order)
                let mut svd: Option<TruncatedSvd> = None;
                for (a, b) in chunks.drain(..) {
                    svd = Some(match svd.take() {
                        None => TruncatedSvd::of(a, b.transpose(), self.rows, self.primary, truncation),
                        Some(svd) => svd.updated(&a, &b.transpose(), truncation),
                    });
                }
                chunks.extend(svd.map(TruncatedSvd::into_product));
            }
        }
    }

    pub(crate) fn state(&self) -> JacobianState {
        let (dense, chunks) = match &self.jacobian {
            Jacobian::Dense(j) => (Some(Stored::from(j)), Vec::new()),
            Jacobian::Chunks(c) => (None, c.iter().map(|(a, b)| (Stored::from(a), Stored::from(b))).collect()),
        };
        JacobianState { dense, chunks, restart_columns: self.restart_columns.clone(), restarts: self.restarts }
    }

    pub(crate) fn restore(&mut self, s: JacobianState) -> Result<(), AccelerationError> {
        let jacobian = match (&self.jacobian, s.dense) {
            (Jacobian::Dense(_), Some(j)) => Jacobian::Dense(j.matrix(self.rows, "the saved Jacobian")?),
            (Jacobian::Chunks(_), None) => {
                let mut chunks = Vec::with_capacity(s.chunks.len());
                for (a, b) in &s.chunks {
                    let a = a.matrix(self.rows, "a saved Jacobian factor")?;
                    let b = b.matrix(a.ncols(), "a saved Jacobian factor")?;
                    if b.ncols() != self.primary {
                        return Err(AccelerationError::State {
                            reason: format!(
                                "a saved Jacobian factor has {} columns, this layout needs {}",
                                b.ncols(),
                                self.primary
                            ),
                        });
                    }
                    chunks.push((a, b));
                }
                Jacobian::Chunks(chunks)
            }
            _ => {
                return Err(AccelerationError::State {
                    reason: "the saved IQN-IMVJ state has another restart mode".to_string(),
                })
            }
        };
        self.jacobian = jacobian;
        self.restart_columns = s.restart_columns;
        self.restarts = s.restarts;
        Ok(())
    }
}

/// RS-LS's initial Jacobian W Z from the kept columns (at most half as many as rows, oldest
/// dropped first), filtered like the window's least squares. `None` without columns.
fn least_squares_jacobian(
    kept: &mut RestartColumns,
    rows: usize,
    filter_kind: Filter,
    weigh: &dyn Fn(&mut [f64]),
) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
    while !kept.v.is_empty() && kept.v.len() * 2 >= rows {
        kept.v.pop_back();
        kept.w.pop_back();
        if let Some(back) = kept.per_window.back_mut() {
            *back = back.saturating_sub(1);
        }
    }
    if kept.v.is_empty() {
        return None;
    }
    let primary = kept.v[0].len();
    let weighted: Vec<DVector<f64>> = kept
        .v
        .iter()
        .map(|c| {
            let mut c = c.clone();
            weigh(&mut c);
            DVector::from_vec(c)
        })
        .collect();
    let filtered = filter(&DMatrix::from_columns(&weighted), filter_kind);
    let z = weighted_pseudo_inverse(&filtered.pseudo_inverse()?, weigh, primary);
    let w_columns: Vec<DVector<f64>> = kept
        .w
        .iter()
        .enumerate()
        .filter(|(i, _)| !filtered.removed.contains(i))
        .map(|(_, c)| DVector::from_column_slice(c))
        .collect();
    Some((DMatrix::from_columns(&w_columns), z))
}

/// Z = Z' P: the pseudo-inverse of the weighted V applied to weighted residuals, as a map of
/// unweighted residuals.
pub(crate) fn weighted_pseudo_inverse(
    z_weighted: &DMatrix<f64>,
    weigh: &dyn Fn(&mut [f64]),
    primary: usize,
) -> DMatrix<f64> {
    let mut z = z_weighted.clone();
    let mut row = vec![0.0; primary];
    for i in 0..z.nrows() {
        row.iter_mut().zip(z.row(i).iter()).for_each(|(r, x)| *r = *x);
        weigh(&mut row);
        z.set_row(i, &nalgebra::RowDVector::from_row_slice(&row));
    }
    z
}

/// A truncated SVD Psi diag(sigma) Phi^T of the Jacobian (Psi: rows x k and Phi: primary x k,
/// orthonormal columns; sigma falling).
struct TruncatedSvd {
    psi: DMatrix<f64>,
    sigma: Vec<f64>,
    phi: DMatrix<f64>,
}

impl TruncatedSvd {
    /// The SVD of a zero Jacobian: no singular values.
    fn empty(rows: usize, primary: usize) -> TruncatedSvd {
        TruncatedSvd { psi: DMatrix::zeros(rows, 0), sigma: Vec::new(), phi: DMatrix::zeros(primary, 0) }
    }

    /// The SVD of A B (`b_t` = B^T), cut below `truncation` times the largest singular value.
    fn of(a: DMatrix<f64>, b_t: DMatrix<f64>, rows: usize, primary: usize, truncation: f64) -> TruncatedSvd {
        if a.ncols() == 0 {
            return TruncatedSvd::empty(rows, primary);
        }
        // A B = Qa (Ra Rb^T) Qb^T; the SVD of the small middle matrix rotates both bases
        let (qa, ra) = thin_qr(a);
        let (qb, rb) = thin_qr(b_t);
        Self::rotated(qa, &ra * rb.transpose(), qb, truncation)
    }

    /// The SVD of this one plus A B (`b_t` = B^T), cut again: only the new columns' parts
    /// outside Psi and Phi are factorized (preCICE's SVD update), not the whole [Psi A].
    fn updated(self, a: &DMatrix<f64>, b_t: &DMatrix<f64>, truncation: f64) -> TruncatedSvd {
        let k = self.sigma.len();
        let m = a.ncols();
        let (qa, ca, ra) = extend_basis(&self.psi, a);
        let (qb, cb, rb) = extend_basis(&self.phi, b_t);
        // Psi S Phi^T + A B = [Psi Qa] (diag(S, 0) + [Ca; Ra] [Cb; Rb]^T) [Phi Qb]^T
        let stack = |c: &DMatrix<f64>, r: &DMatrix<f64>| {
            let mut s = DMatrix::zeros(k + r.nrows(), m);
            s.rows_mut(0, k).copy_from(c);
            s.rows_mut(k, r.nrows()).copy_from(r);
            s
        };
        let (left, right) = (stack(&ca, &ra), stack(&cb, &rb));
        let mut middle = &left * right.transpose();
        for (i, s) in self.sigma.iter().enumerate() {
            middle[(i, i)] += s;
        }
        let join = |basis: DMatrix<f64>, extra: DMatrix<f64>| {
            let (rows, cols) = (basis.nrows(), basis.ncols() + extra.ncols());
            let mut joined = DMatrix::zeros(rows, cols);
            joined.columns_mut(0, basis.ncols()).copy_from(&basis);
            joined.columns_mut(basis.ncols(), extra.ncols()).copy_from(&extra);
            joined
        };
        Self::rotated(join(self.psi, qa), middle, join(self.phi, qb), truncation)
    }

    /// Qa M Qb^T as an SVD: the SVD of the small M = U S V^T rotates both bases.
    fn rotated(qa: DMatrix<f64>, middle: DMatrix<f64>, qb: DMatrix<f64>, truncation: f64) -> TruncatedSvd {
        let (rows, primary) = (qa.nrows(), qb.nrows());
        let svd = middle.svd(true, true);
        let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
            return TruncatedSvd::empty(rows, primary);
        };
        let largest = svd.singular_values.iter().copied().fold(0.0, f64::max);
        let mut order: Vec<usize> = (0..svd.singular_values.len()).collect();
        order.sort_by(|&i, &j| svd.singular_values[j].total_cmp(&svd.singular_values[i]));
        let kept: Vec<usize> = order
            .into_iter()
            .filter(|&i| svd.singular_values[i] > 0.0 && svd.singular_values[i] >= truncation * largest)
            .collect();
        TruncatedSvd {
            psi: &qa * u.select_columns(kept.iter()),
            sigma: kept.iter().map(|&i| svd.singular_values[i]).collect(),
            phi: &qb * v_t.select_rows(kept.iter()).transpose(),
        }
    }

    /// The Jacobian as one chunk: (Psi, diag(sigma) Phi^T).
    fn into_product(self) -> (DMatrix<f64>, DMatrix<f64>) {
        let mut sigma_phi_t = self.phi.transpose();
        for (mut row, s) in sigma_phi_t.row_iter_mut().zip(&self.sigma) {
            row.scale_mut(*s);
        }
        (self.psi, sigma_phi_t)
    }
}

/// `x` split along the orthonormal columns of `basis` and the rest: (Q, C, R) with
/// x = basis C + Q R and Q orthonormal and orthogonal to `basis` (classical Gram-Schmidt,
/// twice, for the orthogonality to hold to round-off).
fn extend_basis(basis: &DMatrix<f64>, x: &DMatrix<f64>) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let mut c = basis.transpose() * x;
    let mut rest = x - basis * &c;
    let again = basis.transpose() * &rest;
    rest -= basis * &again;
    c += again;
    let (q, r) = thin_qr(rest);
    (q, c, r)
}

/// Thin Q (rows x k) and R (k x cols), k = min(rows, cols).
fn thin_qr(m: DMatrix<f64>) -> (DMatrix<f64>, DMatrix<f64>) {
    let qr = m.qr();
    (qr.q(), qr.r())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic matrix with entries in (-1, 1) (a linear congruential sequence).
    fn matrix(rows: usize, cols: usize, seed: u64) -> DMatrix<f64> {
        let mut state = seed;
        DMatrix::from_fn(rows, cols, |_, _| {
            state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        })
    }

    /// Three chunks of rank 2 folded one by one, without truncation, are their sum: the update
    /// factorizes only the new columns' parts outside the bases, so the bases must stay
    /// orthonormal and the product exact (to round-off: entries O(1), sums of a few terms).
    #[test]
    fn updates_of_the_svd_keep_the_sum_of_the_chunks_and_orthonormal_bases() {
        let (rows, primary) = (12, 7);
        let chunks: Vec<_> = (0..3).map(|q| (matrix(rows, 2, 2 * q + 1), matrix(2, primary, 2 * q + 2))).collect();
        let mut sum = DMatrix::zeros(rows, primary);
        let mut svd: Option<TruncatedSvd> = None;
        for (a, b) in &chunks {
            sum += a * b;
            svd = Some(match svd.take() {
                None => TruncatedSvd::of(a.clone(), b.transpose(), rows, primary, 0.0),
                Some(s) => s.updated(a, &b.transpose(), 0.0),
            });
        }
        let svd = svd.expect("three chunks");
        assert_eq!(svd.sigma.len(), 6, "rank 2 + 2 + 2");
        assert!(svd.sigma.windows(2).all(|w| w[0] >= w[1]), "{:?}", svd.sigma);
        for basis in [&svd.psi, &svd.phi] {
            let gram = basis.transpose() * basis;
            let off = (gram - DMatrix::identity(6, 6)).amax();
            assert!(off < 1e-13, "basis not orthonormal: {off:e}");
        }
        let (psi, sigma_phi_t) = svd.into_product();
        let error = (psi * sigma_phi_t - &sum).amax();
        assert!(error < 1e-13 * sum.amax(), "product off by {error:e}");
    }

    /// A truncation keeps the singular values at or above its fraction of the largest.
    #[test]
    fn the_truncation_cuts_the_small_singular_values() {
        let (rows, primary) = (10, 6);
        let mut b = matrix(2, primary, 7);
        b.row_mut(1).scale_mut(1e-6);
        let a = DMatrix::from_fn(rows, 2, |i, j| if i == j { 1.0 } else { 0.0 });
        let svd = TruncatedSvd::of(a, b.transpose(), rows, primary, 1e-4);
        assert_eq!(svd.sigma.len(), 1, "{:?}", svd.sigma);
    }
}
