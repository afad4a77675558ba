//! A square sparse matrix on a fixed pattern, solved by faer's sparse LU: the symbolic
//! analysis (ordering, elimination structure) once per pattern, the numeric factor and its
//! work space reused from solve to solve. Both Newton Jacobians use it (the columns':
//! `newton_system.rs`; the plane-strain solid's displacements and pressures together:
//! `plane_strain/monolithic.rs`); both are unsymmetric. [`CoupledLu`] factorizes only the
//! rows that are coupled to others (the columns' Jacobian: the full cells).

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::perm::PermRef;
use faer::sparse::linalg::lu::simplicial::{self, SimplicialLu};
use faer::sparse::linalg::lu::{factorize_symbolic_lu, LuRef, LuSymbolicParams, NumericLu, SymbolicLu};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};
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

    /// The pattern by columns: column pointers and (sorted) row indices.
    pub fn structure(&self) -> (&[usize], &[usize]) {
        (self.structure.col_ptr(), self.structure.row_idx())
    }

    /// The values, in the order of `structure`'s entries.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// The fill-reducing column order of the symbolic analysis (position to column).
    pub fn column_order(&self) -> &[usize] {
        self.symbolic.col_perm().arrays().0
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

/// Marks an index that is not among the coupled unknowns.
const DECOUPLED: usize = usize::MAX;

/// The LU of a [`SparseLu`]'s current values in which the rows and columns that hold nothing
/// but their diagonal (the columns' Jacobian: the cells that are not full, identity rows) are
/// solved by a division, and only the coupled rest is factorized: by the same simplicial LU,
/// in the same relative column order (the whole pattern's fill-reducing order), so the
/// factors are those of the whole matrix without its zeros. The coupled block's pattern is
/// rebuilt only when the set of coupled rows changes (a cell fills); its buffers are reused.
pub struct CoupledLu {
    block: CoupledBlock,
    /// Per index, whether an off-diagonal value of its row or column is not zero (scratch).
    linked: Vec<bool>,
    /// The coupled block's pattern, the whole matrix's value slot of each entry, its values.
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    source: Vec<usize>,
    values: Vec<f64>,
    factor_work: MemBuffer,
    solve_work: MemBuffer,
    /// The block's right-hand side.
    x: Vec<f64>,
}

/// What a solve with a `CoupledLu` needs: the split and the block's factor.
struct CoupledBlock {
    /// Per index, its place among the coupled unknowns (DECOUPLED: solved by its diagonal).
    place: Vec<usize>,
    /// The coupled indices, ascending.
    coupled: Vec<usize>,
    /// Per index, its diagonal value at the last factorization (used where decoupled).
    diagonal: Vec<f64>,
    /// The block's column order and its inverse; its row pivoting and inverse.
    order: Vec<usize>,
    order_inv: Vec<usize>,
    row_perm: Vec<usize>,
    row_perm_inv: Vec<usize>,
    lu: SimplicialLu<usize, f64>,
}

impl CoupledLu {
    /// Work space for matrices of `n` rows.
    pub fn new(n: usize) -> CoupledLu {
        CoupledLu {
            block: CoupledBlock {
                place: Vec::new(),
                coupled: Vec::new(),
                diagonal: vec![0.0; n],
                order: Vec::new(),
                order_inv: Vec::new(),
                row_perm: Vec::new(),
                row_perm_inv: Vec::new(),
                lu: SimplicialLu::new(),
            },
            linked: vec![false; n],
            col_ptr: Vec::new(),
            row_idx: Vec::new(),
            source: Vec::new(),
            values: Vec::new(),
            factor_work: MemBuffer::new(simplicial::factorize_simplicial_numeric_lu_scratch::<usize, f64>(n, n)),
            solve_work: MemBuffer::new(simplicial::solve_in_place_scratch::<usize, f64>(n, 1, Par::Seq)),
            x: Vec::new(),
        }
    }

    /// Unknowns in the factorized block at the last factorization.
    pub fn coupled_count(&self) -> usize {
        self.block.coupled.len()
    }

    /// Stored entries of the block's L and U factors at the last factorization (its fill).
    pub fn factor_entries(&self) -> usize {
        let lu = &self.block.lu;
        if self.block.coupled.is_empty() {
            return 0;
        }
        lu.l_factor_unsorted().compute_nnz() + lu.u_factor_unsorted().compute_nnz()
    }

    /// Factorizes `matrix`'s current values.
    pub fn factorize(&mut self, matrix: &SparseLu) -> Result<(), String> {
        let (col_ptr, row_idx) = matrix.structure();
        let values = matrix.values();
        let n = col_ptr.len() - 1;
        self.linked.iter_mut().for_each(|l| *l = false);
        for c in 0..n {
            for k in col_ptr[c]..col_ptr[c + 1] {
                let r = row_idx[k];
                if r == c {
                    self.block.diagonal[c] = values[k];
                } else if values[k] != 0.0 {
                    // (NaN too: it is not zero)
                    self.linked[r] = true;
                    self.linked[c] = true;
                }
            }
        }
        let place = &self.block.place;
        let unchanged = place.len() == n && self.linked.iter().zip(place).all(|(l, p)| *l == (*p != DECOUPLED));
        if !unchanged {
            self.rebuild(matrix);
        }
        self.values.clear();
        self.values.extend(self.source.iter().map(|&k| values[k]));
        let b = &mut self.block;
        let m = b.coupled.len();
        if m == 0 {
            return Ok(());
        }
        let block = SparseColMatRef::new(
            SymbolicSparseColMatRef::new_checked(m, m, &self.col_ptr, None, &self.row_idx),
            &self.values,
        );
        simplicial::factorize_simplicial_numeric_lu(
            &mut b.row_perm,
            &mut b.row_perm_inv,
            &mut b.lu,
            block,
            PermRef::new_checked(&b.order, &b.order_inv, m),
            MemStack::new(&mut self.factor_work),
        )
        .map_err(|e| format!("{e:?}"))
    }

    /// The coupled block's pattern and column order for the coupled set in `linked`.
    fn rebuild(&mut self, matrix: &SparseLu) {
        let (col_ptr, row_idx) = matrix.structure();
        let b = &mut self.block;
        b.place.clear();
        b.coupled.clear();
        for (c, &linked) in self.linked.iter().enumerate() {
            b.place.push(if linked { b.coupled.len() } else { DECOUPLED });
            if linked {
                b.coupled.push(c);
            }
        }
        self.col_ptr.clear();
        self.row_idx.clear();
        self.source.clear();
        self.col_ptr.push(0);
        for &c in &b.coupled {
            for k in col_ptr[c]..col_ptr[c + 1] {
                let r = b.place[row_idx[k]];
                if r != DECOUPLED {
                    self.row_idx.push(r);
                    self.source.push(k);
                }
            }
            self.col_ptr.push(self.row_idx.len());
        }
        b.order.clear();
        b.order.extend(matrix.column_order().iter().map(|&c| b.place[c]).filter(|&p| p != DECOUPLED));
        let m = b.coupled.len();
        if m < b.order_inv.len() {
            // faer's simplicial factor keeps its column pointers' length from a larger
            // matrix and then rejects a smaller one: a fresh factor for a smaller block.
            b.lu = SimplicialLu::new();
        }
        b.order_inv.resize(m, 0);
        for (k, &j) in b.order.iter().enumerate() {
            b.order_inv[j] = k;
        }
        b.row_perm.resize(m, 0);
        b.row_perm_inv.resize(m, 0);
    }

    /// Solves in place with the last factorization (`rhs` becomes the solution).
    pub fn solve(&mut self, rhs: &mut [f64]) {
        self.block.solve(rhs, &mut self.x, &mut self.solve_work);
    }

    /// As `solve`, in a work space of its own (for a shared factor).
    pub fn solve_alone(&self, rhs: &mut [f64]) {
        let n = self.block.diagonal.len();
        let mut work = MemBuffer::new(simplicial::solve_in_place_scratch::<usize, f64>(n, 1, Par::Seq));
        self.block.solve(rhs, &mut Vec::new(), &mut work);
    }
}

impl CoupledBlock {
    fn solve(&self, rhs: &mut [f64], x: &mut Vec<f64>, work: &mut MemBuffer) {
        let m = self.coupled.len();
        if m > 0 {
            x.clear();
            x.extend(self.coupled.iter().map(|&c| rhs[c]));
            self.lu.solve_in_place_with_conj(
                PermRef::new_checked(&self.row_perm, &self.row_perm_inv, m),
                PermRef::new_checked(&self.order, &self.order_inv, m),
                Conj::No,
                MatMut::from_column_major_slice_mut(x, m, 1),
                Par::Seq,
                MemStack::new(work),
            );
            for (&c, v) in self.coupled.iter().zip(x.iter()) {
                rhs[c] = *v;
            }
        }
        for ((r, &p), d) in rhs.iter_mut().zip(&self.place).zip(&self.diagonal) {
            if p == DECOUPLED {
                *r /= d;
            }
        }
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

    /// A 5 x 5 matrix on a full pattern whose rows 1 and 3 hold only their diagonal, then
    /// with row 1 coupled, then without again: the coupled LU solves all three to round-off
    /// (exact x = 1..5).
    #[test]
    fn coupled_lu_solves_decoupled_rows_by_their_diagonal() {
        let all = (0..5).flat_map(|r| (0..5).map(move |c| (r, c)));
        let mut a = SparseLu::new(5, all).expect("pattern");
        let mut lu = CoupledLu::new(5);
        let block = [(0, 0, 4.0), (0, 2, 1.0), (2, 0, 1.0), (2, 2, 5.0), (2, 4, 2.0), (4, 2, 1.0), (4, 4, 3.0)];
        let exact = [1.0, 2.0, 3.0, 4.0, 5.0];
        // The coupled block grows (row 1 joins) and shrinks again.
        let rounds = [[(1, 1, 2.0), (3, 3, 0.5)], [(1, 0, 1.0), (3, 3, 0.5)], [(1, 1, 2.0), (3, 3, 0.5)]];
        for (round, extra) in rounds.iter().enumerate() {
            a.clear();
            let mut entries = block.to_vec();
            entries.extend(extra);
            if round == 1 {
                entries.push((1, 1, 2.0));
            }
            let mut b = [0.0; 5];
            for &(r, c, v) in &entries {
                a.add_at(r, c, v);
                b[r] += v * exact[c];
            }
            lu.factorize(&a).expect("regular");
            assert_eq!(lu.coupled_count(), if round == 1 { 4 } else { 3 });
            lu.solve(&mut b);
            // Round-off of a 4 x 4 LU with entries of order 1: a few ulps of 5.
            for (x, e) in b.iter().zip(exact) {
                assert!((x - e).abs() < 1e-14, "round {round}: {b:?}");
            }
        }
    }
}
