//! One trial substep from the state at t to t + dt: move the mesh, update FVF and permeability,
//! solve the pressure in the full cells (`assembly.rs`, with the fabric: `newton.rs` for the
//! columns, `plane_strain/monolithic.rs` for the plane-strain solid), and compute the face fluxes
//! and the step limits (`fluxes.rs`).
//!
//! Method (control-volume fill factor, as in LIMS / PAM-RTM, cell-centred):
//! - full cells are pressure unknowns with incompressible resin: the net outflow of a cell
//!   equals minus the rate of change of its pore volume (Lagrangian mesh, flux relative to the
//!   fibres); implicit in pressure.
//! - cells that are not full are at their air pocket's pressure. Their fill grows by the flux
//!   from full neighbours (explicit in the fill). The pressure condition is placed at the front
//!   inside the front cell, at a distance fill * (cell depth) from the face (ghost-fluid style
//!   sub-cell front; floored at `front_floor`), so a straight front is exact between cell faces.
//! - the substep is limited so no cell's fill grows by more than `max_fill_step`; resin that
//!   overfills a cell is passed on downstream (overflow.rs), so the fill stays in [0, 1] and the
//!   resin volume is conserved to round-off.

use std::sync::Arc;

use petgraph::unionfind::UnionFind;

use crate::cross_flux::CrossFlux;
use crate::error::FlowError;
use crate::faces::{Boundary, FaceLaws, Media};
use crate::gates::{reached, Openings, Patch};
use crate::law::{CompactionLaw, FabricLaw};
use crate::mesh::{Geometry, Neighbour, Topology, Vec3};
use crate::motion;
use crate::newton::ColumnNewton;
use crate::newton_system::NewtonSystem;
use crate::permeability::Frame;
use crate::plane_strain::monolithic::PlaneStrainNewton;
use crate::plane_strain::FabricState;
use crate::pockets::Pockets;
use crate::pressure::PressureSystem;
use crate::setup::Setup;
use crate::setup::SolidModel;
use crate::solid;
use crate::state::FlowState;
use crate::static_faces::StaticFaces;

/// The parts of the model that do not change in time.
pub struct Model {
    pub setup: Setup,
    pub topo: Topology,
    pub initial_nodes: Vec<Vec3>,
    /// Fibre volume of each cell (m^3), conserved.
    pub fibre_volume: Vec<f64>,
    /// Cells inside an inlet hole (not part of the porous domain).
    pub hole: Vec<bool>,
    /// Boundary faces of the gates.
    pub inlet_faces: Vec<usize>,
    /// Each cell's permeability axes before its fibre angle turns them.
    pub frames: Vec<Frame>,
    /// The faces that get the cross-diffusion correction (not K-orthogonal initially).
    pub skewed: Vec<bool>,
    /// The gate or vent of each face (`Wall` for the rest).
    pub patches: Vec<Patch>,
}

/// Saturation deficit below which a cell that has filled still counts as full (see `is_full`).
const REFILL_TOLERANCE: f64 = 1e-6;

/// The linear systems of the substeps, kept from advance to advance (symbolic factorizations
/// done once per mesh).
pub struct Systems {
    /// Rigid fabric: symmetric, Cholesky.
    pub pressure: PressureSystem,
    /// The columns' Newton: unsymmetric, LU.
    pub newton: Option<ColumnNewton>,
    /// The plane-strain fabric's Newton on nodes and pressures: unsymmetric, LU.
    pub plane_strain: Option<PlaneStrainNewton>,
    /// Rigid fabric on a mesh that is not K-orthogonal: the two-point flux with its
    /// cross-diffusion correction, unsymmetric on the cells two faces apart, LU.
    pub corrected: Option<NewtonSystem>,
    /// The rigid fabric's face half-resistances while its nodes do not move.
    pub static_faces: StaticFaces,
}

/// The columns' buffers of `geometry_into`: their ends and their solution.
#[derive(Default)]
pub struct ColumnWork {
    ends: Vec<(Vec3, Vec3)>,
    columns: solid::Columns,
}

/// What a cell is during one substep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Role {
    /// Full of resin: pressure unknown.
    Full,
    /// Not full: at its pocket's pressure, filled by its full neighbours.
    Front { pressure: f64, fill: f64 },
    /// Inlet hole, open: at the inlet pressure.
    Source { pressure: f64 },
    /// Inlet hole before the injection start: no flow.
    Closed,
}

