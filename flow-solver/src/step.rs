//! One trial substep from the state at t to t + dt: move the mesh, update FVF and permeability,
//! solve the pressure in the full cells, and compute the face fluxes and the step limits.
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

use crate::error::FlowError;
use crate::law::{CompactionLaw, FabricLaw};
use crate::mesh::{norm, sub, Geometry, Neighbour, Topology, Vec3};
use crate::motion;
use crate::permeability::{normal_component, tensor};
use crate::pockets::Pockets;
use crate::pressure::PressureSystem;
use crate::plane_strain::FabricState;
use crate::setup::{InletDrive, InletLocation, Setup, Side, SolidModel};
use crate::solid;
use crate::state::FlowState;

/// The parts of the model that do not change in time.
pub struct Model {
    pub setup: Setup,
    pub topo: Topology,
    pub initial_nodes: Vec<Vec3>,
    /// Fibre volume of each cell (m^3), conserved.
    pub fibre_volume: Vec<f64>,
    /// Cells inside an inlet hole (not part of the porous domain).
    pub hole: Vec<bool>,
    /// Boundary faces on the inlet side.
    pub inlet_faces: Vec<usize>,
}

/// Saturation deficit below which a cell that has filled still counts as full (see `is_full`).
const REFILL_TOLERANCE: f64 = 1e-6;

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

/// The fabric's response in the pressure solve of the split.
pub(crate) enum FabricResponse<'a> {
    /// Through-thickness columns: their exact linearised response.
    Columns(FixedStress<'a>),
    /// The plane-strain solid: the same response along the node columns (y) plus along the
    /// node rows (x), both laterally confined 1D models.
    Grid { columns: FixedStress<'a>, rows: FixedStress<'a> },
}

impl FabricResponse<'_> {
    fn previous(&self) -> &[f64] {
        match self {
            FabricResponse::Columns(fs) => fs.previous,
            FabricResponse::Grid { columns, .. } => columns.previous,
        }
    }
}

/// Convergence of the pressure-fabric iteration of one substep.
pub(crate) struct SplitMonitor {
    tolerance: f64,
    height: f64,
    max_iterations: usize,
    /// Relative changes of pressure and nodes in the last iteration.
    last: (f64, f64),
}

impl SplitMonitor {
    pub(crate) fn new(setup: &Setup) -> SplitMonitor {
        let n = &setup.numerics;
        SplitMonitor { tolerance: n.solid_tolerance, height: setup.height, max_iterations: n.max_solid_iterations, last: (f64::NAN, f64::NAN) }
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

    pub(crate) fn failure(&self, time: f64) -> FlowError {
        FlowError::Solve {
            time,
            reason: format!(
                "the fixed-stress iteration between pressure and fabric did not converge in numerics.max_solid_iterations = {} \
                 (last relative changes: pressure {:e}, nodes {:e}; numerics.solid_tolerance = {:e})",
                self.max_iterations, self.last.0, self.last.1, self.tolerance
            ),
        }
    }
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
    pub geometry: Geometry,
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
        let (nodes, stress) = match (&self.setup.law, self.setup.solid) {
            // The plane-strain fabric's placement needs its state (`trial_plane_strain`); here
            // it starts unloaded on the evenly spread mesh.
            (FabricLaw::Rigid, _) | (FabricLaw::Elastic(_), SolidModel::PlaneStrain(_)) => {
                (motion::nodes_at(&self.setup, &self.topo, &self.initial_nodes, t, interface), 0.0)
            }
            (FabricLaw::Elastic(law), SolidModel::Columns) => {
                let mut ends = motion::column_ends(&self.setup, &self.topo, &self.initial_nodes, t, interface);
                let cols = solid::solve(law, self.setup.fvf0, &self.topo, &self.initial_nodes, &ends, pressure, self.interface_spring(), t)?;
                for (end, bottom) in ends.iter_mut().zip(&cols.bottom) {
                    end.0 = *bottom;
                }
                let nodes = motion::place(&self.topo, &ends, |v| &cols.fractions[v][..], &self.initial_nodes);
                let p_ref = self.setup.reference_pressure();
                (nodes, cols.total_stress.iter().fold(0.0, |m: f64, s| m.max((s - p_ref).abs())))
            }
        };
        Ok((self.checked_geometry(t, nodes, pressure)?, stress))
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
        let ends = motion::column_ends(&self.setup, &self.topo, &self.initial_nodes, state.time, &state.interface_displacement);
        let cols = solid::solve(law, self.setup.fvf0, &self.topo, &self.initial_nodes, &ends, &state.pressure, self.interface_spring(), state.time)?;
        let p_ref = self.setup.reference_pressure();
        Ok(cols.total_stress.iter().map(|s| s - p_ref).collect())
    }

