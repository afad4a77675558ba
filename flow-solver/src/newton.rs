//! Newton on the coupled pressure-fabric system of one substep, for the through-thickness
//! columns (DESIGN.md 3.1: internal coupling by a monolithic Newton).
//!
//! Unknowns: the pressures of the full cells; the columns are eliminated exactly (for given
//! pressures each column is put in equilibrium, `solid::solve`), so the nodes are functions of
//! the pressures and Newton runs on R(p) = R(p, x(p)), the cells' mass balances. Its Jacobian
//! is dR/dp at fixed nodes (the face conductances) plus dR/dx dx/dp:
//! - dR/dx, per node moving along its column: the exact derivative of the face fluxes (areas,
//!   distances, dK/dFVF through the cell volumes, the inlet's area) and of the pore volumes,
//!   by forward-mode derivatives of the same formulas the residual evaluates (`faces.rs`).
//! - dx/dp along a column (segment compliances c_i = h_i / M_i, interface spring c_s): a unit
//!   rise of the mean pressure beside segment i changes the column's total stress by
//!   dS = c_i / (sum c + c_s), and node j moves by c_i [j > i] - (c_s + sum_{l<j} c_l) dS.
//!
//! So the convergence is quadratic (tests/newton.rs prints the rates). With
//! `numerics.steps_per_jacobian` = m > 1 the substep's first Jacobian and its LU serve m steps
//! (Shamanskii's method, Kelley, Solving Nonlinear Equations with Newton's Method, 2003, 2.3):
//! each kept-factor step costs a substitution instead of a Jacobian and a factorization.

use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::assembly::fixed_pressure;
use crate::config::FirstIterate;
use crate::cross_flux::CrossFlux;
use crate::dual::{Dual, Real};
use crate::error::FlowError;
use crate::faces::{CellShape, FaceLaws, FaceShape};
use crate::gates::Openings;
use crate::law::CompactionLaw;
use crate::mesh::{cell_volume_centre, face_area_normal_centre, norm, sub, Geometry, Neighbour, Topology, Vec3};
use crate::newton_loop::{iterate, Evaluation, NewtonConstant, NewtonProblem};
use crate::newton_system::NewtonSystem;
use crate::pockets::Pockets;
use crate::solid;
use crate::state::FlowState;
use crate::step::{ColumnWork, Model, Role, Trial};

/// Most nodes one face's conductance depends on: the corners of its two cells (3D hexahedra
/// sharing 4). A 2D face has at most 6.
const MAX_NODES: usize = 12;

/// The nodes a face's (or a cell's) equation terms depend on, where their derivatives go.
#[derive(Clone)]
struct LocalNodes {
    count: usize,
    node: [usize; MAX_NODES],
    /// The derivative slot of (this node, the owner cell) and (this node, the neighbour).
    owner: [usize; MAX_NODES],
    neighbour: [usize; MAX_NODES],
    /// Local index of each corner of the owner, the neighbour and the face.
    owner_corners: [usize; 8],
    neighbour_corners: [usize; 8],
    face_corners: [usize; 4],
}

/// The part dR/dx dx/dp of the Jacobian: its tables (built once per mesh) and work space.
pub struct ColumnJacobian {
    ny: usize,
    /// Per node column, the cells whose equations its nodes enter (sorted).
    touched: Vec<Vec<usize>>,
    /// Start of each column's block in `derivative`: (ny + 1) rows of `touched` entries.
    offset: Vec<usize>,
    faces: Vec<LocalNodes>,
    cells: Vec<LocalNodes>,
    /// Per column and segment, the cells beside the segment.
    beside: Vec<Vec<Vec<usize>>>,
    /// Per column and segment, the matrix slot of (touched[t], beside[b]) at t * len + b.
    slots: Vec<Vec<Vec<usize>>>,
    /// dR_c / ds_n, node n along its column's axis, per (column, node level, touched cell).
    derivative: Vec<f64>,
    /// Per column, its axis at the current iterate; per node, its column.
    axes: Vec<Vec3>,
    column_of: Vec<usize>,
    shapes: ShapeBuffers,
    /// Per cell, whether a term uses its shape (full, or beside a full cell).
    needed: Vec<bool>,
}

