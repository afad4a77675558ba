//! The coupler's end: launch a participant process, shake hands, drive it.

use std::path::{Path, PathBuf};
use std::process::{Child, ExitStatus, Stdio};
use std::rc::Rc;
use std::time::{Duration, Instant};

use crate::cli::ParticipantArgs;
use crate::messages::{pack, unpack_field, Command, FailureKind, FieldHeader, Reply};
use crate::participant::{Announced, FieldSet, InterfaceSpec, Metrics, TimeWindow};
use crate::transport::{Channel, KeepWaiting, Side, Transport, TransportError};
use crate::PROTOCOL_VERSION;

/// How to start one participant.
#[derive(Debug, Clone)]
pub struct Launch {
    pub program: PathBuf,
    /// Extra arguments before the standard ones.
    pub extra_args: Vec<String>,
    pub args: ParticipantArgs,
    /// Where the participant's stderr goes (its log); `None` inherits the coupler's.
    pub log: Option<PathBuf>,
    /// Longest wait for any one reply (handshake, advance, ...).
    pub timeout: Duration,
    /// Working directory of the process; `None`: the coupler's.
    pub workdir: Option<PathBuf>,
}

/// What went wrong with one participant. `Display` names the participant.
#[derive(Debug, thiserror::Error)]
#[error("participant '{participant}': {kind}")]
pub struct LinkError {
    pub participant: String,
    pub kind: LinkErrorKind,
}

#[derive(Debug, thiserror::Error)]
pub enum LinkErrorKind {
    #[error("cannot start '{program}': {reason}")]
    Spawn { program: String, reason: String },
    /// The process ended; `code` is its exit code (None when a signal killed it), `log_tail`
    /// quotes the end of its log.
    #[error("process exited ({status}){log_tail}")]
    Exited { status: String, code: Option<i32>, log_tail: String },
    #[error("no reply within {0:.1} s (hung?)")]
    Timeout(f64),
    #[error("reported failure: {1}")]
    Failed(FailureKind, String),
    #[error("protocol: {0}")]
    Protocol(String),
    #[error("transport: {0}")]
    Transport(TransportError),
    /// SIGINT/SIGTERM reached the coupler while it waited; the exit code to use.
    #[error("stopped by a termination request ({})", if *.0 == 130 { "SIGINT" } else { "SIGTERM" })]
    Terminated(i32),
}

/// Why an announced property does not fit the announced meshes, if it does not.
fn announced_problem(a: &Announced, interface: &InterfaceSpec) -> Option<String> {
    let Some(mesh) = interface.meshes.iter().find(|m| m.name == a.mesh) else {
        return Some(format!("announced '{}' on mesh '{}', which it does not announce", a.name, a.mesh));
    };
    if a.values.len() != mesh.vertex_count() {
        return Some(format!(
            "announced '{}' with {} values on mesh '{}' of {} vertices (one per vertex)",
            a.name,
            a.values.len(),
            a.mesh,
            mesh.vertex_count()
        ));
    }
    a.values.iter().position(|v| !v.is_finite()).map(|i| format!("announced '{}': value {i} is not finite", a.name))
}

fn describe(status: ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (status.code(), status.signal()) {
        (Some(c), _) => format!("exit code {c}"),
        (None, Some(s)) => format!("killed by signal {s}"),
        _ => status.to_string(),
    }
}

/// The last lines of a participant's log, to quote when it died.
fn log_tail(log: &Option<PathBuf>) -> String {
    let Some(path) = log else { return String::new() };
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let lines: Vec<&str> = text.lines().rev().take(5).collect();
    if lines.is_empty() {
        String::new()
    } else {
        let tail: Vec<&str> = lines.into_iter().rev().collect();
        format!("; its log {} ends: {}", path.display(), tail.join(" | "))
    }
}

/// The participant's process: the coupler's child, or one the user started (its pid from the
/// rendezvous files once it has written it).
enum Process {
    Child(Child),
    User { rendezvous: PathBuf, name: String, run_id: String, pid: Option<u32> },
}

