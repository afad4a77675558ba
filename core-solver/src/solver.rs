//! The core's static solver over a built model: loads in, displacements out.

use crate::linear::{LinearError, LinearSystem};
use crate::loads::{add_traction, SurfacePoint};
use crate::model::Model;

/// A model with its factorized stiffness.
#[derive(Debug, Clone)]
pub struct CoreSolver {
    pub model: Model,
    system: LinearSystem,
}

impl CoreSolver {
    /// Assembles and factorizes (once).
    pub fn new(model: Model) -> Result<Self, LinearError> {
        let system = LinearSystem::new(&model.mesh, &model.material, model.dofs.clone())?;
        Ok(CoreSolver { model, system })
    }

    pub fn dim(&self) -> usize {
        self.model.mesh.dim()
    }

    /// Displacements (full, node-major, m) under nodal forces (full, N).
    pub fn solve(&self, forces: &[f64]) -> Vec<f64> {
        self.system.solve(forces)
    }

    /// Full force vector from forces on the interface vertices (`dim` per vertex, N).
    pub fn interface_forces_to_full(&self, interface_forces: &[f64]) -> Vec<f64> {
        let dim = self.dim();
        let mut full = vec![0.0; dim * self.model.mesh.node_count()];
        for (i, &node) in self.model.interface.nodes.iter().enumerate() {
            full[dim * node..dim * node + dim].copy_from_slice(&interface_forces[dim * i..dim * i + dim]);
        }
        full
    }

    /// Interface vertex displacements (`dim` per vertex) out of a full displacement vector.
    pub fn interface_values(&self, full: &[f64]) -> Vec<f64> {
        let dim = self.dim();
        self.model.interface.nodes.iter().flat_map(|&n| full[dim * n..dim * n + dim].iter().copied()).collect()
    }

    /// Consistent nodal forces (full vector) of a pressure `p(x)` (Pa, positive pushes into the
    /// core) on the interface surface.
    pub fn pressure_forces(&self, p: impl Fn([f64; 3]) -> f64) -> Vec<f64> {
        let mesh = &self.model.mesh;
        let mut forces = vec![0.0; self.dim() * mesh.node_count()];
        add_traction(
            mesh,
            &self.model.interface.faces,
            |pt: SurfacePoint| {
                let v = p(pt.x);
                [-v * pt.normal[0], -v * pt.normal[1], -v * pt.normal[2]]
            },
            &mut forces,
        );
        forces
    }
}
