//! The closed air pockets' pressure at the end of a substep (isothermal ideal gas).
//!
//! A trial substep holds each pocket at its pressure at the substep's start. Taken explicitly
//! like that, a pocket is stable only for substeps below its relaxation time V / (p G) (G: how
//! much less resin flows in per pascal of its pressure), which goes to 0 with the pocket's
//! volume: a small pocket squeezed beside a vent held the whole part's flow to substeps of a
//! few microseconds. Here the pocket's end pressure p solves p V(p) = C (its air content), with
//! the resin inflow linear in p about the trial, Q(p) = Q0 - G (p - p0), and the full cells'
//! pressures follow with the response to a unit pocket pressure (one more solve with the
//! trial's factor): exact for the rigid fabric's linear system, a linearisation for the columns.

use crate::assembly::conductance;
use crate::faces::{Boundary, FaceLaws};
use crate::fluxes::Factorized;
use crate::gates::Patch;
use crate::mesh::{Geometry, Neighbour};
use crate::pockets::Pockets;
use crate::state::FlowState;
use crate::step::{Model, Role};

/// A closed pocket's linear response: the pressure change of every cell per pascal of the
/// pocket's pressure (1 in its own front cells), and G = -dQ/dp (m^3/(s Pa)).
pub(crate) struct Response {
    pub shift: Vec<f64>,
    pub sensitivity: f64,
}

impl Model {
    /// The closed pockets' end-of-substep pressures, applied to `pressure` (the trial's, with
    /// each pocket at its start pressure): `inflow` per cell from that pressure. Pockets are
    /// solved one by one (their coupling through the full cells between them is left out).
    /// Returns whether any pressure changed.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn implicit_pockets(
        &self,
        state: &FlowState,
        pockets: &Pockets,
        laws: &FaceLaws,
        g: &Geometry,
        dt: f64,
        inflow: &[f64],
        factor: &dyn Factorized,
        pressure: &mut [f64],
    ) -> bool {
        let mut changed = false;
        for (k, members) in pockets.cells.iter().enumerate() {
            if pockets.vented[k] {
                continue;
            }
            let content: f64 = members.iter().map(|&c| state.air_content[c]).sum();
            // the air volume at the substep's end before this substep's resin comes in
            let room: f64 = members.iter().map(|&c| self.pore_volume(g, c) - state.resin[c]).sum();
            let q0: f64 = members.iter().map(|&c| inflow[c]).sum();
            let response = self.pocket_response(pockets, k, laws, g, factor);
            let (p0, gk) = (pockets.pressure[k], response.sensitivity);
            if content <= 0.0 || gk <= 0.0 {
                continue;
            }
            // p (a + dt G p) = C with a = room - dt (Q0 + G p0): the positive root, in the form
            // that stays exact as dt G goes to 0
            let a = room - dt * (q0 + gk * p0);
            let p1 = 2.0 * content / (a + (a * a + 4.0 * dt * gk * content).sqrt());
            if !(p1.is_finite() && p1 > 0.0) || p1 == p0 {
                continue;
            }
            for (p, s) in pressure.iter_mut().zip(&response.shift) {
                *p += (p1 - p0) * s;
            }
            changed = true;
        }
        changed
    }

    /// Pocket k's response to its own pressure, with the full cells' pressures responding (one
    /// more solve with the trial's factor).
    pub(crate) fn pocket_response(
        &self,
        pockets: &Pockets,
        k: usize,
        laws: &FaceLaws,
        g: &Geometry,
        factor: &dyn Factorized,
    ) -> Response {
        let topo = &self.topo;
        let roles = laws.roles();
        let in_pocket = |c: usize| matches!(roles[c], Role::Front { .. }) && pockets.of_cell[c] == k;
        let pressure_inlet =
            |f| matches!(laws.patch(f), Patch::Gate(_)) && matches!(laws.boundary(f), Some(Boundary::Pressure(_)));
        let mut x: Vec<f64> = (0..topo.cell_count()).map(|c| if in_pocket(c) { 1.0 } else { 0.0 }).collect();
        for (f, face) in topo.faces.iter().enumerate() {
            if let Neighbour::Cell(b) = face.neighbour {
                let a = face.owner;
                if roles[a] == Role::Full && in_pocket(b) {
                    x[a] += conductance(laws, g, f, a, Some(b));
                } else if roles[b] == Role::Full && in_pocket(a) {
                    x[b] += conductance(laws, g, f, a, Some(b));
                }
            }
        }
        factor.solve(&mut x);
        // the known pressures move only with their own pocket (whatever rows the factor has)
        for (c, s) in x.iter_mut().enumerate() {
            if roles[c] != Role::Full {
                *s = if in_pocket(c) { 1.0 } else { 0.0 };
            }
        }
        let mut sensitivity = 0.0;
        for (f, face) in topo.faces.iter().enumerate() {
            let a = face.owner;
            match face.neighbour {
                Neighbour::Cell(b) => {
                    for (c, other) in [(a, b), (b, a)] {
                        if in_pocket(c) && matches!(roles[other], Role::Full | Role::Source { .. }) {
                            sensitivity += conductance(laws, g, f, a, Some(b)) * (1.0 - x[other]);
                        }
                    }
                }
                Neighbour::Boundary(_) => {
                    if in_pocket(a) && pressure_inlet(f) {
                        sensitivity += conductance(laws, g, f, a, None);
                    }
                }
            }
        }
        Response { shift: x, sensitivity }
    }
}
