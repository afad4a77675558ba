//! The Newton Jacobian of the pressure equations on a fixed sparsity pattern: the face
//! couplings and, for a poro-elastic fabric, the cells whose equations a node column's motion
//! touches against the cells beside it. The fabric's flux terms make it unsymmetric, so it is
//! solved by sparse LU; the symbolic analysis (ordering, elimination structure) is done once
//! per mesh, and the numeric factor and the work space are reused from advance to advance.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::lu::{factorize_symbolic_lu, LuRef, LuSymbolicParams, NumericLu, SymbolicLu};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par};

use crate::assembly::Assemble;
use crate::fluxes::Factorized;
use crate::mesh::{Neighbour, Topology};

pub struct NewtonSystem {
    structure: SymbolicSparseColMat<usize>,
    symbolic: SymbolicLu<usize>,
    numeric: NumericLu<usize, f64>,
    factor_work: MemBuffer,
    solve_work: MemBuffer,
    diagonal: Vec<usize>,
    /// Per interior face, the value slots (owner, neighbour) and (neighbour, owner).
    face: Vec<Option<(usize, usize)>>,
    values: Vec<f64>,
}

impl NewtonSystem {
    /// The pattern of the face couplings plus the (row, column) pairs `extra`.
    pub fn new(topo: &Topology, extra: &[(usize, usize)]) -> Result<NewtonSystem, String> {
        let n = topo.cell_count();
        let mut rows: Vec<Vec<usize>> = (0..n).map(|c| vec![c]).collect();
        for face in &topo.faces {
            if let Neighbour::Cell(b) = face.neighbour {
                rows[b].push(face.owner);
                rows[face.owner].push(b);
            }
        }
        for &(r, c) in extra {
            rows[c].push(r);
        }
        let mut col_ptr = vec![0];
        let mut row_idx = Vec::new();
        for mut col in rows {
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
        let mut system = NewtonSystem {
            structure,
            symbolic,
            numeric: NumericLu::new(),
            factor_work,
            solve_work,
            diagonal: Vec::new(),
            face: Vec::new(),
            values: vec![0.0; nnz],
        };
        system.diagonal = (0..n).map(|c| system.slot(c, c).expect("the diagonal is in the pattern")).collect();
        system.face = topo
            .faces
            .iter()
            .map(|face| match face.neighbour {
                Neighbour::Cell(b) => Some((system.slot(face.owner, b)?, system.slot(b, face.owner)?)),
                Neighbour::Boundary(_) => None,
            })
            .collect();
        Ok(system)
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

    pub fn add(&mut self, slot: usize, v: f64) {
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
}

impl Assemble for NewtonSystem {
    fn add_diagonal(&mut self, cell: usize, v: f64) {
        self.values[self.diagonal[cell]] += v;
    }

    fn add_conductance(&mut self, f: usize, a: usize, b: usize, t: f64) {
        self.add_diagonal(a, t);
        self.add_diagonal(b, t);
        if let Some((ab, ba)) = self.face[f] {
            self.values[ab] -= t;
            self.values[ba] -= t;
        }
    }
}

impl Factorized for NewtonSystem {
    /// With the factor of the last `factorize_and_solve` (a work space of its own: this is
    /// the rare path of the air's step limit).
    fn solve(&self, x: &mut [f64]) {
        let mut work = MemBuffer::new(self.symbolic.solve_in_place_scratch::<f64>(1, Par::Seq));
        let n = x.len();
        LuRef::new_unchecked(&self.symbolic, &self.numeric).solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(x, n, 1),
            Par::Seq,
            MemStack::new(&mut work),
        );
    }
}
