//! Raw config -> validated model. Every error names the file, the key, the value and what is
//! allowed.

use std::path::Path;

use protocol::config::ConfigError;

use crate::column_laws::ColumnLaws;
use crate::config::{
    AirConfig, FabricLawConfig, FlowConfig, InletConfig, InterfaceComplianceConfig, InterfaceConfig,
    PermeabilityConfig, SideName,
};
use crate::config::{EndSupportName, InterfaceSupportName, SolidConfig};
use crate::gates::{Gate, Place, Vent};
use crate::law::{CompactionLaw, FabricLaw, Hypoelastic, StVenantKirchhoff, Tabulated};
use crate::layered::Across;
use crate::permeability::{Anisotropy, PermeabilityLaw, Principal};
use crate::plane_strain::{EndSupport, InterfaceSupport, Supports};
use crate::schedule::Schedule;

/// A side of the structured block (`SideName` checked against the dimension).
pub type Side = SideName;

/// What drives the inlet once it is open.
#[derive(Debug, Clone, PartialEq)]
pub enum InletDrive {
    /// Superficial velocity (m/s) through every inlet face.
    Velocity(Schedule),
    /// Total volume rate (m^3/s), split by face area.
    FlowRate(Schedule),
    /// Absolute pressure (Pa).
    Pressure(Schedule),
}