/// The Newton system of the columns: the Jacobian's pattern, factorization and tables.
pub struct ColumnNewton {
    pub system: NewtonSystem,
    jacobian: ColumnJacobian,
    rhs: Vec<f64>,
    step: Vec<f64>,
    /// Per column and segment, the compliance h / M (m/Pa) at the current iterate.
    compliance: Vec<Vec<f64>>,
    /// The columns' total stresses of the substep's last column solve (the next one's start).
    stresses: Vec<f64>,
    /// The iterates' geometry, the previous iterate's nodes and the column solve's buffers,
    /// reused from iteration to iteration (the converged geometry goes to the trial and the
    /// state's previous one comes back through `recycle`).
    geometry: Geometry,
    previous_nodes: Vec<Vec3>,
    work: ColumnWork,
    /// The gates' and vents' openings of the iterate (their buffers reused).
    openings: Openings,
    /// When recording: per trial substep, the Newton steps' largest pressure change relative
    /// to the stress level (for the convergence-rate test and studies).
    log: Option<Vec<Vec<f64>>>,
    /// When recording: where the time goes.
    pub timings: Timings,
}

/// Time spent in the parts of the columns' Newton (accumulated while recording).
#[derive(Debug, Clone, Copy, Default)]
pub struct Timings {
    /// Column equilibrium and mesh geometry (`geometry_at`).
    pub columns: Duration,
    /// Face laws, pressure equations and residual.
    pub assembly: Duration,
    /// dR/dx dx/dp.
    pub jacobian: Duration,
    /// Numeric LU and the solve.
    pub factorization: Duration,
    /// Fluxes and step limits of the converged iterate.
    pub fluxes: Duration,
    pub iterations: usize,
    /// Jacobians built and factorized (fewer than `iterations` with steps_per_jacobian > 1).
    pub factorizations: usize,
    /// Unknowns factorized together, summed over the factorizations (the rest, cells that are
    /// not full, are identity rows: `sparse_lu::CoupledLu`).
    pub factorized_unknowns: usize,
    pub trials: usize,
}

/// Adds the time since `start` to `to` when recording.
fn lap(recording: bool, start: &mut Instant, to: &mut Duration) {
    if recording {
        let now = Instant::now();
        *to += now - *start;
        *start = now;
    }
}

impl ColumnNewton {
    /// Records every trial's Newton steps from now on.
    pub fn record(&mut self) {
        self.log.get_or_insert_with(Vec::new);
    }

    pub fn log(&self) -> &[Vec<f64>] {
        self.log.as_deref().unwrap_or(&[])
    }

    /// Takes back a geometry no longer needed (the state's before a commit) as the next
    /// trial's buffers.
    pub fn recycle(&mut self, geometry: Geometry) {
        self.geometry = geometry;
    }
}

fn node_column(topo: &Topology, n: usize) -> (usize, usize) {
    topo.node_column(n)
}

