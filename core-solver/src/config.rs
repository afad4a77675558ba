//! The `[participants.core]` section of a scene: raw serde types and their validation.
//!
//! ```toml
//! [participants.core]
//! geometry = { length = 0.2, height = 0.02 }        # m; width (m) only for 3D (hex20)
//! material = { kind = "linear", e = 1.0e7, nu = 0.3 } # Pa, -
//! mesh = { nx = 100, ny = 10, element = "quad8", grading = 1.0 }
//! supports = { bottom = "symmetry", left = "roller", right = "roller" }
//! interface = "top"                                 # node set that is loaded and reported
//! interface_load = "force"                          # or "pressure": what the core reads
//! press_direction = [0, -1, 0]                      # the mould closes along it (default -y)
//! load = { kind = "pressure", value = 1.0e5 }       # standalone `solve` only, Pa
//! newton = { tolerance = 1e-10, max_iterations = 30, load_steps = 1 }  # neo-hookean only
//! ```
//! `material = { kind = "neo-hookean", e, nu }` selects the large-strain law (Newton).
//! Instead of `geometry` and a box `mesh`, `mesh = { file = "core.inp" }` reads an Abaqus/CalculiX
//! input file, or `mesh = { file = "core.msh" }` a Gmsh 4.1 file (path relative to the scene's
//! folder, or to the coupler's `--base-dir`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use protocol::config::ConfigError;
use serde::Deserialize;

use crate::shape::ElementKind;

/// The whole section.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoreConfig {
    /// Box dimensions (m); required for a generated mesh, not allowed with `mesh.file`.
    pub geometry: Option<Geometry>,
    #[serde(default)]
    pub mesh: MeshConfig,
    pub material: MaterialConfig,
    /// Support per face (`left`, `right`, `bottom`, `top`, and in 3D `front`, `back`) or per node
    /// set of a mesh file. Default: bottom = "symmetry", left = right = "roller" (and in 3D
    /// front = back = "roller").
    pub supports: Option<BTreeMap<String, Support>>,
    /// Node set (box face) that carries the coupling interface. Default "top".
    #[serde(default = "default_interface")]
    pub interface: String,
    /// What the core reads on its interface: nodal forces ("force", default) or a pressure per
    /// interface vertex ("pressure"), integrated over the faces.
    #[serde(default)]
    pub interface_load: InterfaceLoad,
    /// The direction the mould closes in (a vector, normalised; 2 or 3 components as the
    /// mesh): the interface's summary metrics (mean displacement, total force) are along its
    /// opposite, the direction the interface faces. Default [0, -1, 0]: along +y.
    pub press_direction: Option<Vec<f64>>,
    /// Prescribed interface load for the standalone `solve` command; ignored when coupled.
    pub load: Option<LoadConfig>,
    /// Newton settings (neo-Hookean material only).
    #[serde(default)]
    pub newton: NewtonConfig,
}

fn default_interface() -> String {
    "top".to_string()
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Geometry {
    /// Extent along x, the flow direction (m).
    pub length: f64,
    /// Extent along y, the core thickness of the half model (m).
    pub height: f64,
    /// Extent along z (m), 3D only.
    pub width: Option<f64>,
}

/// Mesh: a structured box (nx, ny, nz, element, grading) or a file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshConfig {
    /// Cells along x (default 100).
    pub nx: Option<usize>,
    /// Cells along y (default 10).
    pub ny: Option<usize>,
    /// Cells along z, 3D only (default 4).
    pub nz: Option<usize>,
    /// "quad8" (2D plane strain, default) or "hex20" (3D); "tet10" only from a mesh file.
    #[serde(default = "default_element")]
    pub element: ElementKind,
    /// Height of the bottom cell row over the top (interface) row; > 1 refines toward the
    /// interface (default 1, uniform).
    #[serde(default = "default_grading")]
    pub grading: f64,
    /// Mesh file: Abaqus/CalculiX `.inp` (CPE8 or C3D20 elements, NSETs for supports) or Gmsh
    /// 4.1 `.msh` (second-order incomplete quads/hexes, physical groups for supports).
    pub file: Option<PathBuf>,
}

