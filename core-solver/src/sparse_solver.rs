//! faer's sparse Cholesky (LL^T) on the upper triangle; the symbolic analysis is kept so that
//! Newton steps only redo the numeric factorization.

use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::{MatMut, Side};

use crate::assembly::UpperPattern;

/// Why the system could not be factorized.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolverError {
    #[error("the stiffness matrix is not positive definite ({0}): the supports do not prevent rigid-body motion, or an element is inverted")]
    NotPositiveDefinite(String),
    #[error("sparse factorization failed: {0}")]
    Factorization(String),
}

/// A factorized symmetric positive definite matrix.
#[derive(Debug, Clone)]
pub struct SparseCholesky {
    symbolic: SymbolicLlt<usize>,
    structure: SymbolicSparseColMat<usize>,
    llt: Llt<usize, f64>,
}

impl SparseCholesky {
    /// Symbolic analysis (fill-reducing ordering) and numeric factorization.
    pub fn factorize(pattern: &UpperPattern, values: Vec<f64>) -> Result<Self, SolverError> {
        faer::set_global_parallelism(faer::Par::Seq);
        let structure = SymbolicSparseColMat::new_checked(
            pattern.size,
            pattern.size,
            pattern.col_ptr.clone(),
            None,
            pattern.row_idx.clone(),
        );
        let symbolic = SymbolicLlt::try_new(structure.as_ref(), Side::Upper)
            .map_err(|e| SolverError::Factorization(format!("{e:?}")))?;
        let llt = Self::numeric(&symbolic, &structure, values)?;
        Ok(SparseCholesky { symbolic, structure, llt })
    }

    fn numeric(
        symbolic: &SymbolicLlt<usize>,
        structure: &SymbolicSparseColMat<usize>,
        values: Vec<f64>,
    ) -> Result<Llt<usize, f64>, SolverError> {
        let matrix = SparseColMat::new(structure.clone(), values);
        Llt::try_new_with_symbolic(symbolic.clone(), matrix.as_ref(), Side::Upper).map_err(|e| match e {
            faer::sparse::linalg::LltError::Numeric(n) => SolverError::NotPositiveDefinite(format!("{n:?}")),
            other => SolverError::Factorization(format!("{other:?}")),
        })
    }

    /// New values on the same pattern (Newton steps): numeric factorization only.
    pub fn refactorize(&mut self, values: Vec<f64>) -> Result<(), SolverError> {
        self.llt = Self::numeric(&self.symbolic, &self.structure, values)?;
        Ok(())
    }

    /// Solves K X = B for `columns` right-hand sides stored column after column in `rhs`.
    pub fn solve_columns_in_place(&self, rhs: &mut [f64], columns: usize) {
        let n = rhs.len() / columns.max(1);
        self.llt.solve_in_place(MatMut::from_column_major_slice_mut(rhs, n, columns));
    }

    /// Solves K x = b, overwriting `rhs` (length = matrix size) with x.
    pub fn solve_in_place(&self, rhs: &mut [f64]) {
        let n = rhs.len();
        self.llt.solve_in_place(MatMut::from_column_major_slice_mut(rhs, n, 1));
    }
}