impl ColumnNewton {
    /// `wide`: the pattern also holds the cells two faces apart, for the cross-diffusion
    /// correction's part of dR/dp (`cross_flux.rs`; meshes that are not K-orthogonal).
    pub fn new(topo: &Topology, wide: bool) -> Result<ColumnNewton, String> {
        let beside = solid::node_column_cells(topo);
        let columns = beside.len();
        let cell_nodes = |c: usize| topo.cell_node_array(c)[..topo.cell_node_count(c)].to_vec();
        let mut touched: Vec<Vec<usize>> = vec![Vec::new(); columns];
        for c in 0..topo.cell_count() {
            let mut near = vec![c];
            for &f in &topo.cell_faces[c] {
                let face = &topo.faces[f];
                near.push(face.owner);
                if let Neighbour::Cell(b) = face.neighbour {
                    near.push(b);
                }
            }
            for n in cell_nodes(c) {
                touched[node_column(topo, n).0].extend(&near);
            }
        }
        touched.iter_mut().for_each(|t| {
            t.sort_unstable();
            t.dedup();
        });
        let mut offset = Vec::with_capacity(columns);
        let mut total = 0;
        for t in &touched {
            offset.push(total);
            total += (topo.ny + 1) * t.len();
        }
        let slot_of = |n: usize, c: usize| -> usize {
            let (v, j) = node_column(topo, n);
            let t = touched[v].binary_search(&c).expect("a cell beside a node is touched by it");
            offset[v] + j * touched[v].len() + t
        };
        let local = |cells: &[usize], owner: usize, neighbour: Option<usize>, face_nodes: &[usize]| -> LocalNodes {
            let mut l = LocalNodes {
                count: 0,
                node: [0; MAX_NODES],
                owner: [usize::MAX; MAX_NODES],
                neighbour: [usize::MAX; MAX_NODES],
                owner_corners: [0; 8],
                neighbour_corners: [0; 8],
                face_corners: [0; 4],
            };
            for &c in cells {
                for n in cell_nodes(c) {
                    if !l.node[..l.count].contains(&n) {
                        l.node[l.count] = n;
                        l.owner[l.count] = slot_of(n, owner);
                        l.neighbour[l.count] = neighbour.map_or(usize::MAX, |b| slot_of(n, b));
                        l.count += 1;
                    }
                }
            }
            let index = |n: usize| l.node[..l.count].iter().position(|&m| m == n).expect("a corner is a local node");
            for (k, n) in cell_nodes(owner).into_iter().enumerate() {
                l.owner_corners[k] = index(n);
            }
            if let Some(b) = neighbour {
                for (k, n) in cell_nodes(b).into_iter().enumerate() {
                    l.neighbour_corners[k] = index(n);
                }
            }
            for (k, &n) in face_nodes.iter().enumerate() {
                l.face_corners[k] = index(n);
            }
            l
        };
        let faces = topo
            .faces
            .iter()
            .enumerate()
            .map(|(f, face)| {
                let face_nodes = &face.nodes[..topo.face_node_count(f)];
                match face.neighbour {
                    Neighbour::Cell(b) => local(&[face.owner, b], face.owner, Some(b), face_nodes),
                    Neighbour::Boundary(_) => local(&[face.owner], face.owner, None, face_nodes),
                }
            })
            .collect();
        let cells = (0..topo.cell_count()).map(|c| local(&[c], c, None, &[])).collect();
        let mut extra = Vec::new();
        for (v, segments) in beside.iter().enumerate() {
            for segment in segments {
                for &r in &touched[v] {
                    extra.extend(segment.iter().map(|&d| (r, d)));
                }
            }
        }
        if wide {
            extra.extend(crate::cross_flux::wide_pairs(topo));
        }
        let system = NewtonSystem::new(topo, &extra)?;
        let slots = beside
            .iter()
            .enumerate()
            .map(|(v, segments)| {
                segments
                    .iter()
                    .map(|segment| {
                        touched[v]
                            .iter()
                            .flat_map(|&r| segment.iter().map(move |&d| (r, d)))
                            .map(|(r, d)| system.slot(r, d).expect("the pattern holds the column pairs"))
                            .collect()
                    })
                    .collect()
            })
            .collect();
        let jacobian = ColumnJacobian {
            ny: topo.ny,
            touched,
            offset,
            faces,
            cells,
            beside,
            slots,
            derivative: vec![0.0; total],
            axes: vec![[0.0; 3]; columns],
            column_of: (0..topo.node_count()).map(|n| node_column(topo, n).0).collect(),
            shapes: ShapeBuffers::default(),
            needed: Vec::new(),
        };
        let n = topo.cell_count();
        Ok(ColumnNewton {
            system,
            jacobian,
            rhs: vec![0.0; n],
            step: vec![0.0; n],
            compliance: Vec::new(),
            stresses: Vec::new(),
            geometry: Geometry::default(),
            previous_nodes: Vec::new(),
            work: ColumnWork::default(),
            openings: Openings::default(),
            log: None,
            timings: Timings::default(),
        })
    }
}

