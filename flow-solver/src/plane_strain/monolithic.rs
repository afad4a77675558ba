//! The substep of the plane-strain fabric by a monolithic Newton on node positions and cell
//! pressures together (DESIGN.md 3.1).
//!
//! Residual: per free node component, the out-of-balance force of the cells (effective stress
//! and pore pressure, `element.rs`); per full cell, dt times its mass balance (net outflow
//! plus the rate of change of its pore volume, `assembly.rs`), in volume units so both blocks
//! scale alike. Jacobian, exact (so Newton converges quadratically: tests/newton.rs prints
//! the rates): the element stiffness (with the hypoelastic update's exact tangent);
//! the pressure's push on the nodes (minus the cell volume's derivative); the face
//! conductances; and the derivatives of the pore volumes and face fluxes (areas, distances,
//! dK/dFVF) with respect to both components of every node, by forward-mode duals over the
//! formulas the residual uses.
//!
//! Stabilisation: the nodal displacements with cell pressures (Q1-P0) do not satisfy the
//! inf-sup condition, so undrained (small dt) the pressure may checkerboard. As Rodrigo,
//! Gaspar, Hu and Zikatanov (2016) for the lowest-order pairs, each full cell's balance gets a
//! fixed-stress type term: the Laplacian of the pressure increment over the substep with the
//! coefficient h^2 / (4 M), M the drained constrained modulus: per interior face between full
//! cells, beta (dp_a - dp_b), beta = area h / (4 M), h the distance between the cell centres,
//! all at the start of the substep (the 1/4 is `numerics.pressure_stabilisation`). It is O(h^2) (vanishes with refinement) and, written as a
//! face flux, conserves the resin: the trial's face fluxes carry it.

use std::sync::Arc;

use super::{corners, element, Assembly, FabricState, Increment, Supports};
use crate::assembly::{fixed_pressure, Assemble};
use crate::dual::{Dual, Real};
use crate::error::FlowError;
use crate::faces::{CellShape, FaceLaws, FaceShape};
use crate::fluxes::Factorized;
use crate::law::CompactionLaw;
use crate::mesh::{cell_volume_centre, face_area_normal_centre, norm, sub, Geometry, Neighbour, Topology, Vec3};
use crate::newton_loop::{iterate, Evaluation, NewtonProblem};
use crate::pockets::Pockets;
use crate::sparse_lu::SparseLu;
use crate::state::FlowState;
use crate::step::{FabricUpdate, Model, Role, Trial};

/// Shortest fraction of a Newton step tried when an iterate inverts a cell.
const SHORTEST_STEP: f64 = 1.0 / 1024.0;

/// The Jacobian of the plane-strain Newton on its fixed pattern (symbolic LU once per mesh):
/// unknowns 2 per node (x, y), then one pressure per cell.
pub struct PlaneStrainNewton {
    lu: SparseLu,
    dofs: usize,
    /// When recording: per trial substep, the Newton steps' largest pressure change relative
    /// to the stress level (for the convergence-rate test and studies).
    log: Option<Vec<Vec<f64>>>,
}

impl PlaneStrainNewton {
    /// Records every trial's Newton steps from now on.
    pub fn record(&mut self) {
        self.log.get_or_insert_with(Vec::new);
    }

    pub fn log(&self) -> &[Vec<f64>] {
        self.log.as_deref().unwrap_or(&[])
    }
}

/// The displacement unknowns of a cell's corners: (x, y) of each.
fn cell_dofs(topo: &Topology, c: usize) -> [usize; 8] {
    let n = topo.cell_node_array(c);
    [2 * n[0], 2 * n[0] + 1, 2 * n[1], 2 * n[1] + 1, 2 * n[2], 2 * n[2] + 1, 2 * n[3], 2 * n[3] + 1]
}

