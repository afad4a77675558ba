//! The substep of a plane-strain fabric: a fixed-stress type split between the pressure and the
//! solid (DESIGN.md 3.1). The pressure solve carries the fabric's linearised pore-volume
//! response B (p - p_k) / dt, B the sum of two laterally confined 1D models built from the
//! drained constrained modulus M of the cells: along each node column (both ends held by the
//! mould and the interface: exact for a thin layer) and along each node row (held at both
//! ends by sliding walls, or with a free end: exact for Mandel's slab). A diagonal
//! fixed-stress term V / M alone stalls here: with the boundaries displacement-controlled, a
//! line's total volume cannot change, and the diagonal term gives that mode a compliance it
//! does not have (contraction -> 1 as dt -> 0). Then the solid is put in equilibrium with the
//! new pressure (Newton), until both stop changing.

use crate::anderson::Anderson;
use crate::error::FlowError;
use crate::fixed_stress::{FabricResponse, FixedStress, SplitMonitor};
use crate::law::CompactionLaw;
use crate::mesh::{norm, sub, Vec3};
use crate::plane_strain::{self, Increment, Supports};
use crate::pockets::Pockets;
use crate::pressure::PressureSystem;
use crate::solid;
use crate::state::FlowState;
use crate::step::{FabricUpdate, Model, Trial};

/// Differences kept by the Anderson acceleration of the split.
const ANDERSON_DEPTH: usize = 5;

impl Model {
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn trial_plane_strain(
        &self,
        system: &mut PressureSystem,
        state: &FlowState,
        pockets: &Pockets,
        dt: f64,
        interface_end: &[Vec3],
        law: &CompactionLaw,
        supports: Supports,
    ) -> Result<Trial, FlowError> {
        let s = &self.setup;
        let t1 = state.time + dt;
        let p_ref = s.reference_pressure();
        let increment = Increment {
            topo: &self.topo,
            law,
            fvf0: s.fvf0,
            width: s.width,
            supports,
            initial: &self.initial_nodes,
            start: &state.geometry.nodes,
            start_state: &state.fabric,
            tolerance: s.numerics.solid_tolerance,
            max_iterations: s.numerics.max_newton_iterations,
            time: t1,
        };
        let fixed = increment.prescribed(s.stroke.travel(t1), interface_end);
        let above_reference = |p: &[f64]| -> Vec<f64> { p.iter().map(|v| v - p_ref).collect() };
        let mut monitor =
            SplitMonitor::new(s, "the fixed-stress iteration between pressure and the plane-strain fabric");
        let mut acceleration = Anderson::new(ANDERSON_DEPTH);
        let mut pressure = state.pressure.clone();
        let mut solid = increment.solve(&fixed, &above_reference(&pressure), &increment.guess(&fixed))?;
        let mut g = self.checked_geometry(t1, solid.nodes.clone(), &pressure)?;
        let column_cells = solid::node_column_cells(&self.topo);
        let row_cells = plane_strain::node_row_cells(&self.topo);
        // A row of nodes held at both ends (sliding walls) cannot change its length.
        let row_end = if plane_strain::rows_held(supports) { 0.0 } else { f64::INFINITY };
        let (dx, dy) = (s.length / s.nx as f64, s.height / s.ny as f64);
        let mut moved = f64::INFINITY;
        for _ in 0..s.numerics.max_solid_iterations {
            let column_compliance = solid::segment_compliance(law, s.fvf0, &self.topo, &self.initial_nodes, &g.nodes);
            let row_compliance = plane_strain::row_compliance(law, &self.topo, &g, &self.fibre_volume);
            let response = FabricResponse {
                columns: FixedStress {
                    cells: &column_cells,
                    compliance: &column_compliance,
                    end_compliance: 0.0,
                    weight: 0.5 * dx * s.width,
                    previous: &pressure,
                },
                rows: FixedStress {
                    cells: &row_cells,
                    compliance: &row_compliance,
                    end_compliance: row_end,
                    weight: 0.5 * dy * s.width,
                    previous: &pressure,
                },
            };
            let mut trial = self.trial_on(system, state, pockets, dt, g.clone(), Some(response))?;
            let change = trial.pressure.iter().zip(&pressure).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            let scale = self.stress_scale(law, &trial.pressure, solid.stress_level);
            if monitor.converged(change, moved, scale) {
                // The solid that made the trial's geometry, so the fluxes, storage and fabric agree.
                let orientation = state.orientation.iter().zip(&solid.rotation).map(|(a, r)| a + r).collect();
                trial.fabric = Some(FabricUpdate { state: solid.state, orientation });
                return Ok(trial);
            }
            let accelerated = acceleration.next(&pressure, &trial.pressure);
            let next = match increment.solve(&fixed, &above_reference(&accelerated), &solid.nodes) {
                Ok(next) => {
                    pressure = accelerated;
                    next
                }
                // An extrapolation too far for the solid: restart from the plain iterate.
                Err(_) => {
                    acceleration = Anderson::new(ANDERSON_DEPTH);
                    pressure = trial.pressure;
                    increment.solve(&fixed, &above_reference(&pressure), &solid.nodes)?
                }
            };
            moved = next.nodes.iter().zip(&solid.nodes).map(|(a, b)| norm(sub(*a, *b))).fold(0.0, f64::max);
            g = self.checked_geometry(t1, next.nodes.clone(), &pressure)?;
            solid = next;
        }
        Err(monitor.failure(t1))
    }
}