/// Where resin enters.
#[derive(Debug, Clone, PartialEq)]
pub enum InletLocation {
    Side(Side),
    Hole { centre: [f64; 3], radius: f64 },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Inlet {
    pub location: InletLocation,
    pub start: f64,
    pub drive: InletDrive,
}

/// A zone of the preform with its own permeability and compaction law (`zones[i]`).
#[derive(Debug, Clone, PartialEq)]
pub struct Zone {
    pub key: String,
    pub permeability: PermeabilityLaw,
    pub anisotropy: Anisotropy,
    /// The compaction law of the zone's node columns (`column_laws.rs`); None: the preform's.
    pub law: Option<CompactionLaw>,
}

/// A pressure hole (`inlet.hole`): the cells whose centres lie within `radius` of `centre`
/// are taken out of the porous domain and held at `pressure` from `start` on.
#[derive(Debug, Clone, PartialEq)]
pub struct Hole {
    pub centre: [f64; 3],
    pub radius: f64,
    pub start: f64,
    pub pressure: Schedule,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AirModel {
    /// The unfilled region is at this pressure (Pa).
    Passive { pressure: f64 },
    /// Isothermal ideal gas per pocket, starting at this pressure (Pa).
    IdealGas { initial_pressure: f64 },
}

impl AirModel {
    pub fn initial_pressure(&self) -> f64 {
        match *self {
            AirModel::Passive { pressure } => pressure,
            AirModel::IdealGas { initial_pressure } => initial_pressure,
        }
    }
}

/// Linear ramp of the mould wall.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stroke {
    pub amount: f64,
    pub duration: f64,
    pub start: f64,
    /// Unit direction the mould closes in; None: along each column, towards the core.
    pub press: Option<[f64; 3]>,
}

impl Stroke {
    /// Downward travel of the wall at time t (m).
    pub fn travel(&self, t: f64) -> f64 {
        if self.amount == 0.0 || t <= self.start {
            return 0.0;
        }
        self.amount * ((t - self.start) / self.duration).min(1.0)
    }
    pub fn end(&self) -> f64 {
        self.start + self.duration
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum InterfaceMotion {
    Fixed,
    /// Uniform displacement (m) over time along each column's axis (+y on the box, the
    /// surface normal on an imported surface).
    Uniform(Schedule),
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Numerics {
    pub max_fill_step: f64,
    pub air_step: f64,
    pub front_floor: f64,
    pub fill_tolerance: f64,
    pub max_substeps: usize,
    pub solid_tolerance: f64,
    pub max_solid_iterations: usize,
    pub steps_per_jacobian: usize,
    pub first_iterate: crate::config::FirstIterate,
    pub predicted_stop: bool,
    pub pressure_stabilisation: f64,
    pub pressure_solver: crate::config::PressureSolver,
}

/// How a poro-elastic fabric is solved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SolidModel {
    /// Through the thickness, 1D per node column (`solid.rs`).
    Columns,
    /// Plane-strain solid on the flow mesh (`plane_strain`).
    PlaneStrain(Supports),
}

/// The validated model of one flow-solver participant.
#[derive(Debug, Clone, PartialEq)]
pub struct Setup {
    /// 2 (plane, per `width`) or 3.
    pub dim: usize,
    pub nx: usize,
    pub ny: usize,
    /// 1 in 2D.
    pub nz: usize,
    pub length: f64,
    pub height: f64,
    pub width: f64,
    pub bottom: f64,
    pub fvf0: f64,
    pub initial_saturation: f64,
    pub law: FabricLaw,
    pub solid: SolidModel,
    pub permeability: PermeabilityLaw,
    pub anisotropy: Anisotropy,
    /// Angle of permeability axis 1 from x (rad), the initial orientation of every cell.
    pub angle: f64,
    pub viscosity: f64,
    pub air: AirModel,
    pub stroke: Stroke,
    /// The pressure hole of `inlet.hole`, if any.
    pub hole: Option<Hole>,
    /// Gates (`gates`, and `inlet` with a side as the first).
    pub gates: Vec<Gate>,
    /// Vents (`vents`, and `outlet` as the first).
    pub vents: Vec<Vent>,
    /// Zones of their own permeability (`zones`).
    pub zones: Vec<Zone>,
    /// The zone of each surface element (None: the preform's own material); empty without zones.
    pub element_zone: Vec<Option<usize>>,
    /// The zone of each node column (`column_laws.rs`); empty without zones.
    pub column_zone: Vec<Option<usize>>,
    pub interface: InterfaceMotion,
    /// Compliance S~ of the Robin interface condition (m/Pa); 0: the interface follows the
    /// partner's displacement exactly.
    pub interface_compliance: f64,
    /// `interface_compliance = { kind = "partner" }`: S~ is this factor times the compliance
    /// the partner announces (set before the first window, [`Setup::set_partner_compliance`]).
    pub robin_safety_factor: Option<f64>,
    /// The partner's interface compliance S (m/Pa) as it announced it, for the Robin condition
    /// and the coupling-strength estimate; None when running alone or not announced.
    pub partner_compliance: Option<f64>,
    pub numerics: Numerics,
    /// Layers over an imported surface (`mesh.surface`); None: the structured box.
    pub preform: Option<std::sync::Arc<crate::preform::Preform>>,
}

impl Setup {
    /// Reference pressure of the interface force: the first vent's pressure, else the initial
    /// air pressure.
    pub fn reference_pressure(&self) -> f64 {
        self.vents.first().map(|v| v.pressure).unwrap_or_else(|| self.air.initial_pressure())
    }

    /// The permeability law and anisotropy of cell `c` (its zone's, else the preform's).
    pub fn material(&self, c: usize) -> (&PermeabilityLaw, &Anisotropy) {
        if self.element_zone.is_empty() {
            return (&self.permeability, &self.anisotropy);
        }
        match self.element_zone[c % self.element_zone.len()] {
            Some(z) => (&self.zones[z].permeability, &self.zones[z].anisotropy),
            None => (&self.permeability, &self.anisotropy),
        }
    }

    /// The compaction law of each node column, `preform` (the fabric's law) where no zone
    /// sets its own.
    pub fn column_laws<'a>(&'a self, preform: &'a CompactionLaw) -> ColumnLaws<'a> {
        ColumnLaws::new(preform, &self.zones, &self.column_zone)
    }

    /// When resin first enters: the earliest gate opening or the hole's start.
    pub fn injection_start(&self) -> f64 {
        self.gates.iter().map(|g| g.open).chain(self.hole.as_ref().map(|h| h.start)).fold(f64::INFINITY, f64::min)
    }

    fn any_initial_cell_centre_within(&self, centre: [f64; 3], radius: f64) -> bool {
        if let Some(p) = &self.preform {
            let g = p.mesh.geometry(p.initial_nodes.clone(), self.width);
            return g.centre.iter().any(|x| {
                let dz_term = if self.dim == 3 { (x[2] - centre[2]).powi(2) } else { 0.0 };
                ((x[0] - centre[0]).powi(2) + (x[1] - centre[1]).powi(2) + dz_term).sqrt() <= radius
            });
        }
        let (dx, dy, dz) = (self.length / self.nx as f64, self.height / self.ny as f64, self.width / self.nz as f64);
        (0..self.nx).any(|i| {
            (0..self.ny).any(|j| {
                (0..self.nz).any(|k| {
                    let x = [(i as f64 + 0.5) * dx, self.bottom + (j as f64 + 0.5) * dy, (k as f64 + 0.5) * dz];
                    let dz_term = if self.dim == 3 { (x[2] - centre[2]).powi(2) } else { 0.0 };
                    ((x[0] - centre[0]).powi(2) + (x[1] - centre[1]).powi(2) + dz_term).sqrt() <= radius
                })
            })
        })
    }

    /// Reads and validates `[participants.NAME]` of a scene file.
    pub fn from_scene(scene: &Path, name: &str) -> Result<Setup, ConfigError> {
        Setup::from_scene_in(scene, name, scene.parent().unwrap_or(Path::new(".")))
    }

    /// As [`Setup::from_scene`], with relative file names relative to `files_dir` (the
    /// coupler's `--base-dir`: the scene it passes may be a resolved copy elsewhere).
    pub fn from_scene_in(scene: &Path, name: &str, files_dir: &Path) -> Result<Setup, ConfigError> {
        let raw: FlowConfig = protocol::config::participant_section(scene, name)?;
        Setup::from_config_in(&raw, scene, &format!("participants.{name}"), files_dir)
    }

    /// Takes the partner's announced compliance S (m/Pa; the largest over the interface, the
    /// safe side of DESIGN.md 3.3 with one S~ for every column): the coupling-strength estimate
    /// uses it, and with `interface_compliance = { kind = "partner" }` S~ = safety_factor S.
    pub fn set_partner_compliance(&mut self, s: f64) {
        self.partner_compliance = Some(s);
        if let Some(factor) = self.robin_safety_factor {
            self.interface_compliance = factor * s;
        }
    }

    /// Whether the Robin condition is on (its S~ may still be to come from the partner).
    pub fn robin(&self) -> bool {
        self.interface_compliance > 0.0 || self.robin_safety_factor.is_some()
    }

    /// Parses and validates the text of a flow section (the keys of `[participants.flow]`);
    /// errors name `<inline>` as the file and `participants.flow` as the prefix.
    pub fn from_section_str(text: &str) -> Result<Setup, ConfigError> {
        let file = Path::new("<inline>");
        let table: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| ConfigError::Syntax { file: file.to_path_buf(), reason: e.to_string() })?;
        let raw: FlowConfig = protocol::config::deserialize_at(file, "participants.flow", toml::Value::Table(table))?;
        Setup::from_config(&raw, file, "participants.flow")
    }

    /// Validates a parsed section; `prefix` is its key path in `file`.
    pub fn from_config(c: &FlowConfig, file: &Path, prefix: &str) -> Result<Setup, ConfigError> {
        Setup::from_config_in(c, file, prefix, file.parent().unwrap_or(Path::new(".")))
    }

    /// As [`Setup::from_config`], with relative file names (`mesh.surface`) relative to `files_dir`.
    pub fn from_config_in(c: &FlowConfig, file: &Path, prefix: &str, files_dir: &Path) -> Result<Setup, ConfigError> {
        let key = |k: &str| format!("{prefix}.{k}");
        let bad = |k: &str, v: &dyn std::fmt::Display, allowed: &str| ConfigError::invalid(file, &key(k), v, allowed);
        let positive = |k: &str, v: f64| -> Result<f64, ConfigError> {
            if v.is_finite() && v > 0.0 {
                Ok(v)
            } else {
                Err(bad(k, &v, "must be a finite number > 0"))
            }
        };

        let f = &c.fabric;
        positive("fabric.length", f.length)?;
        positive("fabric.height", f.height)?;
        positive("fabric.width", f.width)?;
        if !f.bottom.is_finite() {
            return Err(bad("fabric.bottom", &f.bottom, "must be finite"));
        }
        if !(f.fvf0 > 0.0 && f.fvf0 < 1.0) {
            return Err(bad("fabric.fvf0", &f.fvf0, "fibre volume fraction must be in (0, 1)"));
        }
        if !(0.0..=1.0).contains(&f.initial_saturation) {
            return Err(bad("fabric.initial_saturation", &f.initial_saturation, "must be in [0, 1]"));
        }
        let law = fabric_law(&f.law, f.fvf0, "fabric.law", &|k, v, a| bad(k, v, a))?;

        let preform = match &c.mesh.surface {
            None => None,
            Some(path) => {
                for (key, n) in [("mesh.nx", c.mesh.nx), ("mesh.nz", c.mesh.nz)] {
                    if let Some(n) = n {
                        return Err(bad(
                            key,
                            &n,
                            "absent with mesh.surface (the surface's elements are the cells across)",
                        ));
                    }
                }
                positive("fabric.height", f.height)?;
                let full = files_dir.join(path);
                let p = crate::preform::Preform::load(&full, c.mesh.ny.get(), f.height)
                    .map_err(|reason| bad("mesh.surface", &full.display(), &reason))?;
                Some(std::sync::Arc::new(p))
            }
        };
        let (dim, nz) = match (&preform, c.mesh.nz) {
            (Some(p), _) => (p.surface.dim, 1),
            (None, None) => (2, 1),
            (None, Some(nz)) => (3, nz.get()),
        };
        let nx = match (&preform, c.mesh.nx) {
            (Some(p), _) => p.surface.elements.len(),
            (None, Some(nx)) => nx.get(),
            (None, None) => {
                return Err(bad("mesh.nx", &"absent", "cells along x, an integer >= 1 (required on the box)"))
            }
        };
        let solid = match f.solid {
            SolidConfig::Columns => SolidModel::Columns,
            SolidConfig::PlaneStrain { left, right, interface } => {
                if dim != 2 || preform.is_some() {
                    return Err(bad(
                        "fabric.solid.kind",
                        &"plane-strain",
                        "needs a 2D mesh of the box (mesh.nz and mesh.surface absent); 3D and imported meshes use 'columns'",
                    ));
                }
                if law == FabricLaw::Rigid {
                    return Err(bad(
                        "fabric.solid.kind",
                        &"plane-strain",
                        "needs a poro-elastic fabric (fabric.law other than 'rigid')",
                    ));
                }
                let end = |e: EndSupportName| match e {
                    EndSupportName::Sliding => EndSupport::Sliding,
                    EndSupportName::Free => EndSupport::Free,
                };
                let interface = match interface {
                    InterfaceSupportName::Bonded => InterfaceSupport::Bonded,
                    InterfaceSupportName::Sliding => InterfaceSupport::Sliding,
                };
                SolidModel::PlaneStrain(Supports { left: end(left), right: end(right), interface })
            }
        };
        let ny = c.mesh.ny.get();
        if nx * ny * nz > 5_000_000 {
            return Err(bad("mesh", &(nx * ny * nz), "at most 5e6 cells"));
        }

        let permeability = permeability_law(&c.permeability, &|k, v, a| bad(k, v, a))?;
        let anisotropy = anisotropy(&c.anisotropy, preform.as_deref(), &|k, v, a| bad(k, v, a))?;
        let a = &c.anisotropy;
        let viscosity = positive("resin.viscosity", c.resin.viscosity)?;

        let side_ok = |k: &str, s: Side| -> Result<Side, ConfigError> {
            if dim == 2 && matches!(s, Side::Front | Side::Back) {
                Err(bad(
                    k,
                    &format!("{s:?}").to_lowercase(),
                    "a 2D mesh has the boundary sides left, right, bottom, top (front/back need mesh.nz)",
                ))
            } else {
                Ok(s)
            }
        };

        let places = Places { file, prefix, dim, preform: preform.as_deref() };
        let mut vents = Vec::new();
        if let Some(o) = &c.outlet {
            vents.push(Vent {
                key: "outlet".into(),
                place: places.side("outlet.side", side_ok("outlet.side", o.side)?)?,
                pressure: positive("outlet.pressure", o.pressure)?,
                close: f64::INFINITY,
                close_on_arrival: false,
            });
        }
        for (k, v) in c.vents.iter().enumerate() {
            let name = format!("vents[{k}]");
            let close = v.close.unwrap_or(f64::INFINITY);
            if close.is_nan() || close <= 0.0 {
                return Err(bad(&format!("{name}.close"), &close, "must be > 0 (s)"));
            }
            vents.push(Vent {
                place: places.group(&format!("{name}.group"), &v.group)?,
                pressure: positive(&format!("{name}.pressure"), v.pressure)?,
                key: name,
                close,
                close_on_arrival: v.close_on_arrival,
            });
        }
        let default_air = vents.first().map(|v| v.pressure).unwrap_or(1.0e5);
        let air = match c.air {
            AirConfig::Passive { pressure } => {
                AirModel::Passive { pressure: positive("air.pressure", pressure.unwrap_or(default_air))? }
            }
            AirConfig::IdealGas { initial_pressure } => AirModel::IdealGas {
                initial_pressure: positive("air.initial_pressure", initial_pressure.unwrap_or(default_air))?,
            },
        };

        let m = &c.mould;
        if !(m.stroke.is_finite() && m.stroke >= 0.0) {
            return Err(bad("mould.stroke", &m.stroke, "must be >= 0 (m)"));
        }
        if m.stroke > 0.0 {
            positive("mould.stroke_time", m.stroke_time)?;
        }
        if !(m.start.is_finite() && m.start >= 0.0) {
            return Err(bad("mould.start", &m.start, "must be >= 0 (s)"));
        }
        let press = match m.press_direction {
            None => None,
            Some(d) => {
                let length = crate::mesh::norm(d);
                if !(length.is_finite() && length > 0.0) {
                    return Err(bad("mould.press_direction", &format!("{d:?}"), "a finite, non-zero vector"));
                }
                Some(crate::mesh::scale(d, 1.0 / length))
            }
        };
        let stroke = Stroke { amount: m.stroke, duration: m.stroke_time.max(0.0), start: m.start, press };

        let (mut gates, hole) = match &c.inlet {
            None => (Vec::new(), None),
            Some(i) => match inlet(i, dim, file, prefix, &side_ok)? {
                Inlet { location: InletLocation::Side(side), start, drive } => (
                    vec![Gate {
                        key: "inlet".into(),
                        place: places.side("inlet.side", side)?,
                        drive,
                        open: start,
                        close: f64::INFINITY,
                    }],
                    None,
                ),
                Inlet { location: InletLocation::Hole { centre, radius }, start, drive: InletDrive::Pressure(p) } => {
                    (Vec::new(), Some(Hole { centre, radius, start, pressure: p }))
                }
                Inlet { location: InletLocation::Hole { .. }, .. } => unreachable!("inlet() checks the hole's drive"),
            },
        };
        for (k, g) in c.gates.iter().enumerate() {
            let name = format!("gates[{k}]");
            let drive = drive(&g.superficial_velocity, &g.flow_rate, &g.pressure, file, &format!("{prefix}.{name}"))?;
            if !(g.open.is_finite() && g.open >= 0.0) {
                return Err(bad(&format!("{name}.open"), &g.open, "must be >= 0 (s)"));
            }
            let close = g.close.unwrap_or(f64::INFINITY);
            if close.is_nan() || close <= g.open {
                return Err(bad(&format!("{name}.close"), &close, &format!("must be after open ({} s)", g.open)));
            }
            gates.push(Gate {
                place: places.group(&format!("{name}.group"), &g.group)?,
                key: name,
                drive,
                open: g.open,
                close,
            });
        }
        if gates.is_empty() && hole.is_none() {
            return Err(bad("inlet", &"absent", "give an inlet or at least one entry in gates"));
        }
        places.disjoint(&gates, &vents)?;
        let (zones, element_zone) = zones(c, &places, &law, &bad)?;
        let column_zone = match &preform {
            Some(p) => crate::column_laws::column_zones(&p.surface, &element_zone, zones.len()),
            None => Vec::new(),
        };

        let interface = match &c.interface {
            InterfaceConfig::Fixed => InterfaceMotion::Fixed,
            InterfaceConfig::Uniform { displacement } => {
                displacement.validate(file, &key("interface.displacement"), |_| true, "must be finite (m)")?;
                InterfaceMotion::Uniform(displacement.clone())
            }
        };

        let (interface_compliance, robin_safety_factor) = match &c.interface_compliance {
            InterfaceComplianceConfig::Uniform { value } => (positive("interface_compliance.value", *value)?, None),
            // The value arrives from the partner before the first window (set_partner_compliance).
            InterfaceComplianceConfig::Partner { safety_factor } => {
                (0.0, Some(positive("interface_compliance.safety_factor", *safety_factor)?))
            }
            InterfaceComplianceConfig::None => (0.0, None),
        };
        let robin = interface_compliance > 0.0 || robin_safety_factor.is_some();
        if robin && matches!(solid, SolidModel::PlaneStrain(_)) {
            return Err(bad(
                "interface_compliance",
                &interface_compliance,
                "is not available with fabric.solid = plane-strain yet (use columns)",
            ));
        }
        if robin && matches!(law, FabricLaw::Rigid) {
            return Err(bad(
                "interface_compliance",
                &interface_compliance,
                "needs a poro-elastic fabric (fabric.law other than 'rigid')",
            ));
        }

        let n = &c.numerics;
        let in_range = |k: &str, v: f64, lo: f64, hi: f64| -> Result<f64, ConfigError> {
            if v > lo && v <= hi {
                Ok(v)
            } else {
                Err(bad(k, &v, &format!("must be in ({lo}, {hi}]")))
            }
        };
        let numerics = Numerics {
            max_fill_step: in_range("numerics.max_fill_step", n.max_fill_step, 0.0, 1.0)?,
            air_step: in_range("numerics.air_step", n.air_step, 0.0, 1.0)?,
            front_floor: in_range("numerics.front_floor", n.front_floor, 0.0, 0.5)?,
            fill_tolerance: in_range("numerics.fill_tolerance", n.fill_tolerance, 0.0, 0.01)?,
            max_substeps: if n.max_substeps >= 1 {
                n.max_substeps
            } else {
                return Err(bad("numerics.max_substeps", &n.max_substeps, "must be >= 1"));
            },
            solid_tolerance: in_range("numerics.solid_tolerance", n.solid_tolerance, 0.0, 1e-3)?,
            max_solid_iterations: if n.max_solid_iterations >= 1 {
                n.max_solid_iterations
            } else {
                return Err(bad("numerics.max_solid_iterations", &n.max_solid_iterations, "must be >= 1"));
            },
            steps_per_jacobian: if n.steps_per_jacobian >= 1 {
                n.steps_per_jacobian
            } else {
                return Err(bad("numerics.steps_per_jacobian", &n.steps_per_jacobian, "must be >= 1"));
            },
            pressure_stabilisation: if (0.0..=1.0).contains(&n.pressure_stabilisation) {
                n.pressure_stabilisation
            } else {
                return Err(bad("numerics.pressure_stabilisation", &n.pressure_stabilisation, "must be in [0, 1]"));
            },
            first_iterate: n.first_iterate,
            predicted_stop: n.predicted_stop,
            pressure_solver: n.pressure_solver,
        };

        let setup = Setup {
            dim,
            nx,
            ny,
            nz,
            length: f.length,
            height: f.height,
            width: f.width,
            bottom: f.bottom,
            fvf0: f.fvf0,
            initial_saturation: f.initial_saturation,
            law,
            solid,
            permeability,
            anisotropy,
            angle: a.angle.to_radians(),
            viscosity,
            air,
            stroke,
            hole,
            gates,
            vents,
            zones,
            element_zone,
            column_zone,
            interface,
            interface_compliance,
            robin_safety_factor,
            partner_compliance: None,
            numerics,
            preform,
        };
        if let Some(h) = &setup.hole {
            if !setup.any_initial_cell_centre_within(h.centre, h.radius) {
                return Err(bad("inlet.hole.radius", &h.radius, "the hole must contain at least one cell centre"));
            }
        }
        Ok(setup)
    }
}

type BadFn<'a> = dyn Fn(&str, &dyn std::fmt::Display, &str) -> ConfigError + 'a;

/// The law of the table `prefix` (`fabric.law`, `zones[i].law`; its keys named `prefix.e_ref`
/// etc. in errors); `fvf0`: the fabric's initial FVF.
fn fabric_law(l: &FabricLawConfig, fvf0: f64, prefix: &str, bad: &BadFn) -> Result<FabricLaw, ConfigError> {
    let key = |k: &str| format!("{prefix}.{}", k.trim_start_matches("fabric.law."));
    let bad = &|k: &str, v: &dyn std::fmt::Display, a: &str| bad(&key(k), v, a);
    Ok(match l {
        FabricLawConfig::Rigid => FabricLaw::Rigid,
        FabricLawConfig::Hypoelastic { e_ref, fvf_ref, nu } => {
            FabricLaw::Elastic(CompactionLaw::PowerLaw(hypoelastic(*e_ref, *fvf_ref, *nu, 1.0, bad)?))
        }
        FabricLawConfig::PowerLaw { e_ref, fvf_ref, exponent, nu } => {
            FabricLaw::Elastic(CompactionLaw::PowerLaw(hypoelastic(*e_ref, *fvf_ref, *nu, *exponent, bad)?))
        }
        FabricLawConfig::Tabulated { fvf, stress, nu } => {
            FabricLaw::Elastic(CompactionLaw::Tabulated(tabulated(fvf, stress, *nu, bad)?))
        }
        FabricLawConfig::StVenantKirchhoff { e, nu } => {
            if !(e.is_finite() && *e > 0.0) {
                return Err(bad("fabric.law.e", e, "Young's modulus must be a finite number > 0 (Pa)"));
            }
            poisson(*nu, bad)?;
            FabricLaw::Elastic(CompactionLaw::StVenantKirchhoff(StVenantKirchhoff { e: *e, nu: *nu, fvf0 }))
        }
    })
}

fn hypoelastic(e_ref: f64, fvf_ref: f64, nu: f64, exponent: f64, bad: &BadFn) -> Result<Hypoelastic, ConfigError> {
    if !(e_ref.is_finite() && e_ref > 0.0) {
        return Err(bad("fabric.law.e_ref", &e_ref, "must be a finite number > 0 (Pa)"));
    }
    if !(fvf_ref > 0.0 && fvf_ref < 1.0) {
        return Err(bad("fabric.law.fvf_ref", &fvf_ref, "must be in (0, 1)"));
    }
    poisson(nu, bad)?;
    if !(exponent.is_finite() && exponent >= 0.0) {
        return Err(bad("fabric.law.exponent", &exponent, "must be a finite number >= 0"));
    }
    Ok(Hypoelastic { e_ref, fvf_ref, nu, exponent })
}

fn poisson(nu: f64, bad: &BadFn) -> Result<f64, ConfigError> {
    if (0.0..0.5).contains(&nu) {
        Ok(nu)
    } else {
        Err(bad("fabric.law.nu", &nu, "Poisson ratio must be in [0, 0.5)"))
    }
}

/// A compaction table: the rows' FVF strictly increasing in (0, 1), the stress strictly
/// increasing (a compaction curve that falls would have no unique state).
fn tabulated(fvf: &[f64], stress: &[f64], nu: f64, bad: &BadFn) -> Result<Tabulated, ConfigError> {
    if fvf.len() < 2 || fvf.len() != stress.len() {
        return Err(bad(
            "fabric.law.fvf",
            &format!("{} rows (stress has {})", fvf.len(), stress.len()),
            "fvf and stress need the same length, at least 2",
        ));
    }
    if let Some((row, v)) = fvf.iter().enumerate().find(|(_, v)| !(**v > 0.0 && **v < 1.0)) {
        return Err(bad(&format!("fabric.law.fvf[{row}]"), v, "must be in (0, 1)"));
    }
    if let Some(row) = (1..fvf.len()).find(|&k| fvf[k] <= fvf[k - 1]) {
        return Err(bad(
            &format!("fabric.law.fvf[{row}]"),
            &fvf[row],
            &format!("must be above the row before ({}): strictly increasing", fvf[row - 1]),
        ));
    }
    if let Some((row, v)) = stress.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(bad(&format!("fabric.law.stress[{row}]"), v, "must be finite (Pa)"));
    }
    if let Some(row) = (1..stress.len()).find(|&k| stress[k] <= stress[k - 1]) {
        return Err(bad(
            &format!("fabric.law.stress[{row}]"),
            &stress[row],
            &format!(
                "must be above the row before ({}): the compaction stress must rise strictly with FVF",
                stress[row - 1]
            ),
        ));
    }
    Ok(Tabulated { fvf: fvf.to_vec(), stress: stress.to_vec(), nu: poisson(nu, bad)? })
}

/// K2, K3 and the reference vector; with a preform, every element must give the reference a
/// projection onto its tangent plane.
fn anisotropy(
    a: &crate::config::AnisotropyConfig,
    preform: Option<&crate::preform::Preform>,
    bad: &BadFn,
) -> Result<Anisotropy, ConfigError> {
    let principal =
        |ratio_key: &str, ratio: Option<f64>, law_key: &str, law: &Option<PermeabilityConfig>| match (ratio, law) {
            (Some(_), Some(_)) => {
                Err(bad(law_key, &"a law", &format!("give either {ratio_key} or {law_key}, not both")))
            }
            (_, Some(law)) => Ok(Principal::Law(permeability_law_at(law, law_key, bad)?)),
            (Some(r), None) if r.is_finite() && r > 0.0 => Ok(Principal::Ratio(r)),
            (Some(r), None) => Err(bad(ratio_key, &r, "must be finite and > 0")),
            (None, None) => Ok(Principal::Ratio(1.0)),
        };
    let k2 = principal("anisotropy.ratio_2", a.ratio_2, "anisotropy.k2", &a.k2)?;
    let k3 = principal("anisotropy.ratio_3", a.ratio_3, "anisotropy.k3", &a.k3)?;
    if !a.angle.is_finite() {
        return Err(bad("anisotropy.angle", &a.angle, "must be finite (degrees)"));
    }
    let reference = match (a.reference, preform) {
        (None, _) => [1.0, 0.0, 0.0],
        (Some(r), None) => {
            return Err(bad(
                "anisotropy.reference",
                &format!("{r:?}"),
                "applies to imported surfaces (mesh.surface); on the box axis 1 is at `angle` from x towards y",
            ))
        }
        (Some(r), Some(_)) if !(r.iter().all(|v| v.is_finite()) && crate::mesh::norm(r) > 0.0) => {
            return Err(bad("anisotropy.reference", &format!("{r:?}"), "a finite, non-zero vector"))
        }
        (Some(r), Some(_)) => r,
    };
    if let Some(p) = preform {
        if let Err(e) = crate::permeability::surface_frames(&p.surface, reference) {
            return Err(bad(
                "anisotropy.reference",
                &format!("{reference:?}"),
                &format!("is along the normal of surface element {e} (no direction in its tangent plane)"),
            ));
        }
    }
    Ok(Anisotropy { k2, k3, reference })
}

fn permeability_law(p: &PermeabilityConfig, bad: &BadFn) -> Result<PermeabilityLaw, ConfigError> {
    permeability_law_at(p, "permeability", bad)
}

/// The law of the table `prefix` (keys named `prefix.k` etc. in errors).
fn permeability_law_at(p: &PermeabilityConfig, prefix: &str, bad: &BadFn) -> Result<PermeabilityLaw, ConfigError> {
    let key = |k: &str| format!("{prefix}.{}", k.trim_start_matches("permeability."));
    let bad = &|k: &str, v: &dyn std::fmt::Display, a: &str| bad(&key(k), v, a);
    let pos = |k: &str, v: f64| -> Result<f64, ConfigError> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(bad(k, &v, "permeability parameters must be finite and > 0"))
        }
    };
    let finite = |k: &str, v: f64| -> Result<f64, ConfigError> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(bad(k, &v, "must be finite"))
        }
    };
    Ok(match p {
        PermeabilityConfig::Constant { k } => PermeabilityLaw::Constant { k: pos("permeability.k", *k)? },
        PermeabilityConfig::Exponential { c0, c1 } => {
            PermeabilityLaw::Exponential { c0: pos("permeability.c0", *c0)?, c1: finite("permeability.c1", *c1)? }
        }
        PermeabilityConfig::PowerLaw { k_ref, fvf_ref, exponent } => {
            if !(*fvf_ref > 0.0 && *fvf_ref < 1.0) {
                return Err(bad("permeability.fvf_ref", fvf_ref, "must be in (0, 1)"));
            }
            PermeabilityLaw::PowerLaw {
                k_ref: pos("permeability.k_ref", *k_ref)?,
                fvf_ref: *fvf_ref,
                exponent: finite("permeability.exponent", *exponent)?,
            }
        }
        PermeabilityConfig::KozenyCarman { fibre_radius, kozeny_constant } => PermeabilityLaw::KozenyCarman {
            fibre_radius: pos("permeability.fibre_radius", *fibre_radius)?,
            kozeny_constant: pos("permeability.kozeny_constant", *kozeny_constant)?,
        },
        PermeabilityConfig::Table { fvf, k } => {
            if fvf.len() < 2 || fvf.len() != k.len() {
                return Err(bad(
                    "permeability.fvf",
                    &format!("{} entries (k has {})", fvf.len(), k.len()),
                    "fvf and k need the same length, at least 2",
                ));
            }
            if let Some(v) = fvf.iter().find(|v| !(**v > 0.0 && **v < 1.0)) {
                return Err(bad("permeability.fvf", v, "entries must be in (0, 1)"));
            }
            if let Some(w) = fvf.windows(2).find(|w| w[1] <= w[0]) {
                return Err(bad("permeability.fvf", &format!("{} then {}", w[0], w[1]), "must be strictly increasing"));
            }
            for v in k {
                pos("permeability.k", *v)?;
            }
            PermeabilityLaw::Table { fvf: fvf.clone(), ln_k: k.iter().map(|v| v.ln()).collect() }
        }
    })
}