impl PlaneStrainNewton {
    /// The pattern: within each cell all corner components and the cell's pressure; per face,
    /// the pressures beside it against each other and against the corners of both cells.
    pub fn new(topo: &Topology) -> Result<PlaneStrainNewton, String> {
        if topo.dim != 2 {
            return Err("the plane-strain solid needs a 2D mesh".into());
        }
        let dofs = 2 * topo.node_count();
        let p = |c: usize| dofs + c;
        let mut entries = Vec::new();
        for c in 0..topo.cell_count() {
            let d = cell_dofs(topo, c);
            for &r in &d {
                entries.extend(d.iter().map(|&k| (r, k)));
                entries.push((r, p(c)));
                entries.push((p(c), r));
            }
        }
        for face in &topo.faces {
            let mut cells = vec![face.owner];
            if let Neighbour::Cell(b) = face.neighbour {
                cells.push(b);
                entries.push((p(face.owner), p(b)));
                entries.push((p(b), p(face.owner)));
            }
            for &row in &cells {
                for &c in &cells {
                    entries.extend(cell_dofs(topo, c).map(|k| (p(row), k)));
                }
            }
        }
        let lu = SparseLu::new(dofs + topo.cell_count(), entries)?;
        Ok(PlaneStrainNewton { lu, dofs, log: None })
    }
}

/// The pressure equations into the Jacobian's pressure rows (times dt) and their residual
/// dt (A p) (the right-hand side is taken off afterwards).
struct PressureRows<'a> {
    lu: &'a mut SparseLu,
    dofs: usize,
    dt: f64,
    pressure: &'a [f64],
    residual: &'a mut [f64],
}

impl Assemble for PressureRows<'_> {
    fn add_diagonal(&mut self, c: usize, v: f64) {
        self.lu.add_at(self.dofs + c, self.dofs + c, self.dt * v);
        self.residual[c] += self.dt * v * self.pressure[c];
    }

    fn add_conductance(&mut self, _f: usize, a: usize, b: usize, t: f64) {
        for (r, o) in [(a, b), (b, a)] {
            self.lu.add_at(self.dofs + r, self.dofs + r, self.dt * t);
            self.lu.add_at(self.dofs + r, self.dofs + o, -self.dt * t);
            self.residual[r] += self.dt * t * (self.pressure[r] - self.pressure[o]);
        }
    }
}

/// The pressures' response to a change of the pressure equations' right-hand side, with the
/// fabric responding: the last factor of the coupled Jacobian (the air's step limit).
struct CoupledResponse<'a> {
    lu: &'a SparseLu,
    dofs: usize,
    dt: f64,
}

impl Factorized for CoupledResponse<'_> {
    fn solve(&self, x: &mut [f64]) {
        let mut full = vec![0.0; self.dofs + x.len()];
        full[self.dofs..].iter_mut().zip(x.iter()).for_each(|(f, v)| *f = self.dt * v);
        self.lu.solve_with_last_factor(&mut full);
        x.copy_from_slice(&full[self.dofs..]);
    }
}

/// What an evaluation keeps for the step and the result.
struct Evaluated {
    assembly: Assembly,
    geometry: Geometry,
    /// Out-of-balance forces (free components; 0 at prescribed ones), then dt times the
    /// cells' balances.
    residual: Vec<f64>,
}

/// The last Newton step: where it started, its direction (displacements, then pressures), and
/// the fraction of it taken.
struct LastStep {
    nodes: Vec<Vec3>,
    pressure: Vec<f64>,
    delta: Vec<f64>,
    length: f64,
}

/// One substep's Newton problem.
struct Substep<'a> {
    model: &'a Model,
    state: &'a FlowState,
    law: &'a CompactionLaw,
    newton: &'a mut PlaneStrainNewton,
    increment: Increment<'a>,
    roles: &'a [Role],
    dt: f64,
    fixed: Vec<Option<f64>>,
    /// Per face, the stabilisation coefficient beta (m^3/Pa; 0 unless both cells are full).
    stabilisation: Vec<f64>,
    nodes: Vec<Vec3>,
    pressure: Vec<f64>,
    last: Option<LastStep>,
    evaluated: Option<Evaluated>,
}

