//! Newton's method for one implicit-Euler step of the tube flow, with the stopping rule of
//! preCICE's tutorial fluid: at least one update, then stop when |R| / sqrt(|p|^2 + |u|^2) < tol.

use super::equations::{jacobian, residual, StepData};
use super::linear::{LinearError, SparseSystem};

/// Stopping rule of the Newton loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonSettings {
    /// Relative residual |R| / |x| below which the step is converged.
    pub tolerance: f64,
    /// Newton updates allowed before the step fails.
    pub max_iterations: usize,
}

/// How a converged step went.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonOutcome {
    /// Newton updates done.
    pub iterations: usize,
    /// Final |R| / |x|.
    pub relative_residual: f64,
}

/// Why a step failed.
#[derive(Debug, thiserror::Error)]
pub enum StepError {
    #[error("Newton did not converge in {iterations} iterations (relative residual {relative_residual:e})")]
    NotConverged { iterations: usize, relative_residual: f64 },
    #[error("Newton produced a non-finite value in iteration {iteration}")]
    NonFinite { iteration: usize },
    #[error(transparent)]
    Linear(#[from] LinearError),
}

/// Newton solver with its sparse Jacobian and work vectors, reused across steps.
pub struct TubeNewton {
    system: SparseSystem,
    residual: Vec<f64>,
    delta: Vec<f64>,
}

impl TubeNewton {
    /// Sets up the Jacobian pattern for `cells` cells (at least 3).
    pub fn new(cells: usize) -> Result<Self, LinearError> {
        let nodes = cells + 1;
        let ones = vec![1.0; nodes];
        let zeros = vec![0.0; nodes];
        let probe = StepData { u0: &ones, p0: &zeros, a0: &ones, a: &ones, dx: 1.0, dt: 1.0, u_inlet: 1.0, c2: 1.0 };
        let x = vec![1.0; 2 * nodes];
        let mut entries = Vec::new();
        jacobian(&probe, &x, &mut |r, c, _| entries.push((r, c)));
        Ok(Self {
            system: SparseSystem::new(2 * nodes, &entries)?,
            residual: vec![0.0; 2 * nodes],
            delta: vec![0.0; 2 * nodes],
        })
    }

    /// Solves R(x) = 0 for the step `d`, starting from and overwriting `x`.
    pub fn solve(&mut self, d: &StepData, x: &mut [f64], settings: NewtonSettings) -> Result<NewtonOutcome, StepError> {
        let mut updates = 0;
        loop {
            residual(d, x, &mut self.residual);
            let relative_residual = norm(&self.residual) / norm(x).max(f64::MIN_POSITIVE);
            if !relative_residual.is_finite() {
                return Err(StepError::NonFinite { iteration: updates });
            }
            if updates > 0 && relative_residual < settings.tolerance {
                return Ok(NewtonOutcome { iterations: updates, relative_residual });
            }
            if updates >= settings.max_iterations {
                return Err(StepError::NotConverged { iterations: updates, relative_residual });
            }
            self.system.clear();
            let system = &mut self.system;
            jacobian(d, x, &mut |_, _, v| system.push(v));
            for (dl, r) in self.delta.iter_mut().zip(&self.residual) {
                *dl = -r;
            }
            self.system.solve_in_place(&mut self.delta)?;
            for (xi, dl) in x.iter_mut().zip(&self.delta) {
                *xi += dl;
            }
            updates += 1;
        }
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}
