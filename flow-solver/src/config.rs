//! The `[participants.flow]` table of a scene, as written (raw). Every key with unit, default and
//! allowed values; `setup.rs` checks the values and builds the validated model.
//!
//! ```toml
//! [participants.flow]
//! fabric = { length = 0.2, height = 0.004, bottom = 0.02, fvf0 = 0.25 }
//! permeability = { kind = "exponential", c0 = 1.0e-8, c1 = -9.2103 }
//! resin = { viscosity = 0.1 }
//! air = { kind = "passive" }
//! mould = { stroke = 0.002, stroke_time = 0.5 }
//! inlet = { side = "left", superficial_velocity = 0.01, start = 0.5 }
//! outlet = { side = "right", pressure = 1.0e5 }
//! mesh = { nx = 200, ny = 8 }
//! ```

use std::num::NonZeroUsize;

use serde::Deserialize;

use crate::schedule::Schedule;

/// The whole flow-solver section.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlowConfig {
    /// The preform layer: geometry, initial fibre volume fraction, compaction law.
    pub fabric: FabricConfig,
    /// Principal permeability as a law of the fibre volume fraction.
    pub permeability: PermeabilityConfig,
    /// Anisotropy and orientation of the permeability tensor. Default: isotropic.
    #[serde(default)]
    pub anisotropy: AnisotropyConfig,
    pub resin: ResinConfig,
    /// Air model. Default: passive air at the outlet pressure.
    #[serde(default)]
    pub air: AirConfig,
    /// Mould wall (top side) motion. Default: no stroke.
    #[serde(default)]
    pub mould: MouldConfig,
    /// The single inlet of a simple scene (the one-gate case of `gates`). Absent: `gates`.
    #[serde(default)]
    pub inlet: Option<InletConfig>,
    /// Vent / outlet at a fixed pressure (the one-vent case of `vents`). Absent (and no
    /// `vents`): a closed mould.
    #[serde(default)]
    pub outlet: Option<OutletConfig>,
    /// Gates by physical group (or box side), as many as the part needs.
    #[serde(default)]
    pub gates: Vec<GateConfig>,
    /// Vents by physical group (or box side).
    #[serde(default)]
    pub vents: Vec<VentConfig>,
    /// Zones of their own material by physical surface group (`mesh.surface` only).
    #[serde(default)]
    pub zones: Vec<ZoneConfig>,
    pub mesh: MeshConfig,
    /// Interface (bottom side) motion when no partner sends a displacement. Default: fixed.
    #[serde(default)]
    pub interface: InterfaceConfig,
    /// Robin-type interface stabilisation (DESIGN.md 3.3). Default: none.
    #[serde(default)]
    pub interface_compliance: InterfaceComplianceConfig,
    /// Time-stepping controls. Defaults suit the reference case.
    #[serde(default)]
    pub numerics: NumericsConfig,
}

/// `interface_compliance = { kind = "none" }`, `{ kind = "uniform", value = 1.5e-9 }` or
/// `{ kind = "partner", safety_factor = 1.0 }`: the compliance S~ (m/Pa) the flow solver
/// assumes for its partner at every interface face. The interface then gives way by S~ times
/// the change of the compressive traction since the traction last sent; at convergence the
/// two agree, so the coupled answer is the same, but the coupling iteration contracts by
/// |1 - S/S~| instead of amplifying by the coupling strength.
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum InterfaceComplianceConfig {
    #[default]
    None,
    /// A given compliance (m/Pa), > 0.
    Uniform { value: f64 },
    /// Announced by the partner through the protocol before the first window (a core-solver
    /// core estimates it from its own stiffness, a spring-bed stub gives its compliance; the
    /// largest over the interface is used); times `safety_factor` (> 0, default 1; above 1 is
    /// the safe side).
    Partner {
        #[serde(default = "one")]
        safety_factor: f64,
    },
}

