//! The core as a coupling participant: reads "force" on its interface, writes "displacement".

use std::path::Path;

use protocol::cli::ParticipantArgs;
use protocol::config::ConfigError;
use protocol::participant::OutputMoment;
use protocol::{
    Announced, Elements, FieldSet, FieldSpec, InterfaceMesh, InterfaceSpec, Metrics, Participant, ParticipantError,
    TimeWindow,
};

use crate::compliance::UnitPressureResponse;
use crate::config::InterfaceLoad;
use crate::loads::VertexPressureLoad;
use crate::post::nodal_tensors;
use crate::solver::{CoreSolver, InterfaceCompliance};
use crate::vtu::VtkSeries;

/// Name of the interface mesh this participant announces.
pub const INTERFACE_MESH: &str = "core-interface";
/// Field read: nodal force on the core (N, N/m in 2D), global frame.
pub const FORCE: &str = "force";
/// Field read instead of [`FORCE`] with `interface_load = "pressure"`: pressure per interface
/// vertex (Pa, positive into the core).
pub const PRESSURE: &str = "pressure";
/// Field written: nodal displacement of the interface (m), global frame.
pub const DISPLACEMENT: &str = "displacement";

/// Interfaces with at most this many dofs are condensed to a dense compliance (at most 72 MB):
/// a coupling iteration is then a matrix-vector product instead of a sparse substitution.
pub const COMPLIANCE_MAX_DOFS: usize = 3000;

/// The core's quasi-static state: interface forces in, displacements out.
#[derive(Debug, Default, serde::Serialize, serde::Deserialize)]
struct State {
    /// Interface forces (`dim` per vertex).
    force: Vec<f64>,
    /// Interface displacements (`dim` per vertex).
    interface_u: Vec<f64>,
    /// Full displacement field, computed when needed (output) if the compliance was used.
    full: Option<Vec<f64>>,
}

impl Clone for State {
    fn clone(&self) -> Self {
        State { force: self.force.clone(), interface_u: self.interface_u.clone(), full: self.full.clone() }
    }

    /// Into the buffers `self` has: accepting a window or saving a checkpoint allocates nothing.
    fn clone_from(&mut self, source: &Self) {
        self.force.clone_from(&source.force);
        self.interface_u.clone_from(&source.interface_u);
        self.full.clone_from(&source.full);
    }
}

/// Kind tag of the core's restart snapshots; bump it when [`Snapshot`] changes.
const SNAPSHOT_KIND: &str = "core-solver/1";

/// What a restart snapshot holds: the accepted state, the run's extreme, and where the VTU
/// output stands.
#[derive(serde::Serialize, serde::Deserialize)]
struct Snapshot {
    accepted: State,
    max_interface_displacement: f64,
    output: Option<OutputSnapshot>,
}

/// [`Output`]'s counters and the files written so far.
#[derive(serde::Serialize, serde::Deserialize)]
struct OutputSnapshot {
    next: f64,
    last_time: f64,
    written: bool,
    entries: Vec<(f64, String)>,
}

/// Quasi-static core. Linear: each advance is a product with the interface compliance (or one
/// forward/back substitution); neo-Hookean: a Newton solve from the last state.
#[derive(Debug)]
pub struct CoreParticipant {
    solver: CoreSolver,
    compliance: Option<InterfaceCompliance>,
    trial: State,
    accepted: State,
    checkpoint: State,
    output: Option<Output>,
    max_interface_displacement: f64,
    /// Mean interface displacement per unit uniform pressure (m/Pa), linear models.
    pressure_compliance: Option<f64>,
    /// Per interface vertex, its displacement into the core per unit uniform pressure (m/Pa),
    /// announced to the partner (crate::compliance); empty if the estimate failed.
    vertex_compliance: Vec<f64>,
    /// The interface forces of a pressure per vertex (`interface_load = "pressure"`).
    pressure_load: Option<VertexPressureLoad>,
    /// The load read in the last advance (forces or a pressure per vertex; zeros if the
    /// message had none), kept to reuse its buffer.
    load: Vec<f64>,
}

