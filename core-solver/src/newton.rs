//! Static equilibrium of the neo-Hookean core: Newton's method on the total-Lagrangian residual
//! with a backtracking line search; each Newton step re-factorizes the tangent on the fixed
//! sparsity pattern (the symbolic analysis is done once).

use crate::assembly::UpperPattern;
use crate::dofs::DofMap;
use crate::element::element_dofs;
use crate::hyperelastic::{element_response, Inverted, NeoHookean, ReferenceGeometry};
use crate::mesh::Mesh;
use crate::sparse_solver::{SolverError, SparseCholesky};

/// Newton settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonSettings {
    /// Converged when |R| <= tolerance x (|f_ext| + |f_int|) over the free dofs.
    pub tolerance: f64,
    pub max_iterations: usize,
    /// The load is applied in this many equal increments (standalone runs of large loads).
    pub load_steps: usize,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        NewtonSettings { tolerance: 1e-10, max_iterations: 30, load_steps: 1 }
    }
}

/// Why equilibrium was not found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NewtonError {
    #[error("Newton did not converge in {iterations} iterations (load step {step}/{steps}, residual {residual:.3e} of {reference:.3e}); try more load_steps")]
    NotConverged { step: usize, steps: usize, iterations: usize, residual: f64, reference: f64 },
    #[error("element {} inverts (J <= 0) at the start of load step {step}: the load is too large for this mesh", .element + 1)]
    Inverted { element: usize, step: usize },
    #[error("line search found no decrease (load step {step}, iteration {iteration}, residual {residual:.3e})")]
    LineSearch { step: usize, iteration: usize, residual: f64 },
    #[error(transparent)]
    Solver(#[from] SolverError),
}

/// What Newton did: residual norms per iteration of the last load increment; `step_cuts`
/// counts line-search halvings and halved load increments.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NewtonReport {
    pub iterations: usize,
    pub residuals: Vec<f64>,
    pub reference: f64,
    pub step_cuts: usize,
}

/// The nonlinear system over a mesh and its dofs.
#[derive(Debug, Clone)]
pub struct NonlinearSystem {
    dofs: DofMap,
    law: NeoHookean,
    geometry: ReferenceGeometry,
    pattern: UpperPattern,
    factor: Option<SparseCholesky>,
    pub settings: NewtonSettings,
}

struct Evaluation {
    /// f_int - f_ext on the free dofs.
    residual: Vec<f64>,
    /// |f_ext| + |f_int| on the free dofs: the scale the residual is measured against.
    scale: f64,
    values: Option<Vec<f64>>,
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

impl NonlinearSystem {
    /// Fails on an element with a singular reference Jacobian (`Mesh::validate` reports those).
    pub fn new(mesh: &Mesh, law: NeoHookean, dofs: DofMap, settings: NewtonSettings) -> Result<Self, Inverted> {
        let pattern = UpperPattern::new(mesh, &dofs);
        let geometry = ReferenceGeometry::new(mesh)?;
        Ok(NonlinearSystem { dofs, law, geometry, pattern, factor: None, settings })
    }

    pub fn dofs(&self) -> &DofMap {
        &self.dofs
    }

    fn evaluate(&self, mesh: &Mesh, u: &[f64], forces: &[f64], with_tangent: bool) -> Result<Evaluation, Inverted> {
        let mut fint = vec![0.0; self.dofs.total()];
        let mut values = with_tangent.then(|| vec![0.0; self.pattern.row_idx.len()]);
        for e in 0..mesh.element_count() {
            let dofs = element_dofs(mesh, e);
            let ue: Vec<f64> = dofs.iter().map(|&d| u[d]).collect();
            let (fe, ke) = element_response(mesh, &self.geometry, e, &self.law, &ue, with_tangent)?;
            for (a, &d) in dofs.iter().enumerate() {
                fint[d] += fe[a];
            }
            if let (Some(values), Some(ke)) = (values.as_mut(), ke) {
                self.pattern.scatter(&self.dofs, &dofs, &ke, values, None);
            }
        }
        let fi = self.dofs.restrict(&fint);
        let fe = self.dofs.restrict(forces);
        let residual: Vec<f64> = fi.iter().zip(&fe).map(|(a, b)| a - b).collect();
        Ok(Evaluation { residual, scale: norm(&fi) + norm(&fe), values })
    }