impl Default for MeshConfig {
    fn default() -> Self {
        MeshConfig { nx: None, ny: None, nz: None, element: default_element(), grading: 1.0, file: None }
    }
}

fn default_element() -> ElementKind {
    ElementKind::Quad8
}

fn default_grading() -> f64 {
    1.0
}

/// Constitutive law.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum MaterialConfig {
    /// Small-strain isotropic elasticity: `e` (Pa), `nu` (-).
    Linear { e: f64, nu: f64 },
    /// Compressible neo-Hookean, total Lagrangian (large strains), CalculiX's NEO HOOKE law
    /// with the small-strain limit `e` (Pa), `nu` (-): mu = e/(2(1+nu)), K = e/(3(1-2nu)).
    NeoHookean { e: f64, nu: f64 },
}

impl MaterialConfig {
    /// Small-strain constants (e, nu).
    pub fn e_nu(&self) -> (f64, f64) {
        match *self {
            MaterialConfig::Linear { e, nu } | MaterialConfig::NeoHookean { e, nu } => (e, nu),
        }
    }
}

/// Newton settings of the neo-Hookean material (ignored for the linear one).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NewtonConfig {
    /// Relative residual |R| / (|f_ext| + |f_int|) at convergence (default 1e-10).
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
    /// Newton iterations per load step (default 30).
    #[serde(default = "default_max_iterations")]
    pub max_iterations: usize,
    /// Load increments of a standalone solve (default 1; coupled runs start from the last state).
    #[serde(default = "default_load_steps")]
    pub load_steps: usize,
}

impl Default for NewtonConfig {
    fn default() -> Self {
        NewtonConfig {
            tolerance: default_tolerance(),
            max_iterations: default_max_iterations(),
            load_steps: default_load_steps(),
        }
    }
}

fn default_tolerance() -> f64 {
    1e-10
}

fn default_max_iterations() -> usize {
    30
}

fn default_load_steps() -> usize {
    1
}

/// What a support does to the nodes of its set.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub enum Support {
    /// No constraint.
    Free,
    /// All components zero.
    Fixed,
    /// Normal displacement zero (the set must be a plane x, y or z = const).
    Symmetry,
    /// Same as symmetry: a frictionless wall.
    Roller,
    /// A roller along a given normal, on a set of any shape: `{ normal = [nx, ny, nz] }`, the
    /// displacement along it is zero. The normal must lie along x, y or z.
    Normal(Vec<f64>),
    /// All components prescribed (m): `{ displacement = [ux, uy] }`.
    Displacement(Vec<f64>),
}

/// The interface field the core reads when coupled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InterfaceLoad {
    /// Nodal forces (N; N/m in 2D), `dim` per interface vertex, put on the vertices' nodes.
    #[default]
    Force,
    /// Pressure (Pa, positive into the core), one per interface vertex, interpolated with the
    /// faces' quadratic shape functions and integrated into consistent nodal forces.
    Pressure,
}

/// Interface load of the standalone mode, acting on the `interface` surface.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum LoadConfig {
    /// Uniform pressure `value` (Pa), pushing into the core.
    Pressure { value: f64 },
    /// Pressure varying linearly in x from `left` at x = 0 to `right` at x = length (Pa).
    LinearPressure { left: f64, right: f64 },
}

/// A generated box, after validation.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxConfig {
    pub kind: ElementKind,
    pub size: [f64; 3],
    pub cells: [usize; 3],
    pub grading: f64,
}

/// Where the mesh comes from, after validation.
#[derive(Debug, Clone, PartialEq)]
pub enum MeshSource {
    Box(BoxConfig),
    File(PathBuf),
}

/// Validated configuration.
#[derive(Debug, Clone)]
pub struct Validated {
    pub mesh: MeshSource,
    pub material: MaterialConfig,
    pub supports: BTreeMap<String, Support>,
    pub interface: String,
    pub interface_load: InterfaceLoad,
    /// Unit vector against `press_direction` ([0, 1, 0] by default), checked against the
    /// mesh's dimension when the model is built.
    pub opening: Vec<f64>,
    pub load: Option<LoadConfig>,
    pub newton: NewtonConfig,
}

