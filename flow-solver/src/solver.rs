//! The flow solver: state, substepping inside a time window, results.

use std::sync::Arc;

use crate::cross_flux::{skewed_faces, wide_pairs};
use crate::error::FlowError;
use crate::faces::{FaceLaws, Media};
use crate::gates::{self, Openings, Patch};
use crate::law::FabricLaw;
use crate::mesh::{dot, norm, sub, Geometry, Neighbour, Topology, Vec3};
use crate::motion;
use crate::newton::ColumnNewton;
use crate::newton_system::NewtonSystem;
use crate::overflow;
use crate::permeability::{surface_frames, Frame};
use crate::plane_strain::monolithic::PlaneStrainNewton;
use crate::plane_strain::{self, FabricState};
use crate::pockets::Pockets;
use crate::pressure::PressureSystem;
use crate::setup::{AirModel, InletDrive, InterfaceMotion, Setup, Side, SolidModel};
use crate::solid;
use crate::state::{FlowState, History};
use crate::step::{Model, Role, Systems, Trial};

/// Resin filling of the fabric layer on a moving mesh.
pub struct FlowSolver {
    model: Model,
    systems: Systems,
    state: FlowState,
    initial_resin: f64,
    initial_air_content: f64,
    /// Times the substeps land on (injection start, stroke kinks, table breakpoints).
    events: Vec<f64>,
}

impl FlowSolver {
    pub fn new(setup: Setup) -> Result<FlowSolver, FlowError> {
        let topo = match &setup.preform {
            None => Topology::new(setup.dim, setup.nx, setup.ny, setup.nz),
            Some(p) => Topology::layered(&p.mesh, &p.surface, &p.sides),
        };
        let initial_nodes = motion::initial_nodes(&setup, &topo);
        let n = topo.cell_count();
        let g0 = Geometry::new(&topo, initial_nodes.clone(), setup.width);
        let fibre_volume: Vec<f64> = g0.volume.iter().map(|v| setup.fvf0 * v).collect();
        let hole: Vec<bool> = match &setup.hole {
            Some(h) => {
                let planar = setup.dim == 2;
                (0..n)
                    .map(|c| {
                        let mut r = sub(g0.centre[c], h.centre);
                        if planar {
                            r[2] = 0.0;
                        }
                        norm(r) <= h.radius
                    })
                    .collect()
            }
            None => vec![false; n],
        };
        let patches = gates::patches(&topo, &setup.gates, &setup.vents);
        let inlet_faces = (0..topo.faces.len()).filter(|&f| matches!(patches[f], Patch::Gate(_))).collect();
        let mut pressure = PressureSystem::new(&topo, None).map_err(|reason| FlowError::Solve { time: 0.0, reason })?;
        pressure.solver = setup.numerics.pressure_solver;
        let frames = match &setup.preform {
            None => vec![Frame::BOX; n],
            Some(p) => {
                let by_element =
                    surface_frames(&p.surface, setup.anisotropy.reference).map_err(|e| FlowError::Solve {
                        time: 0.0,
                        reason: format!("anisotropy.reference is along the normal of surface element {e}"),
                    })?;
                p.mesh.element_of_cell.iter().map(|&e| by_element[e]).collect()
            }
        };
        let skewed = skewed_faces_of(&setup, &topo, &g0, &fibre_volume, &frames);
        let wide = skewed.iter().any(|&s| s);
        let failed = |reason| FlowError::Solve { time: 0.0, reason };
        let newton = match (&setup.law, setup.solid) {
            (FabricLaw::Elastic(_), SolidModel::Columns) => Some(ColumnNewton::new(&topo, wide).map_err(failed)?),
            _ => None,
        };
        let plane_strain = match (&setup.law, setup.solid) {
            (FabricLaw::Elastic(_), SolidModel::PlaneStrain(_)) => Some(PlaneStrainNewton::new(&topo).map_err(failed)?),
            _ => None,
        };
        let corrected = match &setup.law {
            FabricLaw::Rigid if wide => Some(NewtonSystem::new(&topo, &wide_pairs(&topo)).map_err(failed)?),
            _ => None,
        };
        let systems = Systems { pressure, newton, plane_strain, corrected, static_faces: Default::default() };
        let interface0 = prescribed_interface(&setup, &topo, &initial_nodes, 0.0);
        let model = Model { setup, topo, initial_nodes, fibre_volume, hole, inlet_faces, frames, skewed, patches };
        let p_air = model.setup.air.initial_pressure();
        let p_start = if model.setup.initial_saturation > 0.0 { model.setup.reference_pressure() } else { p_air };
        let (geometry, _) = model.geometry_at(0.0, &interface0, &vec![p_start; n])?;
        let s = &model.setup;
        let resin: Vec<f64> = (0..n)
            .map(|c| if model.hole[c] { 0.0 } else { s.initial_saturation * model.pore_volume(&geometry, c) })
            .collect();
        let air_content: Vec<f64> = (0..n)
            .map(|c| match s.air {
                AirModel::IdealGas { .. } if !model.hole[c] => p_air * (model.pore_volume(&geometry, c) - resin[c]),
                _ => 0.0,
            })
            .collect();
        let permeability =
            (0..n).map(|c| s.material(c).0.principal(model.fibre_volume[c] / geometry.volume[c])).collect();
        let mut events = vec![s.stroke.start, s.stroke.end()];
        if let Some(h) = &s.hole {
            events.push(h.start);
            events.extend(h.pressure.breakpoints());
        }
        for g in &s.gates {
            events.extend([g.open, g.close].into_iter().filter(|t| t.is_finite()));
            match &g.drive {
                InletDrive::Velocity(x) | InletDrive::FlowRate(x) | InletDrive::Pressure(x) => {
                    events.extend(x.breakpoints())
                }
            }
        }
        events.extend(s.vents.iter().map(|v| v.close).filter(|t| t.is_finite()));
        if let InterfaceMotion::Uniform(x) = &s.interface {
            events.extend(x.breakpoints());
        }
        events.sort_by(f64::total_cmp);
        let mut state = FlowState {
            time: 0.0,
            interface_velocity: vec![[0.0; 3]; interface0.len()],
            interface_displacement: interface0,
            pressure: vec![p_start; n],
            pressure_rate: vec![0.0; n],
            newton_constant: Default::default(),
            permeability,
            orientation: vec![s.angle; n],
            fabric: match s.solid {
                SolidModel::PlaneStrain(_) => FabricState::initial(n, s.fvf0),
                SolidModel::Columns => FabricState::default(),
            },
            velocity: vec![[0.0; 3]; n],
            fill_time: vec![-1.0; n],
            injected: 0.0,
            outflow: 0.0,
            inlet_pressure: p_air,
            vent_arrival: vec![-1.0; s.vents.len()],
            dry_spots: Vec::new(),
            dt_hint: f64::INFINITY,
            last_dt: 0.0,
            substeps: 0,
            history: History::default(),
            geometry: Arc::new(geometry),
            resin,
            air_content,
        };
        for c in 0..n {
            if model.is_full(&state, c) {
                state.fill_time[c] = 0.0;
            }
        }
        let initial_resin = state.resin.iter().sum();
        let initial_air_content = state.air_content.iter().sum();
        let mut solver = FlowSolver { model, systems, state, initial_resin, initial_air_content, events };
        solver.update_history();
        Ok(solver)
    }

