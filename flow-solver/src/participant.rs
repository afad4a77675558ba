//! The flow solver as a coupling participant.

use std::path::Path;

use protocol::cli::ParticipantArgs;
use protocol::config::ConfigError;
use protocol::participant::OutputMoment;
use protocol::{FieldSet, FieldSpec, InterfaceSpec, Metrics, Participant, ParticipantError, TimeWindow};

use crate::error::FlowError;
use crate::interface;
use crate::setup::Setup;
use crate::solver::FlowSolver;
use crate::state::FlowState;
use crate::vtk::VtkSeries;

/// Kind tag of the flow solver's restart snapshots; bump it when [`FlowState`] changes.
const SNAPSHOT_KIND: &str = "flow-solver/2";

/// What a restart snapshot holds: the accepted state and where the VTU output stands.
#[derive(serde::Serialize, serde::Deserialize)]
struct Snapshot {
    state: FlowState,
    vtk_entries: Vec<(f64, String)>,
    next_output: f64,
    last_written: f64,
}

/// Reads "displacement" and writes "force" and "pressure" on the fabric's bottom nodes; VTU snapshots every
/// `output_interval` seconds into `OUT/vtk/`.
pub struct FlowParticipant {
    solver: FlowSolver,
    checkpoint: Option<FlowState>,
    vtk: VtkSeries,
    output_interval: Option<f64>,
    next_output: f64,
    last_written: f64,
    /// Robin interface: the compressive traction per vertex (Pa) that the force last sent
    /// carried; None until first needed (then taken from the state, as after a resume).
    sent_stress: Option<Vec<f64>>,
}

impl FlowParticipant {
    /// `output_interval` None: snapshots at the start and the end only.
    pub fn new(
        setup: Setup,
        out: &Path,
        name: &str,
        output_interval: Option<f64>,
    ) -> Result<FlowParticipant, FlowError> {
        let solver = FlowSolver::new(setup)?;
        Ok(FlowParticipant {
            solver,
            checkpoint: None,
            vtk: VtkSeries::new(&out.join("vtk"), name),
            output_interval,
            next_output: output_interval.unwrap_or(f64::INFINITY),
            last_written: f64::NAN,
            sent_stress: None,
        })
    }

    /// Builds from the command line the coupler passes: the scene's `[participants.NAME]` and
    /// `run.output_interval`.
    pub fn from_args(args: &ParticipantArgs) -> Result<FlowParticipant, ConfigError> {
        let setup = Setup::from_scene_in(&args.scene, &args.name, &args.files_dir())?;
        let interval = output_interval(&args.scene)?;
        FlowParticipant::new(setup, &args.out, &args.name, interval).map_err(|e| match e {
            FlowError::Config(c) => c,
            other => ConfigError::invalid(&args.scene, &format!("participants.{}", args.name), "", &other.to_string()),
        })
    }

    pub fn solver(&self) -> &FlowSolver {
        &self.solver
    }

    /// Writes a snapshot of the current state unless it is on disk already; `moment` says
    /// which state it is, for the error of a full disk.
    fn write_vtu(&mut self, moment: OutputMoment) -> Result<(), ParticipantError> {
        let t = self.solver.state().time;
        if t == self.last_written {
            return Ok(());
        }
        crate::vtk::write_snapshot(&mut self.vtk, &self.solver).map_err(|e| {
            protocol::participant::output_failure(moment, &e, self.vtk.len(), &self.vtk.collection_path())
        })?;
        self.last_written = t;
        Ok(())
    }
}

/// The field of the Robin condition: per interface vertex, the compressive normal traction its
/// column carries above the reference pressure (Pa), as the flow solver measures it.
pub const TRACTION: &str = "interface_traction";
/// The normal traction on the core per interface vertex (Pa, positive into the core), for a
/// partner that integrates it over its own faces (mapped consistently, see interface::pressure).
pub const PRESSURE: &str = "pressure";