impl Substep<'_> {
    fn t1(&self) -> f64 {
        self.state.time + self.dt
    }

    /// The stabilisation's face term beta (dp_a - dp_b) of face `f` (volume, out of the owner).
    fn stabilised_volume(&self, f: usize) -> Option<(usize, usize, f64)> {
        let beta = self.stabilisation[f];
        let Neighbour::Cell(b) = self.model.topo.faces[f].neighbour else {
            return None;
        };
        let a = self.model.topo.faces[f].owner;
        let increment = |c: usize| self.pressure[c] - self.state.pressure[c];
        (beta > 0.0).then(|| (a, b, beta * (increment(a) - increment(b))))
    }

    fn place(&mut self) {
        let Some(last) = &self.last else {
            return;
        };
        let dofs = self.newton.dofs;
        self.nodes = last
            .nodes
            .iter()
            .enumerate()
            .map(|(n, x)| [x[0] + last.length * last.delta[2 * n], x[1] + last.length * last.delta[2 * n + 1], x[2]])
            .collect();
        self.pressure = last.pressure.iter().zip(&last.delta[dofs..]).map(|(p, d)| p + last.length * d).collect();
    }

    /// The Jacobian at the evaluated iterate `ev` into the LU's values (the pressure rows'
    /// conductances are there from `evaluate`).
    fn jacobian(&mut self, ev: &Evaluated) {
        let topo = &self.model.topo;
        let dofs = self.newton.dofs;
        let fixed = &self.fixed;
        for t in &ev.assembly.triplets {
            if fixed[t.row].is_none() && fixed[t.col].is_none() {
                self.newton.lu.add_at(t.row, t.col, t.val);
            }
        }
        // Prescribed components: identity rows at the stiffness level (decoupled: their
        // columns are left out above).
        for d in (0..dofs).filter(|&d| fixed[d].is_some()) {
            self.newton.lu.add_at(d, d, ev.assembly.stiffness_level.max(1.0));
        }
        let width = self.model.setup.width;
        for c in (0..topo.cell_count()).filter(|&c| self.roles[c] == Role::Full) {
            let push = element::pressure_push(&corners(topo, &self.nodes, c), width);
            for (k, dof) in cell_dofs(topo, c).into_iter().enumerate() {
                if fixed[dof].is_none() {
                    self.newton.lu.add_at(dof, dofs + c, push[k]);
                }
            }
        }
        let openings = self.model.openings(self.state, &ev.geometry);
        let laws = self.model.face_laws(self.state, self.roles, &openings, self.dt);
        self.differentiate(&laws, &ev.geometry);
    }

    /// The derivatives of the pressure rows with respect to the free node components.
    fn differentiate(&mut self, laws: &FaceLaws, g: &Geometry) {
        let topo = &self.model.topo;
        let width = self.model.setup.width;
        let roles = self.roles;
        let full = |c: usize| roles[c] == Role::Full;
        let dofs = self.newton.dofs;
        for (f, face) in topo.faces.iter().enumerate() {
            let a = face.owner;
            let b = match face.neighbour {
                Neighbour::Cell(b) => Some(b),
                Neighbour::Boundary(_) => None,
            };
            if !laws.enters_balance(a, b) {
                continue;
            }
            let local = LocalNodes::of(topo, a, b);
            let pts: [[Dual<12>; 3]; 6] = local.duals(g);
            let fp = [local.index(face.nodes[0]), local.index(face.nodes[1])].map(|k| pts[k]);
            let (area, normal, centre) = face_area_normal_centre(2, &fp, width);
            let shape = FaceShape { area, normal, centre };
            let ca = local.cell(topo, &pts, a, width);
            let cb = b.map(|b| (b, local.cell(topo, &pts, b, width)));
            let Some(q) = laws.outflow(f, &shape, (a, &ca), cb.as_ref().map(|(b, c)| (*b, c)), &self.pressure) else {
                continue;
            };
            for k in 0..2 * local.count {
                let dof = 2 * local.node[k / 2] + k % 2;
                if self.fixed[dof].is_some() {
                    continue;
                }
                if full(a) {
                    self.newton.lu.add_at(dofs + a, dof, self.dt * q.d[k]);
                }
                if let Some(b) = b.filter(|&b| full(b)) {
                    self.newton.lu.add_at(dofs + b, dof, -self.dt * q.d[k]);
                }
            }
        }
        for c in (0..topo.cell_count()).filter(|&c| full(c)) {
            let local = LocalNodes::of(topo, c, None);
            let pts: [[Dual<12>; 3]; 6] = local.duals(g);
            let volume = local.cell(topo, &pts, c, width).volume;
            for k in 0..2 * local.count {
                let dof = 2 * local.node[k / 2] + k % 2;
                if self.fixed[dof].is_none() {
                    self.newton.lu.add_at(dofs + c, dof, volume.d[k]);
                }
            }
        }
    }
}

