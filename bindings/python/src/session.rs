//! The preCICE participant API as a state machine over the coupler's protocol, without Python.
//!
//! The participant drives its time loop; the coupler drives windows. A call to `advance` that
//! completes a window sends the written data as the reply to the pending advance request and
//! blocks until the coupler's next message: another iteration (restore the checkpoint), or the
//! window accepted and the next one started, or the end of the run (DESIGN.md 8).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use coupler::precice_config::PreciceConfig;
use protocol::messages::{unpack_field, Command, FailureKind, FieldHeader, Reply};
use protocol::transport::{Channel, Checks, KeepWaiting, Side, Transport, TransportError};
use protocol::Sample;
use protocol::{Elements, FieldSpec, InterfaceMesh, InterfaceSpec, TimeWindow, PROTOCOL_VERSION};

/// How long a participant that the user started waits for a coupler to announce its run.
const RENDEZVOUS_WAIT: Duration = Duration::from_secs(120);
/// Window ends closer than this fraction of the window count as reached (round-off of dt sums).
const TIME_TOLERANCE: f64 = 1e-9;

/// A misuse of the API or a failure of the coupling, with the message a preCICE user expects.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct ApiError(pub String);

fn err<T>(message: impl Into<String>) -> Result<T, ApiError> {
    Err(ApiError(message.into()))
}

impl From<TransportError> for ApiError {
    fn from(e: TransportError) -> Self {
        ApiError(format!("the connection to the coupler failed: {e}"))
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    Constructed,
    Initialized,
    Finalized,
}

/// One mesh the participant provides, as it is being defined.
#[derive(Debug, Clone)]
struct MeshState {
    name: String,
    dim: usize,
    coords: Vec<f64>,
    elements: Elements,
}

/// A field read or written, with its values (vertex-major) at the window end and its samples
/// before it: on a read field what the coupler sent (the window start and the writer's
/// substeps), on a written one what the participant wrote at the ends of its substeps.
#[derive(Debug, Clone)]
struct FieldState {
    spec: FieldSpec,
    values: Vec<f64>,
    earlier: Vec<Sample>,
    /// Interpolation degree in time of a read field, as the coupler sends it (the exchange's
    /// `waveform_degree`, from the data's waveform-degree of a preCICE configuration).
    degree: u8,
    written: bool,
}

impl FieldState {
    /// The read field's values at relative time `tau` of the window (0 start, 1 end).
    fn sample(&self, tau: f64) -> Result<Vec<f64>, String> {
        let field = protocol::Field {
            name: self.spec.name.clone(),
            values: self.values.clone(),
            earlier: self.earlier.clone(),
            degree: self.degree,
        };
        field.sample(tau).map_err(|e| e.to_string())
    }

    /// The header of a written field: its substeps' relative times, then the window end.
    fn header(&self) -> FieldHeader {
        FieldHeader {
            name: self.spec.name.clone(),
            len: self.values.len() as u32,
            times: self.earlier.iter().map(|s| s.time).collect(),
            degree: 0,
        }
    }

    /// The written field's value slices in message order (substeps, then the window end).
    fn slices(&self) -> impl Iterator<Item = &[f64]> {
        self.earlier.iter().map(|s| s.values.as_slice()).chain(std::iter::once(self.values.as_slice()))
    }
}

struct Link {
    transport: Transport,
    channel: Channel,
    coupler_pid: u32,
    values: Vec<f64>,
}

impl Link {
    /// The coupler's next command; stops when the coupler is gone or the process is asked to end.
    fn receive(&mut self) -> Result<Command, ApiError> {
        let (transport, pid) = (&self.transport, self.coupler_pid);
        let mut checks = coupler_checks(transport, pid);
        Ok(self.channel.receive::<Command>(&mut self.values, &mut checks)?)
    }
}

/// A wait's checks: the termination flag on every wake-up; the coupler's process (a /proc
/// read) only on waits that bring no message.
fn coupler_checks(transport: &Transport, pid: u32) -> impl KeepWaiting + '_ {
    Checks {
        cheap: move || {
            transport.termination_requested().map_or(Ok(()), |c| Err(format!("termination requested (exit code {c})")))
        },
        liveness: move || {
            if protocol::rendezvous::is_alive(pid) {
                Ok(())
            } else {
                Err(format!("the coupler (process {pid}) is gone"))
            }
        },
    }
}

