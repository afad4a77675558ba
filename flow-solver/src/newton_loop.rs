//! The iteration of a substep's coupled Newton method: evaluate at the iterate, test the last
//! step's changes against the tolerance (`SplitMonitor::newton_converged`), else take a step;
//! an iterate the residual cannot be evaluated at (an inverted cell) makes the last step
//! shorter. The solvers (the plane-strain solid: `plane_strain/monolithic.rs`) implement one
//! evaluation and one step.

use crate::error::FlowError;
use crate::fixed_stress::SplitMonitor;

/// What an evaluation found.
pub(crate) enum Evaluation {
    /// The residual is evaluated; the last step changed pressures by up to `dp` (Pa) and nodes
    /// by up to `dx` (m), at stress level `scale` (Pa).
    Ready { dp: f64, dx: f64, scale: f64 },
    /// The iterate is not admissible (the error if the step cannot be shortened further).
    Inadmissible(FlowError),
}

/// One substep's Newton problem.
pub(crate) trait NewtonProblem {
    fn evaluate(&mut self, first: bool) -> Result<Evaluation, FlowError>;
    /// The Newton step from the last evaluation.
    fn step(&mut self) -> Result<(), FlowError>;
    /// Halves the last step; false if it is already too short (or there is none).
    fn shorten(&mut self) -> bool;
}

/// Iterates `problem` until the monitor accepts a step, in at most `max_iterations` steps and
/// shortenings; `time`: the substep's end, for the failure.
pub(crate) fn iterate(
    problem: &mut impl NewtonProblem,
    monitor: &mut SplitMonitor,
    max_iterations: usize,
    time: f64,
) -> Result<(), FlowError> {
    let mut stepped = false;
    for iteration in 0..=max_iterations {
        match problem.evaluate(iteration == 0)? {
            Evaluation::Inadmissible(error) => {
                if !problem.shorten() {
                    return Err(error);
                }
                continue;
            }
            Evaluation::Ready { dp, dx, scale } => {
                if stepped && monitor.newton_converged(dp, dx, scale) {
                    return Ok(());
                }
            }
        }
        if iteration == max_iterations {
            break;
        }
        problem.step()?;
        stepped = true;
    }
    Err(monitor.failure(time))
}