fn inlet(
    i: &InletConfig,
    dim: usize,
    file: &Path,
    prefix: &str,
    side_ok: &dyn Fn(&str, Side) -> Result<Side, ConfigError>,
) -> Result<Inlet, ConfigError> {
    let key = |k: &str| format!("{prefix}.inlet.{k}");
    let location = match (&i.side, &i.hole) {
        (Some(s), None) => InletLocation::Side(side_ok("inlet.side", *s)?),
        (None, Some(h)) => {
            if h.centre.len() != dim || h.centre.iter().any(|v| !v.is_finite()) {
                return Err(ConfigError::invalid(
                    file,
                    &key("hole.centre"),
                    format!("{:?}", h.centre),
                    &format!("{dim} finite coordinates (m)"),
                ));
            }
            if !(h.radius.is_finite() && h.radius > 0.0) {
                return Err(ConfigError::invalid(file, &key("hole.radius"), h.radius, "must be > 0 (m)"));
            }
            let mut centre = [0.0; 3];
            centre[..dim].copy_from_slice(&h.centre);
            InletLocation::Hole { centre, radius: h.radius }
        }
        _ => {
            return Err(ConfigError::invalid(
                file,
                &format!("{prefix}.inlet"),
                "side and hole",
                "give exactly one of inlet.side and inlet.hole",
            ))
        }
    };
    if !(i.start.is_finite() && i.start >= 0.0) {
        return Err(ConfigError::invalid(file, &key("start"), i.start, "must be >= 0 (s)"));
    }
    let drive = drive(&i.superficial_velocity, &i.flow_rate, &i.pressure, file, &format!("{prefix}.inlet"))?;
    if matches!(location, InletLocation::Hole { .. }) && !matches!(drive, InletDrive::Pressure(_)) {
        return Err(ConfigError::invalid(
            file,
            &format!("{prefix}.inlet"),
            "hole without pressure",
            "a hole inlet is driven by pressure; use side = ... for velocity or flow-rate inlets",
        ));
    }
    Ok(Inlet { location, start: i.start, drive })
}

