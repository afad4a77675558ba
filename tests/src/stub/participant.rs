//! The stub participant: one mesh, read fields, one written field computed by a simple model.

use std::path::Path;

use protocol::config::{participant_section, ConfigError};
use protocol::{FieldSet, FieldSpec, InterfaceMesh, InterfaceSpec, Metrics, Participant, ParticipantError, TimeWindow};

use protocol::config::InvalidSetting;

use super::config::{FaultSpec, FieldDecl, ModelSpec, StubConfig};
use super::mesh::build_mesh;
use super::model::{FieldShape, Model};

/// Kind tag of the stub's snapshots.
const SNAPSHOT_KIND: &str = "stub/1";

/// A participant that stands in for a solver (see `StubConfig` for the scene keys).
pub struct StubParticipant {
    name: String,
    mesh: InterfaceMesh,
    read: Vec<FieldDecl>,
    write: FieldDecl,
    model: Model,
    /// Index into `read` of the model's input, if it has one.
    input: Option<usize>,
    faults: FaultSpec,
    /// Per-component value of the written field before the first window.
    initial: Option<Vec<f64>>,
    last_written: Option<Vec<f64>>,
}

impl StubParticipant {
    /// Builds the stub named `name`; relative files are relative to `base_dir`.
    pub fn new(config: StubConfig, name: &str, base_dir: &Path) -> Result<Self, InvalidSetting> {
        let mesh = build_mesh(&config.mesh)?;
        let dim = mesh.dim;
        let check = |key: &str, f: &FieldDecl| {
            if f.components == 1 || f.components == dim {
                Ok(())
            } else {
                Err(InvalidSetting::new(key, f.components, format!("1 or the mesh dimension {dim}")))
            }
        };
        for (i, f) in config.read.iter().enumerate() {
            check(&format!("read[{i}].components"), f)?;
        }
        for (i, f) in config.write.iter().enumerate() {
            check(&format!("write[{i}].components"), f)?;
        }
        let [write] = config.write.as_slice() else {
            return Err(InvalidSetting::new("write", format!("{} fields", config.write.len()), "exactly one field"));
        };
        let input = if Model::needs_input(&config.model) {
            match config.read.as_slice() {
                [r] if Model::accepts_input(&config.model, r.components as usize, write.components as usize) => Some(0),
                _ => {
                    return Err(InvalidSetting::new(
                        "read",
                        format!("{} fields", config.read.len()),
                        format!(
                            "exactly one field with {} components{} (this model maps it to '{}')",
                            write.components,
                            if matches!(config.model, ModelSpec::SpringBed { .. }) {
                                ", or 1 (a pressure)"
                            } else {
                                ""
                            },
                            write.name
                        ),
                    ))
                }
            }
        } else {
            None
        };
        config.faults.validate()?;
        if let Some(initial) = &config.initial {
            if initial.len() != write.components as usize || initial.iter().any(|v| !v.is_finite()) {
                return Err(InvalidSetting::new(
                    "initial",
                    format!("{initial:?}"),
                    format!("{} finite values, one per component of '{}'", write.components, write.name),
                ));
            }
        }
        let shape = FieldShape { name: &write.name, components: write.components as usize };
        let read_components = input.map_or(0, |i| config.read[i].components as usize);
        let model = Model::build(&config.model, &config.mesh, &mesh, &shape, read_components, base_dir)?;
        Ok(Self {
            name: name.to_string(),
            mesh,
            write: write.clone(),
            read: config.read,
            model,
            input,
            faults: config.faults,
            initial: config.initial,
            last_written: None,
        })
    }

    /// Reads `[participants.NAME]` of `scene`.
    pub fn from_scene(scene: &Path, name: &str, base_dir: &Path) -> Result<Self, ConfigError> {
        let config: StubConfig = participant_section(scene, name)?;
        Self::new(config, name, base_dir).map_err(|e| e.in_scene(scene, &format!("participants.{name}")))
    }

    pub fn mesh(&self) -> &InterfaceMesh {
        &self.mesh
    }