/// Corners of a cell at most (a hexahedron).
const MAX_CORNERS: usize = 8;

/// The shape of one cell, differentiated with respect to its own corners (corner k moving
/// along its column's axis): computed once per cell and Jacobian, and moved into a face's
/// local numbering for each face it borders (`Dual::scattered`) instead of recomputed there.
type CornerShape<const C: usize> = CellShape<Dual<C>>;

/// The buffers of the cells' shapes for the planar (4 corners) and solid (8) meshes.
#[derive(Default)]
struct ShapeBuffers {
    planar: Vec<CornerShape<4>>,
    solid: Vec<CornerShape<MAX_CORNERS>>,
}

impl ColumnJacobian {
    /// Node `n` at its position in `g` as a dual, parameter `k` moving it along its column.
    #[inline]
    fn dual_point<const N: usize>(&self, g: &Geometry, n: usize, k: usize) -> [Dual<N>; 3] {
        let axis = self.axes[self.column_of[n]];
        let x = g.nodes[n];
        [Dual::variable(x[0], k, axis[0]), Dual::variable(x[1], k, axis[1]), Dual::variable(x[2], k, axis[2])]
    }

    /// Cell `c`'s shape with the derivatives along its corners (in `cells[c]`'s order).
    fn corner_shape<const C: usize>(&self, topo: &Topology, g: &Geometry, width: f64, c: usize) -> CornerShape<C> {
        let local = &self.cells[c];
        let mut p = [[Dual::constant(0.0); 3]; MAX_CORNERS];
        for (k, point) in p.iter_mut().enumerate().take(local.count) {
            *point = self.dual_point::<C>(g, local.node[k], k);
        }
        let (volume, centre) = cell_volume_centre(topo.dim, &p[..local.count], width);
        CellShape { volume, centre }
    }

    /// dR/ds of every face and cell term into `derivative`; N: the most nodes of a face's
    /// terms, C: the most corners of a cell; `shapes`: the cells' shapes' buffer.
    #[allow(clippy::too_many_arguments)]
    fn differentiate<const N: usize, const C: usize>(
        &mut self,
        model: &Model,
        laws: &FaceLaws,
        g: &Geometry,
        pressure: &[f64],
        dt: f64,
        shapes: &mut Vec<CornerShape<C>>,
    ) {
        let topo = &model.topo;
        let width = model.setup.width;
        let roles = laws.roles();
        let full = |c: usize| roles[c] == Role::Full;
        self.derivative.iter_mut().for_each(|d| *d = 0.0);
        // The shapes of the cells a term uses: the full cells and their neighbours.
        let unused = CellShape { volume: Dual::constant(0.0), centre: [Dual::constant(0.0); 3] };
        self.needed.clear();
        self.needed.extend((0..topo.cell_count()).map(full));
        for face in &topo.faces {
            if let Neighbour::Cell(b) = face.neighbour {
                if full(face.owner) || full(b) {
                    self.needed[face.owner] = true;
                    self.needed[b] = true;
                }
            }
        }
        shapes.clear();
        for (c, &needed) in self.needed.iter().enumerate() {
            shapes.push(if needed { self.corner_shape::<C>(topo, g, width, c) } else { unused });
        }
        let in_face = |c: usize, corners: &[usize; 8]| -> CellShape<Dual<N>> {
            let slots = &corners[..topo.cell_node_count(c)];
            let shape = &shapes[c];
            CellShape { volume: shape.volume.scattered(slots), centre: shape.centre.map(|x| x.scattered(slots)) }
        };
        for (f, face) in topo.faces.iter().enumerate() {
            let a = face.owner;
            let local = &self.faces[f];
            let b = match face.neighbour {
                Neighbour::Cell(b) => Some(b),
                Neighbour::Boundary(_) => None,
            };
            if !laws.enters_balance(a, b) {
                continue;
            }
            let count = topo.face_node_count(f);
            let mut fp = [[Dual::constant(0.0); 3]; 4];
            for (point, &k) in fp.iter_mut().zip(&local.face_corners).take(count) {
                *point = self.dual_point::<N>(g, local.node[k], k);
            }
            let (area, normal, centre) = face_area_normal_centre(topo.dim, &fp[..count], width);
            let shape = FaceShape { area, normal, centre };
            let ca = in_face(a, &local.owner_corners);
            // The term this face adds to the owner's equation (and subtracts from the neighbour's).
            let cb = b.map(|b| (b, in_face(b, &local.neighbour_corners)));
            let Some(q) = laws.outflow(f, &shape, (a, &ca), cb.as_ref().map(|(b, c)| (*b, c)), pressure) else {
                continue;
            };
            for k in 0..local.count {
                if full(a) {
                    self.derivative[local.owner[k]] += q.d[k];
                }
                if b.is_some_and(full) {
                    self.derivative[local.neighbour[k]] -= q.d[k];
                }
            }
        }
        for (c, shape) in shapes.iter().enumerate() {
            if !full(c) {
                continue;
            }
            let local = &self.cells[c];
            for k in 0..local.count {
                self.derivative[local.owner[k]] += shape.volume.d[k] / dt;
            }
        }
    }

