//! The stub's models at run time: from the written field's spec to its values in a window.

use std::path::Path;

use protocol::InterfaceMesh;

use protocol::config::InvalidSetting;

use super::config::{ExpressionSpec, MeshSpec, ModelSpec};
use super::expression::Expression;
use super::mesh::{outward_normal, tributary_measures};
use super::replay::ReplayTable;

/// Variables of a `prescribed` expression.
const PRESCRIBED_VARIABLES: [&str; 4] = ["t", "x", "y", "z"];
/// Variables of a `function` expression.
const FUNCTION_VARIABLES: [&str; 5] = ["u", "t", "x", "y", "z"];

/// A built model; `components` values per vertex.
pub enum Model {
    SpringBed { compliance: f64, load: BedLoad },
    Constant(Vec<f64>),
    Prescribed(Vec<Expression>),
    Function(Vec<Expression>),
    Replay(ReplayTable),
}

/// What a spring bed reads.
pub enum BedLoad {
    /// Nodal forces (the read field has the written field's shape), turned into tractions by
    /// the vertices' tributary measures: right where the sender lumped them over the same areas.
    Force { measure: Vec<f64> },
    /// The normal traction per vertex (one component, Pa, positive into the bed), mapped
    /// consistently: exact for a uniform pressure whatever the sender's mesh. The bed gives way
    /// against the mesh's outward normal.
    Pressure { normal: [f64; 3] },
}

/// What a model needs to know about the stub's fields.
pub struct FieldShape<'a> {
    pub name: &'a str,
    pub components: usize,
}

impl Model {
    /// Builds `spec` for the written field `write` on `mesh`; relative files are relative to
    /// `base_dir` (the scene's folder).
    pub fn build(
        spec: &ModelSpec,
        mesh_spec: &MeshSpec,
        mesh: &InterfaceMesh,
        write: &FieldShape,
        read_components: usize,
        base_dir: &Path,
    ) -> Result<Self, InvalidSetting> {
        let c = write.components;
        match spec {
            ModelSpec::SpringBed { compliance } => {
                if !(compliance.is_finite() && *compliance >= 0.0) {
                    return Err(InvalidSetting::new("model.compliance", compliance, "a finite number >= 0 (m/Pa)"));
                }
                let load = if read_components == 1 && c > 1 {
                    let normal = outward_normal(mesh_spec).ok_or_else(|| {
                        InvalidSetting::new(
                            "mesh.kind",
                            "(a mesh without one normal)",
                            "a 2D line or a box-face for a spring-bed that reads a pressure",
                        )
                    })?;
                    BedLoad::Pressure { normal }
                } else {
                    BedLoad::Force { measure: force_measures(mesh)? }
                };
                Ok(Model::SpringBed { compliance: *compliance, load })
            }
            ModelSpec::Prescribed { values: Some(values), expression: None } => {
                if values.len() != c || values.iter().any(|v| !v.is_finite()) {
                    return Err(InvalidSetting::new(
                        "model.values",
                        format!("{values:?}"),
                        format!("{c} finite numbers (one per component of '{}')", write.name),
                    ));
                }
                Ok(Model::Constant(values.clone()))
            }
            ModelSpec::Prescribed { values: None, expression: Some(e) } => {
                Ok(Model::Prescribed(compile_all("model.expression", e, c, &PRESCRIBED_VARIABLES)?))
            }
            ModelSpec::Prescribed { .. } => {
                Err(InvalidSetting::new("model", "prescribed", "exactly one of 'values' and 'expression'"))
            }
            ModelSpec::Function { expression } => {
                Ok(Model::Function(compile_all("model.expression", expression, c, &FUNCTION_VARIABLES)?))
            }
            ModelSpec::Replay { file } => {
                let path = if file.is_absolute() { file.clone() } else { base_dir.join(file) };
                let table = ReplayTable::load(&path, write.name, mesh.vertex_count(), c)
                    .map_err(|e| InvalidSetting::new("model.file", file.display(), e))?;
                Ok(Model::Replay(table))
            }
        }
    }

    /// Whether the model needs one read field.
    pub fn needs_input(spec: &ModelSpec) -> bool {
        matches!(spec, ModelSpec::SpringBed { .. } | ModelSpec::Function { .. })
    }

