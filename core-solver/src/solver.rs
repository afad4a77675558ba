//! The core's static solver over a built model: loads in, displacements out.

use crate::config::InterfaceLoad;
use crate::linear::{LinearError, LinearSystem};
use crate::loads::{add_traction, SurfacePoint, VertexPressureLoad};
use crate::mesh::MeshError;
use crate::model::{Law, Model};
use crate::newton::{NewtonError, NewtonReport, NonlinearSystem};

/// Interface displacement as an affine function of the load the core reads, for a linear
/// model: u_I = C q + u_I0, with q the interface forces (`dim` per vertex) or, with
/// `interface_load = "pressure"`, the pressure per vertex. For a pressure, C's columns are the
/// responses to the consistent loads of a unit pressure at one vertex, so a coupling iteration
/// needs no load assembly and the product has one column per vertex instead of one per dof.
/// u_I0 comes from the prescribed displacements. A coupling iteration is one dense
/// matrix-vector product (faer's, vectorised).
#[derive(Debug, Clone)]
pub struct InterfaceCompliance {
    matrix: faer::Mat<f64>,
    offset: Vec<f64>,
}

impl InterfaceCompliance {
    /// Interface displacements (`dim` per vertex) under the load `load` (as the core reads it).
    pub fn apply(&self, load: &[f64]) -> Vec<f64> {
        let mut u = Vec::with_capacity(self.offset.len());
        self.apply_into(load, &mut u);
        u
    }

    /// As [`InterfaceCompliance::apply`], into `u` (resized; no allocation once it has the
    /// capacity).
    pub fn apply_into(&self, load: &[f64], u: &mut Vec<f64>) {
        u.clone_from(&self.offset);
        faer::linalg::matmul::matmul(
            faer::ColMut::from_slice_mut(u).as_mat_mut(),
            faer::Accum::Add,
            self.matrix.as_ref(),
            faer::ColRef::from_slice(load).as_mat(),
            1.0,
            faer::Par::Seq,
        );
    }
}

/// Linear: factorized once. Neo-Hookean: Newton from the last solution.
#[derive(Debug, Clone)]
enum Backend {
    Linear(LinearSystem),
    Nonlinear(NonlinearSystem),
}

/// A model with its solver.
#[derive(Debug, Clone)]
pub struct CoreSolver {
    pub model: Model,
    backend: Backend,
    /// Last solution and its forces: the Newton start of the next solve.
    last: Vec<f64>,
    last_forces: Vec<f64>,
    last_report: Option<NewtonReport>,
}

impl CoreSolver {
    /// Linear: assembles and factorizes (once). Neo-Hookean: prepares the sparsity pattern.
    pub fn new(model: Model) -> Result<Self, LinearError> {
        let backend = match model.law {
            Law::Linear => Backend::Linear(LinearSystem::new(&model.mesh, &model.material, model.dofs.clone())?),
            Law::NeoHookean(law, settings) => {
                model.mesh.validate()?;
                Backend::Nonlinear(NonlinearSystem::new(&model.mesh, law, model.dofs.clone(), settings).map_err(
                    |i| MeshError::NegativeVolume {
                        element: model.mesh.element_id(i.element) as usize,
                        det: 0.0,
                        xi: [0.0; 3],
                    },
                )?)
            }
        };
        let last = vec![0.0; model.dofs.total()];
        Ok(CoreSolver { model, backend, last_forces: last.clone(), last, last_report: None })
    }

    pub fn dim(&self) -> usize {
        self.model.mesh.dim()
    }

    /// Displacements (full, node-major, m) under nodal forces (full, N; dead loads).
    /// The linear path never fails; Newton may.
    pub fn solve(&mut self, forces: &[f64]) -> Result<Vec<f64>, NewtonError> {
        let u = match &mut self.backend {
            Backend::Linear(system) => system.solve(forces),
            Backend::Nonlinear(system) => {
                let (u, report) = system.solve(&self.model.mesh, forces, &self.last, &self.last_forces)?;
                self.last_report = Some(report);
                u
            }
        };
        self.last.clone_from(&u);
        self.last_forces = forces.to_vec();
        Ok(u)
    }