    /// Adds dR/dx dx/dp to `system`, with the segment compliances `compliance` (m/Pa) and the
    /// interface spring's `spring` (m/Pa, 0 for a held bottom).
    fn add_to(&self, system: &mut NewtonSystem, roles: &[Role], compliance: &[Vec<f64>], spring: f64) {
        let full = |c: usize| roles[c] == Role::Full;
        for (v, touched) in self.touched.iter().enumerate() {
            let c = &compliance[v];
            let total: f64 = c.iter().sum::<f64>() + spring;
            let block = &self.derivative[self.offset[v]..self.offset[v] + (self.ny + 1) * touched.len()];
            let level = |j: usize| &block[j * touched.len()..(j + 1) * touched.len()];
            for (t, &r) in touched.iter().enumerate() {
                if !full(r) {
                    continue;
                }
                // sum_j (c_s + C_j) dR/ds_j, C_j the compliance below node j.
                let mut below = spring;
                let mut weighted = 0.0;
                for j in 0..=self.ny {
                    weighted += below * level(j)[t];
                    if j < self.ny {
                        below += c[j];
                    }
                }
                let mut above = 0.0; // sum_{j > i} dR/ds_j
                for i in (0..self.ny).rev() {
                    above += level(i + 1)[t];
                    let response = c[i] * above - c[i] / total * weighted;
                    let segment = &self.beside[v][i];
                    let share = response / segment.len() as f64;
                    for (b, &d) in segment.iter().enumerate() {
                        if full(d) {
                            system.add(self.slots[v][i][t * segment.len() + b], share);
                        }
                    }
                }
            }
        }
    }
}

/// The age of the substep's LU factor (Shamanskii's method, `numerics.steps_per_jacobian`):
/// the factor is kept for `reuse` steps, while each kept-factor step contracts.
#[derive(Default)]
struct KeptFactor {
    /// Steps solved with the current factor (0: none yet in this substep).
    age: usize,
    /// The last two step sizes.
    steps: [f64; 2],
}

impl KeptFactor {
    /// A step that shrinks the change by less than this refactors at once.
    const CONTRACTION: f64 = 0.5;

    fn fresh_needed(&self, reuse: usize) -> bool {
        // (from two steps on the factor, the last step was a kept factor's)
        let [before, last] = self.steps;
        self.age == 0 || self.age >= reuse || (self.age >= 2 && last > Self::CONTRACTION * before)
    }

