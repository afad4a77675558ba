//! The rigid fabric's pressure system solved with a kept Cholesky factor. From one substep to
//! the next the matrix changes only where cells changed role (a front cell filled: its identity
//! row becomes a coupled one), a low-rank change of a large matrix. Refactorizing costs far
//! more than a few solves with the factor (the factor's fill grows faster than the cell count),
//! so the factor of an earlier matrix preconditions conjugate gradients (faer's) on the
//! current one, which converge in a few iterations; when they do not, the caller refactorizes.
//! The same values as the kept factor's: the factor solves exactly.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::solvers::Solve;
use faer::matrix_free::conjugate_gradient::{conjugate_gradient, conjugate_gradient_scratch};
use faer::matrix_free::{LinOp, Precond};
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{MatMut, MatRef, Par, Side};

/// Conjugate-gradient iterations allowed on a kept factor before it is given up (the caller
/// refactorizes). Measured on the plate at 1e5 cells (benches/plate.rs, load 18): a mean of 7
/// iterations per solve, half the solves refactorized, and the CPU per advance 1.55x that of
/// a factorization per solve: the triangular solves of this factor cost too much to win there.
pub const MAX_KEPT_ITERATIONS: usize = 12;

/// The residual of the coupled rows relative to their right-hand side the iterations stop at.
const TOLERANCE: f64 = 1e-13;

/// A Cholesky factor and the matrix values it factors.
pub struct KeptFactor {
    llt: Llt<usize, f64>,
    values: Vec<f64>,
}

/// The upper triangle of a symmetric matrix, as a faer operator.
#[derive(Debug)]
struct UpperSymmetric<'a> {
    structure: &'a SymbolicSparseColMat<usize>,
    values: &'a [f64],
}

/// A kept factor L L^T as a preconditioner: the inverse of S L L^T S, with S the square root
/// of the ratio of the diagonals now and then. A cell that filled since the factorization had
/// an identity row (1 in pascals) and has now a coupled one (conductances, m^3/(s Pa), some
/// 1e-12): without S the preconditioned matrix has eigenvalues that far apart, and the
/// iterations stall. Unchanged rows have S = 1.
#[derive(Debug)]
struct FactorInverse<'a> {
    llt: &'a Llt<usize, f64>,
    /// 1 / S per row.
    inverse_scale: Vec<f64>,
}

impl KeptFactor {
    pub fn new(
        symbolic: &SymbolicLlt<usize>,
        structure: &SymbolicSparseColMat<usize>,
        values: &[f64],
    ) -> Result<KeptFactor, String> {
        let matrix = SparseColMatRef::new(structure.as_ref(), values);
        let llt = Llt::try_new_with_symbolic(symbolic.clone(), matrix, Side::Upper).map_err(|e| format!("{e:?}"))?;
        Ok(KeptFactor { llt, values: values.to_vec() })
    }

    /// Does it factor exactly these values?
    pub fn factors(&self, values: &[f64]) -> bool {
        self.values == values
    }

    /// Solves in place with the factor (exact for the values it factors).
    pub fn solve(&self, rhs: &mut [f64]) {
        let n = rhs.len();
        self.llt.solve_in_place(MatMut::from_column_major_slice_mut(rhs, n, 1));
    }