/// The corners of one or two neighbouring cells, numbered locally for the duals.
struct LocalNodes {
    count: usize,
    node: [usize; 6],
}

impl LocalNodes {
    fn of(topo: &Topology, a: usize, b: Option<usize>) -> LocalNodes {
        let mut l = LocalNodes { count: 0, node: [0; 6] };
        for c in std::iter::once(a).chain(b) {
            for &n in &topo.cell_node_array(c)[..4] {
                if !l.node[..l.count].contains(&n) {
                    l.node[l.count] = n;
                    l.count += 1;
                }
            }
        }
        l
    }

    fn index(&self, n: usize) -> usize {
        self.node[..self.count].iter().position(|&m| m == n).expect("a face's nodes are its cells' corners")
    }

    /// The local nodes as duals: derivative 2k along x and 2k + 1 along y of node k.
    fn duals(&self, g: &Geometry) -> [[Dual<12>; 3]; 6] {
        let mut pts = [[Dual::constant(0.0); 3]; 6];
        for k in 0..self.count {
            let x = g.nodes[self.node[k]];
            pts[k] = [Dual::variable(x[0], 2 * k, 1.0), Dual::variable(x[1], 2 * k + 1, 1.0), Dual::constant(x[2])];
        }
        pts
    }

    fn cell(&self, topo: &Topology, pts: &[[Dual<12>; 3]; 6], c: usize, width: f64) -> CellShape<Dual<12>> {
        let n = topo.cell_node_array(c);
        let p = [0, 1, 2, 3].map(|k| pts[self.index(n[k])]);
        let (volume, centre) = cell_volume_centre(2, &p, width);
        CellShape { volume, centre }
    }
}