    fn record(&mut self, dp: f64) {
        self.steps = [self.steps[1], dp];
    }
}

impl Model {
    /// Adds dR/dx dx/dp of the columns at geometry `g` to `system` (which holds the pressure
    /// equations' matrix).
    #[allow(clippy::too_many_arguments)]
    fn add_column_jacobian(
        &self,
        jacobian: &mut ColumnJacobian,
        system: &mut NewtonSystem,
        roles: &[Role],
        laws: &FaceLaws,
        g: &Geometry,
        pressure: &[f64],
        dt: f64,
        law: &CompactionLaw,
        compliance: &mut Vec<Vec<f64>>,
        spring: f64,
    ) {
        for (v, axis) in jacobian.axes.iter_mut().enumerate() {
            let mut column = self.topo.column_nodes(v);
            let bottom = column.next().expect("a column has nodes");
            let top = column.last().expect("a column has nodes");
            let d = sub(g.nodes[top], g.nodes[bottom]);
            *axis = d.map(|x| x / norm(d));
        }
        let mut shapes = std::mem::take(&mut jacobian.shapes);
        if self.topo.dim == 2 {
            jacobian.differentiate::<6, 4>(self, laws, g, pressure, dt, &mut shapes.planar);
        } else {
            jacobian.differentiate::<MAX_NODES, MAX_CORNERS>(self, laws, g, pressure, dt, &mut shapes.solid);
        }
        jacobian.shapes = shapes;
        solid::segment_compliance_into(
            self.setup.column_laws(law),
            self.setup.fvf0,
            &self.topo,
            &self.initial_nodes,
            &g.nodes,
            compliance,
        );
        jacobian.add_to(system, roles, compliance, spring);
    }

    /// The trial substep of the columns by Newton (module docs, `newton_loop::iterate`);
    /// `law`: the fabric's.
    pub(crate) fn trial_columns(
        &self,
        newton: &mut ColumnNewton,
        state: &FlowState,
        pockets: &Pockets,
        dt: f64,
        interface_end: &[Vec3],
        law: &CompactionLaw,
    ) -> Result<Trial, FlowError> {
        let t1 = state.time + dt;
        let open = self.inlet_open(state.time);
        let roles = self.roles(state, pockets, open, t1);
        // The start pressures, known ones set; where it is on, the extrapolated first iterate
        // (the rates are zero where the pressure was not solved, and after an event).
        let start = |extrapolated: bool| -> Vec<f64> {
            let rates = state.pressure_rate.iter().chain(std::iter::repeat(&0.0));
            let mut pressure = state.pressure.clone();
            for ((p, role), rate) in pressure.iter_mut().zip(&roles).zip(rates) {
                match fixed_pressure(*role) {
                    Some(fixed) => *p = fixed,
                    None if extrapolated => *p += rate * dt,
                    None => {}
                }
            }
            pressure
        };
        let extrapolated = self.setup.numerics.first_iterate == FirstIterate::Extrapolated
            && state.pressure_rate.iter().any(|r| *r != 0.0);
        let step = |newton: &mut ColumnNewton, first: Vec<f64>| {
            self.column_substep(newton, state, pockets, dt, interface_end, law, &roles, first)
        };
        match step(newton, start(extrapolated)) {
            // An extrapolation that overshoots (a column collapses under it, or Newton does not
            // converge from it) is no reason to fail: the substep again from its start.
            Err(_) if extrapolated => step(newton, start(false)),
            result => result,
        }
    }