/// `fabric = { ... }`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FabricConfig {
    /// Flow length along x (m), > 0.
    pub length: f64,
    /// Initial (uncompacted) thickness along y (m), > 0.
    pub height: f64,
    /// Extent along z (m), > 0. Default 1 (2D results are per metre of width).
    #[serde(default = "one")]
    pub width: f64,
    /// y of the bottom (interface) side (m). Default 0.
    #[serde(default)]
    pub bottom: f64,
    /// Initial fibre volume fraction, in (0, 1).
    pub fvf0: f64,
    /// Initial resin saturation of the pores, in [0, 1]. Default 0 (dry).
    #[serde(default)]
    pub initial_saturation: f64,
    /// Compaction law of the fabric. Default rigid: the fabric deforms only with its boundaries.
    #[serde(default)]
    pub law: FabricLawConfig,
    /// How a poro-elastic fabric is solved. Default: through-thickness columns.
    #[serde(default)]
    pub solid: SolidConfig,
}

/// `fabric.solid = { kind = "columns" }` or
/// `fabric.solid = { kind = "plane-strain", left = "sliding", right = "sliding", interface = "bonded" }`.
#[derive(Debug, Clone, Copy, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum SolidConfig {
    /// 1D per node column through the thickness (any dimension).
    #[default]
    Columns,
    /// Plane-strain finite-volume solid on the flow mesh (2D meshes only).
    PlaneStrain {
        /// The end at x = 0: "sliding" (normal displacement zero) or "free" (no traction).
        #[serde(default)]
        left: EndSupportName,
        /// The end at x = length, as `left`.
        #[serde(default)]
        right: EndSupportName,
        /// The interface side: "bonded" (both displacement components from the partner) or
        /// "sliding" (only the normal one; no tangential traction).
        #[serde(default)]
        interface: InterfaceSupportName,
    },
}

/// Support of an end of the fabric layer.
#[derive(Debug, Clone, Copy, Deserialize, Default, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum EndSupportName {
    #[default]
    Sliding,
    Free,
}

/// Support of the fabric on the interface side.
#[derive(Debug, Clone, Copy, Deserialize, Default, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum InterfaceSupportName {
    #[default]
    Bonded,
    Sliding,
}

/// `fabric.law = { kind = "rigid" }` or
/// `fabric.law = { kind = "hypoelastic", e_ref = 1.0e6, fvf_ref = 0.5, nu = 0.0 }`.
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum FabricLawConfig {
    /// No effective stress; interior nodes are distributed linearly between the moving sides.
    #[default]
    Rigid,
    /// Poro-elastic fabric, hypoelastic in true strain: d(sigma_eff) = E(FVF) d(eps), with
    /// E(FVF) = e_ref FVF / fvf_ref. e_ref (Pa) > 0; fvf_ref in (0, 1), default 0.5; Poisson
    /// ratio nu in [0, 0.5), default 0 (the laterally confined column uses the constrained
    /// modulus E (1 - nu) / ((1 + nu) (1 - 2 nu))).
    Hypoelastic {
        e_ref: f64,
        #[serde(default = "half")]
        fvf_ref: f64,
        #[serde(default)]
        nu: f64,
    },
    /// The same with E(FVF) = e_ref (FVF / fvf_ref)^exponent, exponent >= 0 (0: constant E).
    PowerLaw {
        e_ref: f64,
        #[serde(default = "half")]
        fvf_ref: f64,
        exponent: f64,
        #[serde(default)]
        nu: f64,
    },
    /// Hypoelastic in true strain with the confined compressive stress (Pa) tabulated against
    /// FVF: fvf strictly increasing in (0, 1), stress strictly increasing, same length >= 2;
    /// linear between rows and beyond the ends; measured from its value at fvf0. Poisson
    /// ratio nu in [0, 0.5) for the plane-strain solid, default 0.
    Tabulated {
        fvf: Vec<f64>,
        stress: Vec<f64>,
        #[serde(default)]
        nu: f64,
    },
    /// St. Venant-Kirchhoff (total Lagrangian, as in the original method): Young's modulus e
    /// (Pa) > 0, Poisson ratio nu in [0, 0.5), default 0. Its confined stress peaks at the
    /// stretch 1/sqrt(3).
    StVenantKirchhoff {
        e: f64,
        #[serde(default)]
        nu: f64,
    },
}