/// The result of a trial substep (nothing in the state is changed yet).
pub struct Trial {
    pub dt: f64,
    /// The state's own when the substep moves no node.
    pub geometry: Arc<Geometry>,
    pub roles: Vec<Role>,
    pub pressure: Vec<f64>,
    pub permeability: Vec<f64>,
    /// Flux through each face, out of its owner (m^3/s).
    pub face_flux: Vec<f64>,
    /// Net resin inflow of each cell (m^3/s).
    pub inflow: Vec<f64>,
    pub injection_rate: f64,
    pub outflow_rate: f64,
    pub inlet_pressure: f64,
    /// Largest dt the fill and air limits allow for this flux field.
    pub dt_allowed: f64,
    /// The plane-strain fabric at the end of the substep.
    pub fabric: Option<FabricUpdate>,
    /// The columns' Newton constant after the substep.
    pub newton_constant: Option<crate::newton_loop::NewtonConstant>,
}

/// The plane-strain fabric's Gauss points and the cells' fibre orientation after a substep.
pub struct FabricUpdate {
    pub state: FabricState,
    pub orientation: Vec<f64>,
}

impl Model {
    pub fn pore_volume(&self, g: &Geometry, c: usize) -> f64 {
        g.volume[c] - self.fibre_volume[c]
    }

    /// Geometry at time t with the given interface displacement and, for a poro-elastic fabric,
    /// in equilibrium with the cell pressures `pressure`; errors on an inverted cell. Also
    /// returns the largest total compressive stress of a column, relative to the reference
    /// pressure (0 for the rigid fabric).
    pub fn geometry_at(&self, t: f64, interface: &[Vec3], pressure: &[f64]) -> Result<(Geometry, f64), FlowError> {
        self.geometry_from(t, interface, pressure, None)
    }

    /// `geometry_at`, the columns' stresses starting from `stresses` (one per column, the last
    /// solve's: Newton's iterates change them little; empty: a cold start) and left there.
    pub(crate) fn geometry_from(
        &self,
        t: f64,
        interface: &[Vec3],
        pressure: &[f64],
        stresses: Option<&mut Vec<f64>>,
    ) -> Result<(Geometry, f64), FlowError> {
        let mut g = Geometry::default();
        let stress = self.geometry_into(t, interface, pressure, stresses, &mut ColumnWork::default(), &mut g)?;
        Ok((g, stress))
    }

    /// `geometry_from` into `g`, with the columns' buffers `work`: no allocation for the
    /// columns once the buffers have their sizes (the columns' Newton calls it every iteration).
    pub(crate) fn geometry_into(
        &self,
        t: f64,
        interface: &[Vec3],
        pressure: &[f64],
        stresses: Option<&mut Vec<f64>>,
        work: &mut ColumnWork,
        g: &mut Geometry,
    ) -> Result<f64, FlowError> {
        let stress = match (&self.setup.law, self.setup.solid) {
            // The plane-strain fabric's placement needs its state (`trial_plane_strain`); here
            // it starts unloaded on the evenly spread mesh.
            (FabricLaw::Rigid, _) | (FabricLaw::Elastic(_), SolidModel::PlaneStrain(_)) => {
                g.nodes = motion::nodes_at(&self.setup, &self.topo, &self.initial_nodes, t, interface);
                0.0
            }
            (FabricLaw::Elastic(law), SolidModel::Columns) => {
                let ColumnWork { ends, columns: cols } = work;
                motion::column_ends_into(&self.setup, &self.topo, &self.initial_nodes, t, interface, ends);
                let guess = stresses.as_deref().map(|s| &s[..]).filter(|s| s.len() == ends.len());
                solid::solve_into(
                    self.setup.column_laws(law),
                    self.setup.fvf0,
                    &self.topo,
                    &self.initial_nodes,
                    ends,
                    pressure,
                    self.interface_spring(),
                    t,
                    guess,
                    cols,
                )?;
                if let Some(s) = stresses {
                    s.clone_from(&cols.total_stress);
                }
                for (end, bottom) in ends.iter_mut().zip(&cols.bottom) {
                    end.0 = *bottom;
                }
                g.nodes.clone_from(&self.initial_nodes);
                motion::place_into(&self.topo, ends, |v| cols.column_fractions(v), &mut g.nodes);
                let p_ref = self.setup.reference_pressure();
                cols.total_stress.iter().fold(0.0, |m: f64, s| m.max((s - p_ref).abs()))
            }
        };
        g.update(&self.topo, self.setup.width);
        self.check_geometry(t, g, pressure)?;
        Ok(stress)
    }