    fn spec(&self, f: &FieldDecl) -> FieldSpec {
        FieldSpec { name: f.name.clone(), mesh: self.mesh.name.clone(), components: f.components }
    }

    /// The read field the model uses, checked against the mesh.
    fn model_input<'a>(&self, read: &'a FieldSet) -> Result<Option<&'a [f64]>, ParticipantError> {
        let Some(i) = self.input else { return Ok(None) };
        let field = &self.read[i];
        let values = read.require(&field.name)?;
        let expected = self.mesh.vertex_count() * field.components as usize;
        if values.len() != expected {
            return Err(ParticipantError::Protocol(format!(
                "'{}' has {} values, expected {expected}",
                field.name,
                values.len()
            )));
        }
        Ok(Some(values))
    }
}

impl Participant for StubParticipant {
    fn interface(&self) -> InterfaceSpec {
        InterfaceSpec {
            meshes: vec![self.mesh.clone()],
            reads: self.read.iter().map(|f| self.spec(f)).collect(),
            writes: vec![self.spec(&self.write)],
        }
    }

    /// A spring bed announces its compliance at every vertex (m/Pa), as the core does its own.
    fn announced(&self) -> Vec<protocol::Announced> {
        match &self.model {
            Model::SpringBed { compliance, .. } => vec![protocol::Announced {
                name: "interface_compliance".into(),
                mesh: self.mesh.name.clone(),
                values: vec![*compliance; self.mesh.vertex_count()],
            }],
            _ => Vec::new(),
        }
    }

    fn initial_data(&mut self) -> Result<Option<FieldSet>, ParticipantError> {
        Ok(self.initial.as_ref().map(|per_component| {
            let values = (0..self.mesh.vertex_count()).flat_map(|_| per_component.iter().copied()).collect();
            FieldSet::new().with(&self.write.name, values)
        }))
    }

    fn save_checkpoint(&mut self) {
        // Stateless: every advance is a function of the window and the read values.
    }

    fn restore_checkpoint(&mut self) {}

    fn advance(&mut self, window: &TimeWindow, read: &FieldSet) -> Result<FieldSet, ParticipantError> {
        self.faults.before_advance(window)?;
        let input = self.model_input(read)?;
        let mut values =
            self.model.evaluate(&self.mesh, self.write.components as usize, window.end(), input).map_err(|e| {
                ParticipantError::Failed(format!("window {} iteration {}: {e}", window.index, window.iteration))
            })?;
        if self.faults.nan_due(window) {
            if let Some(v) = values.first_mut() {
                *v = f64::NAN;
            }
        }
        if self.faults.short_write_due(window) {
            values.pop();
        }
        self.last_written = Some(values.clone());
        Ok(FieldSet::new().with(&self.write.name, values))
    }

    fn write_snapshot(&self) -> Result<Vec<u8>, ParticipantError> {
        // the models are functions of the window: the last written values are all there is
        Ok(protocol::codec::encode_snapshot(SNAPSHOT_KIND, &self.last_written))
    }

    fn read_snapshot(&mut self, bytes: &[u8]) -> Result<(), ParticipantError> {
        let last: Option<Vec<f64>> = protocol::codec::decode_snapshot(SNAPSHOT_KIND, bytes)
            .map_err(|e| protocol::participant::snapshot_error(&self.name, e))?;
        let expected = self.mesh.vertex_count() * self.write.components as usize;
        if let Some(v) = last.as_ref().filter(|v| v.len() != expected) {
            return Err(ParticipantError::BadInput(format!(
                "{}: snapshot holds {} values of '{}', the mesh needs {expected}",
                self.name,
                v.len(),
                self.write.name
            )));
        }
        self.last_written = last;
        Ok(())
    }

    fn accept_window(&mut self, _window: &TimeWindow) -> Result<Metrics, ParticipantError> {
        let max_abs = self.last_written.as_ref().map_or(0.0, |v| v.iter().fold(0.0_f64, |m, x| m.max(x.abs())));
        Ok(vec![(format!("{}_max_abs_{}", self.name, self.write.name), max_abs)])
    }
}