    /// Whether `spec` can read a field of `read` components when it writes `write`: the
    /// written field's shape, or for a spring bed also a scalar pressure under a vector.
    pub fn accepts_input(spec: &ModelSpec, read: usize, write: usize) -> bool {
        read == write || (matches!(spec, ModelSpec::SpringBed { .. }) && read == 1)
    }

    /// The written values (vertex-major) at the end time `t` of a window, given the read values
    /// `input` (same shape as the output) where the model needs them.
    pub fn evaluate(
        &mut self,
        mesh: &InterfaceMesh,
        components: usize,
        t: f64,
        input: Option<&[f64]>,
    ) -> Result<Vec<f64>, String> {
        let n = mesh.vertex_count();
        let input = || input.ok_or_else(|| "this model needs its read field".to_string());
        match self {
            Model::SpringBed { compliance, load: BedLoad::Force { measure } } => {
                let f = input()?;
                Ok((0..n * components).map(|k| *compliance * f[k] / measure[k / components]).collect())
            }
            Model::SpringBed { compliance, load: BedLoad::Pressure { normal } } => {
                let p = input()?;
                Ok((0..n * components).map(|k| -*compliance * p[k / components] * normal[k % components]).collect())
            }
            Model::Constant(values) => Ok((0..n).flat_map(|_| values.iter().copied()).collect()),
            Model::Prescribed(exprs) => evaluate_per_vertex(mesh, exprs, |_, xyz| [t, xyz[0], xyz[1], xyz[2]].to_vec()),
            Model::Function(exprs) => {
                let u = input()?;
                let c = components;
                let mut out = Vec::with_capacity(n * c);
                for v in 0..n {
                    let xyz = coordinates(mesh, v);
                    for (k, e) in exprs.iter_mut().enumerate() {
                        out.push(e.eval(&[u[v * c + k], t, xyz[0], xyz[1], xyz[2]])?);
                    }
                }
                Ok(out)
            }
            Model::Replay(table) => table.at(t),
        }
    }
}

/// Each vertex's tributary measure, for a bed that reads forces.
fn force_measures(mesh: &InterfaceMesh) -> Result<Vec<f64>, InvalidSetting> {
    let measure = tributary_measures(mesh).ok_or_else(|| {
        InvalidSetting::new("mesh.kind", "points", "a mesh with elements (line or box-face) for spring-bed")
    })?;
    if let Some(v) = measure.iter().position(|m| *m <= 0.0) {
        return Err(InvalidSetting::new("mesh", format!("vertex {v}"), "every vertex in an element of non-zero size"));
    }
    Ok(measure)
}

/// x, y, z of vertex `v` (z = 0 in 2D).
fn coordinates(mesh: &InterfaceMesh, v: usize) -> [f64; 3] {
    let mut xyz = [0.0; 3];
    xyz[..mesh.dim as usize].copy_from_slice(mesh.vertex(v));
    xyz
}

fn evaluate_per_vertex(
    mesh: &InterfaceMesh,
    exprs: &mut [Expression],
    args: impl Fn(usize, [f64; 3]) -> Vec<f64>,
) -> Result<Vec<f64>, String> {
    let mut out = Vec::with_capacity(mesh.vertex_count() * exprs.len());
    for v in 0..mesh.vertex_count() {
        let a = args(v, coordinates(mesh, v));
        for e in exprs.iter_mut() {
            out.push(e.eval(&a)?);
        }
    }
    Ok(out)
}

fn compile_all(
    key: &str,
    spec: &ExpressionSpec,
    components: usize,
    variables: &[&str],
) -> Result<Vec<Expression>, InvalidSetting> {
    let sources: Vec<&str> = match spec {
        ExpressionSpec::One(s) => vec![s.as_str(); components],
        ExpressionSpec::PerComponent(list) => {
            if list.len() != components {
                return Err(InvalidSetting::new(
                    key,
                    format!("{list:?}"),
                    format!("one expression, or {components} (one per component)"),
                ));
            }
            list.iter().map(String::as_str).collect()
        }
    };
    sources
        .iter()
        .enumerate()
        .map(|(k, s)| {
            Expression::compile(s, variables).map_err(|e| {
                let key = if matches!(spec, ExpressionSpec::One(_)) { key.to_string() } else { format!("{key}[{k}]") };
                InvalidSetting::new(key, format!("\"{s}\""), format!("an expression in {}: {e}", variables.join(", ")))
            })
        })
        .collect()
}
