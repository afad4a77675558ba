//! The convergence monitor of the pressure-fabric iterations of a substep (the Newton methods
//! of the columns and of the plane-strain solid; the name recalls the fixed-stress split they
//! replaced).

use crate::error::FlowError;
use crate::setup::Setup;

/// Relative change of pressure and nodes accepted as converged when the fixed-stress iteration
/// no longer contracts (round-off).
const ROUND_OFF_LEVEL: f64 = 1e-6;

/// Convergence of the pressure-fabric iteration of one substep.
pub(crate) struct SplitMonitor {
    /// What iterates, for the failure's reason.
    name: &'static str,
    tolerance: f64,
    height: f64,
    max_iterations: usize,
    /// Relative changes of pressure and nodes in the last iteration.
    last: (f64, f64),
}

impl SplitMonitor {
    pub(crate) fn new(setup: &Setup, name: &'static str) -> SplitMonitor {
        let n = &setup.numerics;
        SplitMonitor {
            name,
            tolerance: n.solid_tolerance,
            height: setup.height,
            max_iterations: n.max_solid_iterations,
            last: (f64::NAN, f64::NAN),
        }
    }

    /// Has the iteration converged, with largest changes `dp` (Pa) and `dx` (m) of pressure
    /// and nodes over the last iteration, at stress level `scale` (Pa)?
    pub(crate) fn converged(&mut self, dp: f64, dx: f64, scale: f64) -> bool {
        if dp <= self.tolerance * scale && dx <= self.tolerance * self.height {
            return true;
        }
        // Undrained (small steps, low permeability) the pressure is set by volume changes
        // near the round-off of the node coordinates, which bounds what the iteration can
        // reach: once it stops contracting below ROUND_OFF_LEVEL, it has converged.
        let stalled = dp / scale >= 0.5 * self.last.0 && dx <= ROUND_OFF_LEVEL * self.height;
        if stalled && dp <= ROUND_OFF_LEVEL * scale {
            return true;
        }
        self.last = (dp / scale, dx / self.height);
        false
    }

    /// Newton's test: as `converged`, or the error left after the last step, estimated from
    /// its contraction theta = (this change) / (previous change) as theta times the change,
    /// is within the tolerance (an upper bound once the iteration contracts superlinearly:
    /// saves the step that would only confirm it).
    pub(crate) fn newton_converged(&mut self, dp: f64, dx: f64, scale: f64) -> bool {
        let (previous_dp, previous_dx) = self.last;
        if self.converged(dp, dx, scale) {
            return true;
        }
        // (NaN before a previous change exists: not converged.)
        let ratio = |now: f64, before: f64| if now == 0.0 { 0.0 } else { now / before };
        let (theta_p, theta_x) = (ratio(dp / scale, previous_dp), ratio(dx / self.height, previous_dx));
        theta_p < 0.1
            && theta_x < 0.1
            && theta_p * dp <= self.tolerance * scale
            && theta_x * dx <= self.tolerance * self.height
    }

    pub(crate) fn failure(&self, time: f64) -> FlowError {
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