    /// The columns' Newton system (None for a rigid or plane-strain fabric): to record and
    /// read its convergence.
    pub fn column_newton(&mut self) -> Option<&mut crate::newton::ColumnNewton> {
        self.systems.newton.as_mut()
    }

    /// The plane-strain solid's Newton system (None for columns or a rigid fabric): to
    /// record and read its convergence.
    pub fn plane_strain_newton(&mut self) -> Option<&mut PlaneStrainNewton> {
        self.systems.plane_strain.as_mut()
    }

    /// The partner's announced interface compliance (m/Pa), see [`Setup::set_partner_compliance`].
    pub fn set_partner_compliance(&mut self, s: f64) {
        self.model.setup.set_partner_compliance(s);
    }

    /// How the rigid fabric's pressure solves went (factorizations, kept-factor iterations).
    pub fn pressure_solves(&self) -> crate::pressure::SolveCounts {
        self.systems.pressure.counts
    }

    pub fn setup(&self) -> &Setup {
        &self.model.setup
    }
    pub fn topology(&self) -> &Topology {
        &self.model.topo
    }
    /// The undeformed mesh nodes.
    pub fn initial_nodes(&self) -> &[Vec3] {
        &self.model.initial_nodes
    }
    pub fn state(&self) -> &FlowState {
        &self.state
    }
    /// Back to a saved state (checkpoint restore).
    pub fn restore(&mut self, state: FlowState) {
        self.state = state;
    }
    /// The model, the state and its pockets (unit tests that set up a substep by hand).
    #[cfg(test)]
    pub(crate) fn parts(&self) -> (&Model, &FlowState, Pockets) {
        (&self.model, &self.state, self.pockets())
    }