/// Reads `[participants.NAME]` of `scene` and validates it; relative file names are relative
/// to the scene's folder.
pub fn load(scene: &Path, name: &str) -> Result<Validated, ConfigError> {
    load_with_base(scene, name, scene.parent().unwrap_or(Path::new(".")))
}

/// As [`load`], with relative file names relative to `base` (the coupler's `--base-dir`).
pub fn load_with_base(scene: &Path, name: &str, base: &Path) -> Result<Validated, ConfigError> {
    let raw: CoreConfig = protocol::config::participant_section(scene, name)?;
    raw.validate(scene, &format!("participants.{name}"), base)
}

fn positive(file: &Path, key: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::invalid(file, key, v, "a finite number > 0"))
    }
}

fn at_least_one(file: &Path, key: &str, v: usize) -> Result<(), ConfigError> {
    if v >= 1 {
        Ok(())
    } else {
        Err(ConfigError::invalid(file, key, v, "an integer >= 1"))
    }
}

/// The coordinate axis a roller normal lies along, or what is allowed.
pub fn normal_axis(n: &[f64]) -> Result<usize, String> {
    let allowed = "a unit vector along x, y or z, e.g. [0, 0, 1] (skew rollers are not supported)";
    let length = n.iter().map(|v| v * v).sum::<f64>().sqrt();
    if !(2..=3).contains(&n.len()) || !length.is_finite() || length == 0.0 {
        return Err(allowed.to_string());
    }
    let axis = (0..n.len()).max_by(|&a, &b| n[a].abs().total_cmp(&n[b].abs())).unwrap_or(0);
    // Components below 1e-12 of the length are round-off of an axis vector written by a program.
    if n.iter().enumerate().any(|(i, v)| i != axis && v.abs() > 1e-12 * length) {
        return Err(allowed.to_string());
    }
    Ok(axis)
}