/// One participant of the preCICE API.
pub struct Session {
    name: String,
    config: PreciceConfig,
    state: State,
    meshes: Vec<MeshState>,
    reads: Vec<FieldState>,
    writes: Vec<FieldState>,
    link: Option<Link>,
    window: Option<TimeWindow>,
    /// Time advanced inside the current window, s.
    elapsed: f64,
    ongoing: bool,
    window_complete: bool,
    write_checkpoint: bool,
    read_checkpoint: bool,
    /// When the pending advance request arrived (the participant's compute time since).
    request_arrived: Instant,
    /// Set once the coupler ended the run (or finalize): the watchdog then lets the coupler go.
    coupling_over: Arc<AtomicBool>,
}

impl Session {
    /// The constructor `Participant(name, configuration_file, rank, size)`.
    pub fn new(name: &str, config_file: &Path, rank: i64, size: i64) -> Result<Session, ApiError> {
        if rank != 0 || size != 1 {
            return err(format!(
                "solver process rank {rank} of size {size}: the coupler couples serial participants only (rank 0 of size 1)"
            ));
        }
        let config = coupler::precice_config::read(config_file).map_err(|e| ApiError(e.to_string()))?;
        let Some(decl) = config.participant(name) else {
            return err(format!(
                "This participant's name, which was specified in the constructor of the preCICE interface as \"{name}\", is not defined in the preCICE configuration {}. Please double-check the correct spelling.",
                config_file.display()
            ));
        };
        let meshes = decl
            .provides
            .iter()
            .map(|m| {
                let dim = config.mesh(m).map_or(0, |d| d.dimensions as usize);
                MeshState { name: m.clone(), dim, coords: vec![], elements: Elements::None }
            })
            .collect();
        let field = |a: &coupler::precice_config::model::DataAccess| -> Result<FieldState, ApiError> {
            let components = config.components(&a.data, &a.mesh).ok_or_else(|| {
                ApiError(format!(
                    "{}:{}: data \"{}\" or mesh \"{}\" is not declared",
                    config_file.display(),
                    a.line.0,
                    a.data,
                    a.mesh
                ))
            })?;
            Ok(FieldState {
                spec: FieldSpec { name: a.data.clone(), mesh: a.mesh.clone(), components },
                values: vec![],
                earlier: vec![],
                degree: 0,
                written: false,
            })
        };
        let reads = decl.reads.iter().map(field).collect::<Result<_, _>>()?;
        let writes = decl.writes.iter().map(field).collect::<Result<_, _>>()?;
        let mut session = Session {
            name: name.to_string(),
            config,
            state: State::Constructed,
            meshes,
            reads,
            writes,
            link: None,
            window: None,
            elapsed: 0.0,
            ongoing: true,
            window_complete: false,
            write_checkpoint: false,
            read_checkpoint: false,
            request_arrived: Instant::now(),
            coupling_over: Arc::new(AtomicBool::new(false)),
        };
        session.config.file = PathBuf::from(config_file);
        Ok(session)
    }

    fn mesh(&self, mesh: &str) -> Result<&MeshState, ApiError> {
        self.meshes.iter().find(|m| m.name == mesh).ok_or_else(|| self.unknown_mesh(mesh))
    }

    fn unknown_mesh(&self, mesh: &str) -> ApiError {
        let known = self.config.mesh(mesh).is_some();
        ApiError(if known {
            format!("The participant \"{}\" does not provide mesh \"{mesh}\": only provided meshes can be defined, read and written here (add <provide-mesh name=\"{mesh}\" /> to it)", self.name)
        } else {
            format!(
                "The mesh named \"{mesh}\" is unknown to preCICE (not in the configuration {}).",
                self.config.file.display()
            )
        })
    }

    fn mesh_mut(&mut self, mesh: &str) -> Result<&mut MeshState, ApiError> {
        if self.state != State::Constructed {
            return err(format!(
                "Mesh \"{mesh}\" cannot be changed after initialize(): define the vertices and connectivity before it."
            ));
        }
        match self.meshes.iter().position(|m| m.name == mesh) {
            Some(i) => Ok(&mut self.meshes[i]),
            None => Err(self.unknown_mesh(mesh)),
        }
    }

