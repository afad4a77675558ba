//! The face laws of one substep: the conductance of a face between two cells (Darcy, two-point,
//! sub-cell front), and what a boundary face imposes. Written over [`Real`], so the same
//! formulas give the pressure matrix (`f64`) and the Newton Jacobian's geometric part (`Dual`).

use crate::dual::Real;
use crate::gates::{Openings, Patch};
use crate::mesh::{dot, norm, sub, Geometry};
use crate::permeability::{Anisotropy, PermeabilityLaw};
use crate::setup::{InletDrive, Setup};
use crate::step::Role;

/// A cell's volume and centre.
#[derive(Clone, Copy)]
pub struct CellShape<S> {
    pub volume: S,
    pub centre: [S; 3],
}

/// A face's area, unit normal (out of its owner) and centre.
#[derive(Clone, Copy)]
pub struct FaceShape<S> {
    pub area: S,
    pub normal: [S; 3],
    pub centre: [S; 3],
}

impl CellShape<f64> {
    pub fn of(g: &Geometry, c: usize) -> CellShape<f64> {
        CellShape { volume: g.volume[c], centre: g.centre[c] }
    }
}

impl FaceShape<f64> {
    pub fn of(g: &Geometry, f: usize) -> FaceShape<f64> {
        FaceShape { area: g.area[f], normal: g.normal[f], centre: g.face_centre[f] }
    }
}

/// What a boundary face imposes on the full cell behind it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Boundary {
    /// Resin enters at this rate per unit face area (m/s).
    Inflow(f64),
    /// The pressure (Pa) is held on the face.
    Pressure(f64),
}

/// The face laws of one substep (roles, permeability, viscosity, boundary conditions).
pub struct FaceLaws<'a> {
    setup: &'a Setup,
    roles: &'a [Role],
    fibre_volume: &'a [f64],
    orientation: &'a [f64],
    t_mid: f64,
    t_end: f64,
    patches: &'a [Patch],
    openings: &'a Openings,
}

impl<'a> FaceLaws<'a> {
    /// `patches`: the gate or vent of each face; `openings`: which are open and each gate's
    /// face area (a flow-rate gate spreads its rate over it; the Jacobian takes it as fixed).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        setup: &'a Setup,
        roles: &'a [Role],
        fibre_volume: &'a [f64],
        orientation: &'a [f64],
        t_start: f64,
        dt: f64,
        patches: &'a [Patch],
        openings: &'a Openings,
    ) -> FaceLaws<'a> {
        FaceLaws {
            setup,
            roles,
            fibre_volume,
            orientation,
            t_mid: t_start + 0.5 * dt,
            t_end: t_start + dt,
            patches,
            openings,
        }
    }

    pub fn roles(&self) -> &[Role] {
        self.roles
    }

    fn law(&self, c: usize) -> (&PermeabilityLaw, &Anisotropy) {
        self.setup.material(c)
    }

    /// n . K . n of cell `c` (permeability from its fibre volume fraction) for the normal `n`.
    fn normal_permeability<S: Real>(&self, c: usize, cell: &CellShape<S>, n: [S; 3]) -> S {
        let (law, aniso) = self.law(c);
        let fvf = S::constant(self.fibre_volume[c]) / cell.volume;
        let k = fvf.chain(law.principal(fvf.value()), law.slope(fvf.value()));
        // n . K . n = K1 ((n.e1)^2 + r2 (n.e2)^2 + r3 n_z^2), e1 at the fibre angle in x-y.
        let angle = self.orientation[c];
        let (sin, cos) = if angle == 0.0 { (0.0, 1.0) } else { angle.sin_cos() };
        let along = n[0].scale(cos) + n[1].scale(sin);
        let across = n[1].scale(cos) - n[0].scale(sin);
        let v = along * along + (across * across).scale(aniso.ratio_2) + (n[2] * n[2]).scale(aniso.ratio_3);
        k * v
    }

    /// Resistance (Pa s / m^3 times area, without the viscosity) from the centre of cell `c` to
    /// the face: d / (n.K.n), the distance shortened to the sub-cell front in a front cell.
    fn half<S: Real>(&self, c: usize, cell: &CellShape<S>, face: &FaceShape<S>) -> S {
        let kn = self.normal_permeability(c, cell, face.normal);
        let d = dot(sub(face.centre, cell.centre), face.normal).abs();
        let d = match self.roles[c] {
            Role::Front { fill, .. } => d.scale(2.0 * fill.max(self.setup.numerics.front_floor)),
            _ => d,
        };
        d / kn
    }

    /// An open hole holds its pressure on its circle, not at the centres of its cells: from a
    /// face at radius r_f the circle is r_f - R0 away (negative if the face lies inside).
    fn hole_offset<S: Real>(&self, c: usize, cell: &CellShape<S>, face: &FaceShape<S>) -> Option<S> {
        let (Role::Source { .. }, Some(hole)) = (self.roles[c], &self.setup.hole) else {
            return None;
        };
        let (centre, radius) = (hole.centre, hole.radius);
        let mut r = sub(face.centre, centre.map(S::constant));
        if self.setup.dim == 2 {
            r[2] = S::constant(0.0);
        }
        Some((norm(r) - S::constant(radius)) / self.normal_permeability(c, cell, face.normal))
    }

    /// The conductance (m^3 / (Pa s)) of a face between cell `a` and cell `b` (None: a boundary
    /// face of `a`).
    pub fn conductance<S: Real>(
        &self,
        face: &FaceShape<S>,
        a: (usize, &CellShape<S>),
        b: Option<(usize, &CellShape<S>)>,
    ) -> S {
        let floor = self.setup.numerics.front_floor;
        let r = match b {
            None => self.half(a.0, a.1, face),
            Some(b) => match (self.hole_offset(a.0, a.1, face), self.hole_offset(b.0, b.1, face)) {
                (Some(off), None) => larger(self.half(b.0, b.1, face) + off, self.half(b.0, b.1, face).scale(floor)),
                (None, Some(off)) => larger(self.half(a.0, a.1, face) + off, self.half(a.0, a.1, face).scale(floor)),
                _ => self.half(a.0, a.1, face) + self.half(b.0, b.1, face),
            },
        };
        face.area / r.scale(self.setup.viscosity)
    }

    /// The gate or vent boundary face `f` belongs to.
    pub fn patch(&self, f: usize) -> Patch {
        self.patches[f]
    }

    /// The condition on boundary face `f`, or None for a wall (or a closed gate or vent). Gate
    /// and vent pressures are at the end of the substep, rates at its middle.
    pub fn boundary(&self, f: usize) -> Option<Boundary> {
        match self.patches[f] {
            Patch::Gate(i) if self.openings.gate[i] => Some(match &self.setup.gates[i].drive {
                InletDrive::Velocity(u) => Boundary::Inflow(u.at(self.t_mid)),
                InletDrive::FlowRate(q) => Boundary::Inflow(q.at(self.t_mid) / self.openings.gate_area[i]),
                InletDrive::Pressure(p) => Boundary::Pressure(p.at(self.t_end)),
            }),
            Patch::Vent(i) if self.openings.vent[i] => Some(Boundary::Pressure(self.setup.vents[i].pressure)),
            _ => None,
        }
    }
}

fn larger<S: Real>(a: S, b: S) -> S {
    if a.value() >= b.value() {
        a
    } else {
        b
    }
}
