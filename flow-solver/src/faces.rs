//! The face laws of one substep: the conductance of a face between two cells (Darcy, two-point,
//! sub-cell front), and what a boundary face imposes. Written over [`Real`], so the same
//! formulas give the pressure matrix (`f64`) and the Newton Jacobian's geometric part (`Dual`).

use crate::assembly::fixed_pressure;
use crate::dual::Real;
use crate::gates::{Openings, Patch};
use crate::mesh::{dot, norm, sub, Geometry, Vec3};
use crate::permeability::{Frame, Ratio};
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

/// What the permeability of each cell is made of: its fibre volume (m^3), fibre angle (rad)
/// and principal frame.
#[derive(Clone, Copy)]
pub struct Media<'a> {
    pub fibre_volume: &'a [f64],
    pub orientation: &'a [f64],
    pub frames: &'a [Frame],
}

/// The face laws of one substep (roles, permeability, viscosity, boundary conditions).
pub struct FaceLaws<'a> {
    setup: &'a Setup,
    roles: &'a [Role],
    media: Media<'a>,
    t_mid: f64,
    t_end: f64,
    patches: &'a [Patch],
    openings: &'a Openings,
    /// The full cells' half-resistances per face (owner, neighbour) on this substep's geometry,
    /// where they do not change (static_faces.rs); None: computed face by face.
    static_halves: Option<&'a [[f64; 2]]>,
}