impl NewtonProblem for Substep<'_> {
    fn evaluate(&mut self, first: bool) -> Result<Evaluation, FlowError> {
        let model = self.model;
        let t1 = self.t1();
        let p_ref = model.setup.reference_pressure();
        let dp: Vec<f64> = self.pressure.iter().map(|p| p - p_ref).collect();
        let assembly = match self.increment.assemble(&self.nodes, &dp) {
            Ok(a) => a,
            Err((cell, det)) => {
                let cell = model.topo.cell_ijk(cell);
                return Ok(Evaluation::Inadmissible(FlowError::FabricInverted { cell, time: t1, det }));
            }
        };
        let geometry = match model.checked_geometry(t1, self.nodes.clone(), &self.pressure) {
            Ok(g) => g,
            Err(e) => return Ok(Evaluation::Inadmissible(e)),
        };
        let openings = model.openings(self.state, &geometry);
        let laws = model.face_laws(self.state, self.roles, &openings, self.dt);
        if first {
            model.check_reference(&laws, t1)?;
        }
        let dofs = self.newton.dofs;
        let cells = model.topo.cell_count();
        let mut residual = vec![0.0; dofs + cells];
        for (d, (r, a)) in residual.iter_mut().zip(&assembly.residual).enumerate() {
            if self.fixed[d].is_none() {
                *r = *a;
            }
        }
        self.newton.lu.clear();
        let mut rhs = vec![0.0; cells];
        let mut rows = PressureRows {
            lu: &mut self.newton.lu,
            dofs,
            dt: self.dt,
            pressure: &self.pressure,
            residual: &mut residual[dofs..],
        };
        model.assemble(&mut rows, &mut rhs, self.state, &laws, &geometry, self.dt);
        residual[dofs..].iter_mut().zip(&rhs).for_each(|(r, b)| *r -= self.dt * b);
        for f in 0..model.topo.faces.len() {
            if let Some((a, b, v)) = self.stabilised_volume(f) {
                residual[dofs + a] += v;
                residual[dofs + b] -= v;
                let beta = self.stabilisation[f];
                for (r, o) in [(a, b), (b, a)] {
                    self.newton.lu.add_at(dofs + r, dofs + r, beta);
                    self.newton.lu.add_at(dofs + r, dofs + o, -beta);
                }
            }
        }
        let stress_level = assembly.points.iter().flat_map(|p| p.stress).fold(0.0f64, |m, v| m.max(v.abs()));
        let scale = model.stress_scale(self.law, &self.pressure, stress_level);
        let (dp, dx) = match &self.last {
            Some(last) => (
                last.length * last.delta[dofs..].iter().fold(0.0f64, |m, v| m.max(v.abs())),
                self.nodes.iter().zip(&last.nodes).map(|(a, b)| norm(sub(*a, *b))).fold(0.0, f64::max),
            ),
            None => (f64::INFINITY, f64::INFINITY),
        };
        self.evaluated = Some(Evaluated { assembly, geometry, residual });
        Ok(Evaluation::Ready { dp, dx, scale })
    }

    fn step(&mut self) -> Result<(), FlowError> {
        let ev = self.evaluated.take().expect("a step follows an evaluation");
        self.jacobian(&ev);
        let mut delta: Vec<f64> = ev.residual.iter().map(|r| -r).collect();
        let time = self.t1();
        let solved = self.newton.lu.factorize_and_solve(&mut delta).and_then(|()| {
            let finite = delta.iter().all(|v| v.is_finite());
            finite.then_some(()).ok_or_else(|| "singular Jacobian (a mechanism: check the supports)".to_string())
        });
        solved.map_err(|reason| FlowError::Solve {
            time,
            reason: format!("plane-strain fabric and pressure (Newton): {reason}"),
        })?;
        self.last = Some(LastStep { nodes: self.nodes.clone(), pressure: self.pressure.clone(), delta, length: 1.0 });
        self.place();
        Ok(())
    }

    fn shorten(&mut self) -> bool {
        match &mut self.last {
            Some(last) if last.length > SHORTEST_STEP => last.length *= 0.5,
            _ => return false,
        }
        self.place();
        true
    }

    fn log(&mut self) -> Option<&mut Vec<f64>> {
        self.newton.log.as_mut().and_then(|log| log.last_mut())
    }
}