impl Process {
    /// `Some(reason)` once the process has ended.
    fn ended(&mut self, log: &Option<PathBuf>) -> Option<LinkErrorKind> {
        match self {
            Process::Child(child) => match child.try_wait() {
                Ok(Some(status)) => Some(LinkErrorKind::Exited {
                    status: describe(status),
                    code: status.code(),
                    log_tail: log_tail(log),
                }),
                _ => None,
            },
            Process::User { rendezvous, name, run_id, pid } => {
                if pid.is_none() {
                    *pid = crate::rendezvous::participant_pid(rendezvous, name, run_id);
                }
                match pid {
                    Some(p) if !crate::rendezvous::is_alive(*p) => Some(LinkErrorKind::Exited {
                        status: format!("process {p}, started by the user, ended"),
                        code: None,
                        log_tail: String::new(),
                    }),
                    _ => None,
                }
            }
        }
    }
}

/// The coupler's checks while it waits for a reply; `stop` keeps why the wait stopped.
struct ReplyWait<'a> {
    process: &'a mut Process,
    transport: &'a Transport,
    log: &'a Option<PathBuf>,
    timeout: Duration,
    deadline: Instant,
    stop: Option<LinkErrorKind>,
}

impl ReplyWait<'_> {
    fn stop_with(&mut self, kind: LinkErrorKind) -> Result<(), String> {
        self.stop = Some(kind);
        Err(String::new())
    }
}

impl KeepWaiting for ReplyWait<'_> {
    fn cheap(&mut self) -> Result<(), String> {
        match self.transport.termination_requested() {
            Some(code) => self.stop_with(LinkErrorKind::Terminated(code)),
            None => Ok(()),
        }
    }

    fn liveness(&mut self) -> Result<(), String> {
        if let Some(ended) = self.process.ended(self.log) {
            self.stop_with(ended)
        } else if Instant::now() > self.deadline {
            self.stop_with(LinkErrorKind::Timeout(self.timeout.as_secs_f64()))
        } else {
            Ok(())
        }
    }
}

/// A running participant process and its channel.
pub struct ParticipantLink {
    pub name: String,
    pub interface: InterfaceSpec,
    /// What the participant announced of its interface for its partners (Hello).
    pub announced: Vec<Announced>,
    transport: Rc<Transport>,
    process: Process,
    channel: Channel,
    log: Option<PathBuf>,
    timeout: Duration,
    values: Vec<f64>,
    finished: bool,
}

impl ParticipantLink {
    /// Starts the program, waits for its handshake, checks version and run, accepts it.
    pub fn launch(transport: Rc<Transport>, launch: &Launch) -> Result<Self, LinkError> {
        let name = launch.args.name.clone();
        let err = |kind| LinkError { participant: name.clone(), kind };
        // open the channel first, so the participant finds our ports when it starts
        let channel = transport
            .channel(&launch.args.run_id, &name, Side::Coupler)
            .map_err(|e| err(LinkErrorKind::Transport(e)))?;
        let stderr = match &launch.log {
            Some(path) => std::fs::File::create(path).map(Stdio::from).map_err(|e| {
                err(LinkErrorKind::Spawn { program: path.display().to_string(), reason: e.to_string() })
            })?,
            None => Stdio::inherit(),
        };
        let mut process = std::process::Command::new(&launch.program);
        process.args(&launch.extra_args).args(launch.args.to_args()).stdin(Stdio::null()).stderr(stderr);
        // participants written against the preCICE API learn the run from these
        process
            .env(crate::rendezvous::ENV_RUN_ID, &launch.args.run_id)
            .env(crate::rendezvous::ENV_COUPLER_PID, std::process::id().to_string())
            .env(crate::rendezvous::ENV_PARTICIPANT, &name);
        if let Some(dir) = &launch.workdir {
            process.current_dir(dir);
        }
        // own process group: a Ctrl-C on the terminal reaches the coupler, which stops the others
        std::os::unix::process::CommandExt::process_group(&mut process, 0);
        let child = process.spawn().map_err(|e| {
            err(LinkErrorKind::Spawn { program: launch.program.display().to_string(), reason: e.to_string() })
        })?;
        let mut link = ParticipantLink {
            name: name.clone(),
            interface: InterfaceSpec { meshes: vec![], reads: vec![], writes: vec![] },
            announced: Vec::new(),
            transport,
            process: Process::Child(child),
            channel,
            log: launch.log.clone(),
            timeout: launch.timeout,
            values: Vec::new(),
            finished: false,
        };
        let hello = link.receive()?;
        link.welcome(hello, &launch.args.run_id)?;
        Ok(link)
    }