    pub fn is_hole(&self, c: usize) -> bool {
        self.model.hole[c]
    }

    /// The interface displacement the scene prescribes at time t (used when no partner sends one).
    pub fn prescribed_interface(&self, t: f64) -> Vec<Vec3> {
        prescribed_interface(&self.model.setup, &self.model.topo, &self.model.initial_nodes, t)
    }

    /// Advances to `t_end`, with the interface displacement going linearly from its current
    /// value to `interface_end` (one vector per interface vertex).
    pub fn advance_to(&mut self, t_end: f64, interface_end: &[Vec3]) -> Result<(), FlowError> {
        let nv = self.model.topo.column_count();
        if interface_end.len() != nv {
            return Err(FlowError::Interface(format!(
                "{} interface displacements given, the interface has {nv} vertices",
                interface_end.len()
            )));
        }
        let (t0, u0) = (self.state.time, self.state.interface_displacement.clone());
        let span = t_end - t0;
        let eps = 1e-12 * t_end.abs().max(1.0);
        let interface_at = |t: f64| -> Vec<Vec3> {
            let s = if span > 0.0 { ((t - t0) / span).clamp(0.0, 1.0) } else { 1.0 };
            u0.iter().zip(interface_end).map(|(a, b)| [0, 1, 2].map(|d| a[d] + s * (b[d] - a[d]))).collect()
        };
        let mut substeps = 0;
        while self.state.time < t_end - eps {
            substeps += 1;
            if substeps > self.model.setup.numerics.max_substeps {
                return Err(FlowError::Stalled {
                    time: self.state.time,
                    reason: format!("more than numerics.max_substeps = {} substeps in one window", substeps - 1),
                });
            }
            let t = self.state.time;
            let t_stop = self.events.iter().copied().find(|&e| e > t + eps && e < t_end - eps).unwrap_or(t_end);
            let remaining = t_stop - t;
            let mut dt = remaining.min(self.state.dt_hint);
            if remaining - dt < 0.05 * dt {
                dt = remaining;
            }
            // the pockets at the substep's start, for its trials and its commit
            let pockets = self.pockets();
            let trial = self.trial_step(dt, &pockets, &interface_at)?;
            let u1 = interface_at(t + trial.dt);
            self.commit(trial, &pockets, u1);
        }
        if substeps > 0 {
            self.refresh_pressure(span)?;
        }
        Ok(())
    }

    /// The pressure of a substep belongs to the fill at its start. For results at the end of a
    /// window, solve once more with the current fill (over a short look-ahead with the mesh
    /// moving on as before) and keep that pressure, inlet pressure and velocity.
    fn refresh_pressure(&mut self, span: f64) -> Result<(), FlowError> {
        // A poro-elastic fabric keeps the pressure of its last substep, which is in equilibrium
        // with the fabric: its look-ahead is ill-posed (over 1e-4 of a step, the volume change
        // of an undrained fabric is at the round-off of the cell volumes, and the split's
        // per-column response misses the coupling of neighbouring columns, which dominates at
        // tiny steps). A cell that filled in the last substep shows its pocket pressure until
        // the next one.
        if !matches!(self.model.setup.law, FabricLaw::Rigid) {
            return Ok(());
        }
        // A short look-ahead: the geometry and permeability of now, the mesh (stroke and
        // interface) moving on at its current rate, so the storage term is that of now.
        let dt = 1e-4 * self.state.dt_hint.min(span);
        if dt.is_nan() || dt <= 0.0 {
            return Ok(());
        }
        let pockets = self.pockets();
        let u: Vec<Vec3> = self
            .state
            .interface_displacement
            .iter()
            .zip(&self.state.interface_velocity)
            .map(|(u, v)| [0, 1, 2].map(|d| u[d] + dt * v[d]))
            .collect();
        let trial = self.model.trial(&mut self.systems, &self.state, &pockets, dt, &u)?;
        let m = &self.model;
        for c in 0..m.topo.cell_count() {
            if trial.roles[c] == Role::Full || matches!(m.setup.air, AirModel::Passive { .. }) {
                self.state.pressure[c] = trial.pressure[c];
            }
        }
        cell_velocities(&m.topo, &trial.geometry, &trial.face_flux, &mut self.state.velocity);
        self.state.inlet_pressure = trial.inlet_pressure;
        self.update_history();
        Ok(())
    }

