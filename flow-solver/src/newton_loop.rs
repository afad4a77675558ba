//! The one Newton iteration of a substep, for both fabrics (the columns: `newton.rs`; the
//! plane-strain solid: `plane_strain/monolithic.rs`). The loop owns the iterations, the
//! stopping test and the stop reason; a solver implements one evaluation and one step:
//! evaluate at the iterate, test the last step's changes against the tolerance, else take a
//! step; an iterate the residual cannot be evaluated at (an inverted cell) makes the last step
//! shorter.
//!
//! A substep may stop after its first step when the Newton constant that earlier substeps
//! measured predicts the error left within the tolerance ([`NewtonConstant`]): the step that
//! would only confirm it (a Jacobian, a factorization and a column solve) is saved.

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
    /// The Newton constant measured over earlier substeps, for solvers that keep one (a
    /// substep may then stop after one step, [`NewtonConstant`]).
    fn constant(&mut self) -> Option<&mut NewtonConstant> {
        None
    }
}

/// The Newton constant omega of ||step_{k+1}|| <= omega / 2 ||step_k||^2 (Deuflhard, Newton
/// Methods for Nonlinear Problems, 2004, 2.1: the affine covariant Lipschitz constant, in the
/// relative pressure changes), measured from the first two steps of the substeps that take
/// two, and kept from substep to substep.
///
/// After a substep's first step of relative size r1 the error left is about the next step,
/// omega / 2 r1^2. Where that is within SAFETY of the tolerance the substep stops: the
/// measurement is an upper bound (decaying by DECAY per measurement, so that one stiff
/// substep is remembered for a while), and every REFRESH-th substep in a row that could stop
/// takes the confirming step anyway, so omega is measured again as the problem changes.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NewtonConstant {
    omega: Option<f64>,
    /// Substeps stopped on the prediction since the last measurement.
    predicted: usize,
}

impl NewtonConstant {
    /// The predicted error may use this share of the tolerance.
    const SAFETY: f64 = 0.1;
    const DECAY: f64 = 0.5;
    const REFRESH: usize = 8;
    /// Second steps below this relative size are round-off: they bound omega from above.
    const FLOOR: f64 = 1e-13;

    /// After a first step of relative size `r1` moving nodes by `dx1` (relative to the
    /// height): is the error predicted within `tolerance`?
    fn predicts_converged(&mut self, r1: f64, dx1: f64, tolerance: f64) -> bool {
        let Some(omega) = self.omega else { return false };
        if self.predicted >= Self::REFRESH {
            return false;
        }
        let next = 0.5 * omega * r1 * r1;
        // (the nodes move with the pressures: their next change in the same proportion)
        let stops = next <= Self::SAFETY * tolerance && dx1 * next / r1 <= Self::SAFETY * tolerance;
        self.predicted += usize::from(stops);
        stops
    }

    /// A substep's first two steps, `r1` and `r2` relative.
    fn measure(&mut self, r1: f64, r2: f64) {
        if r1 <= 0.0 || !r1.is_finite() || !r2.is_finite() {
            return;
        }
        let measured = 2.0 * r2.max(Self::FLOOR) / (r1 * r1);
        self.omega = Some(self.omega.map_or(measured, |old| measured.max(Self::DECAY * old)));
        self.predicted = 0;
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
    /// The error left after the first step, predicted by the Newton constant of earlier
    /// substeps ([`NewtonConstant`]), is within the tolerance.
    Predicted,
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
    let tolerance = setup.numerics.solid_tolerance;
    let mut steps = 0;
    // the relative sizes of the first two steps (for the Newton constant)
    let mut first_steps = [f64::NAN; 2];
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
                    if steps <= 2 {
                        first_steps[steps - 1] = dp / scale;
                    }
                    if steps == 2 {
                        if let Some(constant) = problem.constant() {
                            constant.measure(first_steps[0], first_steps[1]);
                        }
                    }
                    if let Some(reason) = monitor.converged(dp, dx, scale) {
                        return Ok(Outcome { reason, steps });
                    }
                    let dx = dx / setup.height;
                    if steps == 1 && problem.constant().is_some_and(|c| c.predicts_converged(dp / scale, dx, tolerance))
                    {
                        return Ok(Outcome { reason: Converged::Predicted, steps });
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

#[cfg(test)]
mod tests {
    use super::NewtonConstant;

    #[test]
    fn the_constant_predicts_the_next_step_of_a_quadratic_rate() {
        let mut c = NewtonConstant::default();
        // nothing measured yet: never stops early
        assert!(!c.predicts_converged(1e-9, 0.0, 1e-8));
        // steps 1e-3 then 1e-6: omega / 2 = 1
        c.measure(1e-3, 1e-6);
        // a first step of 3e-5 predicts 9e-10 next, within a tenth of 1e-8; 4e-5 predicts 1.6e-9
        assert!(c.predicts_converged(3e-5, 0.0, 1e-8));
        assert!(!c.predicts_converged(4e-5, 0.0, 1e-8));
        // the nodes too: their next change in the same proportion as the pressures'
        assert!(!c.predicts_converged(3e-5, 2.0, 1e-8));
    }

    #[test]
    fn the_constant_is_an_upper_bound_that_decays_and_is_measured_again() {
        let mut c = NewtonConstant::default();
        // a second step at round-off bounds omega by the floor: 2 1e-13 / 1e-12, omega / 2 = 0.1
        c.measure(1e-6, 0.0);
        assert!(c.predicts_converged(9e-5, 0.0, 1e-8) && !c.predicts_converged(1.1e-4, 0.0, 1e-8));
        // a stiffer substep raises it at once (omega / 2 = 100); a milder one halves it at most
        c.measure(1e-4, 1e-6);
        assert!(!c.predicts_converged(1e-5, 0.0, 1e-8));
        c.measure(1e-4, 1e-14);
        // decays by half only (omega / 2 = 50): 5e-6 predicts 1.25e-9, 4e-6 predicts 8e-10
        assert!(!c.predicts_converged(5e-6, 0.0, 1e-8));
        assert!(c.predicts_converged(4e-6, 0.0, 1e-8));
        // the 8th stop in a row takes the confirming step instead (and measures again)
        let mut c = NewtonConstant::default();
        c.measure(1e-3, 1e-6);
        let stops = (0..20).take_while(|_| c.predicts_converged(1e-6, 0.0, 1e-8)).count();
        assert_eq!(stops, NewtonConstant::REFRESH);
        c.measure(1e-3, 1e-6);
        assert!(c.predicts_converged(1e-6, 0.0, 1e-8));
    }
}
