//! The pressure equations of one substep, over cells and faces: per full cell, the net outflow
//! through its faces plus the rate of change of its pore volume is zero (incompressible resin,
//! Lagrangian mesh); cells at a known pressure get an identity row.

use crate::faces::{Boundary, CellShape, FaceLaws, FaceShape};
use crate::mesh::{Geometry, Neighbour};
use crate::state::FlowState;
use crate::step::{Model, Role};

/// A matrix the pressure equations are assembled into.
pub trait Assemble {
    fn add_diagonal(&mut self, cell: usize, v: f64);
    /// The conductance `t` of interior face `f` between the unknown cells `a` and `b`.
    fn add_conductance(&mut self, f: usize, a: usize, b: usize, t: f64);
}

/// The known pressure of a cell that is not an unknown (front, open inlet hole).
pub(crate) fn fixed_pressure(role: Role) -> Option<f64> {
    match role {
        Role::Front { pressure, .. } | Role::Source { pressure } => Some(pressure),
        _ => None,
    }
}

/// The conductance of face `f` on geometry `g` (`a`: its owner, `b`: its neighbour cell, None
/// on the boundary).
pub(crate) fn conductance(laws: &FaceLaws, g: &Geometry, f: usize, a: usize, b: Option<usize>) -> f64 {
    if let Some(t) = laws.static_conductance(f, a, b, g.area[f]) {
        return t;
    }
    let (ca, face) = (CellShape::of(g, a), FaceShape::of(g, f));
    match b {
        Some(b) => laws.conductance(&face, (a, &ca), Some((b, &CellShape::of(g, b)))),
        None => laws.conductance(&face, (a, &ca), None),
    }
}

impl Model {
    /// Assembles the pressure equations on the end-of-step geometry `g` into `matrix` and `rhs`
    /// (both cleared by the caller; `rhs` has one entry per cell).
    pub(crate) fn assemble(
        &self,
        matrix: &mut impl Assemble,
        rhs: &mut [f64],
        state: &FlowState,
        laws: &FaceLaws,
        g: &Geometry,
        dt: f64,
    ) {
        let roles = laws.roles();
        for (c, role) in roles.iter().enumerate() {
            match *role {
                Role::Full => rhs[c] -= (self.pore_volume(g, c) - self.pore_volume(&state.geometry, c)) / dt,
                Role::Front { pressure, .. } | Role::Source { pressure } => {
                    matrix.add_diagonal(c, 1.0);
                    rhs[c] = pressure;
                }
                Role::Closed => {
                    matrix.add_diagonal(c, 1.0);
                    rhs[c] = state.pressure[c];
                }
            }
        }
        for (f, face) in self.topo.faces.iter().enumerate() {
            let a = face.owner;
            match face.neighbour {
                Neighbour::Cell(b) => match (roles[a], roles[b]) {
                    (Role::Full, Role::Full) => matrix.add_conductance(f, a, b, conductance(laws, g, f, a, Some(b))),
                    (Role::Full, other) | (other, Role::Full) => {
                        let unknown = if roles[a] == Role::Full { a } else { b };
                        if let Some(p) = fixed_pressure(other) {
                            let t = conductance(laws, g, f, a, Some(b));
                            matrix.add_diagonal(unknown, t);
                            rhs[unknown] += t * p;
                        }
                    }
                    _ => {}
                },
                Neighbour::Boundary(_) if roles[a] == Role::Full => match laws.boundary(f) {
                    Some(Boundary::Inflow(u)) => rhs[a] += u * g.area[f],
                    Some(Boundary::Pressure(p)) => {
                        let t = conductance(laws, g, f, a, None);
                        matrix.add_diagonal(a, t);
                        rhs[a] += t * p;
                    }
                    None => {}
                },
                Neighbour::Boundary(_) => {}
            }
        }
    }
}