    /// Trial substeps until one satisfies its own limits.
    fn trial_step(
        &mut self,
        mut dt: f64,
        pockets: &Pockets,
        interface_at: &dyn Fn(f64) -> Vec<Vec3>,
    ) -> Result<Trial, FlowError> {
        let scale = self.state.time.abs().max(1.0);
        for attempt in 0.. {
            let u1 = interface_at(self.state.time + dt);
            let trial = self.model.trial(&mut self.systems, &self.state, pockets, dt, &u1)?;
            if dt <= trial.dt_allowed * 1.05 || attempt >= 6 {
                return Ok(trial);
            }
            dt = trial.dt_allowed;
            if dt < 1e-14 * scale {
                return Err(FlowError::Stalled { time: self.state.time, reason: format!("substep limit {dt:e} s") });
            }
        }
        unreachable!("the loop returns")
    }

    fn pockets(&self) -> Pockets {
        let m = &self.model;
        let n = m.topo.cell_count();
        let open: Vec<bool> = (0..n).map(|c| !m.hole[c] && !m.is_full(&self.state, c)).collect();
        if let AirModel::Passive { pressure } = m.setup.air {
            // Passive air has one pressure everywhere, and nothing reads which pocket a cell is
            // in but the air's step limit, the dry spots and the trapped flags, which are the
            // ideal gas's: one pocket of every open cell will do (finding them was a fifth of
            // an advance on the 1e5-cell plate).
            let cells: Vec<usize> = (0..n).filter(|&c| open[c]).collect();
            let mut of_cell = vec![crate::pockets::NONE; n];
            cells.iter().for_each(|&c| of_cell[c] = 0);
            return Pockets { of_cell, cells: vec![cells], vented: vec![true], pressure: vec![pressure] };
        }
        let pore: Vec<f64> = (0..n).map(|c| m.pore_volume(&self.state.geometry, c)).collect();
        let air_volume: Vec<f64> = (0..n).map(|c| (pore[c] - self.state.resin[c]).max(0.0)).collect();
        let openings = m.openings(&self.state, &self.state.geometry);
        let vent_pressure = |f: usize| match m.patches[f] {
            Patch::Vent(i) if openings.vent[i] => Some(m.setup.vents[i].pressure),
            _ => None,
        };
        let links: Vec<bool> = (0..n)
            .map(|c| crate::pockets::links_air(self.state.fill_time[c] >= 0.0, self.state.resin[c], pore[c]))
            .collect();
        Pockets::find(&m.topo, &open, &links, &vent_pressure, &m.setup.air, &air_volume, &self.state.air_content)
    }