impl Model {
    /// The trial substep of the plane-strain fabric by Newton on nodes and pressures (module
    /// docs); `law`: the fabric's.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn trial_plane_strain(
        &self,
        newton: &mut PlaneStrainNewton,
        state: &FlowState,
        pockets: &Pockets,
        dt: f64,
        interface_end: &[Vec3],
        law: &CompactionLaw,
        supports: Supports,
    ) -> Result<Trial, FlowError> {
        let (s, t1) = (&self.setup, state.time + dt);
        let open = self.inlet_open(state.time);
        let roles = self.roles(state, pockets, open, t1);
        let mut substep = self.plane_strain_substep(newton, state, dt, interface_end, law, supports, &roles);
        if let Some(log) = &mut substep.newton.log {
            log.push(Vec::new());
        }
        iterate(&mut substep, s, "the Newton iteration on the plane-strain fabric and pressure", t1)?;
        let ev = substep.evaluated.take().expect("a converged iterate is evaluated");
        let flux_changes: Vec<_> =
            (0..self.topo.faces.len()).filter_map(|f| substep.stabilised_volume(f).map(|v| (f, v))).collect();
        let Substep { newton, increment, pressure, .. } = substep;
        increment.warn_past_limit(ev.assembly.min_stretch);
        let openings = self.openings(state, &ev.geometry);
        let laws = self.face_laws(state, &roles, &openings, dt);
        let response = CoupledResponse { lu: &newton.lu, dofs: newton.dofs, dt };
        let mut trial = self.finish(state, pockets, &laws, dt, Arc::new(ev.geometry), pressure, &response);
        // The stabilisation's volumes as face fluxes, so each cell's resin follows its pore volume.
        for (f, (a, b, v)) in flux_changes {
            trial.face_flux[f] += v / dt;
            trial.inflow[a] -= v / dt;
            trial.inflow[b] += v / dt;
        }
        let orientation = state.orientation.iter().zip(&ev.assembly.rotation).map(|(a, r)| a + r).collect();
        trial.fabric = Some(FabricUpdate { state: FabricState { points: ev.assembly.points }, orientation });
        Ok(trial)
    }

    /// The Newton problem of the substep of length `dt` from `state` with the cells' `roles`.
    #[allow(clippy::too_many_arguments)]
    fn plane_strain_substep<'a>(
        &'a self,
        newton: &'a mut PlaneStrainNewton,
        state: &'a FlowState,
        dt: f64,
        interface_end: &[Vec3],
        law: &'a CompactionLaw,
        supports: Supports,
        roles: &'a [Role],
    ) -> Substep<'a> {
        let s = &self.setup;
        let t1 = state.time + dt;
        let increment = Increment {
            topo: &self.topo,
            law,
            fvf0: s.fvf0,
            width: s.width,
            supports,
            initial: &self.initial_nodes,
            start: &state.geometry.nodes,
            start_state: &state.fabric,
            time: t1,
        };
        let fixed = increment.prescribed(s.stroke.travel(t1), interface_end);
        let nodes = increment.guess(&fixed);
        let mut pressure = state.pressure.clone();
        for (p, role) in pressure.iter_mut().zip(roles) {
            if let Some(known) = fixed_pressure(*role) {
                *p = known;
            }
        }
        let stabilisation = self.stabilisation(law, state, roles);
        Substep {
            model: self,
            state,
            law,
            newton,
            increment,
            roles,
            dt,
            fixed,
            stabilisation,
            nodes,
            pressure,
            last: None,
            evaluated: None,
        }
    }

    /// Per face, the stabilisation coefficient area h / (4 M) between two full cells (module
    /// docs), on the substep's start geometry.
    fn stabilisation(&self, law: &CompactionLaw, state: &FlowState, roles: &[Role]) -> Vec<f64> {
        let g = &state.geometry;
        self.topo
            .faces
            .iter()
            .enumerate()
            .map(|(f, face)| match face.neighbour {
                Neighbour::Cell(b) if roles[face.owner] == Role::Full && roles[b] == Role::Full => {
                    let a = face.owner;
                    let fvf = 0.5 * (self.fibre_volume[a] / g.volume[a] + self.fibre_volume[b] / g.volume[b]);
                    let h = g.normal_distance(a, f) + g.normal_distance(b, f);
                    self.setup.numerics.pressure_stabilisation * g.area[f] * h / law.tangent(fvf)
                }
                _ => 0.0,
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use super::*;
    use crate::law::FabricLaw;
    use crate::setup::{Setup, SolidModel};
    use crate::solver::FlowSolver;

    fn ready(e: Result<Evaluation, FlowError>) {
        assert!(matches!(e.expect("evaluates"), Evaluation::Ready { .. }), "an admissible iterate");
    }

    /// The Jacobian in the LU's values, dense.
    fn dense(lu: &SparseLu, n: usize) -> Vec<Vec<f64>> {
        let mut j = vec![vec![0.0; n]; n];
        let (col_ptr, rows) = lu.structure();
        for c in 0..n {
            for k in col_ptr[c]..col_ptr[c + 1] {
                j[rows[k]][c] = lu.values()[k];
            }
        }
        j
    }

    fn largest(v: &[f64]) -> f64 {
        v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
    }

    /// Issue 11: the monolithic Jacobian is the derivative of the residual it is the Jacobian
    /// of, column by column, on the plane-strain reference's substep from t = 0.69 s (rigid
    /// bed, the front two cells into the layer), at its first Newton iterate: the substep
    /// whose steps 4.0e-3, 7.0e-8, 1.1e-13 gave the lowest observed order (1.22) in
    /// tests/newton.rs. Central differences, step 1e-7 of each unknown's magnitude
    /// (coordinates: at least 1e-7 of a cell height; pressures: 1e-7 of the stress level):
    /// truncation (h/L)^2 ~ 1e-10, the residual's round-off ~ 1e-16 / 1e-7 amplified by the
    /// cancellation of the volumes (coordinates ~0.2 m, cells ~1e-3 m) ~ 1e-7; bound 1e-6 of
    /// the row's largest entry, each column scaled by its unit (a cell height, the stress
    /// level). Measured: largest disagreement 8.8e-9.
    /// Then the residual along the Newton step d, r(x + t d) - (1 - t) r(x) (zero for a linear
    /// residual and an exact Jacobian), falls 4x per halving of t (quadratic) down to the
    /// round-off of the forces: measured, pressure rows 5.5e-19, 1.3e-19, 3.3e-20, 6.9e-21
    /// for t = 1, 1/2, 1/4, 1/8; force rows 4.6e-10, 1.4e-10, 3.1e-11 (N), then the floor
    /// 4e-11. So the third step's 1e-13 is the quadratic remainder near round-off, not a
    /// missing term.
    #[test]
    fn the_jacobian_is_the_derivative_of_the_residual_beside_the_front() {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../cases/sandwich/reference-plane-strain.toml");
        let setup = Setup::from_scene(&path, "flow").expect("plane-strain reference loads");
        let mut solver = FlowSolver::new(setup).expect("solver builds");
        let rest = vec![[0.0; 3]; solver.topology().nx + 1];
        for w in 1..=69 {
            solver.advance_to(w as f64 * 0.01, &rest).expect("advance");
        }
        let (model, state, pockets) = solver.parts();
        let FabricLaw::Elastic(law) = &model.setup.law else { panic!("an elastic fabric") };
        let SolidModel::PlaneStrain(supports) = model.setup.solid else { panic!("the plane-strain solid") };
        let topo = &model.topo;
        let mut newton = PlaneStrainNewton::new(topo).expect("pattern");
        let dt = state.dt_hint.min(0.01);
        let roles = model.roles(state, &pockets, model.inlet_open(state.time), state.time + dt);
        let full = roles.iter().filter(|r| **r == Role::Full).count();
        assert!(full > 0 && full < topo.cell_count(), "a front inside the layer: {full} full cells");
        let mut s = model.plane_strain_substep(&mut newton, state, dt, &rest, law, supports, &roles);
        ready(s.evaluate(true));
        s.step().expect("a Newton step");
        ready(s.evaluate(false));
        let ev = s.evaluated.take().expect("evaluated");
        s.jacobian(&ev);
        let dofs = s.newton.dofs;
        let n = dofs + topo.cell_count();
        let jac = dense(&s.newton.lu, n);
        let mut d: Vec<f64> = ev.residual.iter().map(|r| -r).collect();
        s.newton.lu.factorize_and_solve(&mut d).expect("the Newton step");
        let cell_height = model.setup.height / topo.ny as f64;
        let stress = model.stress_scale(law, &s.pressure, 0.0);
        let unit = |k: usize| if k < dofs { cell_height } else { stress };
        let (nodes, pressure) = (s.nodes.clone(), s.pressure.clone());
        let free: Vec<usize> =
            (0..n).filter(|&k| if k < dofs { s.fixed[k].is_none() } else { roles[k - dofs] == Role::Full }).collect();
        // The residual at nodes + t d_nodes, pressure + t d_pressure.
        let residual_at = |s: &mut Substep, d: &[f64], t: f64| {
            s.nodes =
                nodes.iter().enumerate().map(|(m, x)| [x[0] + t * d[2 * m], x[1] + t * d[2 * m + 1], x[2]]).collect();
            s.pressure = pressure.iter().zip(&d[dofs..]).map(|(p, v)| p + t * v).collect();
            ready(s.evaluate(false));
            s.evaluated.take().expect("evaluated").residual
        };
        let mut fd = vec![vec![0.0; n]; n];
        for &k in &free {
            let mut e = vec![0.0; n];
            e[k] = if k < dofs {
                1e-7 * nodes[k / 2][k % 2].abs().max(cell_height)
            } else {
                1e-7 * pressure[k - dofs].abs().max(stress)
            };
            let (plus, minus) = (residual_at(&mut s, &e, 1.0), residual_at(&mut s, &e, -1.0));
            for r in 0..n {
                fd[r][k] = (plus[r] - minus[r]) / (2.0 * e[k]);
            }
        }
        let name = |k: usize| {
            if k < dofs {
                let node = k / 2;
                let (i, j) = (node % (topo.nx + 1), node / (topo.nx + 1));
                format!("node ({i}, {j}) {}", ["x", "y"][k % 2])
            } else {
                format!("cell {:?} {:?}", topo.cell_ijk(k - dofs), roles[k - dofs])
            }
        };
        let mut worst = 0.0f64;
        let mut disagreements = 0;
        for &r in &free {
            let scale = free.iter().map(|&k| (jac[r][k] * unit(k)).abs()).fold(0.0, f64::max);
            for &k in &free {
                let error = (fd[r][k] - jac[r][k]).abs() * unit(k) / scale;
                worst = worst.max(error);
                if error > 1e-6 {
                    disagreements += 1;
                    println!(
                        "row {} col {}: Jacobian {:.9e}, differences {:.9e}, relative {error:.2e}",
                        name(r),
                        name(k),
                        jac[r][k],
                        fd[r][k]
                    );
                }
            }
        }
        println!("{} unknowns, largest disagreement {worst:.2e} of the row's largest entry", free.len());
        assert_eq!(disagreements, 0, "entries where the Jacobian and the differences disagree (listed above)");
        // The residual along the Newton step.
        let remainder: Vec<(f64, f64)> = [1.0, 0.5, 0.25, 0.125]
            .map(|t| {
                let rt = residual_at(&mut s, &d, t);
                let rho: Vec<f64> = rt.iter().zip(&ev.residual).map(|(a, b)| a - (1.0 - t) * b).collect();
                println!(
                    "t = {t}: remainder, force rows {:.3e} N, pressure rows {:.3e} m^3",
                    largest(&rho[..dofs]),
                    largest(&rho[dofs..])
                );
                (largest(&rho[..dofs]), largest(&rho[dofs..]))
            })
            .to_vec();
        // Order > 1.8 per halving (2^1.8 = 3.48) on the pressure rows, far above their
        // round-off; the force rows' first halving, 10x above their floor (~4e-11 N).
        for w in remainder.windows(2) {
            assert!(w[0].1 / w[1].1 > 3.48, "the pressure rows' remainder is quadratic in the step: {remainder:?}");
        }
        assert!(remainder[0].0 / remainder[1].0 > 2.0f64.powf(1.5), "the force rows' remainder: {remainder:?}");
    }
}