    pub fn mesh_dimensions(&self, mesh: &str) -> Result<usize, ApiError> {
        match self.config.mesh(mesh) {
            Some(m) => Ok(m.dimensions as usize),
            None => Err(self.unknown_mesh(mesh)),
        }
    }

    pub fn data_dimensions(&self, mesh: &str, data: &str) -> Result<usize, ApiError> {
        self.config.mesh(mesh).ok_or_else(|| self.unknown_mesh(mesh))?;
        self.config.components(data, mesh).map(usize::from).ok_or_else(|| {
            ApiError(format!("The data named \"{data}\" is not defined on mesh \"{mesh}\" in the configuration."))
        })
    }

    /// Adds vertices (`dim` coordinates each); returns their ids.
    pub fn set_vertices(&mut self, mesh: &str, coords: &[f64]) -> Result<Vec<i64>, ApiError> {
        let m = self.mesh_mut(mesh)?;
        if !coords.len().is_multiple_of(m.dim) {
            return err(format!(
                "mesh \"{mesh}\" has {} dimensions: {} coordinates are not whole vertices",
                m.dim,
                coords.len()
            ));
        }
        if let Some(bad) = coords.iter().find(|c| !c.is_finite()) {
            return err(format!("mesh \"{mesh}\": vertex coordinate {bad} is not finite"));
        }
        let first = m.coords.len() / m.dim;
        m.coords.extend_from_slice(coords);
        Ok((first..m.coords.len() / m.dim).map(|i| i as i64).collect())
    }

    /// Adds edges (2 ids), triangles (3) or quads (4): `corners` ids per element.
    pub fn set_elements(&mut self, mesh: &str, corners: usize, ids: &[i64]) -> Result<(), ApiError> {
        let what = match corners {
            2 => "edge",
            3 => "triangle",
            _ => "quad",
        };
        let m = self.mesh_mut(mesh)?;
        let count = (m.coords.len() / m.dim) as i64;
        if !ids.len().is_multiple_of(corners) {
            return err(format!("mesh \"{mesh}\": {} vertex ids are not whole {what}s of {corners}", ids.len()));
        }
        if let Some(bad) = ids.iter().find(|&&i| i < 0 || i >= count) {
            return err(format!("Cannot set {what} on mesh \"{mesh}\": Vertex ID {bad} is invalid (the mesh has {count} vertices). Please make sure you only use the results from calls to setMeshVertex/Vertices()."));
        }
        let as_u32 = |c: &[i64]| c.iter().map(|&i| i as u32).collect::<Vec<u32>>();
        let chunks = ids.chunks_exact(corners).map(as_u32);
        let mixed = || {
            ApiError(format!(
                "mesh \"{mesh}\": mixing edges, triangles and quads on one mesh is not supported by the coupler"
            ))
        };
        match (&mut m.elements, corners) {
            (Elements::None, 2) => m.elements = Elements::Edges(vec![]),
            (Elements::None, 3) => m.elements = Elements::Triangles(vec![]),
            (Elements::None, _) => m.elements = Elements::Quads(vec![]),
            _ => {}
        }
        match (&mut m.elements, corners) {
            (Elements::Edges(e), 2) => e.extend(chunks.map(|c| [c[0], c[1]])),
            (Elements::Triangles(t), 3) => t.extend(chunks.map(|c| [c[0], c[1], c[2]])),
            (Elements::Quads(q), 4) => q.extend(chunks.map(|c| [c[0], c[1], c[2], c[3]])),
            _ => return Err(mixed()),
        }
        Ok(())
    }

    /// Coordinates of the vertices set so far on a provided mesh.
    pub fn vertex_coords(&self, mesh: &str) -> Result<&[f64], ApiError> {
        self.mesh(mesh).map(|m| m.coords.as_slice())
    }

    /// Whether a nearest-projection mapping uses `mesh` (then edges/triangles/quads are needed).
    pub fn requires_connectivity(&self, mesh: &str) -> Result<bool, ApiError> {
        self.mesh(mesh)?;
        let uses = |m: &coupler::precice_config::model::MappingDecl| {
            m.kind == coupler::precice_config::model::MappingKind::NearestProjection && (m.from == mesh || m.to == mesh)
        };
        Ok(self.config.participants.iter().flat_map(|p| &p.mappings).any(uses))
    }