/// VTU output every `interval` seconds of simulated time.
#[derive(Debug)]
struct Output {
    series: VtkSeries,
    interval: f64,
    next: f64,
    /// Time of the last accepted window, and whether that state is on disk.
    last_time: f64,
    written: bool,
}

impl CoreParticipant {
    /// `out` is the run folder (VTU files go to `out/vtk`), `output_interval` (s) how often;
    /// `None` writes the first and the last accepted state.
    pub fn new(mut solver: CoreSolver, out: Option<&Path>, output_interval: Option<f64>) -> Self {
        let n = solver.dim() * solver.model.mesh.node_count();
        let nv = solver.dim() * solver.model.interface.nodes.len();
        let compliance = solver.interface_compliance(COMPLIANCE_MAX_DOFS);
        let rest = State { force: vec![0.0; nv], interface_u: vec![0.0; nv], full: Some(vec![0.0; n]) };
        let output = out.map(|dir| Output {
            series: VtkSeries::new(&dir.join("vtk"), "core"),
            interval: output_interval.filter(|i| *i > 0.0).unwrap_or(f64::INFINITY),
            next: 0.0,
            last_time: 0.0,
            written: false,
        });
        let response = crate::compliance::unit_pressure_response(&mut solver);
        let pressure_compliance = match (&compliance, &response) {
            (Some(_), Ok(r)) => Some(mean_pressure_compliance(&solver, r)),
            _ => None,
        };
        if let Some(c) = pressure_compliance {
            tracing::info!(compliance_m_per_pa = c, "core: mean interface compliance under uniform pressure");
        }
        let vertex_compliance = match &response {
            Ok(r) => crate::compliance::per_vertex(&solver, r),
            Err(e) => {
                tracing::warn!("core: no interface compliance to announce: {e}");
                Vec::new()
            }
        };
        let pressure_load =
            (solver.model.interface.load == InterfaceLoad::Pressure).then(|| solver.vertex_pressure_load());
        CoreParticipant {
            pressure_load,
            solver,
            compliance,
            pressure_compliance,
            vertex_compliance,
            trial: rest.clone(),
            accepted: rest.clone(),
            checkpoint: rest,
            output,
            max_interface_displacement: 0.0,
            load: Vec::new(),
        }
    }

    /// Builds from the coupler's launch arguments (scene, name, run folder, base folder).
    pub fn from_args(args: &ParticipantArgs) -> Result<Self, ConfigError> {
        Self::build(&args.scene, &args.name, &args.out, &args.files_dir())
    }

    /// Builds from the scene: `[participants.NAME]` and `run.output_interval` (s); relative
    /// file names are relative to the scene's folder.
    pub fn from_scene(scene: &Path, name: &str, out: &Path) -> Result<Self, ConfigError> {
        Self::build(scene, name, out, scene.parent().unwrap_or(Path::new(".")))
    }