    /// `pockets`: those of the state before the substep.
    fn commit(&mut self, trial: Trial, pockets: &Pockets, interface: Vec<Vec3>) {
        let m = &self.model;
        let n = m.topo.cell_count();
        let dt = trial.dt;
        let t1 = self.state.time + dt;
        let g = &trial.geometry;
        let pore: Vec<f64> = (0..n).map(|c| m.pore_volume(g, c)).collect();
        let st = &mut self.state;
        let mut overfull = Vec::new();
        let mut overdrawn = Vec::new();
        for c in 0..n {
            if m.hole[c] {
                continue;
            }
            st.resin[c] += dt * trial.inflow[c];
            if trial.roles[c] != Role::Full && st.resin[c] > pore[c] {
                overfull.push(c);
            }
            if st.resin[c] < 0.0 {
                overdrawn.push(c);
            }
        }
        let no_room = overflow::spill(&m.topo, g, &pore, &m.hole, &trial.face_flux, &overfull, &mut st.resin);
        if no_room > 0.0 {
            // The fabric is full: the rest leaves through the vent, or (closed mould) stays where
            // it is, slightly overfilling, so the books stay exact.
            if m.setup.vents.is_empty() {
                st.resin[overfull[0]] += no_room;
            } else {
                st.outflow += no_room;
            }
        }
        overflow::drain(&m.topo, &m.hole, &overdrawn, &mut st.resin);
        let air_volume: Vec<f64> = (0..n).map(|c| (pore[c] - st.resin[c]).max(0.0)).collect();
        // A cell full before the substep began had its pressure solved at both ends (one that
        // filled at its start began at its front's pressure). Nothing is carried over an event
        // (the stroke's end, a gate opening): the next substep's pressures do not follow on.
        let solved_at_start = |c: usize| st.fill_time[c] >= 0.0 && st.fill_time[c] < st.time;
        let at_event = self.events.iter().any(|e| (e - t1).abs() <= 1e-12 * t1.abs().max(1.0));
        let rates: Vec<f64> = (0..n)
            .map(|c| {
                let solved = trial.roles[c] == Role::Full && solved_at_start(c) && !at_event;
                if solved {
                    (trial.pressure[c] - st.pressure[c]) / dt
                } else {
                    0.0
                }
            })
            .collect();
        st.pressure_rate = rates;
        if let Some(constant) = trial.newton_constant {
            st.newton_constant = constant;
        }
        st.pressure = trial.pressure;
        if let Some(fabric) = trial.fabric {
            st.fabric = fabric.state;
            st.orientation = fabric.orientation;
        }
        if let AirModel::IdealGas { .. } = m.setup.air {
            pockets.redistribute(&air_volume, &mut st.air_content);
            for (k, members) in pockets.cells.iter().enumerate() {
                let v: f64 = members.iter().map(|&c| air_volume[c]).sum();
                let content: f64 = members.iter().map(|&c| st.air_content[c]).sum();
                let p = if pockets.vented[k] || v <= 0.0 { pockets.pressure[k] } else { content / v };
                for &c in members {
                    if trial.roles[c] != Role::Full {
                        st.pressure[c] = p;
                    }
                }
            }
        }
        let tol = m.setup.numerics.fill_tolerance;
        for c in 0..n {
            if !m.hole[c] && st.fill_time[c] < 0.0 && st.resin[c] >= (1.0 - tol) * pore[c] {
                st.fill_time[c] = t1;
            }
        }
        for (f, patch) in m.patches.iter().enumerate() {
            if let Patch::Vent(i) = *patch {
                if st.vent_arrival[i] < 0.0 && st.fill_time[m.topo.faces[f].owner] >= 0.0 {
                    st.vent_arrival[i] = t1;
                }
            }
        }
        cell_velocities(&m.topo, g, &trial.face_flux, &mut st.velocity);
        st.injected += dt * trial.injection_rate;
        st.outflow += dt * trial.outflow_rate;
        st.inlet_pressure = trial.inlet_pressure;
        st.permeability = trial.permeability;
        let previous = std::mem::replace(&mut st.geometry, trial.geometry);
        if let (Some(newton), Ok(previous)) = (self.systems.newton.as_mut(), Arc::try_unwrap(previous)) {
            newton.recycle(previous);
        }
        st.interface_velocity.clear();
        st.interface_velocity.extend(
            interface.iter().zip(&st.interface_displacement).map(|(a, b)| [0, 1, 2].map(|d| (a[d] - b[d]) / dt)),
        );
        st.interface_displacement = interface;
        st.time = t1;
        st.dt_hint = trial.dt_allowed;
        st.last_dt = dt;
        st.substeps += 1;
        if let AirModel::IdealGas { .. } = self.model.setup.air {
            let after = self.pockets();
            let air_volume: Vec<f64> = (0..n)
                .map(|c| (self.model.pore_volume(&self.state.geometry, c) - self.state.resin[c]).max(0.0))
                .collect();
            after.track(&mut self.state.dry_spots, t1, &self.state.geometry.centre, &air_volume);
        }
        self.update_history();
    }

    fn update_history(&mut self) {
        let max_p = self.max_pressure();
        let (_, max_h, mean_h) = self.heights();
        let max_fvf = self.fvf().into_iter().fold(0.0, f64::max);
        let fill = self.fill_fraction();
        let s = &self.model.setup;
        let t = self.state.time;
        let h = &mut self.state.history;
        h.max_pressure = h.max_pressure.max(max_p);
        // The largest height while resin is injected (the initial, uncompacted height is not
        // what users ask about: how far the resin pressure opens the cavity).
        if gates::reached(t, s.injection_start()) {
            h.max_height = h.max_height.max(max_h);
        }
        h.max_fvf = h.max_fvf.max(max_fvf);
        if h.height_after_compaction.is_none() && t >= s.stroke.end() - 1e-12 * s.stroke.end().max(1.0) {
            h.height_after_compaction = Some(mean_h);
        }
        let all_full = (0..self.model.topo.cell_count()).all(|c| self.model.hole[c] || self.state.fill_time[c] >= 0.0);
        if h.fill_end_time.is_none() && all_full && fill > 0.0 {
            h.fill_end_time = Some(t);
        }
    }