    /// One trial substep's Newton from the first iterate `pressure` (known pressures set).
    #[allow(clippy::too_many_arguments)]
    fn column_substep(
        &self,
        newton: &mut ColumnNewton,
        state: &FlowState,
        pockets: &Pockets,
        dt: f64,
        interface_end: &[Vec3],
        law: &CompactionLaw,
        roles: &[Role],
        pressure: Vec<f64>,
    ) -> Result<Trial, FlowError> {
        let t1 = state.time + dt;
        let recording = newton.log.is_some();
        if let Some(log) = &mut newton.log {
            log.push(Vec::new());
            newton.timings.trials += 1;
        }
        // Warm starts only within the substep and from the state, so a substep repeated from a
        // checkpoint repeats bit for bit.
        newton.stresses.clear();
        let geometry = std::mem::take(&mut newton.geometry);
        let openings = std::mem::take(&mut newton.openings);
        let mut substep = ColumnSubstep {
            model: self,
            state,
            law,
            interface_end,
            dt,
            t1,
            spring: self.interface_spring().map_or(0.0, |k| k.compliance),
            roles: roles.to_vec(),
            newton,
            pressure,
            geometry,
            openings,
            last: None,
            factor: KeptFactor::default(),
            cross: None,
            constant: state.newton_constant.clone(),
            recording,
            clock: Instant::now(),
        };
        let outcome = iterate(&mut substep, &self.setup, "the Newton iteration on pressure and fabric columns", t1);
        let ColumnSubstep { newton, roles, pressure, geometry, openings, constant, mut clock, .. } = substep;
        if let Err(e) = outcome {
            newton.geometry = geometry;
            newton.openings = openings;
            return Err(e);
        }
        let laws = self.face_laws(state, &roles, &openings, dt);
        let mut trial = self.finish(state, pockets, &laws, dt, Arc::new(geometry), pressure, &newton.system);
        trial.newton_constant = Some(constant);
        lap(recording, &mut clock, &mut newton.timings.fluxes);
        newton.openings = openings;
        Ok(trial)
    }
}

/// The cross-diffusion correction of one substep (meshes that are not K-orthogonal) and its
/// Jacobian entries by value slot. Its inputs (the start geometry, the roles, the face laws)
/// are fixed within the substep except the gates' openings, so it is built at the first step
/// and again only when the openings change.
struct SubstepCross {
    openings: Openings,
    flux: CrossFlux,
    jacobian: Vec<(usize, f64)>,
}

impl SubstepCross {
    /// The substep's correction in `cache`, (re)built if it was made for other openings.
    fn of<'c>(
        cache: &'c mut Option<SubstepCross>,
        model: &Model,
        laws: &FaceLaws,
        state: &FlowState,
        openings: &Openings,
        system: &NewtonSystem,
    ) -> &'c SubstepCross {
        if cache.as_ref().is_some_and(|c| c.openings == *openings) {
            return cache.as_ref().expect("checked");
        }
        let flux = CrossFlux::new(&model.topo, laws, &state.geometry, &model.skewed);
        let jacobian = flux
            .jacobian()
            .into_iter()
            .filter_map(|(row, col, v)| system.slot(row, col).map(|slot| (slot, v)))
            .collect();
        cache.insert(SubstepCross { openings: openings.clone(), flux, jacobian })
    }
}

/// One substep of the columns' Newton: the iterate (pressures, and the geometry of the
/// columns in equilibrium with them) and the step's state.
struct ColumnSubstep<'a> {
    model: &'a Model,
    state: &'a FlowState,
    law: &'a CompactionLaw,
    interface_end: &'a [Vec3],
    dt: f64,
    t1: f64,
    /// The interface spring's compliance (m/Pa, 0 for a held bottom).
    spring: f64,
    roles: Vec<Role>,
    newton: &'a mut ColumnNewton,
    pressure: Vec<f64>,
    geometry: Geometry,
    /// The gates' openings at the last evaluation (the face laws borrow them; the buffers are
    /// the step's, handed back at its end).
    openings: Openings,
    /// The largest pressure change of the last step.
    last: Option<f64>,
    factor: KeptFactor,
    /// The cross-diffusion correction, built at the first step (skewed meshes).
    cross: Option<SubstepCross>,
    /// The Newton constant, from the state's.
    constant: NewtonConstant,
    recording: bool,
    clock: Instant,
}