    /// Opens the channel of a participant that the user starts; [`ParticipantLink::poll_hello`]
    /// then tells when it has connected. `rendezvous` is the folder where it writes its pid.
    pub fn await_user(
        transport: Rc<Transport>,
        name: &str,
        run_id: &str,
        rendezvous: &Path,
        timeout: Duration,
    ) -> Result<Self, LinkError> {
        let channel = transport
            .channel(run_id, name, Side::Coupler)
            .map_err(|e| LinkError { participant: name.to_string(), kind: LinkErrorKind::Transport(e) })?;
        Ok(ParticipantLink {
            name: name.to_string(),
            interface: InterfaceSpec { meshes: vec![], reads: vec![], writes: vec![] },
            announced: Vec::new(),
            transport,
            process: Process::User {
                rendezvous: rendezvous.to_path_buf(),
                name: name.to_string(),
                run_id: run_id.to_string(),
                pid: None,
            },
            channel,
            log: None,
            timeout,
            values: Vec::new(),
            finished: false,
        })
    }

    /// A user-started participant: `Ok(true)` once its handshake has arrived and been accepted,
    /// `Ok(false)` while it has not; an error when it is refused or its process ended.
    pub fn poll_hello(&mut self, run_id: &str) -> Result<bool, LinkError> {
        if let Some(kind) = self.process.ended(&self.log) {
            return Err(self.error(kind));
        }
        match self.channel.try_receive::<Reply>(&mut self.values) {
            Ok(None) => Ok(false),
            Ok(Some(hello)) => self.welcome(hello, run_id).map(|()| true),
            Err(e) => Err(self.error(LinkErrorKind::Transport(e))),
        }
    }

    /// Checks a Hello (version, run, name, meshes) and accepts or refuses it.
    fn welcome(&mut self, hello: Reply, run_id: &str) -> Result<(), LinkError> {
        let name = self.name.clone();
        let link = self;
        match hello {
            Reply::Hello { version, run_id: announced_run, name: announced, interface, announced: properties } => {
                let (run_id, expected_run) = (announced_run, run_id);
                let problem = if version != PROTOCOL_VERSION {
                    Some(format!("protocol version {version}, the coupler speaks {PROTOCOL_VERSION}"))
                } else if run_id != expected_run || announced != name {
                    Some(format!("handshake for run '{run_id}' as '{announced}'"))
                } else {
                    interface.meshes.iter().find_map(|m| m.validate().err())
                };
                if let Some(reason) = problem {
                    let _ = link.channel.send(&Command::Reject { reason: reason.clone() }, &[]);
                    return Err(link.error(LinkErrorKind::Protocol(reason)));
                }
                if let Some(problem) = properties.iter().find_map(|a| announced_problem(a, &interface)) {
                    let _ = link.channel.send(&Command::Reject { reason: problem.clone() }, &[]);
                    return Err(link.error(LinkErrorKind::Protocol(problem)));
                }
                link.interface = interface;
                link.announced = properties;
            }
            other => return Err(link.error(LinkErrorKind::Protocol(format!("expected Hello, got {other:?}")))),
        }
        link.channel.send(&Command::Welcome, &[]).map_err(|e| link.error(LinkErrorKind::Transport(e)))?;
        Ok(())
    }

    fn error(&self, kind: LinkErrorKind) -> LinkError {
        LinkError { participant: self.name.clone(), kind }
    }

    /// Waits for the next reply: bounded by the timeout, stops early if the process dies or the
    /// coupler is asked to terminate.
    fn receive(&mut self) -> Result<Reply, LinkError> {
        let mut wait = ReplyWait {
            process: &mut self.process,
            transport: &self.transport,
            log: &self.log,
            timeout: self.timeout,
            deadline: Instant::now() + self.timeout,
            stop: None,
        };
        let result = self.channel.receive::<Reply>(&mut self.values, &mut wait);
        match (result, wait.stop) {
            (_, Some(kind)) => Err(self.error(kind)),
            (Ok(Reply::Failed { kind, message }), None) => Err(self.error(LinkErrorKind::Failed(kind, message))),
            (Ok(reply), None) => Ok(reply),
            (Err(e), None) => Err(self.error(LinkErrorKind::Transport(e))),
        }
    }