    /// 1 in the cells of a dry spot (an air pocket cut off from every open vent), else 0.
    pub fn trapped(&self) -> Vec<f64> {
        let mut flag = vec![0.0; self.model.topo.cell_count()];
        let pockets = self.pockets();
        for (k, members) in pockets.cells.iter().enumerate() {
            if !pockets.vented[k] && matches!(self.model.setup.air, AirModel::IdealGas { .. }) {
                members.iter().for_each(|&c| flag[c] = 1.0);
            }
        }
        flag
    }

    /// Resin saturation (fill factor) per cell, in [0, 1]; 1 in hole cells.
    pub fn saturation(&self) -> Vec<f64> {
        let g = &self.state.geometry;
        (0..self.model.topo.cell_count())
            .map(|c| if self.model.hole[c] { 1.0 } else { self.state.resin[c] / self.model.pore_volume(g, c) })
            .collect()
    }

    /// Fibre volume fraction per cell.
    pub fn fvf(&self) -> Vec<f64> {
        self.model.fibre_volume.iter().zip(&self.state.geometry.volume).map(|(f, v)| f / v).collect()
    }

    /// Principal permeability axis (K1, the fibre direction) per cell: its frame's first axis
    /// turned by the cell's orientation.
    pub fn principal_direction(&self) -> Vec<Vec3> {
        self.model.frames.iter().zip(&self.state.orientation).map(|(f, &angle)| f.turned(angle)[0]).collect()
    }

    /// Pore volume of the porous domain (hole cells excluded), m^3.
    pub fn pore_volume(&self) -> f64 {
        let g = &self.state.geometry;
        (0..self.model.topo.cell_count()).filter(|&c| !self.model.hole[c]).map(|c| self.model.pore_volume(g, c)).sum()
    }

    /// Resin in the fabric (m^3).
    pub fn resin_volume(&self) -> f64 {
        self.state.resin.iter().sum()
    }

    /// Compressive effective stress of the fabric on a bottom or top face (Pa): 0 for the rigid
    /// fabric, else the mean of the end segments of the face's node columns.
    pub fn face_effective_stress(&self, face: usize) -> f64 {
        let m = &self.model;
        match &m.setup.law {
            FabricLaw::Rigid => 0.0,
            FabricLaw::Elastic(law) => {
                let nodes = &m.topo.faces[face].nodes[..m.topo.face_node_count(face)];
                solid::face_stress(
                    m.setup.column_laws(law),
                    m.setup.fvf0,
                    &m.topo,
                    &m.initial_nodes,
                    &self.state.geometry.nodes,
                    nodes,
                )
            }
        }
    }

    /// Plane-strain fabric: the force each node's support exerts on the fabric and its resin
    /// (x, y per node; N per `width`), from the accepted state. None for the other fabrics.
    pub fn support_forces(&self) -> Option<Vec<[f64; 2]>> {
        let m = &self.model;
        if !matches!(m.setup.solid, SolidModel::PlaneStrain(_)) {
            return None;
        }
        let p_ref = m.setup.reference_pressure();
        let dp: Vec<f64> = self.state.pressure.iter().map(|p| p - p_ref).collect();
        Some(plane_strain::support_forces(&m.topo, &self.state.geometry.nodes, &self.state.fabric, &dp, m.setup.width))
    }

    /// Force of the fabric and its resin on the mould wall along the direction the mould opens
    /// in ([`Self::opening_direction`], +y by default) (N; N per `width` in 2D):
    /// the total compressive stress (sigma_c + p - p_ref) on the top faces times their area
    /// (plane strain: minus the supports' forces on the top nodes).
    pub fn mould_force(&self) -> f64 {
        let up = self.opening_direction();
        if let Some(f) = self.support_forces() {
            let t = &self.model.topo;
            return -(0..=t.nx).map(|i| f[t.node(i, t.ny, 0)]).map(|f| f[0] * up[0] + f[1] * up[1]).sum::<f64>();
        }
        let m = &self.model;
        let g = &self.state.geometry;
        let p_ref = m.setup.reference_pressure();
        m.topo
            .faces
            .iter()
            .enumerate()
            .filter(|(_, face)| face.neighbour == Neighbour::Boundary(Side::Top))
            .map(|(f, face)| {
                let total = self.face_effective_stress(f) + self.state.pressure[face.owner] - p_ref;
                total * dot(g.normal[f], up) * g.area[f]
            })
            .sum()
    }