    fn build(scene: &Path, name: &str, out: &Path, base: &Path) -> Result<Self, ConfigError> {
        let cfg = crate::config::load_with_base(scene, name, base)?;
        let model = crate::model::build(&cfg, scene, &format!("participants.{name}"))?;
        let solver = CoreSolver::new(model)
            .map_err(|e| ConfigError::invalid(scene, &format!("participants.{name}"), "this model", &e.to_string()))?;
        let interval = protocol::config::read_table(scene)?
            .get("run")
            .and_then(|r| r.get("output_interval"))
            .and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)));
        Ok(Self::new(solver, Some(out), interval))
    }

    /// Per interface vertex, its displacement into the core per unit uniform pressure (m/Pa).
    pub fn vertex_compliance(&self) -> &[f64] {
        &self.vertex_compliance
    }

    /// Mean vertical interface displacement per unit uniform pressure (m/Pa; linear models): the
    /// interface compliance a Robin-type flow interface can use (DESIGN.md 3.3).
    pub fn pressure_compliance(&self) -> Option<f64> {
        self.pressure_compliance
    }

    pub fn solver(&self) -> &CoreSolver {
        &self.solver
    }

    /// The accepted displacement field (full, node-major).
    pub fn displacement(&mut self) -> Result<Vec<f64>, ParticipantError> {
        self.accepted_full()
    }

    fn accepted_full(&mut self) -> Result<Vec<f64>, ParticipantError> {
        if let Some(full) = &self.accepted.full {
            return Ok(full.clone());
        }
        let forces = self.solver.interface_forces_to_full(&self.accepted.force);
        let full = self.solver.solve(&forces).map_err(|e| ParticipantError::Failed(e.to_string()))?;
        self.accepted.full = Some(full.clone());
        Ok(full)
    }

    fn interface_mesh(&self) -> InterfaceMesh {
        let mesh = &self.solver.model.mesh;
        let dim = mesh.dim();
        let nodes = &self.solver.model.interface.nodes;
        let vertex = |node: usize| nodes.binary_search(&node).map(|i| i as u32).unwrap_or(u32::MAX);
        let coords = nodes.iter().flat_map(|&n| mesh.coords[n][..dim].to_vec()).collect();
        let faces = &self.solver.model.interface.faces;
        let elements = if dim == 2 {
            // A quadratic edge [c0, m, c1] becomes the linear segments c0-m and m-c1.
            Elements::Edges(
                faces
                    .iter()
                    .flat_map(|f| [[vertex(f.nodes[0]), vertex(f.nodes[1])], [vertex(f.nodes[1]), vertex(f.nodes[2])]])
                    .collect(),
            )
        } else {
            // Quadratic faces as linear triangles over all their nodes: an 8-node quad has no
            // centre node (four corner triangles, the mid-node quad split in two); a 6-node
            // triangle splits into its three corner triangles and the mid-node triangle.
            Elements::Triangles(
                faces
                    .iter()
                    .flat_map(|f| {
                        let v: Vec<u32> = f.nodes.iter().map(|&n| vertex(n)).collect();
                        if v.len() == 6 {
                            vec![[v[0], v[3], v[5]], [v[1], v[4], v[3]], [v[2], v[5], v[4]], [v[3], v[4], v[5]]]
                        } else {
                            vec![
                                [v[0], v[4], v[7]],
                                [v[1], v[5], v[4]],
                                [v[2], v[6], v[5]],
                                [v[3], v[7], v[6]],
                                [v[4], v[5], v[6]],
                                [v[4], v[6], v[7]],
                            ]
                        }
                    })
                    .collect(),
            )
        };
        InterfaceMesh { name: INTERFACE_MESH.to_string(), dim: dim as u8, coords, elements }
    }

    /// Writes the accepted state of `moment` (the time `time`); a failure (a full disk) names
    /// the window, the file, and what is lost and kept.
    fn write_output(&mut self, time: f64, moment: OutputMoment) -> Result<(), ParticipantError> {
        if self.output.is_none() {
            return Ok(());
        }
        let u = self.accepted_full()?;
        let Some(out) = self.output.as_mut() else { return Ok(()) };
        let mesh = &self.solver.model.mesh;
        let tensors = nodal_tensors(&self.solver.model, &u);
        out.series.write(time, crate::vtu::vtu_model(mesh, &u, &tensors)).map_err(|e| {
            protocol::participant::output_failure(moment, &e, out.series.entries().len(), &out.series.collection_path())
        })?;
        out.written = true;
        Ok(())
    }

    /// Copies what was read into `self.load`: the interface forces (`dim` per vertex) or the
    /// pressure per vertex. No field (a scene without an exchange to the core, e.g. a rigid
    /// flow side): unloaded.
    fn read_load(&mut self, read: &FieldSet) -> Result<(), ParticipantError> {
        let vertices = self.solver.model.interface.nodes.len();
        let (name, per_vertex) = match self.solver.model.interface.load {
            InterfaceLoad::Force => (FORCE, self.solver.dim()),
            InterfaceLoad::Pressure => (PRESSURE, 1),
        };
        self.load.clear();
        let Some(values) = read.get(name) else {
            self.load.resize(vertices * per_vertex, 0.0);
            return Ok(());
        };
        if values.len() != vertices * per_vertex {
            return Err(ParticipantError::Protocol(format!(
                "field '{name}' has {} values, expected {} ({vertices} vertices x {per_vertex})",
                values.len(),
                vertices * per_vertex
            )));
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(ParticipantError::Failed(format!("received {name} value {i} is not finite")));
        }
        self.load.extend_from_slice(values);
        Ok(())
    }

    /// The largest interface displacement and the mean displacement along the opening
    /// direction (the interface's "y", against the press direction).
    fn interface_metrics(&self, iu: &[f64]) -> (f64, f64) {
        let dim = self.solver.dim();
        let max = iu.chunks(dim).map(|c| c.iter().map(|v| v * v).sum::<f64>().sqrt()).fold(0.0, f64::max);
        let mean_y = iu.chunks(dim).map(|c| self.along_opening(c)).sum::<f64>() / (iu.len() / dim).max(1) as f64;
        (max, mean_y)
    }

    /// Component of one vertex's vector along the opening direction.
    fn along_opening(&self, v: &[f64]) -> f64 {
        v.iter().zip(&self.solver.model.interface.opening).map(|(a, b)| a * b).sum()
    }
}