    fn factorize(&mut self, values: Vec<f64>) -> Result<(), SolverError> {
        match self.factor.as_mut() {
            Some(f) => f.refactorize(values),
            None => {
                self.factor = Some(SparseCholesky::factorize(&self.pattern, values)?);
                Ok(())
            }
        }
    }

    /// Equilibrium displacement (full vector) under nodal `forces` (full, N, dead loads) and the
    /// prescribed displacements, continuing from the equilibrium `start` under `start_forces`
    /// (zeros for the unloaded body). Load and prescribed values go from the start state to the
    /// target in `load_steps` increments; an increment that fails is halved (up to 8 times)
    /// before the error is reported.
    pub fn solve(
        &mut self,
        mesh: &Mesh,
        forces: &[f64],
        start: &[f64],
        start_forces: &[f64],
    ) -> Result<(Vec<f64>, NewtonReport), NewtonError> {
        let steps = self.settings.load_steps.max(1);
        let target_u = self.dofs.prescribed_vector();
        let mut u = start.to_vec();
        let mut report = NewtonReport::default();
        let (mut lambda, mut increment) = (0.0_f64, 1.0 / steps as f64);
        let mut cuts = 0;
        let mut step = 0;
        while lambda < 1.0 {
            let next = (lambda + increment).min(1.0);
            step += 1;
            let f: Vec<f64> = start_forces.iter().zip(forces).map(|(a, b)| a + next * (b - a)).collect();
            let mut trial = u.clone();
            for (d, ud) in trial.iter_mut().enumerate() {
                if self.dofs.prescribed(d).is_some() {
                    *ud = start[d] + next * (target_u[d] - start[d]);
                }
            }
            match self.newton(mesh, &f, &mut trial, step, steps) {
                Ok(r) => {
                    report = r;
                    report.step_cuts += cuts;
                    u = trial;
                    lambda = next;
                }
                Err(e) if cuts < 8 && !matches!(e, NewtonError::Solver(SolverError::Factorization(_))) => {
                    tracing::debug!("load increment {increment:.3e} failed ({e}); halving");
                    increment *= 0.5;
                    cuts += 1;
                }
                Err(e) => return Err(e),
            }
        }
        Ok((u, report))
    }

    fn newton(
        &mut self,
        mesh: &Mesh,
        f: &[f64],
        u: &mut [f64],
        step: usize,
        steps: usize,
    ) -> Result<NewtonReport, NewtonError> {
        let mut report = NewtonReport::default();
        let mut eval =
            self.evaluate(mesh, u, f, true).map_err(|i| NewtonError::Inverted { element: i.element, step })?;
        for iteration in 0..=self.settings.max_iterations {
            let r = norm(&eval.residual);
            report.residuals.push(r);
            report.reference = eval.scale;
            if r <= self.settings.tolerance * eval.scale || r == 0.0 {
                report.iterations = iteration;
                return Ok(report);
            }
            if iteration == self.settings.max_iterations {
                break;
            }
            let values = eval.values.take().unwrap_or_default();
            self.factorize(values)?;
            let mut du: Vec<f64> = eval.residual.iter().map(|v| -v).collect();
            if let Some(factor) = self.factor.as_ref() {
                factor.solve_in_place(&mut du);
            }
            let step_full = self.dofs.expand(&du, 0.0);
            // Backtracking on |R|^2 (Armijo constant 1e-4), halving up to 10 times; a step that
            // inverts an element counts as no decrease.
            let mut alpha = 1.0;
            let mut accepted = None;
            for _ in 0..=10 {
                let trial: Vec<f64> = u.iter().zip(&step_full).map(|(a, b)| a + alpha * b).collect();
                if let Ok(next) = self.evaluate(mesh, &trial, f, true) {
                    let rn = norm(&next.residual);
                    if rn * rn <= (1.0 - 2e-4 * alpha) * r * r || rn <= self.settings.tolerance * next.scale {
                        accepted = Some((trial, next));
                        break;
                    }
                }
                alpha *= 0.5;
                report.step_cuts += 1;
            }
            let Some((trial, next)) = accepted else {
                return Err(NewtonError::LineSearch { step, iteration, residual: r });
            };
            u.copy_from_slice(&trial);
            eval = next;
        }
        Err(NewtonError::NotConverged {
            step,
            steps,
            iterations: self.settings.max_iterations,
            residual: report.residuals.last().copied().unwrap_or(f64::NAN),
            reference: report.reference,
        })
    }
}