    pub fn requires_initial_data(&self) -> Result<bool, ApiError> {
        if self.state != State::Constructed {
            return err("requiresInitialData() has to be called before initialize().");
        }
        Ok(self.config.requires_initial_data(&self.name))
    }

    fn interface(&self) -> InterfaceSpec {
        InterfaceSpec {
            meshes: self
                .meshes
                .iter()
                .map(|m| InterfaceMesh {
                    name: m.name.clone(),
                    dim: m.dim as u8,
                    coords: m.coords.clone(),
                    elements: m.elements.clone(),
                })
                .collect(),
            reads: self.reads.iter().map(|f| f.spec.clone()).collect(),
            writes: self.writes.iter().map(|f| f.spec.clone()).collect(),
        }
    }

    fn vertex_count(&self, mesh: &str) -> usize {
        self.meshes.iter().find(|m| m.name == mesh).map_or(0, |m| m.coords.len() / m.dim.max(1))
    }

    /// Connects to the coupler, shakes hands, sends the initial data, and waits for the first window.
    pub fn initialize(&mut self) -> Result<(), ApiError> {
        match self.state {
            State::Initialized => return err("initialize() may only be called once."),
            State::Finalized => return err("initialize() cannot be called after finalize()."),
            State::Constructed => {}
        }
        for f in self.reads.iter_mut().chain(self.writes.iter_mut()) {
            let n = self.meshes.iter().find(|m| m.name == f.spec.mesh).map_or(0, |m| m.coords.len() / m.dim.max(1));
            f.values.resize(n * f.spec.components as usize, 0.0);
        }
        if let Some(m) = self.meshes.iter().find(|m| m.coords.is_empty()) {
            return err(format!(
                "mesh \"{}\" has no vertices: set them with set_mesh_vertices() before initialize()",
                m.name
            ));
        }
        let run = protocol::rendezvous::join(&self.config.file, &self.name, RENDEZVOUS_WAIT)
            .map_err(|e| ApiError(e.to_string()))?;
        let transport = Transport::new(&format!("{}-{}", self.name, std::process::id()))?;
        let channel = transport.channel(&run.run_id, &self.name, Side::Participant)?;
        let mut link = Link { transport, channel, coupler_pid: run.coupler_pid, values: vec![] };
        {
            let mut checks = coupler_checks(&link.transport, run.coupler_pid);
            link.channel.wait_for_peer(&mut checks)?;
        }
        let hello = Reply::Hello {
            version: PROTOCOL_VERSION,
            run_id: run.run_id.clone(),
            name: self.name.clone(),
            interface: self.interface(),
            // preCICE's API has no such properties to announce
            announced: Vec::new(),
        };
        link.channel.send(&hello, &[])?;
        match link.receive()? {
            Command::Welcome => {}
            Command::Reject { reason } => {
                return err(format!("the coupler refused participant \"{}\": {reason}", self.name))
            }
            other => return err(format!("unexpected message from the coupler before its welcome: {other:?}")),
        }
        self.link = Some(link);
        self.state = State::Initialized;
        coupler_watchdog(run.coupler_pid, self.coupling_over.clone());
        self.next_command()
    }