    /// The direction the mould opens in, against `mould.press_direction`; +y (the box's) when
    /// no press direction is given. Scalar summaries of forces on the mould are along it.
    pub fn opening_direction(&self) -> Vec3 {
        self.model.setup.stroke.press.map_or([0.0, 1.0, 0.0], |d| [-d[0], -d[1], -d[2]])
    }

    /// Resin volume over pore volume (each cell counted up to its pore volume).
    pub fn fill_fraction(&self) -> f64 {
        let g = &self.state.geometry;
        let filled: f64 = (0..self.model.topo.cell_count())
            .filter(|&c| !self.model.hole[c])
            .map(|c| self.state.resin[c].min(self.model.pore_volume(g, c)))
            .sum();
        filled / self.pore_volume()
    }

    /// Initial resin + injected - outflow - resin in the fabric (m^3): zero up to round-off.
    pub fn mass_balance_error(&self) -> f64 {
        self.initial_resin + self.state.injected - self.state.outflow - self.resin_volume()
    }

    /// Total air content p V (Pa m^3) now and at the start (ideal-gas mode; conserved in closed
    /// moulds).
    pub fn air_content(&self) -> (f64, f64) {
        (self.state.air_content.iter().sum(), self.initial_air_content)
    }

    fn max_pressure(&self) -> f64 {
        self.state.pressure.iter().copied().fold(self.state.inlet_pressure, f64::max)
    }

    /// (min, max, mean) of the fluid-domain height over the node columns (m).
    pub fn heights(&self) -> (f64, f64, f64) {
        let nodes = &self.state.geometry.nodes;
        let topo = &self.model.topo;
        // Called after every substep: no per-column buffers.
        let columns = topo.column_count();
        let (mut min, mut max, mut sum) = (f64::INFINITY, f64::NEG_INFINITY, 0.0);
        for v in 0..columns {
            let (bottom, top) = (topo.column_node(v, 0), topo.column_node(v, topo.ny));
            let h = dot(sub(nodes[top], nodes[bottom]), motion::column_axis(topo, &self.model.initial_nodes, v));
            (min, max, sum) = (min.min(h), max.max(h), sum + h);
        }
        (min, max, sum / columns as f64)
    }

    /// Displacement of each interface node from its initial place (m): the received
    /// displacement, plus the give of a Robin interface.
    pub fn interface_node_displacement(&self) -> Vec<Vec3> {
        let m = &self.model;
        m.topo.interface_nodes().into_iter().map(|n| sub(self.state.geometry.nodes[n], m.initial_nodes[n])).collect()
    }

    /// Per interface vertex, the compressive traction its column carries above the reference
    /// pressure (Pa): what the Robin condition compares with the traction last sent.
    pub fn interface_stress(&self) -> Result<Vec<f64>, FlowError> {
        self.model.interface_stress(&self.state)
    }

    /// The row of time-series values for the window that ends now.
    pub fn window_metrics(&self) -> Vec<(String, f64)> {
        let (hmin, hmax, _) = self.heights();
        let max_u = self.interface_node_displacement().into_iter().map(norm).fold(0.0, f64::max);
        let stored_scale = (self.initial_resin + self.state.injected).max(f64::MIN_POSITIVE);
        let air_p = (0..self.model.topo.cell_count())
            .filter(|&c| !self.model.hole[c] && !self.model.is_full(&self.state, c))
            .map(|c| self.state.pressure[c])
            .fold(f64::NAN, f64::max);
        vec![
            ("fill_fraction".into(), self.fill_fraction()),
            ("inlet_pressure_pa".into(), self.state.inlet_pressure),
            ("max_pressure_pa".into(), self.max_pressure()),
            ("min_fluid_height_m".into(), hmin),
            ("max_fluid_height_m".into(), hmax),
            ("max_interface_displacement_m".into(), max_u),
            ("injected_volume_m3".into(), self.state.injected),
            ("outflow_volume_m3".into(), self.state.outflow),
            ("resin_volume_m3".into(), self.resin_volume()),
            ("mass_balance_relative_error".into(), self.mass_balance_error() / stored_scale),
            ("max_fvf".into(), self.fvf().into_iter().fold(0.0, f64::max)),
            ("air_pressure_pa".into(), air_p),
            ("substeps".into(), self.state.substeps as f64),
            ("mould_force_n".into(), self.mould_force()),
        ]
    }