impl FlowParticipant {
    fn robin(&self) -> bool {
        self.solver.setup().robin()
    }

    /// What the participant writes: the force, and with the Robin condition its traction
    /// (remembered as the traction last sent).
    fn written(&mut self) -> Result<FieldSet, FlowError> {
        let out = FieldSet::new()
            .with("force", interface::force(&self.solver))
            .with(PRESSURE, interface::pressure(&self.solver));
        if !self.robin() {
            return Ok(out);
        }
        let traction = self.solver.interface_stress()?;
        self.sent_stress = Some(traction.clone());
        Ok(out.with(TRACTION, traction))
    }

    /// The Robin condition of DESIGN.md 3.3, w = w_received + S~ (s_n - s_n,ref): the solver
    /// takes the spring's rest position w_received + S~ s_n,ref (along each column's axis, +y
    /// on the box, the surface normal on an imported surface) and
    /// lets the interface give way by S~ s_n inside its own solve (solid::InterfaceSpring).
    /// s_n,ref is the traction that produced w_received: read back from the coupler when the
    /// scene routes `interface_traction` to this participant (the coupler's acceleration then
    /// combines it with the force, consistently), else the traction last sent (right only when
    /// the displacement reaches the flow solver unaccelerated).
    fn robin_rest_position(
        &mut self,
        mut received: Vec<crate::mesh::Vec3>,
        reference: Option<Vec<f64>>,
    ) -> Result<Vec<crate::mesh::Vec3>, FlowError> {
        let c = self.solver.setup().interface_compliance;
        if c <= 0.0 {
            return Ok(received);
        }
        let reference = match (reference, &self.sent_stress) {
            (Some(r), _) => r,
            (None, Some(s)) => s.clone(),
            (None, None) => self.solver.interface_stress()?,
        };
        let (topo, initial) = (self.solver.topology(), self.solver.initial_nodes());
        for (v, (u, s)) in received.iter_mut().zip(&reference).enumerate() {
            let axis = crate::motion::column_axis(topo, initial, v);
            (0..3).for_each(|d| u[d] += c * s * axis[d]);
        }
        Ok(received)
    }
}

/// `run.output_interval` (s, > 0) of a scene, if given.
pub fn output_interval(scene: &Path) -> Result<Option<f64>, ConfigError> {
    let table = protocol::config::read_table(scene)?;
    match table.get("run").and_then(|r| r.get("output_interval")) {
        None => Ok(None),
        Some(v) => match v.as_float().or_else(|| v.as_integer().map(|i| i as f64)) {
            Some(x) if x > 0.0 && x.is_finite() => Ok(Some(x)),
            _ => Err(ConfigError::invalid(scene, "run.output_interval", v, "must be a number > 0 (s)")),
        },
    }
}

impl Participant for FlowParticipant {
    fn interface(&self) -> InterfaceSpec {
        let dim = self.solver.topology().dim as u8;
        let spec =
            |name: &str, components| FieldSpec { name: name.into(), mesh: interface::MESH_NAME.into(), components };
        let mut reads = vec![spec("displacement", dim)];
        let mut writes = vec![spec("force", dim), spec(PRESSURE, 1)];
        if self.robin() {
            reads.push(spec(TRACTION, 1));
            writes.push(spec(TRACTION, 1));
        }
        InterfaceSpec { meshes: vec![interface::mesh(&self.solver)], reads, writes }
    }

    fn partner_announced(&mut self, fields: &FieldSet) -> Result<(), ParticipantError> {
        let vertices = self.solver.topology().interface_nodes().len();
        if let Some(s) = crate::partner::compliance(fields, vertices)? {
            tracing::info!(compliance_m_per_pa = s, "flow: the partner's announced interface compliance");
            self.solver.set_partner_compliance(s);
        }
        Ok(())
    }