    /// The interface compliance of the Robin condition (DESIGN.md 3.3), if the scene sets one.
    pub fn interface_spring(&self) -> Option<solid::InterfaceSpring> {
        let c = self.setup.interface_compliance;
        (c > 0.0).then(|| solid::InterfaceSpring { compliance: c, datum: self.setup.reference_pressure() })
    }

    /// Per interface vertex, the total compressive stress of its column above the reference
    /// pressure (Pa) in the state: what the Robin condition measures the traction by. Empty for
    /// the rigid fabric.
    pub fn interface_stress(&self, state: &FlowState) -> Result<Vec<f64>, FlowError> {
        let FabricLaw::Elastic(law) = &self.setup.law else {
            return Ok(Vec::new());
        };
        let ends = motion::column_ends(
            &self.setup,
            &self.topo,
            &self.initial_nodes,
            state.time,
            &state.interface_displacement,
        );
        let cols = solid::solve(
            self.setup.column_laws(law),
            self.setup.fvf0,
            &self.topo,
            &self.initial_nodes,
            &ends,
            &state.pressure,
            self.interface_spring(),
            state.time,
            None,
        )?;
        let p_ref = self.setup.reference_pressure();
        Ok(cols.total_stress.iter().map(|s| s - p_ref).collect())
    }

    /// The geometry of `nodes`, or the collapse of the first cell whose volume is not above its
    /// fibre volume (`pressure`: the cells' pressures the nodes were placed under, for the reason).
    pub(crate) fn checked_geometry(&self, t: f64, nodes: Vec<Vec3>, pressure: &[f64]) -> Result<Geometry, FlowError> {
        let g = Geometry::new(&self.topo, nodes, self.setup.width);
        self.check_geometry(t, &g, pressure)?;
        Ok(g)
    }

    /// The collapse of the first cell of `g` whose volume is not above its fibre volume, if any.
    fn check_geometry(&self, t: f64, g: &Geometry, pressure: &[f64]) -> Result<(), FlowError> {
        if let Some(c) =
            (0..self.topo.cell_count()).find(|&c| g.volume[c].is_nan() || g.volume[c] <= self.fibre_volume[c])
        {
            return Err(FlowError::CellInverted {
                cell: self.topo.cell_ijk(c),
                time: t,
                volume: g.volume[c],
                fibre_volume: self.fibre_volume[c],
                squeeze: self.squeeze_of(c, &g.nodes, pressure),
            });
        }
        Ok(())
    }

    /// How the mould wall and the interface have moved at the thinnest of the node columns
    /// that cell `c` stands on (a cell spans several: where the core bulges under one of its
    /// corners, that corner's column tells), and the pore pressures in the cell's column of cells.
    fn squeeze_of(&self, c: usize, nodes: &[Vec3], pressure: &[f64]) -> crate::error::Squeeze {
        let p_ref = self.setup.reference_pressure();
        let column_max = (0..self.topo.ny)
            .map(|j| pressure[self.topo.cell_in_layer(c, j)] - p_ref)
            .fold(f64::NEG_INFINITY, f64::max);
        let at_column = |v: usize| {
            let (bottom, top) = (self.topo.column_node(v, 0), self.topo.column_node(v, self.topo.ny));
            let axis = motion::column_axis(&self.topo, &self.initial_nodes, v);
            let along = |a: Vec3, b: Vec3| crate::mesh::dot(crate::mesh::sub(a, b), axis);
            crate::error::Squeeze {
                height: along(nodes[top], nodes[bottom]),
                initial_height: along(self.initial_nodes[top], self.initial_nodes[bottom]),
                stroke: along(self.initial_nodes[top], nodes[top]),
                interface_rise: along(nodes[bottom], self.initial_nodes[bottom]),
                pore_pressure: pressure[c] - p_ref,
                column_max_pressure: column_max,
            }
        };
        let (first, _) = self.topo.cell_column_layer(c);
        self.topo
            .cell_nodes(c)
            .into_iter()
            .map(|n| at_column(self.topo.node_column(n).0))
            .fold(at_column(first), |thinnest, s| if s.height < thinnest.height { s } else { thinnest })
    }