impl<'a> FaceLaws<'a> {
    /// `patches`: the gate or vent of each face; `openings`: which are open and each gate's
    /// face area (a flow-rate gate spreads its rate over it; the Jacobian takes it as fixed).
    pub fn new(
        setup: &'a Setup,
        roles: &'a [Role],
        media: Media<'a>,
        t_start: f64,
        dt: f64,
        patches: &'a [Patch],
        openings: &'a Openings,
    ) -> FaceLaws<'a> {
        FaceLaws {
            setup,
            roles,
            media,
            t_mid: t_start + 0.5 * dt,
            t_end: t_start + dt,
            patches,
            openings,
            static_halves: None,
        }
    }

    /// The same laws with the half-resistances of [`StaticFaces`](crate::static_faces::StaticFaces)
    /// on the substep's geometry.
    pub fn with_static_halves(self, halves: &'a [[f64; 2]]) -> FaceLaws<'a> {
        FaceLaws { static_halves: Some(halves), ..self }
    }

    /// The half-resistance from the centre of cell `c` to face `f` on `g` as if `c` were full.
    pub fn full_half(&self, g: &Geometry, f: usize, c: usize) -> f64 {
        self.half_full(c, &CellShape::of(g, c), &FaceShape::of(g, f))
    }

    /// [`conductance`](Self::conductance) of face `f` (owner `a`, neighbour `b`; `area` its
    /// area) from the static half-resistances, when they are given and neither cell is a front
    /// or an open hole (whose distances differ from a full cell's); the same operations, so the
    /// same value to the bit.
    pub fn static_conductance(&self, f: usize, a: usize, b: Option<usize>, area: f64) -> Option<f64> {
        let [owner, neighbour] = self.static_halves?[f];
        let plain = |c: usize| !matches!(self.roles[c], Role::Front { .. } | Role::Source { .. });
        let r = match b {
            None if plain(a) => owner,
            Some(b) if plain(a) && plain(b) => owner + neighbour,
            _ => return None,
        };
        Some(area / (r * self.setup.viscosity))
    }

    pub fn roles(&self) -> &[Role] {
        self.roles
    }

    pub fn setup(&self) -> &Setup {
        self.setup
    }

    /// K1 and the ratios K2 / K1, K3 / K1 of cell `c` (from its fibre volume fraction and its
    /// zone's material), and its principal axes.
    fn principal<S: Real>(&self, c: usize, cell: &CellShape<S>) -> (S, Ratio<S>, Ratio<S>, [Vec3; 3]) {
        let (law, aniso) = self.setup.material(c);
        let fvf = S::constant(self.media.fibre_volume[c]) / cell.volume;
        let k = fvf.chain_law(|x| law.principal(x), |x| law.principal_and_slope(x));
        let axes = self.media.frames[c].turned(self.media.orientation[c]);
        (k, aniso.k2.ratio(fvf, k), aniso.k3.ratio(fvf, k), axes)
    }

    /// n . K . n of cell `c` for the normal `n`: K1 ((n.e1)^2 + r2 (n.e2)^2 + r3 (n.e3)^2).
    fn normal_permeability<S: Real>(&self, c: usize, cell: &CellShape<S>, n: [S; 3]) -> S {
        let (k, r2, r3, [e1, e2, e3]) = self.principal(c, cell);
        let along = |e: Vec3| n[0].scale(e[0]) + n[1].scale(e[1]) + n[2].scale(e[2]);
        let (a1, a2, a3) = (along(e1), along(e2), along(e3));
        k * (a1 * a1 + r2.times(a2 * a2) + r3.times(a3 * a3))
    }

    /// The part of K n across the unit normal `n` in cell `c`: K n - (n.K.n) n (m^2; zero
    /// where n is a principal axis), the cross-diffusion a two-point flux leaves out.
    pub fn skew_permeability(&self, c: usize, cell: &CellShape<f64>, n: Vec3) -> Vec3 {
        let (k, r2, r3, axes) = self.principal(c, cell);
        let ks = [k, k * r2.value(), k * r3.value()];
        let kn = tensor_times(ks, &axes, n);
        let knn = dot(kn, n);
        [0, 1, 2].map(|i| kn[i] - knn * n[i])
    }

    /// n . K . n (m^2) of cell `c` for the unit normal `n`.
    pub fn normal_permeability_of(&self, c: usize, cell: &CellShape<f64>, n: Vec3) -> f64 {
        self.normal_permeability(c, cell, n)
    }

    /// The viscosity (Pa s).
    pub fn viscosity(&self) -> f64 {
        self.setup.viscosity
    }

    /// Resistance (Pa s / m^3 times area, without the viscosity) from the centre of cell `c` to
    /// the face: d / (n.K.n), the distance shortened to the sub-cell front in a front cell.
    fn half<S: Real>(&self, c: usize, cell: &CellShape<S>, face: &FaceShape<S>) -> S {
        let kn = self.normal_permeability(c, cell, face.normal);
        let d = dot(sub(face.centre, cell.centre), face.normal).abs();
        let d = match self.roles[c] {
            Role::Front { fill, .. } => d.scale(2.0 * self.front_depth(fill)),
            _ => d,
        };
        d / kn
    }

    /// Where a front cell's pressure is held: this fraction of twice the centre's distance.
    pub fn front_depth(&self, fill: f64) -> f64 {
        fill.max(self.setup.numerics.front_floor)
    }

    /// The conductance of a face as if both cells were full (the two-point part that the
    /// cross-diffusion correction of `cross_flux.rs` scales its centre-offset term by).
    pub fn full_conductance(
        &self,
        face: &FaceShape<f64>,
        a: (usize, &CellShape<f64>),
        b: Option<(usize, &CellShape<f64>)>,
    ) -> f64 {
        let r = self.half_full(a.0, a.1, face) + b.map_or(0.0, |b| self.half_full(b.0, b.1, face));
        face.area / (r * self.setup.viscosity)
    }

    fn half_full(&self, c: usize, cell: &CellShape<f64>, face: &FaceShape<f64>) -> f64 {
        dot(sub(face.centre, cell.centre), face.normal).abs() / self.normal_permeability(c, cell, face.normal)
    }

    /// The distance from an open hole's circle to the face (None: cell `c` is no open hole).
    pub fn hole_distance(&self, c: usize, face: &FaceShape<f64>) -> Option<f64> {
        let (Role::Source { .. }, Some(hole)) = (self.roles[c], &self.setup.hole) else {
            return None;
        };
        let mut r = sub(face.centre, hole.centre);
        if self.setup.dim == 2 {
            r[2] = 0.0;
        }
        Some(norm(r) - hole.radius)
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

    /// Does a face between `a` and `b` (None: a boundary face of `a`) enter a full cell's mass
    /// balance, with an unknown or a known pressure beside it?
    pub fn enters_balance(&self, a: usize, b: Option<usize>) -> bool {
        let full = |c: usize| self.roles[c] == Role::Full;
        let enters = |c: usize, other: usize| full(c) && (full(other) || fixed_pressure(self.roles[other]).is_some());
        match b {
            Some(b) => enters(a, b) || enters(b, a),
            None => full(a),
        }
    }

    /// The outflow (m^3/s) through face `f` out of cell `a` into `b` (None: a boundary face
    /// of `a`) at pressures `pressure`: what the face adds to `a`'s mass balance and takes
    /// from `b`'s. None for a wall. Over [`Real`]: the Newton Jacobians differentiate it.
    pub fn outflow<S: Real>(
        &self,
        f: usize,
        face: &FaceShape<S>,
        a: (usize, &CellShape<S>),
        b: Option<(usize, &CellShape<S>)>,
        pressure: &[f64],
    ) -> Option<S> {
        match b {
            Some(b) => Some(self.conductance(face, a, Some(b)).scale(pressure[a.0] - pressure[b.0])),
            None => match self.boundary(f)? {
                Boundary::Inflow(u) => Some(-face.area.scale(u)),
                Boundary::Pressure(p) => Some(self.conductance(face, a, None).scale(pressure[a.0] - p)),
            },
        }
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

/// K n for principal values `k` on `axes`.
fn tensor_times(k: [f64; 3], axes: &[Vec3; 3], n: Vec3) -> Vec3 {
    let mut v = [0.0; 3];
    for (ka, e) in k.iter().zip(axes) {
        let c = ka * dot(*e, n);
        for i in 0..3 {
            v[i] += c * e[i];
        }
    }
    v
}

fn larger<S: Real>(a: S, b: S) -> S {
    if a.value() >= b.value() {
        a
    } else {
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On the box's frame, n.K.n is the formula of before the tensor, bit for bit (so the box's
    /// results do not move): K1 ((n.e1)^2 + r2 (n.e2)^2 + r3 n_z^2), e1 = (cos, sin, 0).
    #[test]
    fn box_normal_permeability_is_the_former_formula_to_the_bit() {
        let setup = Setup::from_section_str(
            r#"
fabric = { length = 0.2, height = 0.004, fvf0 = 0.3 }
permeability = { kind = "exponential", c0 = 1.0e-8, c1 = -9.2103 }
anisotropy = { ratio_2 = 0.3, ratio_3 = 0.7 }
resin = { viscosity = 0.1 }
inlet = { side = "left", superficial_velocity = 0.01 }
mesh = { nx = 2, ny = 2 }
"#,
        )
        .expect("scene");
        let fibre_volume = [0.37e-6];
        let cell = CellShape { volume: 1.1e-6, centre: [0.0; 3] };
        for angle in [0.0, 30f64.to_radians(), 90f64.to_radians(), -1.234] {
            let orientation = [angle];
            let frames = [Frame::BOX];
            let media = Media { fibre_volume: &fibre_volume, orientation: &orientation, frames: &frames };
            let roles = [Role::Full];
            let openings = Openings { gate: vec![false], vent: vec![false], gate_area: vec![1.0] };
            let laws = FaceLaws::new(&setup, &roles, media, 0.0, 1.0, &[], &openings);
            for k in 0..50 {
                let t = k as f64 * 0.7;
                let v = [t.cos(), (1.3 * t).sin(), (0.4 * t).cos() - 0.5];
                let n = v.map(|x| x / norm(v));
                let fvf = fibre_volume[0] / cell.volume;
                let k1 = setup.permeability.principal(fvf);
                let (sin, cos) = if angle == 0.0 { (0.0, 1.0) } else { angle.sin_cos() };
                let along = n[0] * cos + n[1] * sin;
                let across = n[1] * cos - n[0] * sin;
                let former = k1 * (along * along + (across * across) * 0.3 + (n[2] * n[2]) * 0.7);
                assert_eq!(
                    laws.normal_permeability_of(0, &cell, n).to_bits(),
                    former.to_bits(),
                    "angle {angle}, n {n:?}"
                );
            }
        }
    }
}