/// Mean interface displacement into the core (against the opening direction) per unit uniform
/// pressure (m/Pa), the offset of prescribed displacements removed.
fn mean_pressure_compliance(solver: &CoreSolver, response: &UnitPressureResponse) -> f64 {
    let dim = solver.dim();
    let count = (response.loaded.len() / dim).max(1) as f64;
    let opening = &solver.model.interface.opening;
    let along = |(a, b): (&[f64], &[f64])| a.iter().zip(b).zip(opening).map(|((a, b), o)| (a - b) * o).sum::<f64>();
    -response.loaded.chunks(dim).zip(response.rest.chunks(dim)).map(along).sum::<f64>() / count
}

impl Participant for CoreParticipant {
    fn interface(&self) -> InterfaceSpec {
        let dim = self.solver.dim() as u8;
        let read = match self.solver.model.interface.load {
            InterfaceLoad::Force => FieldSpec { name: FORCE.into(), mesh: INTERFACE_MESH.into(), components: dim },
            InterfaceLoad::Pressure => FieldSpec { name: PRESSURE.into(), mesh: INTERFACE_MESH.into(), components: 1 },
        };
        InterfaceSpec {
            meshes: vec![self.interface_mesh()],
            reads: vec![read],
            writes: vec![FieldSpec { name: DISPLACEMENT.into(), mesh: INTERFACE_MESH.into(), components: dim }],
        }
    }

    fn announced(&self) -> Vec<Announced> {
        if self.vertex_compliance.is_empty() {
            return Vec::new();
        }
        vec![Announced {
            name: crate::compliance::INTERFACE_COMPLIANCE.into(),
            mesh: INTERFACE_MESH.into(),
            values: self.vertex_compliance.clone(),
        }]
    }

    fn initial_data(&mut self) -> Result<Option<FieldSet>, ParticipantError> {
        Ok(Some(FieldSet::new().with(DISPLACEMENT, self.accepted.interface_u.clone())))
    }

    fn save_checkpoint(&mut self) {
        self.checkpoint.clone_from(&self.accepted);
    }

    fn restore_checkpoint(&mut self) {
        // Quasi-static and linear: the state is the displacement alone.
        self.trial.clone_from(&self.checkpoint);
    }

    fn advance(&mut self, window: &TimeWindow, read: &FieldSet) -> Result<FieldSet, ParticipantError> {
        self.read_load(read)?;
        let trial = &mut self.trial;
        match &self.pressure_load {
            Some(load) => load.forces_into(&self.load, &mut trial.force),
            None => trial.force.clone_from(&self.load),
        }
        match &self.compliance {
            Some(c) => {
                c.apply_into(&self.load, &mut trial.interface_u);
                trial.full = None;
            }
            None => {
                let forces = self.solver.interface_forces_to_full(&trial.force);
                let full = self.solver.solve(&forces).map_err(|e| {
                    ParticipantError::Failed(format!(
                        "window {} (t = {:.6} s), iteration {}: {e}",
                        window.index,
                        window.end(),
                        window.iteration
                    ))
                })?;
                trial.interface_u = self.solver.interface_values(&full);
                trial.full = Some(full);
            }
        }
        Ok(FieldSet::new().with(DISPLACEMENT, trial.interface_u.clone()))
    }

