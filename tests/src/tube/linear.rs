//! A square sparse matrix with a fixed pattern and faer's sparse LU: the symbolic analysis is done
//! once, each Newton step refills the values and refactorizes numerically (sequential).

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::lu::{factorize_symbolic_lu, NumericLu, SymbolicLu};
use faer::sparse::{Pair, SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par};

/// Why the linear solve failed.
#[derive(Debug, thiserror::Error)]
pub enum LinearError {
    #[error("sparse pattern: {0}")]
    Pattern(String),
    #[error("sparse LU: {0}")]
    Factorization(String),
}

/// Pattern, values and LU workspace of one square system.
pub struct SparseSystem {
    symbolic: SymbolicSparseColMat<usize>,
    /// Position in `values` of the k-th entry of the assembly sequence.
    slots: Vec<usize>,
    values: Vec<f64>,
    lu_symbolic: SymbolicLu<usize>,
    lu_numeric: NumericLu<usize, f64>,
    factor_memory: MemBuffer,
    solve_memory: MemBuffer,
    next_entry: usize,
}

impl SparseSystem {
    /// Builds the pattern from the (row, col) sequence that every later assembly repeats.
    pub fn new(dim: usize, entries: &[(usize, usize)]) -> Result<Self, LinearError> {
        let pairs: Vec<Pair<usize, usize>> = entries.iter().map(|&(r, c)| Pair::new(r, c)).collect();
        let (symbolic, _) = SymbolicSparseColMat::try_new_from_indices(dim, dim, &pairs)
            .map_err(|e| LinearError::Pattern(format!("{e:?}")))?;
        let slots = entries
            .iter()
            .map(|&(r, c)| {
                let start = symbolic.col_ptr()[c];
                let rows = &symbolic.row_idx()[start..symbolic.col_ptr()[c + 1]];
                rows.binary_search(&r).map(|k| start + k)
            })
            .collect::<Result<Vec<_>, _>>()
            .map_err(|_| LinearError::Pattern("entry missing from its own pattern".into()))?;
        let lu_symbolic = factorize_symbolic_lu(symbolic.as_ref(), Default::default())
            .map_err(|e| LinearError::Factorization(format!("{e:?}")))?;
        let factor_memory =
            MemBuffer::new(lu_symbolic.factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default()));
        let solve_memory = MemBuffer::new(lu_symbolic.solve_in_place_scratch::<f64>(1, Par::Seq));
        let nnz = symbolic.row_idx().len();
        Ok(Self {
            symbolic,
            slots,
            values: vec![0.0; nnz],
            lu_symbolic,
            lu_numeric: NumericLu::new(),
            factor_memory,
            solve_memory,
            next_entry: 0,
        })
    }

    /// Starts a new assembly: all values zero, the entry sequence from the beginning.
    pub fn clear(&mut self) {
        self.values.iter_mut().for_each(|v| *v = 0.0);
        self.next_entry = 0;
    }

    /// Adds the value of the next entry of the assembly sequence.
    pub fn push(&mut self, value: f64) {
        self.values[self.slots[self.next_entry]] += value;
        self.next_entry += 1;
    }

    /// Factorizes the assembled matrix and overwrites `rhs` with the solution of A x = rhs.
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) -> Result<(), LinearError> {
        let matrix = SparseColMatRef::new(self.symbolic.as_ref(), &self.values);
        let lu = self
            .lu_symbolic
            .factorize_numeric_lu(
                &mut self.lu_numeric,
                matrix,
                Par::Seq,
                MemStack::new(&mut self.factor_memory),
                Default::default(),
            )
            .map_err(|e| LinearError::Factorization(format!("{e:?}")))?;
        let n = rhs.len();
        lu.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(rhs, n, 1),
            Par::Seq,
            MemStack::new(&mut self.solve_memory),
        );
        Ok(())
    }
}
