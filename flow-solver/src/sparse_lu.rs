//! A square sparse matrix on a fixed pattern, solved by faer's sparse LU: the symbolic
//! analysis (ordering, elimination structure) once per pattern, the numeric factor and its
//! work space reused from solve to solve. Both Newton Jacobians use it (the columns':
//! `newton_system.rs`; the plane-strain solid's displacements and pressures together:
//! `plane_strain/monolithic.rs`); both are unsymmetric.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::lu::{factorize_symbolic_lu, LuRef, LuSymbolicParams, NumericLu, SymbolicLu};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par};

pub struct SparseLu {
    structure: SymbolicSparseColMat<usize>,
    symbolic: SymbolicLu<usize>,
    numeric: NumericLu<usize, f64>,
    factor_work: MemBuffer,
    solve_work: MemBuffer,
    values: Vec<f64>,
}

impl SparseLu {
    /// The n x n pattern of the (row, column) pairs `entries` (duplicates allowed) and the diagonal.
    pub fn new(n: usize, entries: impl IntoIterator<Item = (usize, usize)>) -> Result<SparseLu, String> {
        let mut columns: Vec<Vec<usize>> = (0..n).map(|c| vec![c]).collect();
        for (r, c) in entries {
            columns[c].push(r);
        }
        let mut col_ptr = vec![0];
        let mut row_idx = Vec::new();
        for mut col in columns {
            col.sort_unstable();
            col.dedup();
            row_idx.extend(col);
            col_ptr.push(row_idx.len());
        }
        let nnz = row_idx.len();
        let structure = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        // Simplicial on purpose: the supernodal LU took about 15 % less CPU in the
        // column_newton bench (2026-12-17), but its other round-off moved the extreme matrix's
        // K = 1e-12 member from its collapse at t = 6.23 s (the core bulging into the fabric)
        // to a different cell at 6.13 s, diagnosed as a stroke too large for the fabric.
        let params = LuSymbolicParams {
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SIMPLICIAL,
            ..Default::default()
        };
        let symbolic = factorize_symbolic_lu(structure.as_ref(), params).map_err(|e| format!("{e:?}"))?;
        let factor_work = MemBuffer::new(symbolic.factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default()));
        let solve_work = MemBuffer::new(symbolic.solve_in_place_scratch::<f64>(1, Par::Seq));
        Ok(SparseLu { structure, symbolic, numeric: NumericLu::new(), factor_work, solve_work, values: vec![0.0; nnz] })
    }

    /// Stored entries of the pattern.
    pub fn entries(&self) -> usize {
        self.values.len()
    }

    /// The value slot of entry (row, col), if it is in the pattern.
    pub fn slot(&self, row: usize, col: usize) -> Option<usize> {
        let range = self.structure.col_ptr()[col]..self.structure.col_ptr()[col + 1];
        let rows = &self.structure.row_idx()[range.clone()];
        rows.binary_search(&row).ok().map(|k| range.start + k)
    }

    pub fn clear(&mut self) {
        self.values.iter_mut().for_each(|v| *v = 0.0);
    }

    /// Adds `v` to the entry in value slot `slot` (from [`SparseLu::slot`]).
    pub fn add(&mut self, slot: usize, v: f64) {
        self.values[slot] += v;
    }

    /// Adds `v` to entry (row, col), which must be in the pattern.
    pub fn add_at(&mut self, row: usize, col: usize, v: f64) {
        let slot = self.slot(row, col).expect("the matrix's entries are in its pattern");
        self.values[slot] += v;
    }

    /// `out` = A `x`.
    pub fn multiply(&self, x: &[f64], out: &mut [f64]) {
        out.iter_mut().for_each(|v| *v = 0.0);
        let (col_ptr, row_idx) = (self.structure.col_ptr(), self.structure.row_idx());
        for (c, xc) in x.iter().enumerate() {
            for k in col_ptr[c]..col_ptr[c + 1] {
                out[row_idx[k]] += self.values[k] * xc;
            }
        }
    }

    /// Factorizes the current values and solves in place (`rhs` becomes the solution).
    pub fn factorize_and_solve(&mut self, rhs: &mut [f64]) -> Result<(), String> {
        let matrix = SparseColMatRef::new(self.structure.as_ref(), &self.values);
        self.symbolic
            .factorize_numeric_lu(
                &mut self.numeric,
                matrix,
                Par::Seq,
                MemStack::new(&mut self.factor_work),
                Default::default(),
            )
            .map_err(|e| format!("{e:?}"))?;
        self.solve_with_factor(rhs);
        Ok(())
    }

    /// Solves in place with the factor of the last `factorize_and_solve`, whatever the values
    /// are now (the steps of a Newton that keeps its factor).
    pub fn solve_with_factor(&mut self, rhs: &mut [f64]) {
        let n = rhs.len();
        LuRef::new_unchecked(&self.symbolic, &self.numeric).solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(rhs, n, 1),
            Par::Seq,
            MemStack::new(&mut self.solve_work),
        );
    }

    /// As `solve_with_factor`, in a work space of its own (the rare path of the air's step
    /// limit, which holds the matrix shared).
    pub fn solve_with_last_factor(&self, rhs: &mut [f64]) {
        let mut work = MemBuffer::new(self.symbolic.solve_in_place_scratch::<f64>(1, Par::Seq));
        let n = rhs.len();
        LuRef::new_unchecked(&self.symbolic, &self.numeric).solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(rhs, n, 1),
            Par::Seq,
            MemStack::new(&mut work),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_an_unsymmetric_system_twice_on_one_pattern() {
        // [[2, 1, 0], [0, 3, 1], [1, 0, 4]] x = b, exact x = (1, 2, 3).
        let entries = [(0, 1), (1, 2), (2, 0)];
        let mut lu = SparseLu::new(3, entries).expect("pattern");
        for scale in [1.0, 2.0] {
            lu.clear();
            for (r, c, v) in [(0, 0, 2.0), (0, 1, 1.0), (1, 1, 3.0), (1, 2, 1.0), (2, 0, 1.0), (2, 2, 4.0)] {
                lu.add_at(r, c, scale * v);
            }
            let mut b = [4.0 * scale, 9.0 * scale, 13.0 * scale];
            lu.factorize_and_solve(&mut b).expect("regular");
            // Round-off of a 3 x 3 LU: a few ulps.
            for (x, e) in b.iter().zip([1.0, 2.0, 3.0]) {
                assert!((x - e).abs() < 1e-14, "{b:?}");
            }
        }
    }
}