impl NewtonProblem for ColumnSubstep<'_> {
    fn evaluate(&mut self, first: bool) -> Result<Evaluation, FlowError> {
        let model = self.model;
        let newton = &mut *self.newton;
        let stress = model.geometry_into(
            self.t1,
            self.interface_end,
            &self.pressure,
            Some(&mut newton.stresses),
            &mut newton.work,
            &mut self.geometry,
        )?;
        lap(self.recording, &mut self.clock, &mut newton.timings.columns);
        let openings = &mut self.openings;
        model.openings_into(self.state, &self.geometry, openings);
        if first {
            let laws = model.face_laws(self.state, &self.roles, openings, self.dt);
            model.check_reference(&laws, self.t1)?;
        }
        let Some(dp) = self.last else {
            return Ok(Evaluation::Ready { dp: f64::INFINITY, dx: f64::INFINITY, scale: 1.0 });
        };
        let dx =
            self.geometry.nodes.iter().zip(&newton.previous_nodes).map(|(a, b)| norm(sub(*a, *b))).fold(0.0, f64::max);
        let scale = model.stress_scale(self.law, &self.pressure, stress);
        Ok(Evaluation::Ready { dp, dx, scale })
    }

    fn step(&mut self) -> Result<(), FlowError> {
        let model = self.model;
        let (state, dt, g, pressure) = (self.state, self.dt, &self.geometry, &mut self.pressure);
        let laws = model.face_laws(state, &self.roles, &self.openings, dt);
        let ColumnNewton { system, jacobian, rhs, step, timings, compliance, previous_nodes, .. } = &mut *self.newton;
        timings.iterations += usize::from(self.recording);
        system.clear();
        rhs.iter_mut().for_each(|r| *r = 0.0);
        model.assemble(system, rhs, state, &laws, g, dt);
        // The Newton step solves J step = -(A p - b).
        system.multiply(pressure, step);
        step.iter_mut().zip(rhs.iter()).for_each(|(s, b)| *s = b - *s);
        // The cross-diffusion correction (on the substep's start geometry, so affine in the
        // pressures): in the residual, and exactly in the Jacobian.
        if model.has_skewed_faces() {
            let cross = SubstepCross::of(&mut self.cross, model, &laws, state, &self.openings, system);
            cross.flux.subtract_from(step, pressure);
            for &(slot, v) in &cross.jacobian {
                system.add(slot, v);
            }
        }
        lap(self.recording, &mut self.clock, &mut timings.assembly);
        if self.factor.fresh_needed(model.setup.numerics.steps_per_jacobian) {
            model.add_column_jacobian(
                jacobian,
                system,
                &self.roles,
                &laws,
                g,
                pressure,
                dt,
                self.law,
                compliance,
                self.spring,
            );
            lap(self.recording, &mut self.clock, &mut timings.jacobian);
            system.factorize_and_solve(step).map_err(|reason| FlowError::Solve { time: self.t1, reason })?;
            if self.recording {
                timings.factorizations += 1;
                timings.factorized_unknowns += system.coupled_count();
            }
            self.factor.age = 0;
        } else {
            system.solve_with_factor(step);
        }
        self.factor.age += 1;
        lap(self.recording, &mut self.clock, &mut timings.factorization);
        let dp = step.iter().fold(0.0, |m: f64, s| m.max(s.abs()));
        pressure.iter_mut().zip(step.iter()).for_each(|(p, s)| *p += s);
        self.factor.record(dp);
        previous_nodes.clone_from(&g.nodes);
        self.last = Some(dp);
        Ok(())
    }

    /// The columns' iterates are always admissible (an inverted column fails its evaluation).
    fn shorten(&mut self) -> bool {
        false
    }

    fn log(&mut self) -> Option<&mut Vec<f64>> {
        self.newton.log.as_mut().and_then(|log| log.last_mut())
    }

    fn constant(&mut self) -> Option<&mut NewtonConstant> {
        self.model.setup.numerics.predicted_stop.then_some(&mut self.constant)
    }
}