    /// Summary values for the end of the run. fill_time_s is counted from the injection start
    /// (NaN if the part never filled); fill_end_time_s is the absolute time.
    pub fn summary(&self) -> Vec<(String, f64)> {
        let h = &self.state.history;
        let end = h.fill_end_time.unwrap_or(f64::NAN);
        let mut rows: Vec<(String, f64)> = vec![
            ("fill_time_s".into(), end - self.model.setup.injection_start()),
            ("fill_end_time_s".into(), end),
            ("max_pressure_pa".into(), h.max_pressure),
            ("fluid_height_after_compaction_m".into(), h.height_after_compaction.unwrap_or(f64::NAN)),
            ("max_fluid_height_m".into(), h.max_height),
            ("max_fvf".into(), h.max_fvf),
            ("injected_volume_m3".into(), self.state.injected),
            (
                "mass_balance_relative_error".into(),
                self.mass_balance_error() / (self.initial_resin + self.state.injected).max(f64::MIN_POSITIVE),
            ),
            ("substeps".into(), self.state.substeps as f64),
        ];
        if let AirModel::IdealGas { .. } = self.model.setup.air {
            rows.push(("dry_spots".into(), self.state.dry_spots.len() as f64));
        }
        for (i, d) in self.state.dry_spots.iter().enumerate() {
            let name = |what: &str| format!("dry_spot_{i}_{what}");
            rows.extend([
                (name("x_m"), d.centroid[0]),
                (name("y_m"), d.centroid[1]),
                (name("z_m"), d.centroid[2]),
                (name("volume_m3"), d.volume),
                (name("trapped_at_s"), d.trapped_at),
                (name("pressure_pa"), d.pressure),
            ]);
        }
        // Resin arrival at each vent, from the injection start (NaN: never reached).
        for (v, &t) in self.model.setup.vents.iter().zip(&self.state.vent_arrival) {
            let t = if t >= 0.0 { t - self.model.setup.injection_start() } else { f64::NAN };
            rows.push((format!("{}_fill_time_s", v.key.replace(['[', ']'], "_").trim_end_matches('_')), t));
        }
        rows
    }
}

/// Superficial velocity per cell from its face fluxes (exact for a uniform flow).
/// (Into `velocity`, its buffer reused: once per substep.)
fn cell_velocities(topo: &Topology, g: &Geometry, face_flux: &[f64], velocity: &mut Vec<Vec3>) {
    velocity.clear();
    velocity.extend((0..topo.cell_count()).map(|c| {
        let mut v = [0.0; 3];
        for &f in &topo.cell_faces[c] {
            let out = if topo.faces[f].owner == c { face_flux[f] } else { -face_flux[f] };
            let r = sub(g.face_centre[f], g.centre[c]);
            for d in 0..3 {
                v[d] += out * r[d];
            }
        }
        v.map(|x| x / g.volume[c])
    }));
}

/// The scene's interface motion at `t`: each vertex displaced along its column's axis (+y on
/// the box, the surface normal on an imported surface).
fn prescribed_interface(setup: &Setup, topo: &Topology, initial: &[Vec3], t: f64) -> Vec<Vec3> {
    let u = match &setup.interface {
        InterfaceMotion::Fixed => 0.0,
        InterfaceMotion::Uniform(s) => s.at(t),
    };
    (0..topo.column_count()).map(|v| motion::column_axis(topo, initial, v).map(|a| u * a)).collect()
}

/// The faces of the initial mesh that are not K-orthogonal (`cross_flux::skewed_faces`): they
/// get the cross-diffusion correction, and the pressure patterns are widened for it.
fn skewed_faces_of(setup: &Setup, topo: &Topology, g: &Geometry, fibre_volume: &[f64], frames: &[Frame]) -> Vec<bool> {
    let n = topo.cell_count();
    let roles = vec![Role::Full; n];
    let orientation = vec![setup.angle; n];
    let media = Media { fibre_volume, orientation: &orientation, frames };
    // Closed gates and vents: the skew of a face does not depend on its boundary condition.
    let openings = Openings {
        gate: vec![false; setup.gates.len()],
        vent: vec![false; setup.vents.len()],
        gate_area: vec![0.0; setup.gates.len()],
    };
    let patches = gates::patches(topo, &setup.gates, &setup.vents);
    let laws = FaceLaws::new(setup, &roles, media, 0.0, 0.0, &patches, &openings);
    skewed_faces(topo, &laws, g)
}