    fn send(&mut self, command: &Command, values: &[&[f64]]) -> Result<(), LinkError> {
        self.channel
            .send(command, values)
            .map_err(|e| LinkError { participant: self.name.clone(), kind: LinkErrorKind::Transport(e) })
    }

    /// Splits a reply's values into the fields its headers name: every value belongs to one
    /// field, and each field has the size its announced mesh gives it.
    fn fields(&self, headers: &[FieldHeader]) -> Result<FieldSet, LinkError> {
        let protocol = |message: String| self.error(LinkErrorKind::Protocol(message));
        let mut set = FieldSet::new();
        let mut at = 0usize;
        for h in headers {
            self.check_announced(&h.name, h.len as usize).map_err(protocol)?;
            set.fields.push(unpack_field(h, &self.values, &mut at).map_err(protocol)?);
        }
        if at != self.values.len() {
            return Err(protocol(format!(
                "reply carries {} values, its field headers account for {at}",
                self.values.len()
            )));
        }
        Ok(set)
    }

    /// A written field of `len` values must be one the participant announced, sized by its mesh.
    fn check_announced(&self, name: &str, len: usize) -> Result<(), String> {
        let spec = self
            .interface
            .writes
            .iter()
            .find(|w| w.name == name)
            .ok_or_else(|| format!("field '{name}' was not announced as written"))?;
        let mesh = self
            .interface
            .meshes
            .iter()
            .find(|m| m.name == spec.mesh)
            .ok_or_else(|| format!("field '{name}' lives on mesh '{}', which was not announced", spec.mesh))?;
        let vertices = mesh.vertex_count();
        if len != vertices * spec.components as usize {
            return Err(format!(
                "field '{name}' has {len} values, mesh '{}' announced {vertices} vertices x {} components",
                mesh.name, spec.components
            ));
        }
        Ok(())
    }

    /// Asks for the participant's initial data (empty if it has none).
    /// Hands over the partners' announced properties on this participant's meshes.
    pub fn partner(&mut self, fields: &FieldSet) -> Result<(), LinkError> {
        let (headers, slices) = pack(fields);
        self.send(&Command::Partner { fields: headers }, &slices)?;
        match self.receive()? {
            Reply::PartnerTaken => Ok(()),
            other => Err(self.error(LinkErrorKind::Protocol(format!("expected PartnerTaken, got {other:?}")))),
        }
    }

    pub fn initial_data(&mut self) -> Result<FieldSet, LinkError> {
        self.send(&Command::InitialData, &[])?;
        match self.receive()? {
            Reply::InitialData { fields } => self.fields(&fields),
            other => Err(self.error(LinkErrorKind::Protocol(format!("expected InitialData, got {other:?}")))),
        }
    }

    /// Sends one advance; collect the answer with [`ParticipantLink::wait_advanced`] (so two
    /// participants can compute at the same time in parallel schemes).
    pub fn send_advance(
        &mut self,
        window: TimeWindow,
        save_checkpoint: bool,
        restore_checkpoint: bool,
        read: &FieldSet,
    ) -> Result<(), LinkError> {
        let (fields, slices) = pack(read);
        self.send(&Command::Advance { window, save_checkpoint, restore_checkpoint, fields }, &slices)
    }

    /// The written fields of the last advance and the participant's own compute time (s).
    pub fn wait_advanced(&mut self) -> Result<(FieldSet, f64), LinkError> {
        match self.receive()? {
            Reply::Advanced { fields, compute_seconds } => Ok((self.fields(&fields)?, compute_seconds)),
            other => Err(self.error(LinkErrorKind::Protocol(format!("expected Advanced, got {other:?}")))),
        }
    }

