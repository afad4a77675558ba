//! The linear elastic system: assembled and factorized once; each load is a new right-hand side.

use crate::assembly::UpperPattern;
use crate::dofs::DofMap;
use crate::element::{element_dofs, linear_stiffness};
use crate::material::LinearElastic;
use crate::mesh::{Mesh, MeshError};
use crate::sparse_solver::{SolverError, SparseCholesky};

/// Why the linear system could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinearError {
    #[error(transparent)]
    Mesh(#[from] MeshError),
    #[error(transparent)]
    Solver(#[from] SolverError),
}

/// K_ff factorized, plus the load -K_fp u_p of the prescribed displacements.
#[derive(Debug, Clone)]
pub struct LinearSystem {
    dofs: DofMap,
    factor: SparseCholesky,
    rhs_prescribed: Vec<f64>,
}

impl LinearSystem {
    pub fn new(mesh: &Mesh, material: &LinearElastic, dofs: DofMap) -> Result<Self, LinearError> {
        let started = std::time::Instant::now();
        let pattern = UpperPattern::new(mesh, &dofs);
        let mut values = vec![0.0; pattern.row_idx.len()];
        let mut rhs_prescribed = vec![0.0; dofs.free_count()];
        let up = dofs.prescribed_vector();
        for e in 0..mesh.element_count() {
            let ke = linear_stiffness(mesh, e, material)?;
            pattern.scatter(&dofs, &element_dofs(mesh, e), &ke, &mut values, Some((&up, &mut rhs_prescribed)));
        }
        let assembled = started.elapsed().as_secs_f64();
        let nnz = pattern.row_idx.len();
        let factor = SparseCholesky::factorize(&pattern, values)?;
        tracing::info!(
            dofs = dofs.free_count(),
            nnz_upper = nnz,
            assembly_s = assembled,
            factorization_s = started.elapsed().as_secs_f64() - assembled,
            "linear system factorized"
        );
        Ok(LinearSystem { dofs, factor, rhs_prescribed })
    }

    pub fn dofs(&self) -> &DofMap {
        &self.dofs
    }

    /// Solutions for many right-hand sides at once (free dofs only, one column each); a blocked
    /// substitution is much faster than one column at a time.
    pub fn solve_free_columns(&self, rhs: &mut [f64], columns: usize) {
        self.factor.solve_columns_in_place(rhs, columns);
    }

    /// Displacements (full vector, node-major) under the nodal forces `forces` (full vector, N).
    /// Forces on prescribed dofs are taken by the supports.
    pub fn solve(&self, forces: &[f64]) -> Vec<f64> {
        let mut rhs = self.dofs.restrict(forces);
        for (r, p) in rhs.iter_mut().zip(&self.rhs_prescribed) {
            *r += p;
        }
        self.factor.solve_in_place(&mut rhs);
        self.dofs.expand(&rhs, 1.0)
    }
}
