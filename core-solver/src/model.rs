//! From a validated configuration to a mesh with supports, material and interface.

use std::path::Path;

use protocol::config::ConfigError;

use crate::box_mesh::{box_mesh, BoxSpec};
use crate::config::{InterfaceLoad, MaterialConfig, MeshSource, Support, Validated};
use crate::dofs::{Constraints, DofMap};
use crate::hyperelastic::NeoHookean;
use crate::material::LinearElastic;
use crate::mesh::{Face, Mesh};
use crate::newton::NewtonSettings;

/// The loaded surface the coupler sees.
#[derive(Debug, Clone)]
pub struct Interface {
    /// Mesh nodes of the surface, ascending; interface vertex i is mesh node `nodes[i]`.
    pub nodes: Vec<usize>,
    pub faces: Vec<Face>,
    /// What the coupled core reads on it: nodal forces or a pressure per vertex.
    pub load: InterfaceLoad,
    /// Unit vector (`dim` components) the interface's summary metrics are along: against the
    /// press direction, +y by default.
    pub opening: Vec<f64>,
}

/// Which constitutive law the model uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Law {
    /// Small strain, linear: one factorization, then substitutions.
    Linear,
    /// Total-Lagrangian neo-Hookean, solved by Newton.
    NeoHookean(NeoHookean, NewtonSettings),
}

/// Everything needed to assemble: the mesh, the numbered dofs, the material, the interface.
#[derive(Debug, Clone)]
pub struct Model {
    pub mesh: Mesh,
    pub dofs: DofMap,
    /// Small-strain constants (the neo-Hookean law's small-strain limit).
    pub material: LinearElastic,
    pub law: Law,
    pub interface: Interface,
}

/// Builds the model; `file` and `prefix` (e.g. "participants.core") name keys in errors.
pub fn build(cfg: &Validated, file: &Path, prefix: &str) -> Result<Model, ConfigError> {
    let mesh = match &cfg.mesh {
        MeshSource::Box(b) => box_mesh(&BoxSpec { kind: b.kind, size: b.size, cells: b.cells, grading: b.grading }),
        MeshSource::File(path) => read_mesh_file(path)
            .map_err(|e| ConfigError::invalid(file, &format!("{prefix}.mesh.file"), path.display(), &e))?,
    };
    let origin = mesh_origin(cfg);
    mesh.validate().map_err(|e| ConfigError::invalid(file, &format!("{prefix}.mesh"), &origin, &e.to_string()))?;
    let dofs = apply_supports(&mesh, cfg, file, prefix)?;
    let (e, nu) = cfg.material.e_nu();
    let material = LinearElastic { e, nu };
    let law = match cfg.material {
        MaterialConfig::Linear { .. } => Law::Linear,
        MaterialConfig::NeoHookean { e, nu } => Law::NeoHookean(
            NeoHookean::from_e_nu(e, nu),
            NewtonSettings {
                tolerance: cfg.newton.tolerance,
                max_iterations: cfg.newton.max_iterations,
                load_steps: cfg.newton.load_steps,
            },
        ),
    };
    let key = format!("{prefix}.interface");
    let missing = |e: crate::mesh::MeshError| {
        ConfigError::invalid(file, &key, &cfg.interface, &format!("a surface group of {origin}: {e}"))
    };
    let mut nodes = mesh.node_set(&cfg.interface).map_err(missing)?.to_vec();
    nodes.sort_unstable();
    nodes.dedup();
    let faces = mesh.surface(&cfg.interface).map_err(missing)?;
    if faces.is_empty() {
        return Err(ConfigError::invalid(file, &key, &cfg.interface, "a node set that contains whole element faces"));
    }
    let dim = mesh.dim();
    let opening = match cfg.opening.len() {
        3 if dim == 2 && cfg.opening[2] == 0.0 => cfg.opening[..2].to_vec(),
        n if n == dim => cfg.opening.clone(),
        _ => {
            return Err(ConfigError::invalid(
                file,
                &format!("{prefix}.press_direction"),
                format!("{:?}", cfg.opening.iter().map(|v| -v).collect::<Vec<_>>()),
                &format!("a vector in the mesh's {dim} dimensions (in 2D: in the x-y plane)"),
            ))
        }
    };
    Ok(Model { mesh, dofs, material, law, interface: Interface { nodes, faces, load: cfg.interface_load, opening } })
}