    /// Tells the participant that the window converged (its series row: `wait_accepted`), so
    /// that several participants accept at once.
    pub fn send_accept(&mut self, window: TimeWindow) -> Result<(), LinkError> {
        self.send(&Command::Accept { window }, &[])
    }

    /// The series row of the participant that was told to accept.
    pub fn wait_accepted(&mut self) -> Result<Metrics, LinkError> {
        match self.receive()? {
            Reply::Accepted { metrics } => Ok(metrics),
            other => Err(self.error(LinkErrorKind::Protocol(format!("expected Accepted, got {other:?}")))),
        }
    }

    /// Asks the participant to write a snapshot of its accepted state to `path`; returns its
    /// size (bytes) and the participant's time for it (s).
    pub fn write_snapshot(&mut self, path: &std::path::Path) -> Result<(u64, f64), LinkError> {
        self.send(&Command::WriteSnapshot { path: path.display().to_string() }, &[])?;
        match self.receive()? {
            Reply::SnapshotWritten { bytes, seconds } => Ok((bytes, seconds)),
            other => Err(self.error(LinkErrorKind::Protocol(format!("expected SnapshotWritten, got {other:?}")))),
        }
    }

    /// Asks the participant to take its state from the snapshot file `path`.
    pub fn read_snapshot(&mut self, path: &std::path::Path) -> Result<(), LinkError> {
        self.send(&Command::ReadSnapshot { path: path.display().to_string() }, &[])?;
        match self.receive()? {
            Reply::SnapshotRead => Ok(()),
            other => Err(self.error(LinkErrorKind::Protocol(format!("expected SnapshotRead, got {other:?}")))),
        }
    }

    /// Ends the participant: asks it to finish (summary values back), waits for the process to
    /// exit, kills it if it does not within `grace`.
    pub fn finish(&mut self, reason: &str, grace: Duration) -> Result<Metrics, LinkError> {
        self.timeout = self.timeout.min(grace);
        let result = match self.send(&Command::Finish { reason: reason.to_string() }, &[]) {
            Ok(()) => match self.receive() {
                Ok(Reply::Finished { metrics }) => Ok(metrics),
                Ok(other) => Err(self.error(LinkErrorKind::Protocol(format!("expected Finished, got {other:?}")))),
                Err(e) => Err(e),
            },
            Err(e) => Err(e),
        };
        if result.is_ok() && matches!(self.process, Process::User { .. }) {
            // the user's process goes on after the run as it likes
            self.finished = true;
        }
        self.reap(grace);
        result
    }

    /// Waits up to `grace` for the process to exit, then kills it. Idempotent. A process the
    /// user started is killed only here, after a failure (it did not finish the run).
    pub fn reap(&mut self, grace: Duration) {
        if self.finished {
            return;
        }
        self.finished = true;
        let deadline = Instant::now() + grace;
        match &mut self.process {
            Process::Child(child) => {
                while Instant::now() < deadline {
                    if let Ok(Some(_)) = child.try_wait() {
                        return;
                    }
                    std::thread::sleep(Duration::from_millis(5));
                }
                let _ = child.kill();
                let _ = child.wait();
            }
            Process::User { pid: Some(pid), .. } => {
                let pid = *pid;
                while Instant::now() < deadline && crate::rendezvous::is_alive(pid) {
                    std::thread::sleep(Duration::from_millis(5));
                }
                if crate::rendezvous::is_alive(pid) {
                    // not our child: std cannot signal it, the standard `kill` program can
                    let _ = std::process::Command::new("kill")
                        .args(["-KILL", &pid.to_string()])
                        .stderr(Stdio::null())
                        .status();
                    let gone = Instant::now() + Duration::from_secs(2);
                    while Instant::now() < gone && crate::rendezvous::is_alive(pid) {
                        std::thread::sleep(Duration::from_millis(5));
                    }
                }
            }
            Process::User { pid: None, .. } => {}
        }
    }

    /// The process id, if known (for tests and diagnostics).
    pub fn pid(&self) -> Option<u32> {
        match &self.process {
            Process::Child(child) => Some(child.id()),
            Process::User { pid, .. } => *pid,
        }
    }
}

impl Drop for ParticipantLink {
    fn drop(&mut self) {
        self.reap(Duration::from_millis(200));
    }
}