/// Exactly one of a velocity, a rate and a pressure; `at`: the key of the table they are in.
fn drive(
    velocity: &Option<Schedule>,
    rate: &Option<Schedule>,
    pressure: &Option<Schedule>,
    file: &Path,
    at: &str,
) -> Result<InletDrive, ConfigError> {
    let key = |k: &str| format!("{at}.{k}");
    Ok(match (velocity, rate, pressure) {
        (Some(v), None, None) => {
            v.validate(file, &key("superficial_velocity"), |x| x >= 0.0, "must be >= 0 (m/s)")?;
            InletDrive::Velocity(v.clone())
        }
        (None, Some(q), None) => {
            q.validate(file, &key("flow_rate"), |x| x >= 0.0, "must be >= 0 (m^3/s)")?;
            InletDrive::FlowRate(q.clone())
        }
        (None, None, Some(p)) => {
            p.validate(file, &key("pressure"), |x| x > 0.0, "must be > 0 (Pa, absolute)")?;
            InletDrive::Pressure(p.clone())
        }
        _ => {
            return Err(ConfigError::invalid(
                file,
                at,
                "several or none of superficial_velocity, flow_rate, pressure",
                "give exactly one of superficial_velocity, flow_rate, pressure",
            ))
        }
    })
}

/// The zones and the zone of each surface element (empty without zones).
fn zones(
    c: &FlowConfig,
    places: &Places,
    fabric: &FabricLaw,
    bad: &BadFn,
) -> Result<(Vec<Zone>, Vec<Option<usize>>), ConfigError> {
    if c.zones.is_empty() {
        return Ok((Vec::new(), Vec::new()));
    }
    let Some(p) = places.preform else {
        return Err(bad("zones", &"set", "zones are physical groups of a surface mesh: they need mesh.surface"));
    };
    let mut zones = Vec::new();
    let mut element_zone: Vec<Option<usize>> = vec![None; p.surface.elements.len()];
    for (i, z) in c.zones.iter().enumerate() {
        let key = format!("zones[{i}]");
        let prefixed = |k: &str, v: &dyn std::fmt::Display, a: &str| bad(&format!("{key}.{k}"), v, a);
        let permeability = permeability_law(&z.permeability, &prefixed)?;
        let law = zone_law(z.law.as_ref(), c.fabric.fvf0, fabric, &key, bad)?;
        let a = &z.anisotropy;
        let anisotropy = anisotropy(a, Some(p), &prefixed)?;
        if a.reference.is_some() && a.reference != c.anisotropy.reference {
            return Err(prefixed(
                "anisotropy.reference",
                &format!("{:?}", a.reference),
                "a zone keeps the preform's reference vector (anisotropy.reference)",
            ));
        }
        if a.angle != c.anisotropy.angle {
            return Err(prefixed(
                "anisotropy.angle",
                &a.angle,
                "a zone keeps the preform's fibre angle (anisotropy.angle)",
            ));
        }
        let group = match p.surface.groups.get(&z.group) {
            Some(g) if g.dim + 1 == p.surface.dim => g,
            Some(_) => {
                return Err(bad(
                    &format!("{key}.group"),
                    &z.group,
                    "a group of the surface's elements (a physical surface; a physical curve in 2D)",
                ))
            }
            None => {
                let names: Vec<&String> = p.surface.groups.keys().collect();
                return Err(bad(
                    &format!("{key}.group"),
                    &z.group,
                    &format!("a physical group of the surface mesh: it has {names:?}"),
                ));
            }
        };
        for &e in &group.elements {
            if let Some(other) = element_zone[e] {
                return Err(bad(
                    &format!("{key}.group"),
                    &z.group,
                    &format!(
                        "zones must not overlap; it shares elements with zones[{other}] ({:?})",
                        c.zones[other].group
                    ),
                ));
            }
            element_zone[e] = Some(i);
        }
        zones.push(Zone { key, permeability, anisotropy, law });
    }
    Ok((zones, element_zone))
}