    /// Solves `values` x = `rhs` in place by conjugate gradients preconditioned with this
    /// factor. Returns the iterations, or None when they did not converge in
    /// `MAX_KEPT_ITERATIONS` or a row decoupled since the factorization (a cell that became a
    /// known pressure: its residual is in pascals, the others' in m^3/s) (`rhs` is then left
    /// as it was).
    pub fn iterate(&self, structure: &SymbolicSparseColMat<usize>, values: &[f64], rhs: &mut [f64]) -> Option<usize> {
        let n = rhs.len();
        let coupled_now = coupled_rows(structure, values);
        let coupled_then = coupled_rows(structure, &self.values);
        if coupled_now.iter().zip(&coupled_then).any(|(&now, &then)| then && !now) {
            return None;
        }
        let matrix = UpperSymmetric { structure, values };
        // From the factor's solution (the rows that are known pressures now and were then are
        // exact in it and stay so).
        let mut x = rhs.to_vec();
        self.solve(&mut x);
        let scale = rhs.iter().zip(&coupled_now).filter(|(_, &c)| c).map(|(b, _)| b * b).sum::<f64>().sqrt();
        let params = crate::faer_cg::params(TOLERANCE * scale, MAX_KEPT_ITERATIONS);
        let (now, then) = (diagonal(structure, values), diagonal(structure, &self.values));
        let inverse_scale = now.iter().zip(&then).map(|(a, m)| (m / a).sqrt()).collect();
        let precond = FactorInverse { llt: &self.llt, inverse_scale };
        let mut work = MemBuffer::new(conjugate_gradient_scratch(&precond, &matrix, 1, Par::Seq));
        let result = conjugate_gradient(
            MatMut::from_column_major_slice_mut(&mut x, n, 1),
            &precond,
            &matrix,
            MatRef::from_column_major_slice(rhs, n, 1),
            params,
            |_| {},
            Par::Seq,
            MemStack::new(&mut work),
        );
        match result {
            Ok(info) => {
                rhs.copy_from_slice(&x);
                Some(info.iter_count)
            }
            // not converged, or round-off made a search direction look indefinite: refactorize
            Err(_) => None,
        }
    }
}

/// The diagonal of an upper triangle with sorted rows (the last entry of each column).
fn diagonal(structure: &SymbolicSparseColMat<usize>, values: &[f64]) -> Vec<f64> {
    structure.col_ptr()[1..].iter().map(|&end| values[end - 1]).collect()
}

/// Rows with an off-diagonal value (the others are a known pressure's identity row, or a full
/// cell among known pressures).
fn coupled_rows(structure: &SymbolicSparseColMat<usize>, values: &[f64]) -> Vec<bool> {
    let mut coupled = vec![false; structure.ncols()];
    let (col_ptr, row_idx) = (structure.col_ptr(), structure.row_idx());
    for c in 0..structure.ncols() {
        for k in col_ptr[c]..col_ptr[c + 1] {
            if row_idx[k] != c && values[k] != 0.0 {
                coupled[row_idx[k]] = true;
                coupled[c] = true;
            }
        }
    }
    coupled
}

impl UpperSymmetric<'_> {
    fn multiply(&self, x: &[f64], y: &mut [f64]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        let (col_ptr, row_idx) = (self.structure.col_ptr(), self.structure.row_idx());
        for c in 0..x.len() {
            for k in col_ptr[c]..col_ptr[c + 1] {
                let (r, v) = (row_idx[k], self.values[k]);
                y[r] += v * x[c];
                if r != c {
                    y[c] += v * x[r];
                }
            }
        }
    }
}

impl LinOp<f64> for UpperSymmetric<'_> {
    fn apply_scratch(&self, _rhs_ncols: usize, _par: Par) -> StackReq {
        StackReq::EMPTY
    }
    fn nrows(&self) -> usize {
        self.structure.nrows()
    }
    fn ncols(&self) -> usize {
        self.structure.ncols()
    }
    fn apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, _par: Par, _stack: &mut MemStack) {
        let (x, y) = crate::faer_cg::columns(rhs, out);
        self.multiply(x, y);
    }
    fn conj_apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, par: Par, stack: &mut MemStack) {
        self.apply(out, rhs, par, stack);
    }
}

impl LinOp<f64> for FactorInverse<'_> {
    fn apply_scratch(&self, _rhs_ncols: usize, _par: Par) -> StackReq {
        StackReq::EMPTY
    }
    fn nrows(&self) -> usize {
        self.inverse_scale.len()
    }
    fn ncols(&self) -> usize {
        self.inverse_scale.len()
    }
    fn apply(&self, mut out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, _par: Par, _stack: &mut MemStack) {
        for (i, s) in self.inverse_scale.iter().enumerate() {
            out[(i, 0)] = s * rhs[(i, 0)];
        }
        self.llt.solve_in_place(out.as_mut());
        for (i, s) in self.inverse_scale.iter().enumerate() {
            out[(i, 0)] *= s;
        }
    }
    fn conj_apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, par: Par, stack: &mut MemStack) {
        self.apply(out, rhs, par, stack);
    }
}

impl Precond<f64> for FactorInverse<'_> {}