    /// Does any face get the cross-diffusion correction? (Not on a K-orthogonal mesh such as
    /// the box: there the substeps skip building the correction.)
    pub fn has_skewed_faces(&self) -> bool {
        self.skewed.iter().any(|&s| s)
    }

    /// Is the pressure hole (`inlet.hole`) open for a substep starting at `t`?
    pub fn inlet_open(&self, t: f64) -> bool {
        self.setup.hole.as_ref().is_some_and(|h| reached(t, h.start))
    }

    /// Which gates and vents are open for a substep starting at `state.time`, on the geometry `g`.
    pub fn openings(&self, state: &FlowState, g: &Geometry) -> Openings {
        let mut out = Openings::default();
        self.openings_into(state, g, &mut out);
        out
    }

    /// `openings` into `out`, its buffers reused (the columns' Newton asks every iteration).
    pub fn openings_into(&self, state: &FlowState, g: &Geometry, out: &mut Openings) {
        let s = &self.setup;
        out.gate_area.clear();
        out.gate_area.resize(s.gates.len(), 0.0);
        for &f in &self.inlet_faces {
            if let Patch::Gate(i) = self.patches[f] {
                out.gate_area[i] += g.area[f];
            }
        }
        out.gate.clear();
        out.gate.extend(s.gates.iter().map(|gate| gate.is_open(state.time)));
        out.vent.clear();
        out.vent.extend(
            s.vents
                .iter()
                .enumerate()
                .map(|(i, v)| v.is_open(state.time, state.vent_arrival.get(i).copied().unwrap_or(-1.0))),
        );
    }

    /// Is the cell full (saturation >= 1 - tolerance)?
    /// A cell that has filled stays full while its saturation is above 1 - REFILL_TOLERANCE: the
    /// split's linearised pore-volume change and the moved mesh's volumes differ by far more
    /// than fill_tolerance (1e-9) when the interface gives way (Robin condition), and a full
    /// cell that dropped back to the front's pressure for one substep made the pressure curve
    /// saw-toothed (drops of 5-15 % in the reference).
    pub fn is_full(&self, state: &FlowState, c: usize) -> bool {
        let tolerance = if state.fill_time[c] >= 0.0 { REFILL_TOLERANCE } else { self.setup.numerics.fill_tolerance };
        !self.hole[c] && state.resin[c] >= (1.0 - tolerance) * self.pore_volume(&state.geometry, c)
    }

    /// Roles at the start of a substep.
    pub fn roles(&self, state: &FlowState, pockets: &Pockets, open: bool, t_end: f64) -> Vec<Role> {
        let p_in = self.setup.hole.as_ref().map_or(f64::NAN, |h| h.pressure.at(t_end));
        (0..self.topo.cell_count())
            .map(|c| {
                if self.hole[c] {
                    if open {
                        Role::Source { pressure: p_in }
                    } else {
                        Role::Closed
                    }
                } else if self.is_full(state, c) {
                    Role::Full
                } else {
                    let fill = state.resin[c] / self.pore_volume(&state.geometry, c);
                    Role::Front { pressure: pockets.pressure[pockets.of_cell[c]], fill }
                }
            })
            .collect()
    }

    /// The trial substep of length `dt` from `state`, with the interface at `interface_end` at
    /// the end of the step. A poro-elastic fabric is coupled to the pressure (DESIGN.md 3.1): the
    /// columns by Newton on the coupled system (`newton.rs`), the plane-strain solid by Newton
    /// on nodes and pressures together (`plane_strain/monolithic.rs`).
    pub fn trial(
        &self,
        systems: &mut Systems,
        state: &FlowState,
        pockets: &Pockets,
        dt: f64,
        interface_end: &[Vec3],
    ) -> Result<Trial, FlowError> {
        let t1 = state.time + dt;
        let FabricLaw::Elastic(law) = &self.setup.law else {
            let g = self.rigid_geometry_at(t1, interface_end, state)?;
            let faces = &mut systems.static_faces;
            return match systems.corrected.as_mut() {
                Some(corrected) => self.trial_corrected(corrected, &mut systems.pressure, faces, state, pockets, dt, g),
                None => self.trial_on(&mut systems.pressure, faces, state, pockets, dt, g),
            };
        };
        match (self.setup.solid, systems.newton.as_mut(), systems.plane_strain.as_mut()) {
            (SolidModel::PlaneStrain(supports), _, Some(newton)) => {
                self.trial_plane_strain(newton, state, pockets, dt, interface_end, law, supports)
            }
            (SolidModel::Columns, Some(newton), _) => {
                self.trial_columns(newton, state, pockets, dt, interface_end, law)
            }
            _ => Err(FlowError::Solve {
                time: t1,
                reason: "the poro-elastic fabric needs its Newton system (FlowSolver::new builds it)".into(),
            }),
        }
    }