/// `permeability = { kind = ..., ... }`: principal value K1 (m^2) as a function of FVF.
#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum PermeabilityConfig {
    /// K = k (m^2), > 0.
    Constant { k: f64 },
    /// K = c0 exp(c1 FVF); c0 (m^2) > 0, c1 finite (e.g. ln(1e-4) = -9.2103).
    Exponential { c0: f64, c1: f64 },
    /// K = k_ref (FVF / fvf_ref)^exponent; k_ref (m^2) > 0, fvf_ref in (0, 1).
    PowerLaw { k_ref: f64, fvf_ref: f64, exponent: f64 },
    /// Kozeny-Carman: K = r^2 (1 - FVF)^3 / (4 k FVF^2); fibre_radius r (m) > 0,
    /// kozeny_constant k > 0.
    KozenyCarman { fibre_radius: f64, kozeny_constant: f64 },
    /// Log-linear interpolation in a table: fvf strictly increasing in (0, 1), k (m^2) > 0,
    /// same length >= 2; held constant outside the table.
    Table { fvf: Vec<f64>, k: Vec<f64> },
}

/// `anisotropy = { ratio_2 = 0.25, ratio_3 = 1.0, angle = 30.0 }`, or with laws of their own:
/// `anisotropy = { k2 = { kind = "constant", k = 2.5e-11 }, angle = 30.0, reference = [1, 0, 0] }`.
///
/// The principal axes: on the structured box axis 1 lies in the x-y plane at `angle` from x
/// towards y, axis 2 normal to it in that plane, axis 3 = z. On an imported surface
/// (`mesh.surface`) axes 1 and 2 lie in the tangent plane of each surface element and axis 3
/// is its normal (through the thickness): axis 1 is `reference` projected onto the tangent
/// plane and turned by `angle` about the normal (right-handed), the convention of RTM tools.
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct AnisotropyConfig {
    /// K2 / K1, > 0. Default 1 (or `k2`).
    #[serde(default)]
    pub ratio_2: Option<f64>,
    /// K3 / K1, > 0. Default 1 (or `k3`).
    #[serde(default)]
    pub ratio_3: Option<f64>,
    /// K2 (m^2) as a law of FVF of its own, the kinds of `permeability`; not with `ratio_2`.
    #[serde(default)]
    pub k2: Option<PermeabilityConfig>,
    /// K3 (m^2) as a law of FVF of its own; not with `ratio_3`.
    #[serde(default)]
    pub k3: Option<PermeabilityConfig>,
    /// Angle of axis 1 (degrees), finite. Default 0.
    #[serde(default)]
    pub angle: f64,
    /// Imported surfaces only: the reference vector [x, y, z] of axis 1, finite, not normal
    /// to any element. Default [1, 0, 0].
    #[serde(default)]
    pub reference: Option<[f64; 3]>,
}

/// `resin = { viscosity = 0.1 }`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResinConfig {
    /// Dynamic viscosity (Pa s), > 0. The resin is incompressible.
    pub viscosity: f64,
}

/// `air = { kind = "passive" }` or `air = { kind = "ideal-gas", initial_pressure = 1e5 }`.
#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum AirConfig {
    /// Air leaves freely: the unfilled region is at `pressure` (Pa, > 0; default the outlet
    /// pressure, or 1e5 in a closed mould).
    Passive { pressure: Option<f64> },
    /// Isothermal ideal gas, uniform pressure in each connected air pocket; pockets touching the
    /// outlet are at the outlet pressure. initial_pressure (Pa, > 0; default the outlet pressure,
    /// or 1e5 in a closed mould).
    IdealGas { initial_pressure: Option<f64> },
}

impl Default for AirConfig {
    fn default() -> Self {
        AirConfig::Passive { pressure: None }
    }
}