impl CoreConfig {
    /// Semantic checks; `prefix` is the key path of the section (e.g. "participants.core"),
    /// `base` the folder relative file names start from.
    pub fn validate(self, file: &Path, prefix: &str, base: &Path) -> Result<Validated, ConfigError> {
        let key = |k: &str| format!("{prefix}.{k}");
        let (e, nu) = self.material.e_nu();
        positive(file, &key("material.e"), e)?;
        if !(nu > -1.0 && nu < 0.5) {
            return Err(ConfigError::invalid(
                file,
                &key("material.nu"),
                nu,
                "a Poisson ratio in (-1, 0.5); 0.5 (incompressible) is not supported",
            ));
        }
        positive(file, &key("newton.tolerance"), self.newton.tolerance)?;
        at_least_one(file, &key("newton.max_iterations"), self.newton.max_iterations)?;
        at_least_one(file, &key("newton.load_steps"), self.newton.load_steps)?;
        let mesh = match (&self.mesh.file, self.geometry) {
            (Some(path), None) => {
                for (k, given) in
                    [("nx", self.mesh.nx.is_some()), ("ny", self.mesh.ny.is_some()), ("nz", self.mesh.nz.is_some())]
                {
                    if given {
                        return Err(ConfigError::invalid(
                            file,
                            &key(&format!("mesh.{k}")),
                            "given",
                            "nothing: the mesh comes from mesh.file",
                        ));
                    }
                }
                MeshSource::File(base.join(path))
            }
            (Some(_), Some(_)) => {
                return Err(ConfigError::invalid(
                    file,
                    &key("geometry"),
                    "given",
                    "no geometry table when mesh.file is given",
                ))
            }
            (None, None) => {
                return Err(ConfigError::invalid(
                    file,
                    &key("geometry"),
                    "missing",
                    "a table { length, height } (m), or mesh.file",
                ))
            }
            (None, Some(g)) => {
                let kind = self.mesh.element;
                positive(file, &key("geometry.length"), g.length)?;
                positive(file, &key("geometry.height"), g.height)?;
                let nx = self.mesh.nx.unwrap_or(100);
                let ny = self.mesh.ny.unwrap_or(10);
                at_least_one(file, &key("mesh.nx"), nx)?;
                at_least_one(file, &key("mesh.ny"), ny)?;
                positive(file, &key("mesh.grading"), self.mesh.grading)?;
                let (width, nz) = match (kind, g.width) {
                    (ElementKind::Tet10, _) => {
                        return Err(ConfigError::invalid(
                            file,
                            &key("mesh.element"),
                            "tet10",
                            "quad8 or hex20 for a generated box; tet10 meshes come from mesh.file (Gmsh)",
                        ))
                    }
                    (ElementKind::Quad8, None) => (0.0, 0),
                    (ElementKind::Quad8, Some(w)) => {
                        return Err(ConfigError::invalid(
                            file,
                            &key("geometry.width"),
                            w,
                            "no width for the 2D element quad8 (use element = \"hex20\")",
                        ))
                    }
                    (ElementKind::Hex20, None) => {
                        return Err(ConfigError::invalid(
                            file,
                            &key("geometry.width"),
                            "missing",
                            "a width (m) for the 3D element hex20",
                        ))
                    }
                    (ElementKind::Hex20, Some(w)) => {
                        positive(file, &key("geometry.width"), w)?;
                        let nz = self.mesh.nz.unwrap_or(4);
                        at_least_one(file, &key("mesh.nz"), nz)?;
                        (w, nz)
                    }
                };
                if kind == ElementKind::Quad8 && self.mesh.nz.is_some() {
                    return Err(ConfigError::invalid(file, &key("mesh.nz"), "given", "no nz for the 2D element quad8"));
                }
                MeshSource::Box(BoxConfig {
                    kind,
                    size: [g.length, g.height, width],
                    cells: [nx, ny, nz],
                    grading: self.mesh.grading,
                })
            }
        };
        let three_d = matches!(&mesh, MeshSource::Box(b) if b.kind == ElementKind::Hex20);
        let supports = self.supports.unwrap_or_else(|| {
            let mut s = BTreeMap::from([
                ("bottom".to_string(), Support::Symmetry),
                ("left".to_string(), Support::Roller),
                ("right".to_string(), Support::Roller),
            ]);
            if three_d {
                s.insert("front".to_string(), Support::Roller);
                s.insert("back".to_string(), Support::Roller);
            }
            s
        });
        for (name, s) in &supports {
            if let Support::Normal(n) = s {
                normal_axis(n).map_err(|allowed| {
                    ConfigError::invalid(file, &key(&format!("supports.{name}.normal")), format!("{n:?}"), &allowed)
                })?;
            }
            if let Support::Displacement(v) = s {
                let dim = match &mesh {
                    MeshSource::Box(b) => Some(b.kind.dim()),
                    MeshSource::File(_) => None,
                };
                if dim.is_some_and(|d| d != v.len()) || v.iter().any(|x| !x.is_finite()) {
                    return Err(ConfigError::invalid(
                        file,
                        &key(&format!("supports.{name}.displacement")),
                        format!("{v:?}"),
                        "one finite value (m) per spatial dimension",
                    ));
                }
            }
        }
        let opening = match &self.press_direction {
            None => vec![0.0, 1.0, 0.0],
            Some(d) => {
                let length = d.iter().map(|v| v * v).sum::<f64>().sqrt();
                if !(2..=3).contains(&d.len()) || !length.is_finite() || length == 0.0 {
                    return Err(ConfigError::invalid(
                        file,
                        &key("press_direction"),
                        format!("{d:?}"),
                        "a finite, non-zero vector of 2 or 3 components (m/m), e.g. [0, 0, -1]",
                    ));
                }
                d.iter().map(|v| -v / length).collect()
            }
        };
        let pressures = match self.load {
            Some(LoadConfig::Pressure { value }) => vec![("load.value", value)],
            Some(LoadConfig::LinearPressure { left, right }) => vec![("load.left", left), ("load.right", right)],
            None => vec![],
        };
        for (k, v) in pressures {
            if !v.is_finite() {
                return Err(ConfigError::invalid(file, &key(k), v, "a finite pressure (Pa)"));
            }
        }
        Ok(Validated {
            mesh,
            material: self.material,
            supports,
            interface: self.interface,
            interface_load: self.interface_load,
            opening,
            load: self.load,
            newton: self.newton,
        })
    }
}