/// Where the mesh comes from, for messages: the file, or "the generated box".
fn mesh_origin(cfg: &Validated) -> String {
    match &cfg.mesh {
        MeshSource::File(path) => path.display().to_string(),
        MeshSource::Box(_) => "the generated box".to_string(),
    }
}

/// A mesh file by its extension: `.inp` (Abaqus/CalculiX) or `.msh` (Gmsh 4.1).
fn read_mesh_file(path: &Path) -> Result<Mesh, String> {
    match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
        Some("inp") => crate::inp::read_mesh(path).map_err(|e| e.to_string()),
        Some("msh") => crate::msh::read_mesh(path).map_err(|e| e.to_string()),
        _ => Err("a mesh file ending in .inp (Abaqus/CalculiX) or .msh (Gmsh 4.1)".to_string()),
    }
}

/// The axis a planar node set is normal to: the coordinate that does not vary over it.
fn normal_axis(mesh: &Mesh, nodes: &[usize]) -> Option<usize> {
    let dim = mesh.dim();
    let scale = mesh
        .coords
        .iter()
        .flat_map(|c| c.iter().take(dim).map(|v| v.abs()))
        .fold(0.0_f64, f64::max)
        .max(f64::MIN_POSITIVE);
    (0..dim).find(|&axis| {
        let (lo, hi) = nodes.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &n| {
            (lo.min(mesh.coords[n][axis]), hi.max(mesh.coords[n][axis]))
        });
        hi - lo <= 1e-9 * scale
    })
}

fn apply_supports(mesh: &Mesh, cfg: &Validated, file: &Path, prefix: &str) -> Result<DofMap, ConfigError> {
    let dim = mesh.dim();
    let mut constraints = Constraints::new(dim, mesh.node_count());
    for (name, support) in &cfg.supports {
        let key = format!("{prefix}.supports.{name}");
        let nodes = mesh.node_set(name).map_err(|e| {
            ConfigError::invalid(
                file,
                &key,
                format!("{support:?}"),
                &format!("a key that names a boundary set of {}: {e}", mesh_origin(cfg)),
            )
        })?;
        let mut prescribe = |component: usize, value: f64| -> Result<(), ConfigError> {
            for &n in nodes {
                constraints
                    .prescribe(n, component, value)
                    .map_err(|e| ConfigError::invalid(file, &key, format!("{support:?}"), &e.to_string()))?;
            }
            Ok(())
        };
        match support {
            Support::Free => {}
            Support::Fixed => (0..dim).try_for_each(|c| prescribe(c, 0.0))?,
            Support::Symmetry | Support::Roller => {
                let axis = normal_axis(mesh, nodes).ok_or_else(|| {
                    ConfigError::invalid(
                        file,
                        &key,
                        format!("{support:?}"),
                        "a set that is a plane x, y or z = const (else use \"fixed\")",
                    )
                })?;
                prescribe(axis, 0.0)?;
            }
            Support::Normal(n) => {
                let axis = crate::config::normal_axis(n).ok().filter(|&a| a < dim).ok_or_else(|| {
                    ConfigError::invalid(
                        file,
                        &format!("{key}.normal"),
                        format!("{n:?}"),
                        "an axis of the mesh's dimension",
                    )
                })?;
                prescribe(axis, 0.0)?;
            }
            Support::Displacement(v) => {
                if v.len() != dim {
                    return Err(ConfigError::invalid(
                        file,
                        &format!("{key}.displacement"),
                        format!("{v:?}"),
                        "one value (m) per spatial dimension",
                    ));
                }
                v.iter().enumerate().try_for_each(|(c, &x)| prescribe(c, x))?;
            }
        }
    }
    Ok(constraints.into_dof_map())
}
