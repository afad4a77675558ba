//! The pressure system on a fixed sparsity pattern: one unknown per cell, a coupling per
//! interior face. Cells with a known pressure get an identity row and no couplings (their
//! values move to the right-hand side), so the matrix stays symmetric positive definite and the
//! symbolic Cholesky analysis is done once per mesh.

use std::collections::HashMap;

use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{MatMut, Side as FaerSide};

use crate::mesh::{Neighbour, Topology};

/// Matrix values in the upper triangle (column-major) and the factorization machinery.
pub struct PressureSystem {
    structure: SymbolicSparseColMat<usize>,
    symbolic: SymbolicLlt<usize>,
    diagonal: Vec<usize>,
    /// Value index of the coupling of each face (None for boundary faces).
    coupling: Vec<Option<usize>>,
    /// Value index of each (upper, lower) pair of cells of one group, when the pattern has
    /// them: the poro-elastic fabric couples the cells beside a node column.
    column_pairs: HashMap<(usize, usize), usize>,
    pub values: Vec<f64>,
}

/// What a stored entry belongs to while the pattern is built.
#[derive(Clone, Copy, PartialEq)]
enum Slot {
    Diagonal,
    Face(usize),
    ColumnPair,
}

impl PressureSystem {
    /// The pattern of the face couplings, and with `groups` all pairs of cells within each
    /// group (the through-thickness fabric's response: the cells beside one node column).
    pub fn new(topo: &Topology, groups: Option<&[Vec<usize>]>) -> Result<PressureSystem, String> {
        faer::set_global_parallelism(faer::Par::Seq);
        let n = topo.cell_count();
        // rows[col] = (row, slot), upper triangle.
        let mut rows: Vec<Vec<(usize, Slot)>> = (0..n).map(|c| vec![(c, Slot::Diagonal)]).collect();
        for (f, face) in topo.faces.iter().enumerate() {
            if let Neighbour::Cell(nb) = face.neighbour {
                let (r, c) = (face.owner.min(nb), face.owner.max(nb));
                rows[c].push((r, Slot::Face(f)));
            }
        }
        if let Some(groups) = groups {
            for column in groups {
                for (a, &r) in column.iter().enumerate() {
                    for &c in &column[a + 1..] {
                        rows[r.max(c)].push((r.min(c), Slot::ColumnPair));
                    }
                }
            }
        }
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx: Vec<usize> = Vec::new();
        let mut diagonal = vec![0; n];
        let mut coupling = vec![None; topo.faces.len()];
        let mut pairs = HashMap::new();
        col_ptr.push(0);
        for (c, mut col) in rows.into_iter().enumerate() {
            col.sort_by_key(|e| e.0);
            let first = row_idx.len();
            for (r, slot) in col {
                if row_idx.len() == first || row_idx[row_idx.len() - 1] != r {
                    row_idx.push(r);
                }
                let index = row_idx.len() - 1;
                match slot {
                    Slot::Diagonal => diagonal[c] = index,
                    Slot::Face(f) => coupling[f] = Some(index),
                    Slot::ColumnPair => {}
                }
                if r != c && groups.is_some() {
                    pairs.insert((r, c), index);
                }
            }
            col_ptr.push(row_idx.len());
        }
        let nnz = row_idx.len();
        let structure = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        let symbolic = SymbolicLlt::try_new(structure.as_ref(), FaerSide::Upper).map_err(|e| format!("{e:?}"))?;
        Ok(PressureSystem { structure, symbolic, diagonal, coupling, column_pairs: pairs, values: vec![0.0; nnz] })
    }

    /// Adds `v` to the symmetric entry (a, b) of two cells of one cell column (the diagonal
    /// when a == b). Needs the pattern built with their group.
    pub fn add_column_entry(&mut self, a: usize, b: usize, v: f64) {
        if a == b {
            self.add_diagonal(a, v);
        } else {
            let slot = self.column_pairs[&(a.min(b), a.max(b))];
            self.values[slot] += v;
        }
    }

    pub fn clear(&mut self) {
        self.values.iter_mut().for_each(|v| *v = 0.0);
    }

    pub fn add_diagonal(&mut self, cell: usize, v: f64) {
        self.values[self.diagonal[cell]] += v;
    }

    /// Adds the conductance `t` of interior face `f` between two unknown cells.
    pub fn add_conductance(&mut self, f: usize, owner: usize, neighbour: usize, t: f64) {
        self.add_diagonal(owner, t);
        self.add_diagonal(neighbour, t);
        if let Some(slot) = self.coupling[f] {
            self.values[slot] -= t;
        }
    }

    /// The product of the (symmetric) matrix with `x`.
    pub fn multiply(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; x.len()];
        let col_ptr = self.structure.col_ptr();
        let row_idx = self.structure.row_idx();
        for c in 0..x.len() {
            for k in col_ptr[c]..col_ptr[c + 1] {
                let (r, v) = (row_idx[k], self.values[k]);
                y[r] += v * x[c];
                if r != c {
                    y[c] += v * x[r];
                }
            }
        }
        y
    }

    /// Factorizes and solves in place (`rhs` becomes the solution); the factor is returned for
    /// further right-hand sides.
    pub fn solve(&self, rhs: &mut [f64]) -> Result<Factor, String> {
        let matrix = SparseColMatRef::new(self.structure.as_ref(), &self.values);
        let llt =
            Llt::try_new_with_symbolic(self.symbolic.clone(), matrix, FaerSide::Upper).map_err(|e| format!("{e:?}"))?;
        let factor = Factor { llt };
        factor.solve(rhs);
        Ok(factor)
    }
}

/// A factorized pressure matrix.
pub struct Factor {
    llt: Llt<usize, f64>,
}

impl Factor {
    pub fn solve(&self, rhs: &mut [f64]) {
        let n = rhs.len();
        self.llt.solve_in_place(MatMut::from_column_major_slice_mut(rhs, n, 1));
    }
}

impl crate::assembly::Assemble for PressureSystem {
    fn add_diagonal(&mut self, cell: usize, v: f64) {
        PressureSystem::add_diagonal(self, cell, v);
    }
    fn add_conductance(&mut self, f: usize, a: usize, b: usize, t: f64) {
        PressureSystem::add_conductance(self, f, a, b, t);
    }
}

impl crate::fluxes::Factorized for Factor {
    fn solve(&self, x: &mut [f64]) {
        Factor::solve(self, x);
    }
}