    /// The geometry of `nodes`, or the collapse of the first cell whose volume is not above its
    /// fibre volume (`pressure`: the cells' pressures the nodes were placed under, for the reason).
    pub(crate) fn checked_geometry(&self, t: f64, nodes: Vec<Vec3>, pressure: &[f64]) -> Result<Geometry, FlowError> {
        let g = Geometry::new(&self.topo, nodes, self.setup.width);
        if let Some(c) = (0..self.topo.cell_count()).find(|&c| g.volume[c].is_nan() || g.volume[c] <= self.fibre_volume[c]) {
            return Err(FlowError::CellInverted {
                cell: self.topo.cell_ijk(c),
                time: t,
                volume: g.volume[c],
                fibre_volume: self.fibre_volume[c],
                squeeze: self.squeeze_of(c, &g.nodes, pressure),
            });
        }
        Ok(g)
    }

    /// How the mould wall and the interface have moved at the node column on the low-x side
    /// of cell `c` (thickness along y), and the pore pressures in the cell's column of cells.
    fn squeeze_of(&self, c: usize, nodes: &[Vec3], pressure: &[f64]) -> crate::error::Squeeze {
        let [i, _, k] = self.topo.cell_ijk(c);
        let (bottom, top) = (self.topo.node(i, 0, k), self.topo.node(i, self.topo.ny, k));
        let p_ref = self.setup.reference_pressure();
        let column_max = (0..self.topo.ny).map(|j| pressure[self.topo.cell(i, j, k)] - p_ref).fold(f64::NEG_INFINITY, f64::max);
        crate::error::Squeeze {
            height: nodes[top][1] - nodes[bottom][1],
            stroke: self.initial_nodes[top][1] - nodes[top][1],
            interface_rise: nodes[bottom][1] - self.initial_nodes[bottom][1],
            pore_pressure: pressure[c] - p_ref,
            column_max_pressure: column_max,
        }
    }

