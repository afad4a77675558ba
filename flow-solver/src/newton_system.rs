//! The Newton Jacobian of the pressure equations on a fixed sparsity pattern: the face
//! couplings and, for a poro-elastic fabric, the cells whose equations a node column's motion
//! touches against the cells beside it. The fabric's flux terms make it unsymmetric, so it is
//! solved by sparse LU (`sparse_lu.rs`: the symbolic analysis once per mesh, the numeric
//! factor and the work space reused from advance to advance). Only the rows coupled to
//! others are factorized (`CoupledLu`): the cells that are not full have identity rows, and
//! before the front has crossed the mould they are most of the matrix.

use crate::assembly::Assemble;
use crate::fluxes::Factorized;
use crate::mesh::{Neighbour, Topology};
use crate::sparse_lu::{CoupledLu, SparseLu};

pub struct NewtonSystem {
    /// The pattern and values (its own factor unused).
    lu: SparseLu,
    factor: CoupledLu,
    diagonal: Vec<usize>,
    /// Per interior face, the value slots (owner, neighbour) and (neighbour, owner).
    face: Vec<Option<(usize, usize)>>,
}

impl NewtonSystem {
    /// The pattern of the face couplings plus the (row, column) pairs `extra`.
    pub fn new(topo: &Topology, extra: &[(usize, usize)]) -> Result<NewtonSystem, String> {
        let faces = topo.faces.iter().filter_map(|face| match face.neighbour {
            Neighbour::Cell(b) => Some([(face.owner, b), (b, face.owner)]),
            Neighbour::Boundary(_) => None,
        });
        let lu = SparseLu::new(topo.cell_count(), faces.flatten().chain(extra.iter().copied()))?;
        let diagonal = (0..topo.cell_count()).map(|c| lu.slot(c, c).expect("the diagonal is in the pattern")).collect();
        let face = topo
            .faces
            .iter()
            .map(|face| match face.neighbour {
                Neighbour::Cell(b) => Some((lu.slot(face.owner, b)?, lu.slot(b, face.owner)?)),
                Neighbour::Boundary(_) => None,
            })
            .collect();
        let factor = CoupledLu::new(topo.cell_count());
        Ok(NewtonSystem { lu, factor, diagonal, face })
    }

    /// Stored entries of the pattern.
    pub fn entries(&self) -> usize {
        self.lu.entries()
    }

    /// The value slot of entry (row, col), if it is in the pattern.
    pub fn slot(&self, row: usize, col: usize) -> Option<usize> {
        self.lu.slot(row, col)
    }

    pub fn clear(&mut self) {
        self.lu.clear();
    }

    pub fn add(&mut self, slot: usize, v: f64) {
        self.lu.add(slot, v);
    }

    /// `out` = A `x`.
    pub fn multiply(&self, x: &[f64], out: &mut [f64]) {
        self.lu.multiply(x, out);
    }

    /// Factorizes the current values and solves in place (`rhs` becomes the solution).
    pub fn factorize_and_solve(&mut self, rhs: &mut [f64]) -> Result<(), String> {
        self.factor.factorize(&self.lu)?;
        self.factor.solve(rhs);
        Ok(())
    }

    /// Unknowns factorized together at the last factorization (the rest are identity rows).
    pub fn coupled_count(&self) -> usize {
        self.factor.coupled_count()
    }

    /// Stored entries of the L and U factors of the last factorization (its fill).
    pub fn factor_entries(&self) -> usize {
        self.factor.factor_entries()
    }

    /// Solves in place with the factor of the last `factorize_and_solve`, whatever the values
    /// are now (the steps of a Newton that keeps its factor).
    pub fn solve_with_factor(&mut self, rhs: &mut [f64]) {
        self.factor.solve(rhs);
    }
}

impl Assemble for NewtonSystem {
    fn add_diagonal(&mut self, cell: usize, v: f64) {
        self.lu.add(self.diagonal[cell], v);
    }

    fn add_conductance(&mut self, f: usize, a: usize, b: usize, t: f64) {
        self.add_diagonal(a, t);
        self.add_diagonal(b, t);
        if let Some((ab, ba)) = self.face[f] {
            self.lu.add(ab, -t);
            self.lu.add(ba, -t);
        }
    }
}

impl Factorized for NewtonSystem {
    /// With the factor of the last `factorize_and_solve` (a work space of its own: this is
    /// the rare path of the air's step limit).
    fn solve(&self, x: &mut [f64]) {
        self.factor.solve_alone(x);
    }
}
