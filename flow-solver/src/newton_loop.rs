//! The one Newton iteration of a substep, for both fabrics (the columns: `newton.rs`; the
//! plane-strain solid: `plane_strain/monolithic.rs`). The loop owns the iterations, the
//! stopping test and the stop reason; a solver implements one evaluation and one step:
//! evaluate at the iterate, test the last step's changes against the tolerance, else take a
//! step; an iterate the residual cannot be evaluated at (an inverted cell) makes the last step
//! shorter.

use crate::error::FlowError;
use crate::setup::Setup;

/// Relative change of pressure and nodes accepted as converged when the iteration no longer
/// contracts (round-off).
const ROUND_OFF_LEVEL: f64 = 1e-6;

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
    /// Where the steps' largest pressure changes relative to the stress level go, when the
    /// solver records them (the convergence-rate tests and studies).
    fn log(&mut self) -> Option<&mut Vec<f64>> {
        None
    }
}

/// Why the iteration accepted its iterate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Converged {
    /// The last step's changes are within `numerics.solid_tolerance`.
    Tolerance,
    /// The changes stopped contracting below the round-off level of the node coordinates.
    RoundOff,
    /// The error left after the last step, estimated from its contraction, is within the
    /// tolerance.
    ErrorEstimate,
}

/// How the iteration ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Outcome {
    pub reason: Converged,
    /// Newton steps taken (shortenings not counted).
    pub steps: usize,
}

/// Convergence of the pressure-fabric iteration of one substep.
struct Monitor {
    /// What iterates, for the failure's reason.
    name: &'static str,
    tolerance: f64,
    height: f64,
    max_iterations: usize,
    /// Relative changes of pressure and nodes in the last iteration.
    last: (f64, f64),
}

impl Monitor {
    fn new(setup: &Setup, name: &'static str) -> Monitor {
        let n = &setup.numerics;
        Monitor {
            name,
            tolerance: n.solid_tolerance,
            height: setup.height,
            max_iterations: n.max_solid_iterations,
            last: (f64::NAN, f64::NAN),
        }
    }

    /// Has the iteration converged, with largest changes `dp` (Pa) and `dx` (m) of pressure
    /// and nodes over the last step, at stress level `scale` (Pa)? Besides the tolerance,
    /// the error left after the last step, estimated from its contraction theta = (this
    /// change) / (previous change) as theta times the change, may be within the tolerance
    /// (an upper bound once the iteration contracts superlinearly: saves the step that would
    /// only confirm it).
    fn converged(&mut self, dp: f64, dx: f64, scale: f64) -> Option<Converged> {
        let (previous_dp, previous_dx) = self.last;
        if dp <= self.tolerance * scale && dx <= self.tolerance * self.height {
            return Some(Converged::Tolerance);
        }
        // Undrained (small steps, low permeability) the pressure is set by volume changes
        // near the round-off of the node coordinates, which bounds what the iteration can
        // reach: once it stops contracting below ROUND_OFF_LEVEL, it has converged.
        let stalled = dp / scale >= 0.5 * self.last.0 && dx <= ROUND_OFF_LEVEL * self.height;
        if stalled && dp <= ROUND_OFF_LEVEL * scale {
            return Some(Converged::RoundOff);
        }
        self.last = (dp / scale, dx / self.height);
        // (NaN before a previous change exists: not converged.)
        let ratio = |now: f64, before: f64| if now == 0.0 { 0.0 } else { now / before };
        let (theta_p, theta_x) = (ratio(dp / scale, previous_dp), ratio(dx / self.height, previous_dx));
        (theta_p < 0.1
            && theta_x < 0.1
            && theta_p * dp <= self.tolerance * scale
            && theta_x * dx <= self.tolerance * self.height)
            .then_some(Converged::ErrorEstimate)
    }

    fn failure(&self, time: f64) -> FlowError {
        FlowError::Solve {
            time,
            reason: format!(
                "{} did not converge in numerics.max_solid_iterations = {} \
                 (last relative changes: pressure {:e}, nodes {:e}; numerics.solid_tolerance = {:e})",
                self.name, self.max_iterations, self.last.0, self.last.1, self.tolerance
            ),
        }
    }
}

/// Iterates `problem` until a step is accepted, in at most `numerics.max_solid_iterations`
/// steps and shortenings; `name`: what iterates and `time`: the substep's end, for the failure.
pub(crate) fn iterate(
    problem: &mut impl NewtonProblem,
    setup: &Setup,
    name: &'static str,
    time: f64,
) -> Result<Outcome, FlowError> {
    let mut monitor = Monitor::new(setup, name);
    let max_iterations = setup.numerics.max_solid_iterations;
    let mut steps = 0;
    for iteration in 0..=max_iterations {
        match problem.evaluate(iteration == 0)? {
            Evaluation::Inadmissible(error) => {
                if !problem.shorten() {
                    return Err(error);
                }
                continue;
            }
            Evaluation::Ready { dp, dx, scale } => {
                if steps > 0 {
                    if let Some(log) = problem.log() {
                        log.push(dp / scale);
                    }
                    if let Some(reason) = monitor.converged(dp, dx, scale) {
                        return Ok(Outcome { reason, steps });
                    }
                }
            }
        }
        if iteration == max_iterations {
            break;
        }
        problem.step()?;
        steps += 1;
    }
    Err(monitor.failure(time))
}