    pub fn inlet_open(&self, t: f64) -> bool {
        t >= self.setup.inlet.start - 1e-12 * self.setup.inlet.start.abs().max(1.0)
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
        let p_in = match &self.setup.inlet.drive {
            InletDrive::Pressure(s) => s.at(t_end),
            _ => f64::NAN,
        };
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
    /// the end of the step. A poro-elastic fabric is coupled to the pressure by a fixed-stress
    /// type split (DESIGN.md 3.1): the pressure solve carries the fabric's linearised pore-volume
    /// response B (p - p_k) to the change of pressure (`add_fabric_response`), then the fabric
    /// is put in equilibrium with the new pressure, until both stop changing. B is the exact
    /// Jacobian of a column with both ends held, so for 1D columns this is Newton on the
    /// monolithic system; unlike the fixed-strain staggering, it converges for incompressible
    /// resin at any step size.
    pub fn trial(
        &self,
        system: &mut PressureSystem,
        state: &FlowState,
        pockets: &Pockets,
        dt: f64,
        interface_end: &[Vec3],
    ) -> Result<Trial, FlowError> {
        let t1 = state.time + dt;
        let FabricLaw::Elastic(law) = &self.setup.law else {
            let (g, _) = self.geometry_at(t1, interface_end, &state.pressure)?;
            return self.trial_on(system, state, pockets, dt, g, None);
        };
        if let SolidModel::PlaneStrain(supports) = self.setup.solid {
            return self.trial_plane_strain(system, state, pockets, dt, interface_end, law, supports);
        }
        let mut monitor = SplitMonitor::new(&self.setup);
        let mut pressure = state.pressure.clone();
        let (mut g, mut stress) = self.geometry_at(t1, interface_end, &pressure)?;
        let cells = solid::node_column_cells(&self.topo);
        let s = &self.setup;
        let (base, corners) = if s.dim == 2 { (s.length / s.nx as f64 * s.width, 2.0) } else { (s.length / s.nx as f64 * s.width / s.nz as f64, 4.0) };
        for _ in 0..self.setup.numerics.max_solid_iterations {
            let compliance = solid::segment_compliance(law, s.fvf0, &self.topo, &self.initial_nodes, &g.nodes);
            let end_compliance = self.interface_spring().map_or(0.0, |k| k.compliance);
            let fixed_stress = FixedStress { cells: &cells, compliance: &compliance, end_compliance, weight: base / corners, previous: &pressure };
            let trial = self.trial_on(system, state, pockets, dt, g.clone(), Some(FabricResponse::Columns(fixed_stress)))?;
            let (next, next_stress) = self.geometry_at(t1, interface_end, &trial.pressure)?;
            let dp = trial.pressure.iter().zip(&pressure).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            let dx = next.nodes.iter().zip(&g.nodes).map(|(a, b)| norm(sub(*a, *b))).fold(0.0, f64::max);
            let scale = self.stress_scale(law, &trial.pressure, stress.max(next_stress));
            if monitor.converged(dp, dx, scale) {
                return Ok(trial);
            }
            pressure = trial.pressure;
            g = next;
            stress = next_stress;
        }
        Err(monitor.failure(t1))
    }

    /// The stress level of a substep: the largest |p - p_ref| or fabric stress, floored at a
    /// strain of 1e-6 (a fabric at rest has none).
    pub(crate) fn stress_scale(&self, law: &CompactionLaw, pressure: &[f64], fabric_stress: f64) -> f64 {
        let p_ref = self.setup.reference_pressure();
        let floor = 1e-6 * law.tangent(self.setup.fvf0);
        pressure.iter().map(|p| (p - p_ref).abs()).fold(fabric_stress.max(floor), f64::max)
    }

    /// The substep on the given end-of-step geometry, with the fixed-stress storage if any.
    pub(crate) fn trial_on(
        &self,
        system: &mut PressureSystem,
        state: &FlowState,
        pockets: &Pockets,
        dt: f64,
        g: Geometry,
        fixed_stress: Option<FabricResponse>,
    ) -> Result<Trial, FlowError> {
        let s = &self.setup;
        let topo = &self.topo;
        let t1 = state.time + dt;
        let n = topo.cell_count();
        let mu = s.viscosity;

        let permeability: Vec<f64> =
            (0..n).map(|c| s.permeability.principal(self.fibre_volume[c] / g.volume[c])).collect();
        let tensors: Vec<[[f64; 3]; 3]> =
            (0..n).map(|c| tensor(permeability[c], &s.anisotropy, state.orientation[c])).collect();
        // The inlet is open for a substep that starts at or after the injection start (the
        // substeps land on it); pressures are implicit, at the end of the substep.
        let open = self.inlet_open(state.time);
        let roles = self.roles(state, pockets, open, t1);

        // Resistance (Pa s / m^3 times area) from a cell's centre to face f: d / (n.K.n), with
        // the distance shortened to the sub-cell front in front cells.
        let half = |c: usize, f: usize| -> f64 {
            let kn = normal_component(&tensors[c], &g.normal[f]);
            let d = g.normal_distance(c, f);
            let d = match roles[c] {
                Role::Front { fill, .. } => 2.0 * d * fill.max(s.numerics.front_floor),
                _ => d,
            };
            d / kn
        };
        // An open hole holds its pressure on its circle, not at the centres of its cells: from
        // a face at radius r_f the circle is r_f - R0 away (negative if the face lies inside).
        let hole_offset = |c: usize, f: usize| -> Option<f64> {
            let (Role::Source { .. }, &InletLocation::Hole { centre, radius }) = (roles[c], &s.inlet.location) else {
                return None;
            };
            let mut r = crate::mesh::sub(g.face_centre[f], centre);
            if s.dim == 2 {
                r[2] = 0.0;
            }
            Some((crate::mesh::norm(r) - radius) / normal_component(&tensors[c], &g.normal[f]))
        };
        let conductance = |f: usize, a: usize, b: Option<usize>| -> f64 {
            let r = match b {
                None => half(a, f),
                Some(b) => match (hole_offset(a, f), hole_offset(b, f)) {
                    (Some(off), None) => (half(b, f) + off).max(s.numerics.front_floor * half(b, f)),
                    (None, Some(off)) => (half(a, f) + off).max(s.numerics.front_floor * half(a, f)),
                    _ => half(a, f) + half(b, f),
                },
            };
            g.area[f] / (mu * r)
        };

        let t_mid = state.time + 0.5 * dt;
        let inlet_area: f64 = self.inlet_faces.iter().map(|&f| g.area[f]).sum();
        let inlet_side = match s.inlet.location {
            InletLocation::Side(side) => Some(side),
            InletLocation::Hole { .. } => None,
        };
        let outlet = s.outlet;
        // Boundary condition of face f: Some(Ok(rate in)) or Some(Err(pressure)) or None (wall).
        let boundary = |side: Side, f: usize| -> Option<Result<f64, f64>> {
            if Some(side) == inlet_side && open {
                return Some(match &s.inlet.drive {
                    InletDrive::Velocity(u) => Ok(u.at(t_mid) * g.area[f]),
                    InletDrive::FlowRate(q) => Ok(q.at(t_mid) * g.area[f] / inlet_area),
                    InletDrive::Pressure(p) => Err(p.at(t1)),
                });
            }
            match outlet {
                Some(o) if o.side == side => Some(Err(o.pressure)),
                _ => None,
            }
        };

        // Assemble.
        system.clear();
        let mut rhs = vec![0.0; n];
        for c in 0..n {
            match roles[c] {
                Role::Full => {
                    let storage = self.pore_volume(&g, c) - self.pore_volume(&state.geometry, c);
                    rhs[c] -= storage / dt;
                }
                Role::Front { pressure, .. } | Role::Source { pressure } => {
                    system.add_diagonal(c, 1.0);
                    rhs[c] = pressure;
                }
                Role::Closed => {
                    system.add_diagonal(c, 1.0);
                    rhs[c] = state.pressure[c];
                }
            }
        }
        match &fixed_stress {
            Some(FabricResponse::Columns(fs)) => add_fabric_response(system, &mut rhs, &roles, fs, dt),
            Some(FabricResponse::Grid { columns, rows }) => {
                add_fabric_response(system, &mut rhs, &roles, columns, dt);
                add_fabric_response(system, &mut rhs, &roles, rows, dt);
            }
            None => {}
        }
        for (f, face) in topo.faces.iter().enumerate() {
            let a = face.owner;
            match face.neighbour {
                Neighbour::Cell(b) => match (roles[a], roles[b]) {
                    (Role::Full, Role::Full) => system.add_conductance(f, a, b, conductance(f, a, Some(b))),
                    (Role::Full, other) | (other, Role::Full) => {
                        let unknown = if roles[a] == Role::Full { a } else { b };
                        if let Some(p) = fixed_pressure(other) {
                            let t = conductance(f, a, Some(b));
                            system.add_diagonal(unknown, t);
                            rhs[unknown] += t * p;
                        }
                    }
                    _ => {}
                },
                Neighbour::Boundary(side) => {
                    if roles[a] != Role::Full {
                        continue;
                    }
                    match boundary(side, f) {
                        Some(Ok(q)) => rhs[a] += q,
                        Some(Err(p)) => {
                            let t = conductance(f, a, None);
                            system.add_diagonal(a, t);
                            rhs[a] += t * p;
                        }
                        None => {}
                    }
                }
            }
        }
        let pressure_side = |side: Side| {
            (Some(side) == inlet_side && open && matches!(s.inlet.drive, InletDrive::Pressure(_)))
                || outlet.is_some_and(|o| o.side == side)
        };
        self.check_reference(&roles, &pressure_side, t1)?;
        // With the fabric's response the matrix is ill-conditioned along the per-column
        // constant (B has no stiffness there): solve for the change from the previous iterate
        // so the round-off shrinks with the change.
        let base = fixed_stress.as_ref().map(|fs| fs.previous().to_vec());
        if let Some(p0) = &base {
            let product = system.multiply(p0);
            rhs.iter_mut().zip(product).for_each(|(r, m)| *r -= m);
        }
        let factor = system.solve(&mut rhs).map_err(|reason| FlowError::Solve { time: t1, reason })?;
        let pressure = match base {
            Some(p0) => rhs.iter().zip(p0).map(|(d, p)| p + d).collect(),
            None => rhs,
        };

        // Fluxes.
        let mut face_flux = vec![0.0; topo.faces.len()];
        let mut inflow = vec![0.0; n];
        let mut injection_rate = 0.0;
        let mut outflow_rate = 0.0;
        let mut inlet_p_sum = 0.0;
        let mut inlet_a_sum = 0.0;
        let mut pocket_conductance = vec![0.0; pockets.cells.len()];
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
                    let t = conductance(f, a, Some(b));
                    for (c, other) in [(a, b), (b, a)] {
                        if matches!(roles[c], Role::Front { .. }) && roles[other] != Role::Closed {
                            pocket_conductance[pockets.of_cell[c]] += t;
                        }
                    }
                    let q = t * (pressure[a] - pressure[b]);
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
                Neighbour::Boundary(side) => {
                    let bc = if matches!(roles[a], Role::Full | Role::Front { .. }) { boundary(side, f) } else { None };
                    let is_inlet = Some(side) == inlet_side;
                    let q = match bc {
                        Some(Ok(q_in)) => {
                            let t = conductance(f, a, None);
                            inlet_p_sum += (pressure[a] + q_in / t) * g.area[f];
                            inlet_a_sum += g.area[f];
                            -q_in
                        }
                        Some(Err(p)) => {
                            let front = matches!(roles[a], Role::Front { .. });
                            if !is_inlet && front {
                                0.0 // resin does not reach the vent from a front cell: air leaves there
                            } else {
                                let t = conductance(f, a, None);
                                if front {
                                    pocket_conductance[pockets.of_cell[a]] += t;
                                }
                                if is_inlet {
                                    inlet_p_sum += p * g.area[f];
                                    inlet_a_sum += g.area[f];
                                }
                                t * (pressure[a] - p)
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
            match (roles.iter().find(|r| matches!(r, Role::Source { .. })), inlet_side) {
                (Some(Role::Source { pressure }), _) => *pressure,
                (_, Some(_)) => {
                    let cells: Vec<usize> = self.inlet_faces.iter().map(|&f| topo.faces[f].owner).collect();
                    cells.iter().map(|&c| pressure[c]).sum::<f64>() / cells.len().max(1) as f64
                }
                _ => s.reference_pressure(),
            }
        };

        // Step limits from this flux field.
        // The fill of a front cell changes by at most max_fill_step per substep, both ways (a
        // front cell that empties under suction draws on its full neighbours: overflow.rs).
        let mut dt_allowed = f64::INFINITY;
        for c in 0..n {
            if let Role::Front { .. } = roles[c] {
                if inflow[c] != 0.0 {
                    dt_allowed = dt_allowed.min(s.numerics.max_fill_step * self.pore_volume(&g, c) / inflow[c].abs());
                }
            }
        }
        if let crate::setup::AirModel::IdealGas { .. } = s.air {
            for (k, members) in pockets.cells.iter().enumerate() {
                let v_air: f64 = members.iter().map(|&c| (self.pore_volume(&g, c) - state.resin[c]).max(0.0)).sum();
                if pockets.vented[k] || pocket_conductance[k] == 0.0 || v_air <= 0.0 {
                    continue;
                }
                // Isothermal pocket: dp/dt = (p / V) Q(p) with dQ/dp = -G, relaxation rate p G / V.
                let g_eff = pocket_sensitivity(topo, &roles, pockets, k, &factor, &|f, a, b| conductance(f, a, b), &|side| {
                    Some(side) == inlet_side && open && matches!(s.inlet.drive, InletDrive::Pressure(_))
                });
                let rate = pockets.pressure[k] * g_eff / v_air;
                if rate > 0.0 {
                    dt_allowed = dt_allowed.min(s.numerics.air_step / rate);
                }
            }
        }

        Ok(Trial {
            dt,
            geometry: g,
            roles,
            pressure,
            permeability,
            face_flux,
            inflow,
            injection_rate,
            outflow_rate,
            inlet_pressure,
            dt_allowed,
            fabric: None,
        })
    }

    /// Every group of full cells needs a known pressure somewhere (a front, the inlet hole, an
    /// outlet or a pressure inlet), else the mould is full and closed and the resin cannot move.
    fn check_reference(&self, roles: &[Role], pressure_side: &dyn Fn(Side) -> bool, time: f64) -> Result<(), FlowError> {
        let topo = &self.topo;
        let n = topo.cell_count();
        let mut seen = vec![false; n];
        let mut stack = Vec::new();
        for seed in 0..n {
            if roles[seed] != Role::Full || seen[seed] {
                continue;
            }
            let mut referenced = false;
            seen[seed] = true;
            stack.push(seed);
            while let Some(c) = stack.pop() {
                for &f in &topo.cell_faces[c] {
                    let face = &topo.faces[f];
                    match face.neighbour {
                        Neighbour::Boundary(side) => referenced |= pressure_side(side),
                        Neighbour::Cell(nb) => {
                            let other = if face.owner == c { nb } else { face.owner };
                            match roles[other] {
                                Role::Full if !seen[other] => {
                                    seen[other] = true;
                                    stack.push(other);
                                }
                                Role::Front { .. } | Role::Source { .. } => referenced = true,
                                _ => {}
                            }
                        }
                    }
                }
            }
            if !referenced {
                return Err(FlowError::NoPressureReference { cell: topo.cell_ijk(seed), time });
            }
        }
        Ok(())
    }
}

/// -dQ/dp_k: how much less resin flows into pocket k per pascal of its pressure, with the full
/// cells' pressures responding (one more solve with the existing factor).
fn pocket_sensitivity(
    topo: &Topology,
    roles: &[Role],
    pockets: &Pockets,
    k: usize,
    factor: &crate::pressure::Factor,
    conductance: &dyn Fn(usize, usize, Option<usize>) -> f64,
    pressure_inlet: &dyn Fn(Side) -> bool,
) -> f64 {
    let n = topo.cell_count();
    let in_pocket = |c: usize| matches!(roles[c], Role::Front { .. }) && pockets.of_cell[c] == k;
    let mut x: Vec<f64> = (0..n).map(|c| if in_pocket(c) { 1.0 } else { 0.0 }).collect();
    for (f, face) in topo.faces.iter().enumerate() {
        if let Neighbour::Cell(b) = face.neighbour {
            let a = face.owner;
            if roles[a] == Role::Full && in_pocket(b) {
                x[a] += conductance(f, a, Some(b));
            } else if roles[b] == Role::Full && in_pocket(a) {
                x[b] += conductance(f, a, Some(b));
            }
        }
    }
    factor.solve(&mut x);
    let mut g = 0.0;
    for (f, face) in topo.faces.iter().enumerate() {
        let a = face.owner;
        match face.neighbour {
            Neighbour::Cell(b) => {
                for (c, other) in [(a, b), (b, a)] {
                    if in_pocket(c) && matches!(roles[other], Role::Full | Role::Source { .. }) {
                        g += conductance(f, a, Some(b)) * (1.0 - x[other]);
                    }
                }
            }
            Neighbour::Boundary(side) => {
                if in_pocket(a) && pressure_inlet(side) {
                    g += conductance(f, a, None);
                }
            }
        }
    }
    g
}

fn fixed_pressure(role: Role) -> Option<f64> {
    match role {
        Role::Front { pressure, .. } | Role::Source { pressure } => Some(pressure),
        _ => None,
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