/// The compaction law of zone `key` (`key.law`): poro-elastic, in a poro-elastic preform.
fn zone_law(
    l: Option<&FabricLawConfig>,
    fvf0: f64,
    fabric: &FabricLaw,
    key: &str,
    bad: &BadFn,
) -> Result<Option<CompactionLaw>, ConfigError> {
    let Some(l) = l else { return Ok(None) };
    let at = format!("{key}.law");
    if matches!(fabric, FabricLaw::Rigid) {
        return Err(bad(
            &format!("{at}.kind"),
            &"a compaction law",
            "needs a poro-elastic preform (fabric.law other than 'rigid'): the columns of a rigid fabric are not solved",
        ));
    }
    match fabric_law(l, fvf0, &at, bad)? {
        FabricLaw::Elastic(law) => Ok(Some(law)),
        FabricLaw::Rigid => Err(bad(
            &format!("{at}.kind"),
            &"rigid",
            "a zone's law is one of the poro-elastic kinds of fabric.law (hypoelastic, power-law, tabulated, st-venant-kirchhoff)",
        )),
    }
}

/// Resolves the places of gates and vents on the box or the layered mesh.
struct Places<'a> {
    file: &'a Path,
    prefix: &'a str,
    dim: usize,
    preform: Option<&'a crate::preform::Preform>,
}