    /// The dense interface compliance of a linear model for the load it reads (None for the
    /// neo-Hookean law, or when the interface has more than `max_dofs` dofs). Costs one blocked
    /// substitution with one column per load value: per interface dof for forces, per vertex
    /// for a pressure.
    pub fn interface_compliance(&self, max_dofs: usize) -> Option<InterfaceCompliance> {
        let Backend::Linear(system) = &self.backend else { return None };
        let dim = self.dim();
        let dofs = system.dofs();
        let interface_dofs: Vec<usize> =
            self.model.interface.nodes.iter().flat_map(|&n| (0..dim).map(move |c| dim * n + c)).collect();
        let ni = interface_dofs.len();
        if ni > max_dofs {
            return None;
        }
        let columns = self.unit_load_columns(&interface_dofs);
        let nf = dofs.free_count();
        let mut rhs = vec![0.0; nf * columns.len()];
        for (col, entries) in columns.iter().enumerate() {
            for &(d, value) in entries {
                if let Some(f) = dofs.free(d) {
                    rhs[col * nf + f] = value;
                }
            }
        }
        system.solve_free_columns(&mut rhs, columns.len());
        let matrix = faer::Mat::from_fn(ni, columns.len(), |row, col| match dofs.free(interface_dofs[row]) {
            Some(f) => rhs[col * nf + f],
            None => 0.0,
        });
        let offset = self.interface_values(&system.solve(&vec![0.0; dofs.total()]));
        Some(InterfaceCompliance { matrix, offset })
    }

    /// The nodal forces (dof, value) of each unit load the core can read: a unit force per
    /// interface dof, or the consistent forces of a unit pressure at one interface vertex.
    fn unit_load_columns(&self, interface_dofs: &[usize]) -> Vec<Vec<(usize, f64)>> {
        match self.model.interface.load {
            InterfaceLoad::Force => interface_dofs.iter().map(|&d| vec![(d, 1.0)]).collect(),
            InterfaceLoad::Pressure => {
                let load = self.vertex_pressure_load();
                let vertices = self.model.interface.nodes.len();
                let mut unit = vec![0.0; vertices];
                let mut forces = Vec::new();
                (0..vertices)
                    .map(|v| {
                        unit[v] = 1.0;
                        load.forces_into(&unit, &mut forces);
                        unit[v] = 0.0;
                        forces.iter().zip(interface_dofs).filter(|(f, _)| **f != 0.0).map(|(&f, &d)| (d, f)).collect()
                    })
                    .collect()
            }
        }
    }

    /// Newton's record of the last solve (None on the linear path).
    pub fn last_report(&self) -> Option<&NewtonReport> {
        self.last_report.as_ref()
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

    /// Consistent nodal forces (full vector) of a pressure given per interface vertex (Pa,
    /// positive pushes into the core; `pressure[i]` at mesh node `interface.nodes[i]`), on the
    /// undeformed geometry. The pressure is interpolated over each face with the face's own
    /// quadratic shape functions, so a uniform, linear or quadratic pressure gives the exact
    /// consistent forces at corner and mid-side nodes alike.
    pub fn vertex_pressure_forces(&self, pressure: &[f64]) -> Vec<f64> {
        let mesh = &self.model.mesh;
        let interface = &self.model.interface;
        let vertex = |node: usize| interface.nodes.binary_search(&node).ok();
        // Face node -> interface vertex, resolved once.
        let face_vertices: Vec<Vec<Option<usize>>> =
            interface.faces.iter().map(|f| f.nodes.iter().map(|&n| vertex(n)).collect()).collect();
        let mut forces = vec![0.0; self.dim() * mesh.node_count()];
        add_traction(
            mesh,
            &interface.faces,
            |pt: SurfacePoint| {
                let v: f64 = face_vertices[pt.face]
                    .iter()
                    .zip(pt.shape)
                    .map(|(i, n)| i.and_then(|i| pressure.get(i)).map_or(0.0, |p| n * p))
                    .sum();
                [-v * pt.normal[0], -v * pt.normal[1], -v * pt.normal[2]]
            },
            &mut forces,
        );
        forces
    }

    /// The interface forces of a pressure per vertex as [`CoreSolver::vertex_pressure_forces`]
    /// gives them on the interface vertices, with the faces' geometry evaluated once.
    pub fn vertex_pressure_load(&self) -> VertexPressureLoad {
        let interface = &self.model.interface;
        let vertex = |node: usize| interface.nodes.binary_search(&node).ok();
        VertexPressureLoad::new(&self.model.mesh, &interface.faces, interface.nodes.len(), vertex)
    }

    /// Consistent nodal forces (full vector) of a pressure `p(x)` (Pa, positive pushes into the
    /// core) on the interface surface, on the undeformed geometry (a dead load).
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