    /// Waits for and carries out the coupler's commands until it asks for an advance or ends the run.
    fn next_command(&mut self) -> Result<(), ApiError> {
        loop {
            let link = self.link.as_mut().ok_or_else(|| ApiError("not connected to the coupler".into()))?;
            let command = link.receive()?;
            match command {
                Command::InitialData => {
                    let data = self.config.initialized_data(&self.name);
                    let fields: Vec<&FieldState> =
                        self.writes.iter().filter(|f| f.written && data.contains(&f.spec.name.as_str())).collect();
                    let headers = fields.iter().map(|f| f.header()).collect();
                    let slices: Vec<&[f64]> = fields.iter().flat_map(|f| f.slices()).collect();
                    let link = self.link.as_mut().ok_or_else(|| ApiError("not connected".into()))?;
                    link.channel.send(&Reply::InitialData { fields: headers }, &slices)?;
                }
                Command::Advance { window, save_checkpoint, restore_checkpoint, fields } => {
                    self.take_read(&fields)?;
                    // a window (new or repeated) starts without substeps written
                    self.writes.iter_mut().for_each(|f| f.earlier.clear());
                    self.window = Some(window);
                    self.elapsed = 0.0;
                    self.write_checkpoint = save_checkpoint;
                    self.read_checkpoint = restore_checkpoint;
                    self.request_arrived = Instant::now();
                    return Ok(());
                }
                Command::Accept { .. } => {
                    self.window_complete = true;
                    let link = self.link.as_mut().ok_or_else(|| ApiError("not connected".into()))?;
                    link.channel.send(&Reply::Accepted { metrics: vec![] }, &[])?;
                }
                Command::Finish { reason } => {
                    self.coupling_over.store(true, Ordering::Relaxed);
                    let link = self.link.as_mut().ok_or_else(|| ApiError("not connected".into()))?;
                    link.channel.send(&Reply::Finished { metrics: vec![] }, &[])?;
                    self.ongoing = false;
                    self.write_checkpoint = false;
                    self.read_checkpoint = false;
                    if !reason.is_empty() {
                        return err(format!("the coupler stopped the run: {reason}"));
                    }
                    return Ok(());
                }
                Command::Partner { .. } => {
                    // the partners' announced properties: nothing in preCICE's API reads them
                    let link = self.link.as_mut().ok_or_else(|| ApiError("not connected".into()))?;
                    link.channel.send(&Reply::PartnerTaken, &[])?;
                }
                Command::WriteSnapshot { .. } | Command::ReadSnapshot { .. } => {
                    return self.refuse(
                        "restart (run.checkpoint_interval) is not supported by participants of the preCICE API",
                    );
                }
                Command::Welcome | Command::Reject { .. } => {
                    return err(format!("unexpected message from the coupler: {command:?}"))
                }
            }
        }
    }

    /// Tells the coupler why this participant cannot go on, and returns that as the error.
    fn refuse<T>(&mut self, message: &str) -> Result<T, ApiError> {
        if let Some(link) = self.link.as_mut() {
            let _ =
                link.channel.send(&Reply::Failed { kind: FailureKind::BadInput, message: message.to_string() }, &[]);
        }
        self.ongoing = false;
        err(message)
    }

    /// Stores the read fields of an advance request.
    fn take_read(&mut self, headers: &[FieldHeader]) -> Result<(), ApiError> {
        let link = self.link.as_ref().ok_or_else(|| ApiError("not connected".into()))?;
        let mut at = 0usize;
        for h in headers {
            let Some(f) = self.reads.iter_mut().find(|f| f.spec.name == h.name) else {
                return err(format!(
                    "the coupler sent data \"{}\", which participant \"{}\" does not read",
                    h.name, self.name
                ));
            };
            let field = unpack_field(h, &link.values, &mut at)
                .map_err(|why| ApiError(format!("a message from the coupler: {why}")))?;
            if field.values.len() != f.values.len() {
                return err(format!(
                    "data \"{}\" arrived with {} values, the mesh has {}",
                    h.name,
                    field.values.len(),
                    f.values.len()
                ));
            }
            f.values = field.values;
            f.earlier = field.earlier;
            f.degree = field.degree;
        }
        Ok(())
    }

    fn require_initialized(&self, call: &str) -> Result<TimeWindow, ApiError> {
        match self.state {
            State::Constructed => err(format!("{call} cannot be called before initialize().")),
            State::Finalized => err(format!("{call} cannot be called after finalize().")),
            State::Initialized => self.window.ok_or_else(|| ApiError(format!("{call}: no time window yet"))),
        }
    }

    /// Time left in the current window (preCICE: the largest step the participant may take).
    pub fn max_time_step_size(&self) -> Result<f64, ApiError> {
        let window = self.require_initialized("getMaxTimeStepSize()")?;
        if !self.ongoing {
            return err("getMaxTimeStepSize() cannot be called after the coupling has ended (isCouplingOngoing() returned false).");
        }
        Ok((window.size - self.elapsed).max(0.0))
    }

    pub fn is_coupling_ongoing(&self) -> bool {
        self.state != State::Finalized && self.ongoing
    }
    pub fn is_time_window_complete(&self) -> bool {
        self.window_complete
    }
    pub fn requires_writing_checkpoint(&self) -> bool {
        self.write_checkpoint
    }
    pub fn requires_reading_checkpoint(&self) -> bool {
        self.read_checkpoint
    }