    fn initial_data(&mut self) -> Result<Option<FieldSet>, ParticipantError> {
        self.write_vtu(OutputMoment::Start)?;
        self.written().map(Some).map_err(Into::into)
    }

    fn save_checkpoint(&mut self) {
        self.checkpoint = Some(self.solver.state().clone());
    }

    fn restore_checkpoint(&mut self) {
        if let Some(s) = &self.checkpoint {
            self.solver.restore(s.clone());
        }
    }

    fn advance(&mut self, window: &TimeWindow, read: &FieldSet) -> Result<FieldSet, ParticipantError> {
        if self.vtk.is_empty() {
            self.write_vtu(OutputMoment::Start)?;
        }
        if self.solver.setup().robin() && self.solver.setup().interface_compliance <= 0.0 {
            return Err(ParticipantError::BadInput(format!(
                "interface_compliance = {{ kind = \"partner\" }}, but the partner announced no '{}' on an exchange \
                 to this participant (a core-solver core and a spring-bed stub do, along a consistent exchange \
                 such as 'displacement'); otherwise set interface_compliance = {{ kind = \"uniform\", value = ... }} (m/Pa)",
                crate::partner::INTERFACE_COMPLIANCE
            )));
        }
        let u = match read.get("displacement") {
            Some(values) => {
                let received = interface::displacement(&self.solver, values)?;
                let reference = read.get(TRACTION).map(|t| interface::traction(&self.solver, t)).transpose()?;
                self.robin_rest_position(received, reference)?
            }
            None => self.solver.prescribed_interface(window.end()),
        };
        self.solver.advance_to(window.end(), &u)?;
        Ok(self.written()?)
    }

    fn accept_window(&mut self, window: &TimeWindow) -> Result<Metrics, ParticipantError> {
        let t = window.end();
        if let Some(dt) = self.output_interval {
            if t >= self.next_output - 1e-9 * dt {
                self.write_vtu(OutputMoment::Window(*window))?;
                while self.next_output <= t + 1e-9 * dt {
                    self.next_output += dt;
                }
            }
        }
        let mut metrics = self.solver.window_metrics();
        if let Some(k) = crate::strength::estimate(&self.solver, window.size) {
            metrics.push(("coupling_strength".into(), k.strength));
            metrics.push(("coupling_factor".into(), k.factor));
        }
        Ok(metrics)
    }

    fn write_snapshot(&self) -> Result<Vec<u8>, ParticipantError> {
        let snapshot = Snapshot {
            state: self.solver.state().clone(),
            vtk_entries: self.vtk.entries().to_vec(),
            next_output: self.next_output,
            last_written: self.last_written,
        };
        Ok(protocol::codec::encode_snapshot(SNAPSHOT_KIND, &snapshot))
    }

    fn read_snapshot(&mut self, bytes: &[u8]) -> Result<(), ParticipantError> {
        let s: Snapshot = protocol::codec::decode_snapshot(SNAPSHOT_KIND, bytes)
            .map_err(|e| protocol::participant::snapshot_error("flow-solver", e))?;
        let (cells, now) = (s.state.pressure.len(), self.solver.state().pressure.len());
        let (nodes, now_nodes) = (s.state.geometry.nodes.len(), self.solver.state().geometry.nodes.len());
        if cells != now || nodes != now_nodes {
            return Err(ParticipantError::BadInput(format!(
                "flow-solver: snapshot of a mesh with {cells} cells and {nodes} nodes, the scene's has {now} and {now_nodes}"
            )));
        }
        self.solver.restore(s.state);
        self.checkpoint = None;
        self.vtk.resume_after(s.vtk_entries);
        self.next_output = s.next_output;
        self.last_written = s.last_written;
        Ok(())
    }

    fn finish(&mut self) -> Result<Metrics, ParticipantError> {
        self.write_vtu(OutputMoment::End { time: self.solver.state().time })?;
        Ok(self.solver.summary())
    }
}