    fn accept_window(&mut self, window: &TimeWindow) -> Result<Metrics, ParticipantError> {
        self.accepted.clone_from(&self.trial);
        let (max, mean_y) = self.interface_metrics(&self.accepted.interface_u);
        self.max_interface_displacement = self.max_interface_displacement.max(max);
        let dim = self.solver.dim();
        let force_y: f64 = self.accepted.force.chunks(dim).map(|c| self.along_opening(c)).sum();
        let time = window.end();
        let mut due = false;
        if let Some(out) = self.output.as_mut() {
            out.last_time = time;
            out.written = false;
            if time >= out.next - 1e-9 * window.size {
                out.next = ((time / out.interval + 1e-9).floor() + 1.0) * out.interval;
                due = true;
            }
        }
        if due {
            self.write_output(time, OutputMoment::Window(*window))?;
        }
        let mut metrics: Metrics = vec![
            ("core_max_interface_displacement_m".into(), max),
            ("core_mean_interface_displacement_y_m".into(), mean_y),
            ("core_interface_force_y_n".into(), force_y),
        ];
        if let Some(report) = self.solver.last_report() {
            metrics.push(("core_newton_iterations".into(), report.iterations as f64));
        }
        Ok(metrics)
    }

    fn write_snapshot(&self) -> Result<Vec<u8>, ParticipantError> {
        let snapshot = Snapshot {
            accepted: self.accepted.clone(),
            max_interface_displacement: self.max_interface_displacement,
            output: self.output.as_ref().map(|o| OutputSnapshot {
                next: o.next,
                last_time: o.last_time,
                written: o.written,
                entries: o.series.entries().to_vec(),
            }),
        };
        Ok(protocol::codec::encode_snapshot(SNAPSHOT_KIND, &snapshot))
    }

    fn read_snapshot(&mut self, bytes: &[u8]) -> Result<(), ParticipantError> {
        let s: Snapshot = protocol::codec::decode_snapshot(SNAPSHOT_KIND, bytes)
            .map_err(|e| protocol::participant::snapshot_error("core-solver", e))?;
        let interface = self.accepted.force.len();
        let full = self.solver.dim() * self.solver.model.mesh.node_count();
        let full_ok = s.accepted.full.as_ref().is_none_or(|f| f.len() == full);
        if s.accepted.force.len() != interface || s.accepted.interface_u.len() != interface || !full_ok {
            return Err(ParticipantError::BadInput(format!(
                "core-solver: snapshot of an interface with {} values, the scene's mesh has {interface}",
                s.accepted.force.len()
            )));
        }
        if self.compliance.is_none() {
            // Newton starts from the last solution: solve the accepted load again (the
            // neo-Hookean core then resumes to Newton's tolerance, the linear one exactly)
            let forces = self.solver.interface_forces_to_full(&s.accepted.force);
            self.solver
                .solve(&forces)
                .map_err(|e| ParticipantError::Failed(format!("core-solver: restoring the snapshot's state: {e}")))?;
        }
        self.accepted = s.accepted;
        self.trial = self.accepted.clone();
        self.checkpoint = self.accepted.clone();
        self.max_interface_displacement = s.max_interface_displacement;
        if let (Some(out), Some(saved)) = (self.output.as_mut(), s.output) {
            out.next = saved.next;
            out.last_time = saved.last_time;
            out.written = saved.written;
            out.series.resume_after(saved.entries);
        }
        Ok(())
    }

    fn finish(&mut self) -> Result<Metrics, ParticipantError> {
        // The final state, unless it is on disk already.
        if let Some(time) = self.output.as_ref().filter(|o| !o.written).map(|o| o.last_time) {
            self.write_output(time, OutputMoment::End { time })?;
        }
        let mut metrics: Metrics = vec![("core_max_interface_displacement_m".into(), self.max_interface_displacement)];
        if let Some(c) = self.pressure_compliance {
            metrics.push(("core_pressure_compliance_m_per_pa".into(), c));
        }
        Ok(metrics)
    }
}