    fn check_ids(&self, call: &str, mesh: &str, data: &str, ids: &[i64]) -> Result<(), ApiError> {
        let n = self.vertex_count(mesh) as i64;
        match ids.iter().find(|&&i| i < 0 || i >= n) {
            Some(bad) => err(format!(
                "Cannot {call} data \"{data}\" {} invalid Vertex ID ({bad}) of mesh \"{mesh}\" (it has {n} vertices). Please make sure you only use the results from calls to setMeshVertex/Vertices().",
                if call == "read" { "from" } else { "to" }
            )),
            None => Ok(()),
        }
    }

    /// `write_data`: values (components per vertex) for the vertices `ids`.
    pub fn write(&mut self, mesh: &str, data: &str, ids: &[i64], values: &[f64]) -> Result<(), ApiError> {
        self.mesh(mesh)?;
        let Some(i) = self.writes.iter().position(|f| f.spec.name == data && f.spec.mesh == mesh) else {
            return err(format!(
                "This participant does not use Data \"{data}\", but attempted to write it. Please extend the configuration of participant \"{}\" by defining <write-data mesh=\"{mesh}\" name=\"{data}\" />.",
                self.name
            ));
        };
        match self.state {
            State::Finalized => return err("writeData(...) cannot be called after finalize()."),
            State::Constructed if !self.config.initialized_data(&self.name).contains(&data) => {
                return err(format!(
                    "writeData(...) of data \"{data}\" cannot be called before initialize(): participant \"{}\" does not initialize it (no <exchange data=\"{data}\" ... initialize=\"true\"/>). Check requires_initial_data() first.",
                    self.name
                ));
            }
            _ => {}
        }
        if self.state == State::Initialized && !self.ongoing {
            return err(
                "writeData(...) cannot be called after the coupling has ended (isCouplingOngoing() returned false).",
            );
        }
        self.check_ids("write", mesh, data, ids)?;
        let c = self.writes[i].spec.components as usize;
        if values.len() != ids.len() * c {
            return err(format!("Input sizes are inconsistent attempting to write {c}D data \"{data}\" to mesh \"{mesh}\". You passed {} vertices and {} data components, but we expected {} data components ({c} x {}).", ids.len(), values.len(), ids.len() * c, ids.len()));
        }
        if let Some(bad) = values.iter().find(|v| !v.is_finite()) {
            return err(format!("writeData(...) of data \"{data}\" on mesh \"{mesh}\": the value {bad} is not finite"));
        }
        let n = self.vertex_count(mesh);
        let f = &mut self.writes[i];
        f.values.resize(n * c, 0.0);
        for (k, &id) in ids.iter().enumerate() {
            f.values[id as usize * c..(id as usize + 1) * c].copy_from_slice(&values[k * c..(k + 1) * c]);
        }
        f.written = true;
        Ok(())
    }

    /// `read_data`: values of the vertices `ids` at `relative_read_time` into the current step.
    pub fn read(&self, mesh: &str, data: &str, ids: &[i64], relative_read_time: f64) -> Result<Vec<f64>, ApiError> {
        self.mesh(mesh)?;
        let Some(f) = self.reads.iter().find(|f| f.spec.name == data && f.spec.mesh == mesh) else {
            return err(format!(
                "This participant does not use Data \"{data}\", but attempted to read it. Please extend the configuration of participant \"{}\" by defining <read-data mesh=\"{mesh}\" name=\"{data}\" />.",
                self.name
            ));
        };
        let window = self.require_initialized("readData(...)")?;
        if !self.ongoing {
            return err(
                "readData(...) cannot be called after the coupling has ended (isCouplingOngoing() returned false).",
            );
        }
        self.check_ids("read", mesh, data, ids)?;
        let remaining = window.size - self.elapsed;
        if !(relative_read_time >= 0.0 && relative_read_time <= remaining * (1.0 + TIME_TOLERANCE) + f64::EPSILON) {
            return err(format!(
                "readData(...) of data \"{data}\": the relative read time {relative_read_time} is outside the rest of the time window [0, {remaining}] (t = {} in a window of {}).",
                window.start + self.elapsed,
                window.size
            ));
        }
        let tau = ((self.elapsed + relative_read_time) / window.size).clamp(0.0, 1.0);
        let c = f.spec.components as usize;
        let line = self.config.data(data).map_or(0, |d| d.line.0);
        f.sample(tau)
            .map_err(|why| {
                ApiError(format!(
                    "readData(...) of data \"{data}\" (declared on line {line} of {}): {why}",
                    self.config.file.display()
                ))
            })
            .map(|values| {
                ids.iter().flat_map(|&id| values[id as usize * c..(id as usize + 1) * c].iter().copied()).collect()
            })
    }