/// `mould = { stroke = 0.002, stroke_time = 0.5, start = 0.0 }`.
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct MouldConfig {
    /// Downward travel of the mould wall (m), >= 0. Default 0.
    #[serde(default)]
    pub stroke: f64,
    /// Duration of the linear ramp (s), > 0 when stroke > 0.
    #[serde(default)]
    pub stroke_time: f64,
    /// Start of the ramp (s), >= 0. Default 0.
    #[serde(default)]
    pub start: f64,
    /// Direction the mould closes in (a vector, normalised; each node column shortens by the
    /// stroke's component along its own direction). Default: each column's own direction, the
    /// surface normal (-y for the box: the wall moves down).
    pub press_direction: Option<[f64; 3]>,
}

/// A side of the fabric block.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SideName {
    /// x = 0
    Left,
    /// x = length
    Right,
    /// the interface side (y = bottom)
    Bottom,
    /// the mould wall (y = bottom + height)
    Top,
    /// z = 0 (3D only)
    Front,
    /// z = width (3D only)
    Back,
    /// A side face of an imported surface on a boundary edge that no side group names (not a
    /// scene value: gates and vents name such edges by their own groups).
    #[serde(skip)]
    Edge,
}

/// `inlet = { side = "left", start = 0.5, superficial_velocity = 0.01 }`: exactly one of `side`
/// and `hole`, exactly one of `superficial_velocity`, `flow_rate`, `pressure`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InletConfig {
    /// The whole side is the inlet gate.
    pub side: Option<SideName>,
    /// A hole: the cells whose centres lie within `radius` of `centre` (pressure inlets only).
    pub hole: Option<HoleConfig>,
    /// Injection start (s), >= 0. Default 0. Before it the inlet is a closed wall.
    #[serde(default)]
    pub start: f64,
    /// Superficial (Darcy) velocity into the fabric through the side (m/s), >= 0; a constant
    /// or a table over absolute time.
    pub superficial_velocity: Option<Schedule>,
    /// Volume flow rate through the side (m^3/s; per metre of width in 2D unless a width is
    /// given), >= 0, split over the side's faces by area.
    pub flow_rate: Option<Schedule>,
    /// Absolute inlet pressure (Pa), > 0.
    pub pressure: Option<Schedule>,
}

/// `gates = [{ group = "gate", flow_rate = 1.0e-6, open = 0.0, close = 30.0 }]`: where
/// (`group`: a physical group of `mesh.surface`, or on the box one of its sides `left`,
/// `right`, `bottom`, `top`, `front`, `back`) and exactly one of `superficial_velocity`,
/// `flow_rate`, `pressure`. What a group injects through follows its dimension: a point (a
/// node column) or a line injects through the side faces along the part's boundary where it
/// lies on the boundary, else through the mould face of the elements that touch it; a surface
/// group (an area gate) through the mould face of its elements.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GateConfig {
    pub group: String,
    /// Superficial (Darcy) velocity through every gate face (m/s), >= 0.
    pub superficial_velocity: Option<Schedule>,
    /// Volume rate of the gate (m^3/s; per metre of width in 2D), >= 0, shared by face area.
    pub flow_rate: Option<Schedule>,
    /// Absolute pressure held on the gate's faces (Pa), > 0.
    pub pressure: Option<Schedule>,
    /// Opening time (s), >= 0. Default 0. Before it the gate is a wall.
    #[serde(default)]
    pub open: f64,
    /// Closing time (s), > open. Default: never. After it the gate is a wall.
    pub close: Option<f64>,
}

/// `vents = [{ group = "vent", pressure = 1.0e5, close = 20.0, close_on_arrival = true }]`:
/// where (as a gate's `group`), the pressure it holds (Pa, absolute, > 0), and when it closes:
/// at `close` (s, > 0; default never) or, with `close_on_arrival` (default false), as soon
/// as one cell behind it is full of resin.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VentConfig {
    pub group: String,
    pub pressure: f64,
    pub close: Option<f64>,
    #[serde(default)]
    pub close_on_arrival: bool,
}

