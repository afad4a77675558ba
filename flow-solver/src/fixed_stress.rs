//! The fixed-stress type split of the plane-strain fabric (DESIGN.md 3.1): the pressure solve
//! carries the fabric's linearised pore-volume response B (p - p_k) / dt, and the convergence
//! monitor of the pressure-fabric iterations (also the columns' Newton).

use crate::error::FlowError;
use crate::pressure::PressureSystem;
use crate::setup::Setup;
use crate::step::Role;

/// Relative change of pressure and nodes accepted as converged when the fixed-stress iteration
/// no longer contracts (round-off).
const ROUND_OFF_LEVEL: f64 = 1e-6;

/// The fabric's linearised pore-volume response for the split: per node column and segment
/// the cells beside it and its compliance h / M (m / Pa), the base area each cell gives each of
/// its node columns (m^2), and the pressure of the previous iterate it is measured from.
pub(crate) struct FixedStress<'a> {
    pub(crate) cells: &'a [Vec<Vec<usize>>],
    pub(crate) compliance: &'a [Vec<f64>],
    /// Compliance of the interface spring under every column (m/Pa; 0: the bottom is held;
    /// infinite: a free end, the line's total stress does not change).
    pub(crate) end_compliance: f64,
    pub(crate) weight: f64,
    pub(crate) previous: &'a [f64],
}

/// The plane-strain fabric's response in the pressure solve of the split: the columns' exact
/// linearised response along the node columns (y) plus the same along the node rows (x), both
/// laterally confined 1D models.
pub(crate) struct FabricResponse<'a> {
    pub(crate) columns: FixedStress<'a>,
    pub(crate) rows: FixedStress<'a>,
}

impl FabricResponse<'_> {
    /// Adds both responses to the pressure equations.
    pub(crate) fn add_to(&self, system: &mut PressureSystem, rhs: &mut [f64], roles: &[Role], dt: f64) {
        add_fabric_response(system, rhs, roles, &self.columns, dt);
        add_fabric_response(system, rhs, roles, &self.rows, dt);
    }
}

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

/// Adds B (p - p_k) / dt to the pressure equations of the full cells. In a node column with
/// both ends held, segment j (compliance c_j = h_j / M_j) changes its height by
/// c_j (dpbar_j - dS), pbar_j the mean pressure of the n cells beside it, and the column's
/// total stress S moves so that the heights still add up: dS = sum c_j dpbar_j / sum c_j.
/// An interface spring of compliance c_s lets the column grow by c_s dS, so then
/// dS = sum c_j dpbar_j / (sum c_j + c_s) and the response no longer sums to zero.
/// A cell's volume changes by w (its base area over its corners) times the height change of
/// each of its corner columns. So each node column adds (w / n) (diag(c) - c c^T / sum c),
/// spread over the cells beside each segment: the exact Jacobian of the column model
/// (symmetric, positive semidefinite); cells at a known pressure have dp = 0 and drop out.
fn add_fabric_response(system: &mut PressureSystem, rhs: &mut [f64], roles: &[Role], fs: &FixedStress, dt: f64) {
    for (layers, c) in fs.cells.iter().zip(fs.compliance) {
        let total: f64 = c.iter().sum::<f64>() + fs.end_compliance;
        let n = layers[0].len() as f64;
        let entries: Vec<(usize, usize)> = layers
            .iter()
            .enumerate()
            .flat_map(|(j, cells)| cells.iter().map(move |&cell| (cell, j)))
            .filter(|&(cell, _)| roles[cell] == Role::Full)
            .collect();
        for (ia, &(a, ja)) in entries.iter().enumerate() {
            for &(b, jb) in &entries[ia..] {
                let diag = if ja == jb { c[ja] } else { 0.0 };
                if diag == 0.0 && total.is_infinite() {
                    continue; // a line with a free end: its segments respond alone
                }
                let v = fs.weight / n * (diag - c[ja] * c[jb] / total) / dt;
                system.add_column_entry(a, b, v);
                rhs[a] += v * fs.previous[b];
                if a != b {
                    rhs[b] += v * fs.previous[a];
                }
            }
        }
    }
}