    /// The rigid fabric's geometry at `t1`: the state's when no node moved (no stroke, no
    /// interface motion: recomputing it was a tenth of an advance on the 1e5-cell plate).
    fn rigid_geometry_at(
        &self,
        t1: f64,
        interface_end: &[Vec3],
        state: &FlowState,
    ) -> Result<Arc<Geometry>, FlowError> {
        let nodes = motion::nodes_at(&self.setup, &self.topo, &self.initial_nodes, t1, interface_end);
        if nodes == state.geometry.nodes {
            return Ok(Arc::clone(&state.geometry));
        }
        self.checked_geometry(t1, nodes, &state.pressure).map(Arc::new)
    }

    /// The stress level of a substep: the largest |p - p_ref| or fabric stress, floored at a
    /// strain of 1e-6 (a fabric at rest has none).
    pub(crate) fn stress_scale(&self, law: &CompactionLaw, pressure: &[f64], fabric_stress: f64) -> f64 {
        let p_ref = self.setup.reference_pressure();
        let floor = 1e-6 * law.tangent(self.setup.fvf0);
        pressure.iter().map(|p| (p - p_ref).abs()).fold(fabric_stress.max(floor), f64::max)
    }

    /// The face laws of a substep on its end-of-step geometry `g`.
    pub(crate) fn face_laws<'a>(
        &'a self,
        state: &'a FlowState,
        roles: &'a [Role],
        openings: &'a Openings,
        dt: f64,
    ) -> FaceLaws<'a> {
        let media = Media { fibre_volume: &self.fibre_volume, orientation: &state.orientation, frames: &self.frames };
        FaceLaws::new(&self.setup, roles, media, state.time, dt, &self.patches, openings)
    }

    /// The roles of the substep of length `dt` from `state` and the gates' and vents'
    /// openings on its end-of-step geometry `g`: what its face laws are made of. The inlet is
    /// open for a substep that starts at or after the injection start (the substeps land on
    /// it); pressures are implicit, at the end of the substep.
    fn substep_start(&self, state: &FlowState, pockets: &Pockets, dt: f64, g: &Geometry) -> (Vec<Role>, Openings) {
        let open = self.inlet_open(state.time);
        (self.roles(state, pockets, open, state.time + dt), self.openings(state, g))
    }

    /// The substep on the given end-of-step geometry (the rigid fabric): one symmetric solve.
    pub(crate) fn trial_on(
        &self,
        system: &mut PressureSystem,
        faces: &mut StaticFaces,
        state: &FlowState,
        pockets: &Pockets,
        dt: f64,
        g: Arc<Geometry>,
    ) -> Result<Trial, FlowError> {
        let (roles, openings) = self.substep_start(state, pockets, dt, &g);
        let laws = self.face_laws(state, &roles, &openings, dt);
        let halves = faces.on(&self.topo, &g, &laws);
        let laws = laws.with_static_halves(halves);
        let cross = self.has_skewed_faces().then(|| CrossFlux::new(&self.topo, &laws, &state.geometry, &self.skewed));
        self.two_point_trial(system, state, pockets, dt, g, &laws, cross.as_ref())
    }

    /// The rigid substep by the symmetric two-point solve, with the deferred cross-diffusion
    /// correction `cross` if there is one.
    #[allow(clippy::too_many_arguments)]
    fn two_point_trial(
        &self,
        system: &mut PressureSystem,
        state: &FlowState,
        pockets: &Pockets,
        dt: f64,
        g: Arc<Geometry>,
        laws: &FaceLaws,
        cross: Option<&CrossFlux>,
    ) -> Result<Trial, FlowError> {
        let t1 = state.time + dt;
        system.clear();
        let mut rhs = vec![0.0; self.topo.cell_count()];
        self.assemble(system, &mut rhs, state, laws, &g, dt);
        self.check_reference(laws, t1)?;
        let failed = |reason| FlowError::Solve { time: t1, reason };
        // The deferred correction iterates from the two-point right-hand side (kept only then).
        let correction = cross.filter(|c| !c.is_empty()).map(|c| (c, rhs.clone()));
        let factor = system.solve(&mut rhs).map_err(failed)?;
        let pressure = match correction {
            Some((cross, two_point)) => cross.iterate(&two_point, rhs, |r| factor.solve(r)).map_err(failed)?,
            None => rhs,
        };
        Ok(self.finish(state, pockets, laws, dt, g, pressure, &factor))
    }

    /// The rigid substep with the cross-diffusion correction solved with the two-point flux in
    /// one unsymmetric system (deferred correction converges too slowly on skewed triangles:
    /// measured, a relative change of 5e-10 after 200 iterations on the triangulated strip);
    /// without corrections the symmetric solve of `trial_on`.
    #[allow(clippy::too_many_arguments)]
    fn trial_corrected(
        &self,
        corrected: &mut NewtonSystem,
        system: &mut PressureSystem,
        faces: &mut StaticFaces,
        state: &FlowState,
        pockets: &Pockets,
        dt: f64,
        g: Arc<Geometry>,
    ) -> Result<Trial, FlowError> {
        let t1 = state.time + dt;
        let (roles, openings) = self.substep_start(state, pockets, dt, &g);
        let laws = self.face_laws(state, &roles, &openings, dt);
        let halves = faces.on(&self.topo, &g, &laws);
        let laws = laws.with_static_halves(halves);
        let cross = CrossFlux::new(&self.topo, &laws, &state.geometry, &self.skewed);
        if cross.is_empty() {
            return self.two_point_trial(system, state, pockets, dt, g, &laws, None);
        }
        corrected.clear();
        let mut rhs = vec![0.0; self.topo.cell_count()];
        self.assemble(corrected, &mut rhs, state, &laws, &g, dt);
        self.check_reference(&laws, t1)?;
        // The correction is affine in the full cells' pressures: its constant part (the known
        // pressures') to the right-hand side, its slopes into the matrix.
        let known: Vec<f64> = roles.iter().map(|r| if *r == Role::Full { 0.0 } else { f64::NAN }).collect();
        cross.subtract_from(&mut rhs, &known);
        for (row, col, v) in cross.jacobian() {
            let slot = corrected.slot(row, col).ok_or_else(|| FlowError::Solve {
                time: t1,
                reason: format!("the corrected pressure system has no entry ({row}, {col})"),
            })?;
            corrected.add(slot, v);
        }
        corrected.factorize_and_solve(&mut rhs).map_err(|reason| FlowError::Solve { time: t1, reason })?;
        Ok(self.finish(state, pockets, &laws, dt, g, rhs, corrected))
    }

    /// Every group of full cells needs a known pressure somewhere (a front, the inlet hole, an
    /// outlet or a pressure inlet), else the mould is full and closed and the resin cannot move.
    /// The groups are joined face by face (a union-find in the faces' order: a traversal cell
    /// by cell took a tenth of an advance on the 1e5-cell plate); the error names the group's
    /// first cell.
    pub(crate) fn check_reference(&self, laws: &FaceLaws, time: f64) -> Result<(), FlowError> {
        let topo = &self.topo;
        let roles = laws.roles();
        let full = |c: usize| roles[c] == Role::Full;
        let n = topo.cell_count();
        let mut groups = UnionFind::<usize>::new(n);
        let mut referenced = vec![false; n];
        for (f, face) in topo.faces.iter().enumerate() {
            let a = face.owner;
            match face.neighbour {
                Neighbour::Boundary(_) => {
                    if full(a) && matches!(laws.boundary(f), Some(Boundary::Pressure(_))) {
                        referenced[a] = true;
                    }
                }
                Neighbour::Cell(b) => match (roles[a], roles[b]) {
                    (Role::Full, Role::Full) => {
                        groups.union(a, b);
                    }
                    (Role::Full, Role::Front { .. } | Role::Source { .. }) => referenced[a] = true,
                    (Role::Front { .. } | Role::Source { .. }, Role::Full) => referenced[b] = true,
                    _ => {}
                },
            }
        }
        let mut group_referenced = vec![false; n];
        for c in (0..n).filter(|&c| referenced[c]) {
            group_referenced[groups.find_mut(c)] = true;
        }
        match (0..n).find(|&c| full(c) && !group_referenced[groups.find_mut(c)]) {
            Some(cell) => Err(FlowError::NoPressureReference { cell: topo.cell_ijk(cell), time }),
            None => Ok(()),
        }
    }
}