/// `zones = [{ group = "ring", permeability = { kind = "constant", k = 1.0e-9 } }]`: the
/// elements of a physical group of `mesh.surface` (of the surface's own dimension) and the
/// permeability of the cells over them, in the same tables as the preform's own
/// `permeability` and `anisotropy` (default isotropic; the fibre angle stays the preform's),
/// and optionally the compaction law of the node columns on them (`law`, the table of
/// `fabric.law`, a poro-elastic kind in a poro-elastic preform; default the preform's; a column
/// on a zone's border takes the side with most of its area, `column_laws.rs`). The initial
/// FVF stays `fabric.fvf0`. No element may be in two zones.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ZoneConfig {
    pub group: String,
    pub permeability: PermeabilityConfig,
    #[serde(default)]
    pub anisotropy: AnisotropyConfig,
    #[serde(default)]
    pub law: Option<FabricLawConfig>,
}

/// `hole = { centre = [x, y], radius = r }` (3 coordinates in 3D).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HoleConfig {
    /// Hole centre (m), dim coordinates.
    pub centre: Vec<f64>,
    /// Hole radius (m), > 0, must contain at least one cell centre.
    pub radius: f64,
}

/// `outlet = { side = "right", pressure = 1.0e5 }`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutletConfig {
    pub side: SideName,
    /// Absolute pressure (Pa), > 0. Also the reference pressure of the interface force.
    pub pressure: f64,
}

/// `mesh = { nx = 200, ny = 8 }` (2D) or `mesh = { nx = 40, ny = 4, nz = 10 }` (3D), or layers
/// over an imported surface: `mesh = { surface = "part.msh", ny = 4 }`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshConfig {
    /// Cells along x, >= 1; required on the box, absent with `surface`.
    pub nx: Option<NonZeroUsize>,
    /// Cells (layers) through the thickness, >= 1.
    pub ny: NonZeroUsize,
    /// Cells along z, >= 1; absent for a 2D (plane) model (box only).
    pub nz: Option<NonZeroUsize>,
    /// A Gmsh MSH 4.1 surface (first-order quads; a polyline of segments in the plane z = 0
    /// for 2D), relative to the scene file: the preform's face on the core, extruded by
    /// `fabric.height` along its averaged node normals in `ny` layers. Its boundary edges (2D:
    /// end points) carry physical groups named after the sides `left`, `right`, `front`,
    /// `back` (a boundary edge in none of them is a wall, unless a gate or vent group holds
    /// it). The surface may face any way: the columns run along its normals, and
    /// `mould.press_direction` says where the mould closes.
    pub surface: Option<std::path::PathBuf>,
}

/// `interface = { kind = "fixed" }` or `{ kind = "uniform", displacement = [[t, uy], ...] }`.
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum InterfaceConfig {
    /// The interface stays where it is (rigid core).
    #[default]
    Fixed,
    /// The whole interface moves by `displacement` (m, a constant or a table over time) along
    /// each column's axis (+y on the box, the surface normal on an imported surface);
    /// used when running alone or when the partner sends nothing.
    Uniform { displacement: Schedule },
}

