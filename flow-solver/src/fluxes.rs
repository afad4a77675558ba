//! From the pressures of a substep: the face fluxes, each cell's net inflow, the injection and
//! outflow rates, the inlet pressure, and the largest substep this flux field allows.

use std::sync::Arc;

use crate::assembly::conductance;
use crate::cross_flux::CrossFlux;
use crate::faces::{Boundary, FaceLaws};
use crate::gates::Patch;
use crate::mesh::{Geometry, Neighbour};
use crate::pockets::Pockets;
use crate::setup::AirModel;
use crate::state::FlowState;
use crate::step::{Model, Role, Trial};

/// A factorized system matrix that more right-hand sides can be solved with.
pub trait Factorized {
    fn solve(&self, x: &mut [f64]);
}

/// The face fluxes and what follows from them.
struct Flow {
    face_flux: Vec<f64>,
    inflow: Vec<f64>,
    injection_rate: f64,
    outflow_rate: f64,
    inlet_pressure: f64,
    /// Per pocket, the conductance of the faces through which it is filled.
    pocket_conductance: Vec<f64>,
}

impl Model {
    /// The trial substep of length `dt` from its end-of-step geometry `g` and pressures
    /// (`factor`: the system matrix the pressures came from, for the closed pockets' end
    /// pressures).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn finish(
        &self,
        state: &FlowState,
        pockets: &Pockets,
        laws: &FaceLaws,
        dt: f64,
        g: Arc<Geometry>,
        pressure: Vec<f64>,
        factor: &dyn Factorized,
    ) -> Trial {
        let mut pressure = pressure;
        let mut flow = self.flow(state, pockets, laws, &g, &pressure);
        if matches!(self.setup.air, AirModel::IdealGas { .. })
            && self.implicit_pockets(state, pockets, laws, &g, dt, &flow.inflow, factor, &mut pressure)
        {
            flow = self.flow(state, pockets, laws, &g, &pressure);
        }
        let dt_allowed = self.step_limit(state, pockets, laws, &g, &flow);
        let s = &self.setup;
        let permeability = (0..self.topo.cell_count())
            .map(|c| s.material(c).0.principal(self.fibre_volume[c] / g.volume[c]))
            .collect();
        Trial {
            dt,
            geometry: g,
            roles: laws.roles().to_vec(),
            pressure,
            permeability,
            face_flux: flow.face_flux,
            inflow: flow.inflow,
            injection_rate: flow.injection_rate,
            outflow_rate: flow.outflow_rate,
            inlet_pressure: flow.inlet_pressure,
            dt_allowed,
            fabric: None,
            newton_constant: None,
        }
    }

    fn flow(&self, state: &FlowState, pockets: &Pockets, laws: &FaceLaws, g: &Geometry, pressure: &[f64]) -> Flow {
        let topo = &self.topo;
        let roles = laws.roles();
        let mut face_flux = vec![0.0; topo.faces.len()];
        let mut inflow = vec![0.0; topo.cell_count()];
        let (mut injection_rate, mut outflow_rate) = (0.0, 0.0);
        let (mut inlet_p_sum, mut inlet_a_sum) = (0.0, 0.0);
        let mut pocket_conductance = vec![0.0; pockets.cells.len()];
        // The cross-diffusion correction per face (None: none, so an uncorrected face's flux is
        // the two-point one to the bit).
        let mut cross = vec![None; topo.faces.len()];
        for (f, q) in CrossFlux::new(topo, laws, &state.geometry, &self.skewed).fluxes(pressure) {
            cross[f] = Some(q);
        }
        let corrected = |f: usize, q: f64| cross[f].map_or(q, |c| q + c);
        for (f, face) in topo.faces.iter().enumerate() {
            let a = face.owner;
            let q = match face.neighbour {
                Neighbour::Cell(b) => {
                    let flowing = match (roles[a], roles[b]) {
                        (Role::Closed, _) | (_, Role::Closed) => false,
                        (Role::Full, _) | (_, Role::Full) => true,
                        (Role::Source { .. }, Role::Front { .. }) | (Role::Front { .. }, Role::Source { .. }) => true,
                        _ => false,
                    };
                    if !flowing {
                        continue;
                    }
                    let t = conductance(laws, g, f, a, Some(b));
                    for (c, other) in [(a, b), (b, a)] {
                        if matches!(roles[c], Role::Front { .. }) && roles[other] != Role::Closed {
                            pocket_conductance[pockets.of_cell[c]] += t;
                        }
                    }
                    let q = corrected(f, t * (pressure[a] - pressure[b]));
                    inflow[a] -= q;
                    inflow[b] += q;
                    if matches!(roles[a], Role::Source { .. }) {
                        injection_rate += q;
                    }
                    if matches!(roles[b], Role::Source { .. }) {
                        injection_rate -= q;
                    }
                    q
                }
                Neighbour::Boundary(_) => {
                    let bc = if matches!(roles[a], Role::Full | Role::Front { .. }) { laws.boundary(f) } else { None };
                    let is_inlet = matches!(laws.patch(f), Patch::Gate(_));
                    let q = match bc {
                        Some(Boundary::Inflow(u)) => {
                            let (t, q_in) = (conductance(laws, g, f, a, None), u * g.area[f]);
                            inlet_p_sum += (pressure[a] + q_in / t) * g.area[f];
                            inlet_a_sum += g.area[f];
                            -q_in
                        }
                        Some(Boundary::Pressure(p)) => {
                            let front = matches!(roles[a], Role::Front { .. });
                            if !is_inlet && front {
                                0.0 // resin does not reach the vent from a front cell: air leaves there
                            } else {
                                let t = conductance(laws, g, f, a, None);
                                if front {
                                    pocket_conductance[pockets.of_cell[a]] += t;
                                }
                                if is_inlet {
                                    inlet_p_sum += p * g.area[f];
                                    inlet_a_sum += g.area[f];
                                }
                                corrected(f, t * (pressure[a] - p))
                            }
                        }
                        None => 0.0,
                    };
                    inflow[a] -= q;
                    if is_inlet {
                        injection_rate -= q;
                    } else {
                        outflow_rate += q;
                    }
                    q
                }
            };
            face_flux[f] = q;
        }
        let inlet_pressure = if inlet_a_sum > 0.0 {
            inlet_p_sum / inlet_a_sum
        } else {
            match (roles.iter().find(|r| matches!(r, Role::Source { .. })), self.inlet_faces.is_empty()) {
                (Some(Role::Source { pressure }), _) => *pressure,
                (_, false) => {
                    let count = self.inlet_faces.len().max(1) as f64;
                    self.inlet_faces.iter().map(|&f| pressure[topo.faces[f].owner]).sum::<f64>() / count
                }
                _ => self.setup.reference_pressure(),
            }
        };
        Flow { face_flux, inflow, injection_rate, outflow_rate, inlet_pressure, pocket_conductance }
    }

    /// The largest dt the fill and air limits allow for this flux field. The fill of a front
    /// cell changes by at most max_fill_step per substep, both ways (a front cell that empties
    /// under suction draws on its full neighbours: overflow.rs); a closed pocket's air volume
    /// (and so its pressure, its end pressure being implicit: pocket_pressure.rs) by at most
    /// air_step of itself, a limit for accuracy that lifts as the pocket settles.
    fn step_limit(&self, state: &FlowState, pockets: &Pockets, laws: &FaceLaws, g: &Geometry, flow: &Flow) -> f64 {
        let s = &self.setup;
        let roles = laws.roles();
        let mut dt_allowed = f64::INFINITY;
        for c in 0..self.topo.cell_count() {
            if let Role::Front { .. } = roles[c] {
                if flow.inflow[c] != 0.0 {
                    dt_allowed =
                        dt_allowed.min(s.numerics.max_fill_step * self.pore_volume(g, c) / flow.inflow[c].abs());
                }
            }
        }
        if let AirModel::IdealGas { .. } = s.air {
            for (k, members) in pockets.cells.iter().enumerate() {
                if pockets.vented[k] || flow.pocket_conductance[k] == 0.0 {
                    continue;
                }
                let v_air: f64 = members.iter().map(|&c| (self.pore_volume(g, c) - state.resin[c]).max(0.0)).sum();
                let q: f64 = members.iter().map(|&c| flow.inflow[c]).sum();
                if q != 0.0 && v_air > 0.0 {
                    dt_allowed = dt_allowed.min(s.numerics.air_step * v_air / q.abs());
                }
            }
        }
        dt_allowed
    }
}