impl Places<'_> {
    fn bad(&self, k: &str, v: &dyn std::fmt::Display, allowed: &str) -> ConfigError {
        ConfigError::invalid(self.file, &format!("{}.{k}", self.prefix), v, allowed)
    }

    /// A side as `inlet.side` / `outlet.side` name it; on a layered mesh the faces of its
    /// group (or of the base / mould face).
    fn side(&self, key: &str, side: Side) -> Result<Place, ConfigError> {
        let Some(p) = self.preform else { return Ok(Place::Side(side)) };
        let name = format!("{side:?}").to_lowercase();
        match side {
            Side::Top | Side::Bottom => Ok(Place::Faces(self.level_faces(p, side))),
            _ => self.group(key, &name),
        }
    }

    fn level_faces(&self, p: &crate::preform::Preform, side: Side) -> Vec<usize> {
        let want = if side == Side::Top { Across::Top } else { Across::Base };
        (0..p.mesh.faces.len()).filter(|&f| p.mesh.faces[f].across == want).collect()
    }

    /// A physical group of the surface mesh, or a side of the box.
    fn group(&self, key: &str, name: &str) -> Result<Place, ConfigError> {
        let Some(p) = self.preform else {
            let sides =
                if self.dim == 2 { "left, right, bottom, top" } else { "left, right, bottom, top, front, back" };
            return match crate::gates::box_side(name) {
                Some(side) if self.dim == 3 || !matches!(side, Side::Front | Side::Back) => Ok(Place::Side(side)),
                _ => Err(self.bad(
                    key,
                    &name,
                    &format!("a side of the box: {sides} (physical groups need mesh.surface)"),
                )),
            };
        };
        let faces = match crate::gates::group_faces(&p.surface, &p.mesh, name) {
            Some(faces) => faces,
            None => match crate::gates::box_side(name) {
                Some(side @ (Side::Top | Side::Bottom)) => self.level_faces(p, side),
                _ => {
                    let names: Vec<&String> = p.surface.groups.keys().collect();
                    return Err(self.bad(
                        key,
                        &name,
                        &format!("a physical group of the surface mesh: it has {names:?}"),
                    ));
                }
            },
        };
        if faces.is_empty() {
            return Err(self.bad(
                key,
                &name,
                "a group that touches a node of the surface's elements (this one touches none)",
            ));
        }
        Ok(Place::Faces(faces))
    }

    /// No face is in two gates or vents.
    fn disjoint(&self, gates: &[Gate], vents: &[Vent]) -> Result<(), ConfigError> {
        let all: Vec<(&str, &Place)> = gates
            .iter()
            .map(|g| (g.key.as_str(), &g.place))
            .chain(vents.iter().map(|v| (v.key.as_str(), &v.place)))
            .collect();
        for (i, (a, pa)) in all.iter().enumerate() {
            for (b, pb) in &all[..i] {
                let shared = match (pa, pb) {
                    (Place::Side(x), Place::Side(y)) => x == y,
                    (Place::Faces(x), Place::Faces(y)) => x.iter().any(|f| y.binary_search(f).is_ok()),
                    _ => false,
                };
                if shared {
                    let key = if a.starts_with("gates") || a.starts_with("vents") {
                        format!("{a}.group")
                    } else {
                        format!("{a}.side")
                    };
                    return Err(self.bad(
                        &key,
                        a,
                        &format!("gates and vents must not share faces; this one shares some with {b}"),
                    ));
                }
            }
        }
        Ok(())
    }
}