    /// `advance(dt)`: completes the window when `dt` reaches its end (then exchanges with the
    /// coupler and waits for what comes next), or subcycles inside it.
    pub fn advance(&mut self, dt: f64) -> Result<(), ApiError> {
        let window = self.require_initialized("advance()")?;
        if !self.ongoing {
            return err("advance() cannot be called after the coupling has ended: isCouplingOngoing() returned false (the final time window was completed).");
        }
        let remaining = window.size - self.elapsed;
        if !(dt.is_finite() && dt > 0.0) {
            return err(format!(
                "advance() cannot be called with a time step size of {dt}: it must be positive and finite."
            ));
        }
        if dt > remaining * (1.0 + TIME_TOLERANCE) + f64::EPSILON {
            return err(format!(
                "Time step size {dt} exceeds the maximum allowed time step size {remaining} in the remainder of this time window. Did you restrict your time step size, \"dt = min(precice_dt, solver_dt)\"?"
            ));
        }
        self.write_checkpoint = false;
        self.read_checkpoint = false;
        self.window_complete = false;
        self.elapsed += dt;
        if window.size - self.elapsed > TIME_TOLERANCE * window.size {
            // a substep ends inside the window: what was written so far is its sample (the
            // coupler passes it on where the exchange has substeps)
            let time = self.elapsed / window.size;
            for f in self.writes.iter_mut().filter(|f| f.written) {
                f.earlier.push(Sample { time, values: f.values.clone() });
            }
            return Ok(());
        }
        let compute_seconds = self.request_arrived.elapsed().as_secs_f64();
        let headers = self.writes.iter().map(|f| f.header()).collect();
        let slices: Vec<&[f64]> = self.writes.iter().flat_map(|f| f.slices()).collect();
        let link = self.link.as_mut().ok_or_else(|| ApiError("not connected".into()))?;
        link.channel.send(&Reply::Advanced { fields: headers, compute_seconds }, &slices)?;
        self.next_command()
    }

    /// `finalize()`: ends the connection. Before the end of the coupling it tells the coupler,
    /// which stops the run with this participant's name and the reason.
    pub fn finalize(&mut self) -> Result<(), ApiError> {
        if self.state == State::Finalized {
            return err("finalize() may only be called once.");
        }
        if self.state == State::Initialized && self.ongoing {
            let t = self.window.map_or(0.0, |w| w.start + self.elapsed);
            let message = format!("finalize() was called at t = {t} s, before the end of the coupling");
            if let Some(link) = self.link.as_mut() {
                let _ = link.channel.send(&Reply::Failed { kind: FailureKind::Failed, message }, &[]);
            }
        }
        self.coupling_over.store(true, Ordering::Relaxed);
        self.link = None;
        self.state = State::Finalized;
        self.ongoing = false;
        Ok(())
    }
}

/// Ends this process when the coupler is gone while the participant computes (it notices only
/// when it next talks to the coupler otherwise): a participant must not outlive its run.
fn coupler_watchdog(pid: u32, done: Arc<AtomicBool>) {
    std::thread::spawn(move || loop {
        std::thread::sleep(Duration::from_millis(100));
        if done.load(Ordering::Relaxed) {
            return;
        }
        if !protocol::rendezvous::is_alive(pid) && !done.load(Ordering::Relaxed) {
            eprintln!("error: the coupler (process {pid}) is gone; this participant exits");
            std::process::exit(1);
        }
    });
}

impl Drop for Session {
    fn drop(&mut self) {
        if self.state == State::Initialized && self.ongoing {
            if let Some(link) = self.link.as_mut() {
                let message = "the participant ended without finalize(), before the end of the coupling".to_string();
                let _ = link.channel.send(&Reply::Failed { kind: FailureKind::Failed, message }, &[]);
            }
        }
    }
}
