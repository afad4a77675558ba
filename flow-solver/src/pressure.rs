//! The pressure system on a fixed sparsity pattern: one unknown per cell, a coupling per
//! interior face. Cells with a known pressure get an identity row and no couplings (their
//! values move to the right-hand side), so the matrix stays symmetric positive definite and the
//! symbolic Cholesky analysis is done once per mesh.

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
    pub values: Vec<f64>,
}

impl PressureSystem {
    pub fn new(topo: &Topology) -> Result<PressureSystem, String> {
        faer::set_global_parallelism(faer::Par::Seq);
        let n = topo.cell_count();
        // rows[col] = (row, slot): slot None = diagonal, Some(face) = coupling.
        let mut rows: Vec<Vec<(usize, Option<usize>)>> = (0..n).map(|c| vec![(c, None)]).collect();
        for (f, face) in topo.faces.iter().enumerate() {
            if let Neighbour::Cell(nb) = face.neighbour {
                let (r, c) = (face.owner.min(nb), face.owner.max(nb));
                rows[c].push((r, Some(f)));
            }
        }
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::new();
        let mut diagonal = vec![0; n];
        let mut coupling = vec![None; topo.faces.len()];
        col_ptr.push(0);
        for (c, mut col) in rows.into_iter().enumerate() {
            col.sort_by_key(|e| e.0);
            for (r, slot) in col {
                match slot {
                    None => diagonal[c] = row_idx.len(),
                    Some(f) => coupling[f] = Some(row_idx.len()),
                }
                row_idx.push(r);
            }
            col_ptr.push(row_idx.len());
        }
        let nnz = row_idx.len();
        let structure = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        let symbolic = SymbolicLlt::try_new(structure.as_ref(), FaerSide::Upper).map_err(|e| format!("{e:?}"))?;
        Ok(PressureSystem { structure, symbolic, diagonal, coupling, values: vec![0.0; nnz] })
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

    /// Factorizes and solves in place (`rhs` becomes the solution); the factor is returned for
    /// further right-hand sides.
    pub fn solve(&self, rhs: &mut [f64]) -> Result<Factor, String> {
        let matrix = SparseColMatRef::new(self.structure.as_ref(), &self.values);
        let llt = Llt::try_new_with_symbolic(self.symbolic.clone(), matrix, FaerSide::Upper).map_err(|e| format!("{e:?}"))?;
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