/// `numerics = { max_fill_step = 0.25, ... }`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NumericsConfig {
    /// Largest change of a cell's fill factor in one substep (Courant-type limit), in (0, 1].
    /// Default 0.25.
    #[serde(default = "default_max_fill_step")]
    pub max_fill_step: f64,
    /// Largest relative change of a closed air pocket's air volume in one substep, in (0, 1].
    /// Default 0.2.
    #[serde(default = "default_air_step")]
    pub air_step: f64,
    /// Smallest distance to the front inside a front cell, as a fraction of the cell, in (0, 0.5].
    /// Default 0.01.
    #[serde(default = "default_front_floor")]
    pub front_floor: f64,
    /// A cell counts as filled when its saturation is at least 1 - fill_tolerance, in (0, 0.01].
    /// Default 1e-9.
    #[serde(default = "default_fill_tolerance")]
    pub fill_tolerance: f64,
    /// Substeps allowed in one coupling window before giving up, >= 1. Default 100000.
    #[serde(default = "default_max_substeps")]
    pub max_substeps: usize,
    /// Poro-elastic fabric: the pressure-fabric iteration (the columns' Newton, the plane-strain
    /// solid's Newton on nodes and pressures) stops when the pressure changes by less than this times the stress
    /// level and the nodes by less than this times the column height (Newton: or its error
    /// estimate, contraction times the last change, is below that), in (0, 1e-3]. Default 1e-10.
    #[serde(default = "default_solid_tolerance")]
    pub solid_tolerance: f64,
    /// Pressure-fabric iterations (Newton steps or split iterations) allowed per substep, >= 1.
    /// Default 200.
    #[serde(default = "default_max_solid_iterations")]
    pub max_solid_iterations: usize,
    /// Columns' Newton: steps taken per Jacobian and LU factorization, >= 1. Default 1 (Newton,
    /// quadratic); m > 1 keeps the substep's factor for m steps (Shamanskii's method, order
    /// m + 1 per factorization), and refactors early when a kept factor's step does not contract.
    #[serde(default = "one_step")]
    pub steps_per_jacobian: usize,
    /// Columns' Newton: its first iterate in each substep. Default extrapolated.
    #[serde(default)]
    pub first_iterate: FirstIterate,
    /// Columns' Newton: a substep may stop after its first step when the Newton constant
    /// measured over earlier substeps predicts the error left within a tenth of
    /// solid_tolerance (newton_loop.rs, `NewtonConstant`). Default true.
    #[serde(default = "yes")]
    pub predicted_stop: bool,
    /// Plane-strain fabric: the coefficient of the pressure stabilisation (Rodrigo, Gaspar, Hu
    /// and Zikatanov 2016: coefficient times h^2 / M times the Laplacian of the substep's
    /// pressure increment), in [0, 1]. Default 0.25, theirs; 0 turns it off (for studies: the
    /// pressure checkerboards at small steps under a non-uniform load).
    #[serde(default = "default_pressure_stabilisation")]
    pub pressure_stabilisation: f64,
    /// Rigid fabric: how the pressure system is solved when its values change (kept_factor.rs).
    #[serde(default)]
    pub pressure_solver: PressureSolver,
}

/// `numerics.first_iterate`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FirstIterate {
    /// Each full cell's pressure carried on along its rate over the last substep: a smooth
    /// fill's first step is then its second difference in time (about 1e-6 of the stress level
    /// in the reference) instead of its first (1e-3).
    #[default]
    Extrapolated,
    /// The pressures at the substep's start.
    Start,
}

/// `numerics.pressure_solver`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PressureSolver {
    /// A new Cholesky factorization for every new matrix (the kept one when the values are
    /// the same).
    #[default]
    Direct,
    /// Conjugate gradients preconditioned by the last factor, refactorizing when they take
    /// more than a few iterations.
    KeptFactor,
    /// Conjugate gradients preconditioned by smoothed-aggregation algebraic multigrid
    /// (multigrid_cg.rs): for large meshes, where a factor's fill grows faster than the cells.
    Multigrid,
}

impl Default for NumericsConfig {
    fn default() -> Self {
        NumericsConfig {
            max_fill_step: default_max_fill_step(),
            air_step: default_air_step(),
            front_floor: default_front_floor(),
            fill_tolerance: default_fill_tolerance(),
            max_substeps: default_max_substeps(),
            solid_tolerance: default_solid_tolerance(),
            max_solid_iterations: default_max_solid_iterations(),
            steps_per_jacobian: one_step(),
            first_iterate: FirstIterate::Extrapolated,
            predicted_stop: true,
            pressure_stabilisation: default_pressure_stabilisation(),
            pressure_solver: PressureSolver::Direct,
        }
    }
}

fn one() -> f64 {
    1.0
}
fn half() -> f64 {
    0.5
}
fn default_pressure_stabilisation() -> f64 {
    0.25
}
fn yes() -> bool {
    true
}
fn one_step() -> usize {
    1
}
fn default_solid_tolerance() -> f64 {
    1e-10
}
fn default_max_solid_iterations() -> usize {
    200
}
fn default_max_fill_step() -> f64 {
    0.25
}
fn default_air_step() -> f64 {
    0.2
}
fn default_front_floor() -> f64 {
    0.01
}
fn default_fill_tolerance() -> f64 {
    1e-9
}
fn default_max_substeps() -> usize {
    100_000
}
